"""Analytic derivatives of the lobes (brdf.models.derivatives) against finite differences
everywhere and against an independent 40-digit mpmath reference at the stiff edges
(alpha = 1e-4 at the specular peak, exponent 1e6, grazing directions)."""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

from brdf.models import create
from brdf.models.derivatives import supports, value_and_derivatives

WL = np.array([450.0, 550.0, 650.0])

MODELS = [
    ("lambert", {"albedo": [0.2, 0.3, 0.4]}),
    ("oren_nayar", {"sigma": 0.4}),
    ("oren_nayar", {"variant": "fujii", "sigma": 0.4}),
    ("phong", {"exponent": 30.0}),
    ("blinn_phong", {"exponent": 50.0, "ks": [0.2, 0.4, 0.6]}),
    ("ward", {"alpha": 0.2}),
    ("ward", {"alpha_x": 0.2, "alpha_y": 0.35}),
    ("ggx", {}),
    ("ggx", {"eta": [0.2, 1.1, 1.4], "k": [3.9, 2.6, 2.0], "alpha": 0.3}),
    ("ggx", {"fresnel": "dielectric", "eta": 1.5, "alpha": 0.3}),
    ("ggx", {"fresnel": "dielectric", "eta": 0.8, "alpha": 0.3}),  # total internal reflection
    ("ggx", {"fresnel": "schlick", "f0": 0.04, "shadowing": "separable"}),
    ("ggx", {"fresnel": "none", "alpha_x": 0.1, "alpha_y": 0.4}),
    ("beckmann", {"alpha": 0.3}),
    ("beckmann", {"alpha_x": 0.2, "alpha_y": 0.4, "shadowing": "separable",
                  "fresnel": "schlick", "f0": 0.1}),
]


def _dirs(rng, n):
    v = rng.normal(size=(n, 3))
    v[:, 2] = np.abs(v[:, 2]) + 0.02
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def pairs():
    rng = np.random.default_rng(3)
    wi, wo = _dirs(rng, 400), _dirs(rng, 400)
    wo[:5, 2] = -0.1  # below the horizon: value and derivatives 0
    wo[:5] /= np.linalg.norm(wo[:5], axis=1, keepdims=True)
    return wi, wo


def _central(model, name, wi, wo, wl):
    """Richardson-extrapolated central difference of f in the scalar parameter ``name``."""
    v = model.values[name]
    v = float(np.mean(v)) if not isinstance(v, float) else v
    lo, hi = next(p for p in model.params if p.name == name).bounds
    h = 1e-4 * max(abs(v), 1e-2)
    if lo is not None:
        h = min(h, 0.5 * (v - lo)) if v > lo else h
    if hi is not None:
        h = min(h, 0.5 * (hi - v)) if v < hi else h

    def d(h):
        fp = model.with_values(**{name: v + h}).eval(wi, wo, wavelength=wl)
        fm = model.with_values(**{name: v - h}).eval(wi, wo, wavelength=wl)
        return (fp - fm) / (2 * h)

    return (4 * d(h / 2) - d(h)) / 3


@pytest.mark.parametrize(("name", "kw"), MODELS, ids=[f"{n}-{i}" for i, (n, _) in
                                                      enumerate(MODELS)])
def test_derivatives_match_finite_differences(name, kw, pairs):
    wi, wo = pairs
    model = create(name, **kw)
    assert supports(model)
    f, deriv = value_and_derivatives(model, wi, wo, WL)
    # the derivative kernel's value against the eval kernel's: two code paths of one
    # model value (~60 operations, each within 2 ulp): 4 ulp x 60 = 240 ulp
    np.testing.assert_allclose(f, model.eval(wi, wo, wavelength=WL),
                               rtol=240 * np.finfo(np.float64).eps, atol=0)
    assert set(deriv) == {p.name for p in model.params}
    for pname, d in deriv.items():
        assert d.shape == f.shape and np.all(d[:5] == 0.0)
        # a spectral parameter given per band: the derivative in band l's value; the
        # finite difference moves all bands at once, which is the same because the
        # bands are independent
        ref = _central(create(name, **{**kw, pname: float(np.mean(model.values[pname]))})
                       if not isinstance(model.values[pname], float) else model,
                       pname, wi, wo, WL)
        if not isinstance(model.values[pname], float):
            m1 = create(name, **{**kw, pname: float(np.mean(model.values[pname]))})
            d = value_and_derivatives(m1, wi, wo, WL)[1][pname]
        scale = np.max(np.abs(ref))
        assert scale > 0, pname
        assert np.max(np.abs(d - ref)) <= 1e-6 * scale, pname


def test_sum_prefixes_and_grey_mode(pairs):
    wi, wo = pairs
    m = create("lambert", albedo=0.3) + create("ggx", fresnel="schlick", f0=0.05)
    f, d = value_and_derivatives(m, wi, wo)
    assert f.shape == (400,) and set(d) == {"lambert.albedo", "ggx.alpha", "ggx.f0"}
    g, dg = value_and_derivatives(m.components[1], wi, wo)
    np.testing.assert_array_equal(d["ggx.alpha"], dg["alpha"])
    np.testing.assert_allclose(f, m.eval(wi, wo), rtol=1e-15)


def test_models_without_derivatives_return_none(pairs):
    wi, wo = pairs
    m = create("lambert") + create("lafortune")
    assert not supports(m)
    assert value_and_derivatives(m, wi, wo) is None


# ------------------------------------------------------------------ mpmath edges
mp.mp.dps = 40


def _mp_vec(v):
    v = [mp.mpf(float(x)) for x in v]
    n = mp.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def _mp_conductor(c, eta, k):
    n = mp.mpc(eta, k)
    s2 = 1 - c * c
    root = mp.sqrt(n * n - s2)
    rs = (c - root) / (c + root)
    rp = (n * n * c - root) / (n * n * c + root)
    return (abs(rs) ** 2 + abs(rp) ** 2) / 2


def _mp_ggx(wi, wo, alpha, eta, k):
    """Textbook GGX (Walter 2007): D G2 F / (4 cos cos), height-correlated Smith."""
    h = [a + b for a, b in zip(wi, wo, strict=True)]
    hn = mp.sqrt(sum(x * x for x in h))
    h = [x / hn for x in h]
    cos_h = h[2]
    tan2_h = (1 - cos_h**2) / cos_h**2
    a2 = alpha * alpha
    d = 1 / (mp.pi * a2 * cos_h**4 * (1 + tan2_h / a2) ** 2)

    def lam(w):
        t2 = (1 - w[2] ** 2) / w[2] ** 2
        return (-1 + mp.sqrt(1 + a2 * t2)) / 2

    g2 = 1 / (1 + lam(wi) + lam(wo))
    c = sum(a * b for a, b in zip(wi, h, strict=True))
    return _mp_conductor(c, eta, k) * d * g2 / (4 * wi[2] * wo[2])


def _mp_blinn(wi, wo, n):
    h = [a + b for a, b in zip(wi, wo, strict=True)]
    cos_h = h[2] / mp.sqrt(sum(x * x for x in h))
    norm = (n + 2) * (n + 4) / (8 * mp.pi * (mp.power(2, -n / 2) + n))
    return norm * cos_h**n


EDGES = [  # (wi, wo): near the specular peak, and grazing
    ([0.3, 0.1, 0.95], [-0.3, -0.1001, 0.95]),
    ([0.0, 0.0, 1.0], [1e-3, 0.0, 1.0]),
    ([0.999999, 0.0, 1e-6], [-0.9, 0.2, 0.3]),
    ([0.7, 0.7, 1e-5], [-0.7, -0.7, 2e-5]),
]


@pytest.mark.parametrize("alpha", [1e-4, 3e-3, 0.9])
@pytest.mark.parametrize("edge", range(len(EDGES)))
def test_ggx_conductor_derivatives_at_the_stiff_edges(alpha, edge):
    wi64, wo64 = (np.array(v) / np.linalg.norm(v) for v in EDGES[edge])
    wi, wo = _mp_vec(wi64), _mp_vec(wo64)  # the same float64 directions, in 40 digits
    eta, k = 0.2, 3.9
    m = create("ggx", alpha=alpha, eta=eta, k=k)
    f, d = value_and_derivatives(m, wi64[None], wo64[None])
    ref_f = _mp_ggx(wi, wo, mp.mpf(alpha), eta, k)
    refs = {
        "alpha": mp.diff(lambda a: _mp_ggx(wi, wo, a, eta, k), mp.mpf(alpha)),
        "eta": mp.diff(lambda e: _mp_ggx(wi, wo, mp.mpf(alpha), e, k), mp.mpf(eta)),
        "k": mp.diff(lambda kk: _mp_ggx(wi, wo, mp.mpf(alpha), eta, kk), mp.mpf(k)),
    }
    # the value is as conditioned as the lobe is narrow (alpha 1e-4 near grazing): 1e-8
    assert float(f[0]) == pytest.approx(float(ref_f), rel=1e-8, abs=1e-300)
    for name, ref in refs.items():
        ref = float(ref)
        if ref == 0.0 or abs(ref) < 1e-250:
            assert abs(float(d[name][0])) < 1e-250
        else:
            assert float(d[name][0]) == pytest.approx(ref, rel=1e-6), name


@pytest.mark.parametrize("n", [1.0, 1e3, 1e6])
def test_blinn_phong_exponent_derivative_up_to_1e6(n):
    # a half-vector angle ~ 1/sqrt(n): inside the lobe, where the value is not 0
    t = 0.7 / np.sqrt(n)
    wi = np.array([np.sin(t), 0.0, np.cos(t)])
    wo = np.array([-np.sin(t) + 2e-3 / np.sqrt(n), 0.0, np.cos(t)])
    wo /= np.linalg.norm(wo)
    wim, wom = _mp_vec(wi), _mp_vec(wo)
    m = create("blinn_phong", kd=0.0, ks=1.0, exponent=n)
    _, d = value_and_derivatives(m, wi[None], wo[None])
    ref = float(mp.diff(lambda e: _mp_blinn(wim, wom, e), mp.mpf(n)))
    assert float(d["exponent"][0]) == pytest.approx(ref, rel=1e-6)
