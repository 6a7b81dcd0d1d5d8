"""Importance sampling of the analytic models: sample / pdf / weight.

Independent references: the pdf's quadrature over the sphere (it must integrate to 1,
or over the hemisphere to the observed fraction of valid samples), a chi-square
goodness-of-fit of the sampled directions against the pdf (brdf.models.chi2, in the
manner of Mitsuba 3's ChiSquareTest), the model's eval (weight = f cos / pdf) and the
quadrature albedo (white furnace: mean(weight) within 4 standard errors).  The full
grid of incidences and roughnesses at 10^6 samples is in
tests/regression/test_sampling_chi2.py (slow).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf.errors import BRDFTypeError, BRDFValueError
from brdf.geometry import spherical_to_direction
from brdf.models import create, sampling
from brdf.models.chi2 import bin_integrals, chi2_test

N_CHI2 = 200_000  # samples per chi-square test here (10^6 in the regression test)


def _kinds():
    return {
        "lambert": create("lambert", albedo=0.6),
        "oren_nayar": create("oren_nayar", albedo=0.8, sigma=0.4),
        "ggx": create("ggx", alpha=0.2),
        "ggx_aniso": create("ggx", alpha_x=0.08, alpha_y=0.4, fresnel="dielectric", eta=1.5),
        "beckmann": create("beckmann", alpha=0.3, fresnel="schlick", f0=0.5),
        "beckmann_aniso": create("beckmann", alpha_x=0.5, alpha_y=0.1),
        "phong": create("phong", kd=0.2, ks=0.7, exponent=40.0),
        "blinn_phong": create("blinn_phong", kd=0.3, ks=0.6, exponent=200.0),
        "sum": create("lambert", albedo=0.3)
        + create("ggx", alpha=0.05)
        + create("beckmann", alpha=0.6, fresnel="none"),
    }


KINDS = _kinds()


def _wi(theta, phi=0.4):
    return spherical_to_direction(np.array(theta), np.array(phi))


def _sphere_integral(pdf, n_quad=12):
    """∫ pdf over the whole sphere: the upper-hemisphere bins plus their mirror images."""
    up = bin_integrals(pdf, 40, 80, n_quad).sum()
    down = bin_integrals(lambda w: pdf(w * np.array([1.0, 1.0, -1.0])), 40, 80, n_quad).sum()
    return up + down


# ------------------------------------------------------------------ contract
def test_can_sample_flags_and_the_error_for_materials_without_sampling():
    for m in KINDS.values():
        assert m.can_sample
    for name in ("ward", "ashikhmin_shirley", "lafortune"):
        m = create(name)
        assert not m.can_sample
        with pytest.raises(BRDFTypeError, match="has no importance sampling"):
            m.sample([0, 0, 1.0], [[0.5, 0.5]])
        with pytest.raises(BRDFTypeError, match="has no importance sampling"):
            m.pdf([0, 0, 1.0], [0, 0, 1.0])
    mixed = create("lambert") + create("ward")
    assert not mixed.can_sample
    with pytest.raises(BRDFTypeError, match="Sum"):
        mixed.sample([0, 0, 1.0], [[0.5, 0.5]])


@pytest.mark.parametrize(
    "u, match",
    [
        ([[0.5, 1.0]], r"\[0, 1\)"),
        ([[-0.1, 0.5]], r"\[0, 1\)"),
        ([[0.5, 0.5, 0.5]], r"\(\.\.\., 2\)"),
    ],
)
def test_bad_u_is_one_clear_error(u, match):
    with pytest.raises(BRDFValueError, match=match):
        KINDS["ggx"].sample([0, 0, 1.0], u)


def test_shapes_broadcast_and_spectral_weights(rng):
    m = KINDS["ggx"]
    wo, pdf, w = m.sample(_wi(0.5), rng.random((2, 5, 2)))
    assert wo.shape == (2, 5, 3) and pdf.shape == (2, 5) and w.shape == (2, 5)
    gold = create("ggx", alpha=0.2, eta=[1.5, 0.43, 0.17], k=[1.9, 2.4, 3.6])
    wl = [450.0, 550.0, 650.0]
    wo, pdf, w = gold.sample(np.broadcast_to(_wi(0.5), (7, 3)), rng.random((7, 2)), wl)
    assert w.shape == (7, 3)
    assert gold.pdf(np.broadcast_to(_wi(0.5), (7, 3)), wo, wl).shape == (7,)


def test_mixture_probabilities_follow_the_documented_rule():
    """P_k proportional to the albedo estimates: lambert albedo, F(1) of the conductor."""
    eta, k = 0.958, 6.69
    f0 = ((eta - 1) ** 2 + k * k) / ((eta + 1) ** 2 + k * k)
    m = create("lambert", albedo=0.3) + create("ggx", alpha=0.2, eta=eta, k=k)
    probs = [p for p, _, _ in m._mixture(None)]
    np.testing.assert_allclose(probs, [0.3 / (0.3 + f0), f0 / (0.3 + f0)], rtol=1e-12)
    # a zero estimate is floored at 1e-3 of the largest: every lobe stays sampled
    m0 = create("lambert", albedo=0.0) + create("ggx", alpha=0.2, fresnel="none")
    probs = [p for p, _, _ in m0._mixture(None)]
    np.testing.assert_allclose(probs, [1e-3 / 1.001, 1 / 1.001], rtol=1e-12)


# ------------------------------------------------------------ pdf integrals
@pytest.mark.parametrize("dist", ["ggx", "beckmann"])
@pytest.mark.parametrize("alpha", [(0.05, 0.05), (0.8, 0.8), (0.1, 0.5)])
@pytest.mark.parametrize("theta", [0.0, 0.9, 1.45])
def test_vndf_pdf_integrates_to_one_over_the_sphere(dist, alpha, theta):
    """Unclipped at the horizon, the visible-normal pdf of wo is a density: ∫ = 1."""
    wi = _wi(theta)
    ax, ay = alpha
    nq = 24 if min(ax, ay) < 0.1 and theta > 1.2 else 12

    def pdf(w):
        return sampling.vndf_pdf(np.broadcast_to(wi, w.shape), w, ax, ay, dist)

    # 1e-3: the pdf is discontinuous at wo = -wi (h turns through a great circle there),
    # which the bin quadrature resolves to ~3e-4 for GGX alpha 0.8
    assert _sphere_integral(pdf, nq) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("n", [1.0, 40.0, 2000.0])
def test_power_lobe_pdf_integrates_to_one(n):
    axis = np.array([[0.6, 0.0, 0.8]])

    def pdf(w):
        return sampling.power_lobe_pdf(np.broadcast_to(axis, w.shape), w, n)

    assert _sphere_integral(pdf, 24 if n > 100 else 12) == pytest.approx(1.0, abs=2e-4)


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("theta", [0.3, 1.3])
def test_model_pdf_integrates_to_the_fraction_of_valid_samples(kind, theta, rng):
    """∫_H2 pdf = 1 - P(invalid); P(invalid) observed, 4 binomial standard errors."""
    m, wi, n = KINDS[kind], _wi(theta), 100_000
    wo, pdf, _ = m.sample(wi, rng.random((n, 2)))
    valid = np.mean(wo[:, 2] > 0)
    integral = bin_integrals(lambda w: m.pdf(np.broadcast_to(wi, w.shape), w), 40, 80, 12).sum()
    se = np.sqrt(max(valid * (1 - valid), 1.0 / n) / n)
    assert abs(integral - valid) <= 4 * se + 2e-4
    if kind in ("lambert", "oren_nayar"):
        assert integral == pytest.approx(1.0, abs=1e-6)


# ------------------------------------------------------------- consistency
@pytest.mark.parametrize("kind", sorted(KINDS))
def test_weight_is_f_cos_over_pdf(kind, rng):
    m, wi = KINDS[kind], _wi(1.0)
    wo, pdf, w = m.sample(wi, rng.random((20_000, 2)))
    wib = np.broadcast_to(wi, wo.shape)
    p2 = m.pdf(wib, wo)
    np.testing.assert_allclose(pdf, p2, rtol=1e-13, atol=0)
    f = m.eval(wib, wo)
    ok = pdf > 0
    assert np.all(w[~ok] == 0) and np.all(wo[~ok, 2] <= 0)
    ref = f[ok] * wo[ok, 2] / pdf[ok]
    np.testing.assert_allclose(w[ok], ref, rtol=1e-12, atol=0)
    assert np.all(np.isfinite(w)) and np.all(w >= 0)
    np.testing.assert_allclose(np.linalg.norm(wo, axis=1), 1.0, atol=1e-12)


def test_lambert_weight_is_exactly_its_albedo(rng):
    _, _, w = KINDS["lambert"].sample(_wi(0.7), rng.random((1000, 2)))
    np.testing.assert_allclose(w, 0.6, rtol=1e-12)


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("theta", [0.0, 0.8, 1.45])
def test_white_furnace_mc_albedo_matches_quadrature(kind, theta, rng):
    """mean(weight) against model.albedo (quadrature, ~1e-4): 4 standard errors."""
    m, wi, n = KINDS[kind], _wi(theta), 200_000
    _, _, w = m.sample(wi, rng.random((n, 2)))
    ref = float(m.albedo(wi))
    se = w.std() / np.sqrt(n)
    assert abs(w.mean() - ref) <= 4 * se + 2e-4 * ref, (w.mean(), ref, se)


# -------------------------------------------------------------- chi-square
def _chi2(m, wi, n=N_CHI2, **kw):
    wib = np.broadcast_to(wi, (1, 3))
    return chi2_test(
        lambda u: m.sample(wi, u)[0],
        lambda w: m.pdf(np.broadcast_to(wib, w.shape), w),
        n,
        seed=7,
        **kw,
    )


@pytest.mark.parametrize("kind", sorted(KINDS))
@pytest.mark.parametrize("theta", [0.2, 1.2])
def test_chi2_sampled_directions_follow_the_pdf(kind, theta):
    r = _chi2(KINDS[kind], _wi(theta))
    assert r.quadrature_error < 0.1
    assert r.p_value > 0.01, (r.statistic, r.dof)


def test_chi2_fails_on_the_ndf_pdf_without_visible_normal_weighting():
    """Walter 2007's pdf D(h) cosθh / (4 wo·h) is not what the VNDF sampler draws."""
    m, wi, a = create("ggx", alpha=0.5), _wi(1.2), 0.5

    def ndf_pdf(w):
        wib = np.broadcast_to(wi, w.shape)
        h = sampling.half_vector(wib, w)
        d = np.sum(w * h, axis=-1)
        p = sampling.ndf(h, a, a, "ggx") * h[:, 2] / (4.0 * np.where(d > 0, d, 1.0))
        return np.where((w[:, 2] > 0) & (d > 0), p, 0.0)

    r = chi2_test(lambda u: m.sample(wi, u)[0], ndf_pdf, N_CHI2, seed=7)
    assert r.p_value < 1e-6
    good = _chi2(m, wi)
    assert good.p_value > 0.01


def test_chi2_fails_on_a_slightly_wrong_roughness():
    """Sampling alpha = 0.2 against the pdf of alpha = 0.21 (5 %) is detected."""
    m, wi = create("beckmann", alpha=0.2), _wi(0.6)
    wrong = create("beckmann", alpha=0.21)
    r = chi2_test(
        lambda u: m.sample(wi, u)[0],
        lambda w: wrong.pdf(np.broadcast_to(wi, w.shape), w),
        N_CHI2,
        seed=7,
    )
    assert r.p_value < 1e-6


@pytest.mark.parametrize(
    "m",
    [
        create("ggx", alpha=1e-4),
        create("beckmann", alpha=1e-4),
        create("ggx", alpha=1.0),
        create("beckmann", alpha_x=1.0, alpha_y=1e-4),
        create("phong", exponent=1e6),
        create("blinn_phong", exponent=1e6),
        create("lambert") + create("beckmann", alpha=0.5),
    ],
    ids=repr,
)
@pytest.mark.parametrize(
    "wi", [[0, 0, 1.0], [np.sqrt(1 - 1e-16), 0, 1e-8], [0.6, 0, -0.8], [0, 1.0, 0.0]]
)
def test_edges_are_finite_and_below_the_horizon_gives_weight_zero(m, wi, rng):
    """Extreme roughness/exponents, wi on the normal, cos θi = 1e-8, wi below; u at 0 and
    just under 1 (RuntimeWarnings from brdf are errors in this suite)."""
    u = rng.random((500, 2))
    u[0], u[1] = 0.0, np.nextafter(1.0, 0.0)
    wo, pdf, w = m.sample(wi, u)
    assert np.all(np.isfinite(wo)) and np.all(np.isfinite(pdf)) and np.all(np.isfinite(w))
    assert np.all(w >= 0) and np.all(pdf >= 0)
    if wi[2] <= 0:
        assert np.all(w == 0) and np.all(pdf == 0)


def test_a_sampled_spectrum_parameter_needs_wavelength_for_pdf():
    m = create("lambert", albedo={"wavelengths": [400.0, 700.0], "values": [0.2, 0.5]})
    with pytest.raises(BRDFValueError, match="sample and pdf"):
        m.pdf([0, 0, 1.0], [0, 0, 1.0])
    assert float(m.pdf([0, 0, 1.0], [0, 0, 1.0], wavelength=[500.0])) == pytest.approx(1 / np.pi)
