"""ABC (Löw et al. 2012) and SGD (Bagher et al. 2012) at their published MERL parameters.

The reference here is a second, independent transcription of the formulas as the public
dj_brdf toolkit (Dupuy) writes them: scalar, from angles (θ, φ) rather than vectors, the
Rusinkiewicz half/difference angles, the V-groove masking with cos(φh - φo), the
Cook-Torrance g-form of the dielectric Fresnel, (1 - c²)/c² ... and mpmath for the SGD
shadowing's exponential (the published c reaches 1e38).  The model must agree to 1e-10
relative at random and near-specular direction pairs for every published material.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import mpmath
import numpy as np
import pytest

from brdf import materials, models
from brdf.errors import BRDFFileNotFoundError, BRDFKeyError, BRDFValueError
from brdf.models.published_fits import fits_dir, published_names, published_parameters
from brdf.models.sgd import ndf_normalisation, upper_gamma
from brdf.traits import CHANNEL_WAVELENGTHS

from ..conftest import SHARED_DATA

RTOL = 1e-10


@pytest.fixture(scope="module")
def fits() -> Path:
    """The published CSV folder ($BRDF_FITS_DIR or ../shared/data/fits); skip if absent."""
    try:
        return fits_dir(os.environ.get("BRDF_FITS_DIR") or SHARED_DATA / "fits")
    except BRDFFileNotFoundError:
        pytest.skip(f"published MERL fits absent ({SHARED_DATA / 'fits'}; the reference data "
                    "folder lives beside the checkout)")


def _angles(rng, n_random=12, n_specular=12):
    """(θi, φi, θo, φo) arrays: uniform pairs plus pairs within θh in [1e-4, 0.3] of the
    mirror direction (where the sharp published lobes live)."""
    ti = np.arccos(rng.uniform(0.02, 1.0, n_random + n_specular))
    pi_ = rng.uniform(0, 2 * np.pi, ti.size)
    to = np.arccos(rng.uniform(0.02, 1.0, n_random))
    po = rng.uniform(0, 2 * np.pi, n_random)
    # near specular: tilt the mirror direction by a small angle
    wi = _vec(ti[n_random:], pi_[n_random:])
    mirror = wi * np.array([-1.0, -1.0, 1.0])
    eps = 10 ** rng.uniform(-4, np.log10(0.3), n_specular)
    axis = np.cross(mirror, rng.normal(size=(n_specular, 3)))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    wo = mirror * np.cos(eps)[:, None] + axis * np.sin(eps)[:, None]
    wo[:, 2] = np.abs(wo[:, 2])
    to2 = np.arctan2(np.hypot(wo[:, 0], wo[:, 1]), wo[:, 2])
    po2 = np.arctan2(wo[:, 1], wo[:, 0])
    return ti, pi_, np.concatenate([to, to2]), np.concatenate([po, po2])


def _vec(t, p):
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)


def _half_diff(ti, pi_, to, po):
    """dj_brdf-style half angles (θh, φh) and cos θd, scalar."""
    wi = (math.sin(ti) * math.cos(pi_), math.sin(ti) * math.sin(pi_), math.cos(ti))
    wo = (math.sin(to) * math.cos(po), math.sin(to) * math.sin(po), math.cos(to))
    h = [a + b for a, b in zip(wi, wo, strict=True)]
    n = math.sqrt(sum(c * c for c in h))
    h = [c / n for c in h]
    th = math.atan2(math.hypot(h[0], h[1]), h[2])
    ph = math.atan2(h[1], h[0])
    cos_d = math.cos(th) * math.cos(ti) + math.cos(ph - pi_) * math.sin(th) * math.sin(ti)
    return th, ph, cos_d


def _fresnel_g(c, n):
    """Unpolarised dielectric Fresnel, Cook-Torrance's g form (dj_brdf's)."""
    g = math.sqrt(n * n + c * c - 1.0)
    a = (c * (g + c) - 1.0) / (c * (g - c) + 1.0)
    return 0.5 * (g - c) ** 2 / (g + c) ** 2 * (1.0 + a * a)


def ref_abc(q, ti, pi_, to, po, ch):
    th, ph, cos_d = _half_diff(ti, pi_, to, po)
    kd, a = q["kd"][ch], q["a"][ch]
    one_minus = 2.0 * math.sin(0.5 * th) ** 2
    d = a / (1.0 + q["b"] * one_minus) ** q["c"]
    cos_do = math.cos(th) * math.cos(to) + math.cos(ph - po) * math.sin(th) * math.sin(to)
    g = min(1.0, 2.0 * math.cos(to) * math.cos(th) / cos_do,
            2.0 * math.cos(ti) * math.cos(th) / cos_d)
    f = _fresnel_g(cos_d, q["eta"])
    return kd / math.pi + f * d * g / (math.pi * math.cos(ti) * math.cos(to))


def _ref_g1(theta, theta0, c, k, lam):
    t = max(0.0, theta - theta0)
    with mpmath.workdps(60):  # 1 - e cancels when c t^k ~ 1e-16 and lam ~ 1e7
        e = mpmath.exp(mpmath.mpf(c) * mpmath.mpf(t) ** k)
        return float(min(1, max(0, 1 + lam * (1 - e))))


def ref_sgd(q, ti, pi_, to, po, ch):
    th, _, cos_d = _half_diff(ti, pi_, to, po)
    v = {k: q[k][ch] for k in q}
    c2 = math.cos(th) ** 2
    ax = v["alpha"] + math.tan(th) ** 2 / v["alpha"]
    d = v["kap"] * math.exp(-ax) / (math.pi * ax ** v["p"] * c2 * c2)
    f = v["f0"] - cos_d * v["f1"] + (1.0 - cos_d) ** 5 * (1.0 - v["f0"])
    g = (_ref_g1(ti, v["theta0"], v["c"], v["k"], v["lam"])
         * _ref_g1(to, v["theta0"], v["c"], v["k"], v["lam"]))
    return (v["rho_d"] + v["rho_s"] * f * d * g / (math.cos(ti) * math.cos(to))) / math.pi


REFS = {"abc": ref_abc, "sgd": ref_sgd}


@pytest.mark.parametrize("name", ["abc", "sgd"])
def test_every_published_material_matches_independent_transcription(fits, name):
    rng = np.random.default_rng(2012)
    ti, pi_, to, po = _angles(rng)
    wi, wo = _vec(ti, pi_), _vec(to, po)
    names = published_names(name, fits)
    assert len(names) == 100
    worst, spec_seen = 0.0, 0
    for material in names:
        q = published_parameters(name, material, fits)
        got = materials.published(name, material, fits).eval(wi, wo)
        assert got.shape == (ti.size, 3)
        ref = np.array([[REFS[name](q, *a, ch) for ch in range(3)]
                        for a in zip(ti, pi_, to, po, strict=True)])
        err = np.abs(got - ref) / np.maximum(np.abs(ref), 1e-300)
        worst = max(worst, float(err.max()))
        assert err.max() <= RTOL, (material, float(err.max()))
        diffuse = np.array(q["kd" if name == "abc" else "rho_d"]) / np.pi
        spec_seen += int(np.any(ref > 2 * diffuse))  # the glossy term was exercised
    assert spec_seen >= 95, spec_seen  # the pairs reach every lobe, not only the diffuse term
    assert worst < RTOL


def test_ndf_integral_closed_form_and_published_normalisation(fits):
    # kap alpha Γ(1 - p, alpha) against a quadrature of D cos θh over the hemisphere
    from scipy import integrate

    q = published_parameters("sgd", "gold-metallic-paint", fits)
    m = models.create("sgd", **q)
    closed = m.ndf_integral(WL)
    for ch in range(3):
        a, p, kap = q["alpha"][ch], q["p"][ch], q["kap"][ch]

        def integrand(t, a=a, p=p, kap=kap):
            x = a + math.tan(t) ** 2 / a
            return (2 * math.pi * kap * math.exp(-x) / (math.pi * x ** p * math.cos(t) ** 4)
                    * math.cos(t) * math.sin(t))

        num, _ = integrate.quad(integrand, 0, math.pi / 2, points=[math.atan(math.sqrt(a))],
                                epsabs=0, epsrel=1e-12, limit=200)
        assert closed[ch] == pytest.approx(num, rel=1e-9)
    # the published kap is the NDF's normalisation for every material but chrome (whose
    # alpha were hand-rounded in the table): a check of the x = alpha + tan²/alpha convention
    off = []
    for material in published_names("sgd", fits):
        q = published_parameters("sgd", material, fits)
        r = np.array(q["kap"]) / ndf_normalisation(q["alpha"], q["p"])
        if np.abs(r - 1).max() > 1e-4:
            off.append(material)
    assert off == ["chrome"]


@pytest.mark.parametrize("s", [-1.7, -1.0, -0.5, 0.0, 1e-9, 0.3, 1.0, 2.5])
@pytest.mark.parametrize("x", [1e-5, 0.1, 2.0, 30.0])
def test_upper_gamma_against_mpmath(s, x):
    ref = float(mpmath.gammainc(s, a=x))
    assert upper_gamma(s, x) == pytest.approx(ref, rel=1e-11)


def test_upper_gamma_rejects_bad_range():
    with pytest.raises(BRDFValueError, match="x must be > 0"):
        upper_gamma(-0.5, 0.0)
    with pytest.raises(BRDFValueError, match="s must be finite"):
        upper_gamma(float("nan"), 1.0)


ABC_Q = dict(kd=[0.1, 0.2, 0.3], a=[50.0, 40.0, 30.0], b=1e4, c=0.8, eta=2.2)


def _sgd_q(fits=None):
    return dict(rho_d=[0.05, 0.03, 0.02], rho_s=[0.04, 0.6, 0.3], alpha=[0.015, 0.03, 0.05],
                p=[0.46, 0.45, 1.3], f0=[6.0, 0.24, 0.58], f1=[5.0, 0.18, 0.48],
                kap=[46.4, 24.6, 14.8], lam=[2.6, 2.9, 0.0], c=[1e38, 1e-7, 5e-8],
                k=[47.8, 36.3, 31.6], theta0=[0.2, 0.07, -0.07])


MODELS = {"abc": lambda: models.create("abc", **ABC_Q),
          "sgd": lambda: models.create("sgd", **_sgd_q())}
WL = list(CHANNEL_WAVELENGTHS)


@pytest.mark.parametrize("name", ["abc", "sgd"])
def test_reciprocity_and_horizon(name, rng):
    m = MODELS[name]()
    v = rng.normal(size=(2000, 3))
    v[:, 2] = np.abs(v[:, 2])
    wi = v / np.linalg.norm(v, axis=1, keepdims=True)
    wo = np.roll(wi, 1, axis=0)
    a, b = m.eval(wi, wo, WL), m.eval(wo, wi, WL)
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)
    assert np.all(np.isfinite(a)) and np.all(a >= 0)
    below = wo * np.array([1.0, 1.0, -1.0])
    assert np.all(m.eval(wi, below, WL) == 0)
    flat = np.array([[1.0, 0.0, 0.0]])
    assert np.all(m.eval(flat, wo[:5], WL) == 0)
    # grazing: finite, non-negative, and at the mirror direction too
    g = np.array([[math.sqrt(1 - 1e-16), 0.0, 1e-8]])
    for w2 in (g * np.array([-1, -1, 1]), g, wi[:3]):
        f = m.eval(np.broadcast_to(g, w2.shape), w2, WL)
        assert np.all(np.isfinite(f)) and np.all(f >= 0), f
    # wi == wo == normal
    n = np.array([[0.0, 0.0, 1.0]])
    assert np.all(np.isfinite(m.eval(n, n, WL)))


@pytest.mark.parametrize("name", ["abc", "sgd"])
def test_albedo_finite(fits, name):
    # energy sanity on three published materials per model: finite, positive directional
    # albedo by the toolkit's quadrature (the published fits are not all energy conserving:
    # the numbers are reported, not bounded by 1)
    for material in ("gold-metallic-paint", "blue-acrylic", "white-diffuse-bball"):
        m = materials.published(name, material, fits).model
        wi = _vec(np.radians([0.0, 45.0, 80.0]), np.zeros(3))
        a = m.albedo(wi, WL)
        assert a.shape == (3, 3)
        assert np.all(np.isfinite(a)) and np.all(a > 0), (material, a)
        assert np.all(a < 5.0), (material, a)


def test_parameter_errors():
    with pytest.raises(BRDFValueError, match=r"abc\.kd"):
        models.create("abc", kd=1.5)
    with pytest.raises(BRDFValueError, match=r"abc\.eta"):
        models.create("abc", eta=0.8)
    with pytest.raises(BRDFValueError, match=r"sgd\.alpha"):
        models.create("sgd", alpha=0.0)
    with pytest.raises(BRDFValueError, match=r"sgd\.theta0"):
        models.create("sgd", theta0=2.0)
    with pytest.raises(BRDFKeyError, match="lambda"):
        models.create("sgd", **{"lambda": 1.0})
    with pytest.raises(BRDFValueError, match="3 values but wavelength has 2"):
        models.create("sgd", **_sgd_q()).eval([0, 0, 1.0], [0, 0, 1.0], WL[:2])


def test_loader_errors(fits, tmp_path):
    with pytest.raises(BRDFKeyError, match="did you mean 'gold-metallic-paint'"):
        materials.published("abc", "gold-metalic-paint", fits)
    with pytest.raises(BRDFKeyError, match="did you mean 'abc'"):
        materials.published("abd", "gold-metallic-paint", fits)
    with pytest.raises(BRDFFileNotFoundError, match="published MERL fits were not found"):
        materials.published("abc", "gold-metallic-paint", tmp_path / "nowhere")
    # SGD's otherName is accepted and gives the same parameters
    assert materials.published("sgd", "metallic-gold", fits).name == "sgd:gold-metallic-paint"
    assert (published_parameters("sgd", "metallic-gold", fits)
            == published_parameters("sgd", "gold-metallic-paint", fits))


def test_registry_spec_and_material(fits):
    from brdf import materials

    assert {"abc", "sgd"} <= set(models.available())
    m = materials.load("abc:kd=rgb(0.1,0.2,0.3),a=rgb(50,40,30),b=1e4,c=0.8,eta=2.2")
    assert m.traits.colour == "rgb"
    wi, wo = _vec(np.array([0.4]), np.array([0.0])), _vec(np.array([0.45]), np.array([np.pi]))
    np.testing.assert_allclose(m.eval(wi, wo), MODELS["abc"]().eval(wi, wo, WL), rtol=1e-14)
    pub = materials.published("sgd", "gold-metallic-paint", fits)
    back = materials.load(materials.spec.spec_text(pub))
    np.testing.assert_allclose(back.eval(wi, wo), pub.eval(wi, wo), rtol=1e-14)
    assert models.from_dict(pub.model.to_dict()).values.keys() == pub.model.values.keys()
    s = models.create("lambert", albedo=0.1) + MODELS["sgd"]()
    assert np.all(np.isfinite(s.eval(wi, wo, WL)))
