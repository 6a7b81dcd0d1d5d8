"""Energy: closed-form albedos, Phong normalisations, the mirror limit, albedo <= 1.

The hemispherical integrals here use their own quadrature, centred on the mirror
direction r of wi (``model.albedo`` integrates over the half vector instead):
wo = cos t r + sin t (cos p u + sin p v), u the component of the normal
orthogonal to r; for each p the visible range is t in [0, t_c(p)] with
tan t_c = -r_z / (u_z cos p), so the integrand is smooth on the domain;
composite Gauss-Legendre in t on panels doubling from the lobe width, and in p on
panels clustered around p = ±π/2 where t_c turns fast at grazing incidence.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import models
from brdf.geometry import spherical_to_direction


def hemi_integral(model, theta_i, width, *, n_t=16, n_p=8, cone=None, moment=False,
                  phi_i=0.3, p_scale=1.0):
    """∫ f(wi, wo) cosθo dωo (optionally only within angle ``cone`` of the mirror, or the
    f-cos-weighted integral of the angle to the mirror when ``moment``)."""
    wi = spherical_to_direction(theta_i, phi_i)
    r = wi * np.array([-1.0, -1.0, 1.0])
    z = np.array([0.0, 0.0, 1.0])
    u = z - r[2] * r
    nu = np.linalg.norm(u)
    u = np.array([np.cos(phi_i + np.pi), np.sin(phi_i + np.pi), 0.0]) if nu < 1e-12 else u / nu
    v = np.cross(r, u)
    edges = [0.0]
    b = width / 8
    while b < np.pi:
        edges.append(b)
        b *= 2
    edges = np.array(sorted(set(edges + [np.pi / 2, np.pi])))  # r·wo = 0 is a kink
    x, w = np.polynomial.legendre.leggauss(n_t)
    # azimuth: Gauss-Legendre panels clustered where t_c(p) turns fast (p = ±π/2, width
    # ~ r_z / u_z at grazing incidence) and where a half-vector lobe, squeezed by cosθi
    # across the plane of incidence, is longest (p = 0, π)
    centres = [0.0, np.pi / 2, np.pi, 1.5 * np.pi, 2 * np.pi]
    pe = list(centres)
    d = min(max(r[2], 1e-6), p_scale) / 4
    while d < np.pi / 4:
        pe += [c + sgn * d for c in centres for sgn in (-1, 1)]
        d *= 2
    pe = np.array(sorted({e for e in pe if 0.0 <= e <= 2 * np.pi}))
    xp, wp = np.polynomial.legendre.leggauss(n_p)
    p = ((0.5 * np.diff(pe))[:, None] * xp + (0.5 * (pe[1:] + pe[:-1]))[:, None]).ravel()
    wpp = ((0.5 * np.diff(pe))[:, None] * wp).ravel()
    tc = np.arctan2(r[2], -u[2] * np.cos(p))
    if cone is not None:
        tc = np.minimum(tc, cone)
    lo = np.minimum(edges[:-1, None], tc)
    hi = np.minimum(edges[1:, None], tc)
    t = (0.5 * (hi - lo))[..., None] * x + (0.5 * (hi + lo))[..., None]
    wt = (0.5 * (hi - lo))[..., None] * w * np.sin(t) * wpp[None, :, None]
    pp = np.broadcast_to(p[None, :, None], t.shape)
    wo = (np.cos(t)[..., None] * r + np.sin(t)[..., None] * (
        np.cos(pp)[..., None] * u + np.sin(pp)[..., None] * v)).reshape(-1, 3)
    wo /= np.linalg.norm(wo, axis=1)[:, None]
    ok = wo[:, 2] > 0
    f = model.eval(wi, wo[ok])
    g = wt.reshape(-1)[ok] * wo[ok, 2]
    if moment:
        g = g * t.reshape(-1)[ok]
    return float(np.sum(f * g))


ANGLES = [0.0, 0.4, 0.8, 1.2, 1.45, 1.55]


@pytest.mark.parametrize("theta", ANGLES)
def test_lambert_closed_form(theta):
    m = models.create("lambert", albedo=0.7)
    assert hemi_integral(m, theta, 1.0) == pytest.approx(0.7, rel=1e-9)
    assert float(m.albedo(spherical_to_direction(theta, 0.0))) == pytest.approx(0.7, rel=1e-9)


@pytest.mark.parametrize("theta", ANGLES)
def test_phong_closed_form_n1(theta):
    """n = 1: ∫ max(0, r·w) max(0, z·w) dω = 2/3 ((π - γ) cos γ + sin γ), γ = θi."""
    m = models.create("phong", kd=0.0, ks=1.0, exponent=1.0)
    ref = ((np.pi - theta) * np.cos(theta) + np.sin(theta)) / np.pi
    assert hemi_integral(m, theta, 1.0) == pytest.approx(ref, rel=1e-8)
    # model.albedo integrates over h, where the kink r·wo = 0 is not on a panel edge
    assert float(m.albedo(spherical_to_direction(theta, 0.0))) == pytest.approx(ref, rel=5e-4)


@pytest.mark.parametrize("n", [1.0, 10.0, 1e3, 1e6])
@pytest.mark.parametrize("name", ["phong", "blinn_phong"])
def test_normal_incidence_albedo_is_ks(name, n):
    m = models.create(name, kd=0.0, ks=0.8, exponent=n)
    assert hemi_integral(m, 0.0, 1 / np.sqrt(n)) == pytest.approx(0.8, rel=1e-6)


@pytest.mark.parametrize("theta", [0.3, 0.8, 1.2])
def test_phong_unclipped_albedo_is_ks_cos(theta):
    """A narrow lobe not cut by the horizon: albedo = ks cos θi exactly."""
    m = models.create("phong", kd=0.0, ks=1.0, exponent=1e3)
    assert hemi_integral(m, theta, 0.03) == pytest.approx(np.cos(theta), rel=1e-7)


def test_blinn_phong_normalisation_candidates():
    """At n = 10: (n+8)/(8π) gains energy (1.075), (n+2)/(8π) loses it (0.72), the
    exact factor (n+2)(n+4)/(8π(2^(-n/2)+n)) (used) gives 1."""
    n = 10.0
    raw = models.create("blinn_phong", kd=0.0, ks=1.0, exponent=n)
    from brdf.models.phong import blinn_phong_norm

    integral = hemi_integral(raw, 0.0, 0.3) / blinn_phong_norm(n)  # ∫ cos^n θh cos θo dω
    assert (n + 8) / (8 * np.pi) * integral == pytest.approx(1.075, abs=5e-4)
    assert (n + 2) / (8 * np.pi) * integral == pytest.approx(0.7166, abs=5e-4)
    assert (n + 2) * (n + 4) / (8 * np.pi * (2 ** (-n / 2) + n)) * integral == pytest.approx(
        1.0, rel=1e-9)


@pytest.mark.parametrize("name", ["phong", "blinn_phong"])
def test_mirror_limit(name):
    """Exponents 10 (eggshell), 100 (mildly shiny), 1000 (really glossy), 10000 (nearly
    mirror): the reflected energy concentrates around the mirror direction."""
    theta = 0.5
    fractions, spreads = [], []
    for n in (10.0, 100.0, 1e3, 1e4):
        m = models.create(name, kd=0.0, ks=1.0, exponent=n)
        total = hemi_integral(m, theta, 1 / np.sqrt(n))
        fractions.append(hemi_integral(m, theta, 1 / np.sqrt(n), cone=0.1) / total)
        spreads.append(hemi_integral(m, theta, 1 / np.sqrt(n), moment=True) / total)
    assert np.all(np.diff(fractions) > 0), fractions
    assert fractions[0] < 0.1 and fractions[-1] > 0.99, fractions
    ratios = np.array(spreads[:-1]) / np.array(spreads[1:])
    # mean angle to the mirror shrinks like n^(-1/2)  (ratio sqrt(10) = 3.16 per decade)
    assert np.all(np.abs(ratios[1:] / np.sqrt(10) - 1) < 0.05), ratios
    assert spreads[-1] < 3 / np.sqrt(1e4)


SWEEP = [
    ("lambert", dict(albedo=1.0), 1.0),
    ("oren_nayar", dict(albedo=1.0, sigma=0.0, variant="fujii"), 1.0),
    ("oren_nayar", dict(albedo=1.0, sigma=0.3, variant="fujii"), 1.0),
    ("oren_nayar", dict(albedo=1.0, sigma=1.0, variant="fujii"), 1.0),
    ("phong", dict(kd=0.0, ks=1.0, exponent=1.0), 1.0),
    ("phong", dict(kd=0.5, ks=0.5, exponent=1e6), 1e-3),
    ("blinn_phong", dict(kd=0.0, ks=1.0, exponent=1.0), 1.0),
    ("blinn_phong", dict(kd=0.0, ks=1.0, exponent=30.0), 0.2),
    ("blinn_phong", dict(kd=0.0, ks=1.0, exponent=1e6), 1e-3),
    ("ashikhmin_shirley", dict(rd=1.0, rs=0.0, nu=10.0, nv=10.0), 0.3),
    ("ashikhmin_shirley", dict(rd=0.0, rs=1.0, nu=1.0, nv=1.0), 1.0),
    ("ashikhmin_shirley", dict(rd=0.5, rs=0.5, nu=10.0, nv=1e3), 0.03, 0.1),
    ("ashikhmin_shirley", dict(rd=0.0, rs=1.0, nu=1e5, nv=1e5), 3e-3),
    ("lafortune", dict(kd=0.0, ks_1=1.0, n_1=1.0), 1.0),
    ("lafortune", dict(kd=0.0, ks_1=1.0, n_1=1e5), 3e-3),
    ("lafortune", dict(kd=0.0, ks_1=1.0, n_1=3.0, cx_1=1.0, cy_1=1.0, cz_1=1.0), 1.0),
    ("lafortune", dict(kd=0.0, ks_1=1.0, n_1=3.0, cx_1=-1.0, cy_1=-1.0, cz_1=0.3), 1.0),
]
for _a in (1e-4, 1e-2, 0.3, 1.0):
    SWEEP += [("ward", dict(kd=0.0, ks=1.0, alpha=_a), _a)]
    for _d in ("ggx", "beckmann"):
        for _sh in ("correlated", "separable"):
            SWEEP += [(_d, dict(alpha=_a, fresnel="none", shadowing=_sh), _a)]
SWEEP += [
    ("ward", dict(kd=0.0, ks=1.0, alpha_x=0.05, alpha_y=0.5), 0.05, 0.1),
    ("ggx", dict(alpha_x=0.02, alpha_y=0.4, fresnel="none"), 0.02, 0.05),
    ("beckmann", dict(alpha_x=0.4, alpha_y=0.02, fresnel="none", shadowing="separable"), 0.02,
     0.05),
    ("ggx", dict(alpha=0.2, fresnel="conductor", eta=0.2, k=3.9), 0.2),
]
# total internal reflection: F has an infinite slope at the critical angle, so the
# quadratures converge slowly there; checked separately with a looser consistency


@pytest.mark.slow
def test_albedo_with_total_internal_reflection():
    m = models.create("ggx", alpha=0.2, fresnel="dielectric", eta=0.6)
    for theta in ANGLES:
        a = hemi_integral(m, theta, 0.2, n_t=32, n_p=16)
        assert a <= 1 + 1e-3
        b = float(m.albedo(spherical_to_direction(theta, 0.3), n_theta=24, n_phi=16))
        assert b == pytest.approx(a, rel=2e-2), (theta, a, b)


@pytest.mark.parametrize("theta", [1.2, 1.45, 1.55])
def test_oren_nayar_qualitative_energy_excess_is_bounded(theta):
    """The qualitative model (the default) is not exactly energy conserving at grazing
    incidence: its excess stays below 1.6 % (1.53 % measured at σ = 0.2, documented in
    OrenNayar's docstring); the "fujii" variant is in the <= 1 sweep."""
    worst = 0.0
    for sigma in (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.6, 1.0, 1.5):
        m = models.create("oren_nayar", albedo=1.0, sigma=sigma)
        worst = max(worst, hemi_integral(m, theta, 1.0))
    assert worst <= 1.016
    assert worst > 1.0  # the excess is real, not a test artefact


@pytest.mark.slow
@pytest.mark.parametrize("case", SWEEP, ids=[f"{c[0]}-{i}" for i, c in enumerate(SWEEP)])
def test_albedo_at_most_one(case):
    """Entries: (model, parameters, lobe width, [anisotropy ratio: then the incidence
    plane is put along a lobe axis, φi = 0, so that the azimuth panels align])."""
    name, kw, width = case[:3]
    aniso = len(case) > 3
    extra = dict(phi_i=0.0, p_scale=case[3]) if aniso else {}
    m = models.create(name, **kw)
    for theta in ANGLES:
        a = hemi_integral(m, theta, width, n_p=16 if aniso else 8, **extra)
        a2 = hemi_integral(m, theta, width, n_t=24, n_p=32 if aniso else 12, **extra)
        assert abs(a - a2) < 2e-4 * max(a2, 1e-3), (theta, a, a2)  # the quadrature converged
        assert a2 <= 1 + 1e-3, f"{name} {kw} theta_i={theta}: albedo {a2}"
        # the model's own quadrature (over the half vector)
        b = float(m.albedo(spherical_to_direction(theta, extra.get("phi_i", 0.3))))
        assert b == pytest.approx(a2, rel=2e-3, abs=1e-6), (theta, a2, b)
