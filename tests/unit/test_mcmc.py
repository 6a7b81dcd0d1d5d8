"""Bayesian estimation (brdf.fit.sample): likelihood, priors, convergence, resume, colour."""

from __future__ import annotations

import json

import colour
import h5py
import numpy as np
import pytest
from scipy import stats

import brdf.models as M
from brdf.errors import BRDFKeyError, BRDFValueError
from brdf.fit import sample
from brdf.fit.bayes.likelihood import LogPosterior, _prepare
from brdf.fit.bayes.priors import Prior, default_prior, resolve_priors
from brdf.fit.data import as_fit_data
from brdf.fit.layout import Layout
from tests.conftest import random_hemisphere


def _data(model, n, rel_noise, seed, floor=1e-3):
    rng = np.random.default_rng(seed)
    wi, wo = random_hemisphere(rng, n), random_hemisphere(rng, n)
    f = model.eval(wi, wo)
    sig = rel_noise * f + floor
    return {"wi": wi, "wo": wo, "values": f + sig * rng.standard_normal(n), "sigma": sig}


GLOSSY = M.create("lambert", albedo=0.4) + M.create("ggx", alpha=0.25)
GLOSSY_FIXED = ["ggx.eta", "ggx.k"]


# ----------------------------------------------------------------- likelihood
@pytest.mark.parametrize("likelihood", ["gaussian", "student_t"])
def test_log_likelihood_matches_scipy(likelihood):
    """The generic path against scipy.stats' densities (an independent reference)."""
    d = _data(GLOSSY, 200, 0.05, 1)
    fd = as_fit_data(d)
    lay = Layout(GLOSSY, None, fixed=GLOSSY_FIXED)
    pri = resolve_priors(lay.decls, lay.free_names(), None)
    post = LogPosterior(lay, fd, pri, likelihood=likelihood, nu=5.0, batched=False)
    theta = np.array([0.41, 0.24])
    f = M.create("lambert", albedo=0.41).eval(d["wi"], d["wo"]) + M.create(
        "ggx", alpha=0.24).eval(d["wi"], d["wo"])
    if likelihood == "gaussian":
        ref = stats.norm.logpdf(d["values"], f, d["sigma"]).sum() + 0.5 * np.log(2 * np.pi) * 200
    else:
        ref = stats.t.logpdf(d["values"], 5.0, f, d["sigma"]).sum()
    s = post.coordinates(theta)[None]
    got = post(s)[0] - post.log_prior(s)[0]
    assert got == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("discrepancy", [False, True])
@pytest.mark.parametrize("likelihood", ["gaussian", "student_t"])
@pytest.mark.parametrize("with_sigma", [True, False])
def test_batched_kernel_equals_walker_by_walker(discrepancy, likelihood, with_sigma):
    models = [
        (M.create("ggx", alpha=0.2), ["eta", "k"]),
        (M.create("lambert", albedo=0.3) + M.create("beckmann", alpha=0.1, fresnel="schlick",
                                                     f0=0.05), []),
        (M.create("lambert", albedo=0.3) + M.create("ggx", alpha=0.1, fresnel="dielectric",
                                                     shadowing="separable"), ["ggx.eta"]),
        (M.create("beckmann", alpha=0.3, shadowing="separable"), []),
    ]
    rng = np.random.default_rng(3)
    for model, fixed in models:
        d = _data(model, 300, 0.05, 2)
        if not with_sigma:
            d["sigma"] = None
        fd = as_fit_data(d)
        lay = Layout(model, None, fixed=fixed)
        pri = resolve_priors(lay.decls, lay.free_names(), None)
        kw = dict(likelihood=likelihood, discrepancy=discrepancy)
        fast, slow = LogPosterior(lay, fd, pri, **kw), LogPosterior(lay, fd, pri, batched=False,
                                                                  **kw)
        assert fast._batch is not None and slow._batch is None
        theta0 = np.array([np.mean(v) for k, v in model.values.items() if k not in fixed]
                          + [0.02] * len(fast.extra))
        # 37 walkers: two full blocks of the kernel and a partial one
        s = fast.coordinates(theta0)[None] + 0.01 * rng.standard_normal((37, fast.ndim))
        np.testing.assert_allclose(fast(s), slow(s), rtol=1e-11)


@pytest.mark.parametrize("noise", [False, True])
def test_compiled_coordinates_and_prior_equal_the_numpy_ones(noise):
    """The fused natural-values + prior pass against natural() and log_prior(), to a few
    ulps, with walkers outside the box and outside the (r, g) map's domain."""
    model = M.create("ggx", alpha=0.2, eta=1.2, k=3.0)
    d = _data(model, 80, 0.05, 4)
    if noise:
        d["sigma"] = None
    fd = as_fit_data(d)
    lay = Layout(model, None)
    pri = resolve_priors(lay.decls, lay.free_names(), None)
    post = LogPosterior(lay, fd, pri, fresnel="rg", discrepancy=True)
    assert post._fast is not None and post.rg is not None
    rng = np.random.default_rng(5)
    theta0 = np.array([0.2, 1.2, 3.0, 0.01] + ([0.01] if noise else []))
    s = post.coordinates(theta0)[None] + 0.3 * rng.standard_normal((40, post.ndim))
    s[:3, 1] = [-0.2, 1.3, 0.999]  # r outside (0, 1) and near its edge
    s[3, 0] = 5.0  # ln alpha beyond the box
    ref_theta = post.natural(s)
    ref_lp = post.log_prior(s, ref_theta)
    assert np.sum(np.isfinite(ref_lp)) >= 10 and np.sum(~np.isfinite(ref_lp)) >= 4
    theta, lp = np.empty_like(ref_theta), np.empty(40)
    _prepare(s, *post._fast, theta, lp)
    # Two code paths: numba's scalar libm exp/log against numpy's (SIMD on AVX-512), each
    # within 2 ulp of the exact value, so they may differ by 4 ulp. theta: one exp, then at
    # most one product (noise scale) or the (r, g) map's 8 correctly rounded operations on
    # inputs that are not exp'ed: 8 ulp. NaN and -inf (outside the domain / the box) sit at
    # the same places in both (assert_allclose compares them exactly).
    eps = np.finfo(np.float64).eps
    np.testing.assert_allclose(theta, ref_theta, rtol=8 * eps, atol=0)
    # ln prior: const + 4 logs (terms of size <= 8 here) + 4 sums: 4 ulp of 8 per log and
    # one rounding of the sum per addition, over |terms| <= 5 * 8: atol 5 * 4 * 8 eps.
    np.testing.assert_allclose(lp, ref_lp, rtol=0, atol=5 * 4 * 8 * eps)
    assert np.array_equal(np.isneginf(lp), np.isneginf(ref_lp))
    numpy_path = LogPosterior(lay, fd, pri, fresnel="rg", discrepancy=True, kernel="numpy")
    assert numpy_path._fast is None
    # the log posterior: the prior above + -chi^2 / 2 over 80 samples x 4 bands; each model
    # value (GGX conductor, ~60 operations, 3 of them transcendental) within 60 x 4 ulp
    # = 5e-14 of the other path's; chi^2 sums 320 squared residuals whose relative change is
    # that times f / (y - f) (<= 1e2 for 5 % noise): rtol 1e-11, the tolerance of the batched
    # kernel against the walker-by-walker path above (measured here: 3e-15)
    got, ref = post(s), numpy_path(s)
    assert np.array_equal(np.isfinite(got), np.isfinite(ref))
    np.testing.assert_allclose(got, ref, rtol=1e-11, atol=0)
    with pytest.raises(BRDFValueError, match="kernel must be one of"):
        LogPosterior(lay, fd, pri, kernel="gpu")


def test_outside_the_prior_is_minus_infinity_without_evaluating():
    d = _data(GLOSSY, 50, 0.05, 1)
    lay = Layout(GLOSSY, None, fixed=GLOSSY_FIXED)
    post = LogPosterior(lay, as_fit_data(d), resolve_priors(lay.decls, lay.free_names(), None),
                        batched=False)
    s = post.coordinates(np.array([[1.5, 0.2], [0.5, 2.0], [0.5, 0.2]]))
    lp = post(s)
    assert np.isneginf(lp[0]) and np.isneginf(lp[1]) and np.isfinite(lp[2])
    assert post.n_evals == 1


# --------------------------------------------------------------------- priors
def test_default_priors_follow_the_declarations():
    lay = Layout(GLOSSY, None, fixed=GLOSSY_FIXED)
    pri = resolve_priors(lay.decls, lay.free_names(), None)
    assert pri["lambert.albedo"].kind == "uniform" and pri["lambert.albedo"].support == (0, 1)
    assert pri["ggx.alpha"].kind == "loguniform"
    # log-uniform is flat in s = ln(alpha), normalised over [ln lo, ln hi]
    p = pri["ggx.alpha"]
    s = np.log([1e-3, 1e-2, 0.5])
    np.testing.assert_allclose(p.logpdf_s(s, True), -np.log(np.log(p.b / p.a)), rtol=1e-12)
    # uniform integrates to 1
    x = np.linspace(0, 1, 10001)
    assert np.trapezoid(np.exp(pri["lambert.albedo"].logpdf(x)), x) == pytest.approx(1.0)


def test_prior_overrides_and_errors():
    lay = Layout(GLOSSY, None, fixed=GLOSSY_FIXED)
    pri = resolve_priors(lay.decls, lay.free_names(), {"ggx.alpha": ("normal", 0.2, 0.05)})
    assert pri["ggx.alpha"].kind == "normal"
    with pytest.raises(BRDFKeyError, match="alpha_x"):
        resolve_priors(lay.decls, lay.free_names(), {"alpha_x": ("normal", 0.2, 0.05)})
    with pytest.raises(BRDFValueError, match="kind"):
        resolve_priors(lay.decls, lay.free_names(), {"ggx.alpha": ("cauchy", 0.2, 0.05)})
    with pytest.raises(BRDFValueError, match="sd > 0"):
        Prior("normal", 0.2, -1.0, 0.0, 1.0)
    with pytest.raises(BRDFValueError, match="lo > 0"):
        Prior("loguniform", 0.0, 1.0, 0.0, 1.0)
    draws = pri["ggx.alpha"].draw(np.random.default_rng(0), 1000)
    assert draws.min() >= 1e-4 and abs(draws.mean() - 0.2) < 0.01
    assert default_prior(lay.decls["ggx.alpha"]).support == (1e-4, 1.0)


# ------------------------------------------------------------------- sampling
@pytest.mark.slow
def test_well_posed_problem_converges_with_rhat_below_1_01():
    d = _data(GLOSSY, 300, 0.03, 7)
    post = sample(GLOSSY, d, fixed=GLOSSY_FIXED, max_steps=4000, progress=False, seed=1)
    assert post.converged, post.reason
    assert all(r < 1.01 for r in post.rhat)
    target = post.options["ess_target"]
    assert np.min(post.ess) >= target and np.min(post.ess_tail) >= target
    assert post.options["linear"] == ["lambert.albedo"]  # integrated out, drawn exactly
    assert 0.1 < post.acceptance < 0.95
    s = post.summary
    for name, true in (("lambert.albedo", 0.4), ("ggx.alpha", 0.25)):
        assert abs(s[name]["mean"] - true) < 5 * s[name]["sd"]
        assert s[name]["q05"] < s[name]["q50"] < s[name]["q95"]
    # the posterior sd agrees with the least-squares standard error (a Gaussian problem)
    for name in ("lambert.albedo", "ggx.alpha"):
        assert s[name]["sd"] == pytest.approx(post.start.stderr[name], rel=0.25)
    d = post.to_dict()
    for key in ("params", "tau", "ess", "rhat", "acceptance", "converged", "wall_seconds"):
        assert key in d
    json.dumps(d)
    assert "converged" in post.report()


def test_a_short_budget_is_reported_as_not_converged():
    d = _data(GLOSSY, 200, 0.03, 8)
    post = sample(GLOSSY, d, fixed=GLOSSY_FIXED, max_steps=60, check_every=20, progress=False,
                  ess_target=1e5)
    assert not post.converged
    assert "ESS" in post.reason
    assert "NOT CONVERGED" in post.report()
    assert post.to_dict()["converged"] is False


@pytest.mark.slow
def test_stiff_posterior_converges_or_says_it_did_not():
    """Very low noise and a strongly correlated specular amplitude and roughness."""
    model = M.create("ggx", alpha=0.05, fresnel="schlick", f0=0.3)
    d = _data(model, 150, 1e-4, 9, floor=1e-6)
    post = sample(model, d, max_steps=1500, progress=False, seed=2)
    corr = post.correlation[0, 1]
    if post.converged:
        assert all(r < 1.01 for r in post.rhat)
        assert abs(post.summary["alpha"]["mean"] - 0.05) < 5 * post.summary["alpha"]["sd"]
    else:
        assert post.reason and "NOT CONVERGED" in post.report()
    assert np.isfinite(corr)


@pytest.mark.slow
def test_predictive_check_covers_held_out_samples():
    d = _data(GLOSSY, 600, 0.05, 11)
    post = sample(GLOSSY, d, fixed=GLOSSY_FIXED, max_steps=1500, progress=False, holdout=0.25)
    c = post.coverage
    assert c["n_values"] == 150
    # binomial(150, 0.9): 3.3 sd either side
    assert 0.9 - 3.3 * np.sqrt(0.09 / 150) <= c["coverage"] <= 1.0


@pytest.mark.slow
def test_student_t_is_robust_to_outliers():
    d = _data(GLOSSY, 300, 0.03, 12)
    y = d["values"].copy()
    y[::25] *= 5.0  # 4 % gross outliers
    d["values"] = y
    g = sample(GLOSSY, d, fixed=GLOSSY_FIXED, max_steps=800, progress=False, holdout=0)
    t = sample(GLOSSY, d, fixed=GLOSSY_FIXED, max_steps=800, progress=False, holdout=0,
               likelihood="student_t", nu=2.0)
    err_g = abs(g.summary["lambert.albedo"]["mean"] - 0.4)
    err_t = abs(t.summary["lambert.albedo"]["mean"] - 0.4)
    assert err_t < 0.3 * err_g


@pytest.mark.slow
def test_colour_interval_against_colour_science():
    """A grey Lambertian's colour under D65 at 45:0 is albedo x the white's XYZ."""
    model = M.create("lambert", albedo=0.5)
    d = _data(model, 300, 0.01, 13)
    post = sample(model, d, max_steps=600, progress=False, light="D65")
    c = post.colour
    # the grey reflectance is constant, so every band of the light counts (360-830 nm)
    sd = colour.SDS_ILLUMINANTS["D65"].copy().align(colour.SpectralShape(360, 830, 1))
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(sd.shape)
    white = colour.sd_to_XYZ(colour.sd_ones(sd.shape), cmfs, sd, method="Integration") / 100
    albedo = post.summary["albedo"]["mean"]
    np.testing.assert_allclose(c["xyz_mean"], albedo * white, rtol=2e-3)
    assert np.all(c["srgb_q05"] <= c["srgb_mean"]) and np.all(c["srgb_mean"] <= c["srgb_q95"])
    true_srgb = colour.cctf_encoding(colour.XYZ_to_sRGB(0.5 * white, apply_cctf_encoding=False))
    assert np.all(c["srgb_q05"] - 0.01 <= true_srgb) and np.all(true_srgb <= c["srgb_q95"] + 0.01)
    assert 0 <= c["dE00_median"] <= c["dE00_q95"] < 1.0


# --------------------------------------------------------------- persistence
@pytest.mark.slow
def test_resumed_run_continues_the_same_chain(tmp_path):
    d = _data(GLOSSY, 150, 0.05, 14)
    kw = dict(fixed=GLOSSY_FIXED, progress=False, check_every=50, ess_target=1e9, seed=5,
              n_ensembles=2, flush_seconds=0.0)
    sample(GLOSSY, d, backend=tmp_path / "a.h5", max_steps=100, **kw)
    resumed = sample(GLOSSY, d, backend=tmp_path / "a.h5", max_steps=200, **kw)
    whole = sample(GLOSSY, d, backend=tmp_path / "b.h5", max_steps=200, **kw)
    assert resumed.n_steps == whole.n_steps == 200
    with h5py.File(tmp_path / "a.h5") as fa, h5py.File(tmp_path / "b.h5") as fb:
        for k in range(2):
            g = f"runs/default/ensemble_{k}"
            np.testing.assert_array_equal(fa[g]["chain"][:200], fb[g]["chain"][:200])
        assert "summary" in fa["runs/default"].attrs
    np.testing.assert_array_equal(resumed.draws, whole.draws)


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
def test_interrupted_run_loses_nothing(tmp_path, monkeypatch):
    import emcee

    d = _data(GLOSSY, 150, 0.05, 15)
    kw = dict(fixed=GLOSSY_FIXED, progress=False, check_every=40, ess_target=1e9, seed=6,
              n_ensembles=1, flush_seconds=60.0)
    real = emcee.EnsembleSampler.run_mcmc
    calls = {"n": 0}

    def crashing(self, *a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(self, *a, **k)

    monkeypatch.setattr(emcee.EnsembleSampler, "run_mcmc", crashing)
    with pytest.raises(KeyboardInterrupt):
        sample(GLOSSY, d, backend=tmp_path / "a.h5", max_steps=200, **kw)
    monkeypatch.setattr(emcee.EnsembleSampler, "run_mcmc", real)
    with h5py.File(tmp_path / "a.h5") as f:  # the two finished chunks were flushed
        assert f["runs/default/ensemble_0"].attrs["iteration"] == 80
    resumed = sample(GLOSSY, d, backend=tmp_path / "a.h5", max_steps=200, **kw)
    whole = sample(GLOSSY, d, backend=tmp_path / "b.h5", max_steps=200, **kw)
    np.testing.assert_array_equal(resumed.draws, whole.draws)


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
def test_corner_plot_is_written(tmp_path):
    d = _data(GLOSSY, 150, 0.05, 16)
    post = sample(GLOSSY, d, fixed=GLOSSY_FIXED, max_steps=200, progress=False)
    out = post.corner(tmp_path / "c.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize("kw, match", [
    ({"n_walkers": 0}, "n_walkers"),
    ({"max_steps": 0}, "max_steps"),
    ({"holdout": 1.5}, "holdout"),
    ({"likelihood": "cauchy"}, "likelihood"),
    ({"nu": -1.0}, "nu"),
    ({"priors": {"beta": ("uniform", 0, 1)}}, "beta"),
])
def test_bad_arguments(kw, match):
    d = _data(GLOSSY, 60, 0.05, 17)
    with pytest.raises((BRDFValueError, BRDFKeyError), match=match):
        sample(GLOSSY, d, fixed=GLOSSY_FIXED, max_steps=kw.pop("max_steps", 50),
               progress=False, **kw)


def test_resume_with_other_dimensions_is_refused(tmp_path):
    d = _data(GLOSSY, 60, 0.05, 18)
    sample(GLOSSY, d, fixed=GLOSSY_FIXED, max_steps=20, progress=False, backend=tmp_path / "c.h5")
    with pytest.raises(BRDFValueError, match="run 'default'"):
        sample(GLOSSY, d, fixed=["ggx.eta"], max_steps=20, progress=False,
               backend=tmp_path / "c.h5")


def test_batched_kernel_with_a_per_band_diffuse_albedo():
    wl = np.array([450.0, 550.0, 650.0])
    model = M.create("lambert", albedo=[0.2, 0.4, 0.6]) + M.create(
        "ggx", alpha=0.15, fresnel="schlick", f0=0.04)
    rng = np.random.default_rng(4)
    wi, wo = random_hemisphere(rng, 200), random_hemisphere(rng, 200)
    f = model.eval(wi, wo, wavelength=wl)
    sig = 0.03 * f + 1e-3
    fd = as_fit_data({"wi": wi, "wo": wo, "values": f + sig * rng.standard_normal(f.shape),
                      "sigma": sig, "wavelengths": wl})
    lay = Layout(model, wl, spectral=["lambert.albedo"])
    pri = resolve_priors(lay.decls, lay.free_names(), None)
    fast, slow = LogPosterior(lay, fd, pri), LogPosterior(lay, fd, pri, batched=False)
    assert fast._batch is not None and lay.n_free == 5
    theta0 = np.array([0.2, 0.4, 0.6, 0.15, 0.04])
    s = fast.coordinates(theta0)[None] + 0.01 * rng.standard_normal((16, 5))
    np.testing.assert_allclose(fast(s), slow(s), rtol=1e-11)
    # a per-band specular parameter is not covered: the walker-by-walker path is used
    lay2 = Layout(model, wl, spectral=["lambert.albedo", "ggx.f0"])
    pri2 = resolve_priors(lay2.decls, lay2.free_names(), None)
    assert LogPosterior(lay2, fd, pri2)._batch is None


def test_corner_plot_of_a_single_parameter(tmp_path):
    model = M.create("lambert", albedo=0.5)
    post = sample(model, _data(model, 100, 0.02, 19), max_steps=100, progress=False)
    assert post.corner(tmp_path / "one.png").stat().st_size > 0


@pytest.mark.parametrize("likelihood", ["gaussian", "student_t"])
def test_batched_kernel_covers_per_band_fresnel(likelihood):
    """eta (dielectric coat) and eta, k (conductor) free per band, as an RGB fit of a
    measured file has them: the compiled pass equals the model walker by walker."""
    wl = np.array([450.0, 550.0, 650.0])
    cases = [
        M.create("lambert", albedo=[0.6, 0.3, 0.2])
        + M.create("ggx", alpha=0.3, fresnel="dielectric", eta=[1.45, 1.5, 1.6]),
        M.create("ggx", alpha=0.2, eta=[0.2, 0.9, 1.1], k=[3.9, 2.4, 2.2]),
    ]
    rng = np.random.default_rng(5)
    for model in cases:
        wi, wo = random_hemisphere(rng, 200), random_hemisphere(rng, 200)
        f = model.eval(wi, wo, wl)
        sig = 0.03 * f + 1e-3
        fd = as_fit_data({"wi": wi, "wo": wo, "wavelengths": wl,
                          "values": f + sig * rng.standard_normal(f.shape), "sigma": sig})
        lay = Layout(model, wl)
        assert any(n.endswith("eta") for n in lay.band_names)
        pri = resolve_priors(lay.decls, lay.free_names(), None)
        fast = LogPosterior(lay, fd, pri, likelihood=likelihood)
        slow = LogPosterior(lay, fd, pri, likelihood=likelihood, batched=False)
        assert fast._batch is not None and slow._batch is None
        theta0 = lay.natural(lay.to_free(model.values))
        s = fast.coordinates(theta0)[None] + 0.01 * rng.standard_normal(
            (37, fast.ndim))
        np.testing.assert_allclose(fast(s), slow(s), rtol=1e-11)
