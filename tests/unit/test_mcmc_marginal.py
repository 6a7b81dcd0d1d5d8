"""Bayesian layer, issue 16: linear amplitudes integrated out, (r, g) Fresnel coordinates,
the instrument in the likelihood, the verdict, idempotent reruns, option groups."""

from __future__ import annotations

import emcee
import numpy as np
import pytest
from scipy import integrate, stats

import brdf.models as M
from brdf.errors import BRDFTypeError, BRDFWarning
from brdf.fit import sample
from brdf.fit.bayes import fresnel_rg
from brdf.fit.bayes.likelihood import LogPosterior
from brdf.fit.bayes.options import SamplerOptions
from brdf.fit.bayes.priors import resolve_priors
from brdf.fit.data import as_fit_data
from brdf.fit.forward import from_data, instrument_values
from brdf.fit.layout import Layout
from tests.conftest import random_hemisphere


def _data(model, n, rel_noise, seed, floor=1e-3, wl=None):
    rng = np.random.default_rng(seed)
    wi, wo = random_hemisphere(rng, n), random_hemisphere(rng, n)
    f = np.asarray(model.eval(wi, wo, wavelength=wl))
    sig = rel_noise * f + floor
    d = {"wi": wi, "wo": wo, "values": f + sig * rng.standard_normal(f.shape), "sigma": sig}
    if wl is not None:
        d["wavelengths"] = wl
    return d


# ------------------------------------------------------------ (r, g) Fresnel
def test_gulbrandsen_round_trip_and_jacobian():
    rng = np.random.default_rng(0)
    eta = rng.uniform(0.05, 20.0, 2000)
    k = rng.uniform(0.0, 20.0, 2000)
    r, g = fresnel_rg.eta_k_to_rg(eta, k)
    assert np.all((r > 0) & (r < 1))
    e2, k2 = fresnel_rg.rg_to_eta_k(r, g)
    np.testing.assert_allclose(e2, eta, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(k2, k, rtol=1e-12, atol=1e-10)
    # r is the normal-incidence reflectance of the conductor Fresnel factor
    m = M.create("ggx", alpha=0.3, eta=float(eta[0]), k=float(k[0]))
    n = np.array([[0.0, 0.0, 1.0]])
    f = m.eval(n, n) * 4 * np.pi * 0.3**2  # D(0) = 1/(pi a^2), G = 1 at normal incidence
    assert f[0] == pytest.approx(r[0], rel=1e-9)
    # the Jacobian against central differences
    h = 1e-6
    sel = (k > 0.5) & (r < 0.95)
    r, g, eta, k = r[sel][:50], g[sel][:50], eta[sel][:50], k[sel][:50]
    de_dr = (np.subtract(*[fresnel_rg.rg_to_eta_k(r + s, g)[0] for s in (h, -h)])) / (2 * h)
    dk_dr = (np.subtract(*[fresnel_rg.rg_to_eta_k(r + s, g)[1] for s in (h, -h)])) / (2 * h)
    de_dg = (np.subtract(*[fresnel_rg.rg_to_eta_k(r, g + s)[0] for s in (h, -h)])) / (2 * h)
    dk_dg = (np.subtract(*[fresnel_rg.rg_to_eta_k(r, g + s)[1] for s in (h, -h)])) / (2 * h)
    det = np.abs(de_dr * dk_dg - de_dg * dk_dr)
    np.testing.assert_allclose(fresnel_rg.log_jacobian(r, eta, k), np.log(det), atol=1e-5)


@pytest.mark.slow
def test_sampling_the_prior_alone_reproduces_the_stated_prior():
    """emcee on the log prior in the sampler's coordinates (log alpha, r, g): the draws
    mapped back follow the priors stated in (alpha, eta, k) (KS tests, thinned chains)."""
    model = M.create("ggx", alpha=0.2, eta=1.5, k=3.0)
    d = _data(model, 20, 0.05, 1)
    lay = Layout(model, None)
    pri = resolve_priors(lay.decls, lay.free_names(),
                         {"eta": ("uniform", 0.5, 3.0), "k": ("uniform", 1.0, 5.0),
                          "alpha": ("loguniform", 0.05, 0.5)})
    post = LogPosterior(lay, as_fit_data(d), pri, fresnel="rg")
    assert post.rg is not None
    rng = np.random.default_rng(2)
    theta0 = np.column_stack([np.exp(rng.uniform(np.log(0.05), np.log(0.5), 32)),
                              rng.uniform(0.5, 3.0, 32), rng.uniform(1.0, 5.0, 32)])
    s0 = post.coordinates(theta0)
    sampler = emcee.EnsembleSampler(32, 3, post.log_prior, vectorize=True)
    sampler.random_state = np.random.RandomState(3).get_state()
    sampler.run_mcmc(s0, 12000, progress=False)
    tau = np.max(sampler.get_autocorr_time(tol=0))
    # thinned to ~10 tau so that the KS test sees (nearly) independent draws
    flat = sampler.get_chain(discard=int(5 * tau), thin=int(10 * tau) + 1, flat=True)
    th = post.natural(flat)
    assert stats.kstest(np.log(th[:, 0]), stats.uniform(np.log(0.05), np.log(10)).cdf).pvalue > 1e-3
    assert stats.kstest(th[:, 1], stats.uniform(0.5, 2.5).cdf).pvalue > 1e-3
    assert stats.kstest(th[:, 2], stats.uniform(1.0, 4.0).cdf).pvalue > 1e-3
    assert th.shape[0] > 300
    # the same test rejects the density without its Jacobian (so it can fail)
    lp_no_j = post.log_prior(flat) - fresnel_rg.log_jacobian(flat[:, 1], th[:, 1], th[:, 2])
    w = np.exp(-fresnel_rg.log_jacobian(flat[:, 1], th[:, 1], th[:, 2]))
    assert np.all(np.isfinite(lp_no_j))
    idx = np.random.default_rng(4).choice(th.shape[0], th.shape[0], p=w / w.sum())
    assert stats.kstest(th[idx, 1], stats.uniform(0.5, 2.5).cdf).pvalue < 1e-3


# ------------------------------------------------------- linear amplitudes
def _posteriors(model, d, fixed, priors=None, wl=None):
    fd = as_fit_data(d)
    lay = Layout(model, wl, fixed=fixed, spectral="shared")
    pri = resolve_priors(lay.decls, lay.free_names(), priors)
    marg = LogPosterior(lay, fd, pri, linear=True)
    full = LogPosterior(lay, fd, pri, linear=False, batched=False)
    return marg, full


def test_marginal_equals_the_numerical_integral_over_two_amplitudes():
    """ln ∫∫ exp(full log posterior) d albedo d f0 (Simpson on a fine grid) = the closed form."""
    model = M.create("lambert", albedo=0.3) + M.create("ggx", alpha=0.2, fresnel="schlick",
                                                       f0=0.06)
    d = _data(model, 120, 0.05, 4)
    fd = as_fit_data(d)
    lay = Layout(model, None)
    pri = resolve_priors(lay.decls, lay.free_names(), {"ggx.f0": ("normal", 0.05, 0.02)})
    marg = LogPosterior(lay, fd, pri, linear=True)
    full = LogPosterior(lay, fd, pri, linear=False)  # all walked (kernel = walker path, above)
    assert marg.linear_labels == ["lambert.albedo", "ggx.f0"]
    assert marg.sampled_labels == ["ggx.alpha"] and full.ndim == 3
    for alpha in (0.19, 0.21):
        s_m = marg.coordinates(np.array([0.3, alpha, 0.06]))[None]
        got = marg(s_m)[0]
        mean, linv = marg._batch.conditional(marg.natural(s_m))
        sd = np.sqrt(np.diag(linv[0].T @ linv[0]))
        ax = [np.linspace(mean[0, j] - 9 * sd[j], mean[0, j] + 9 * sd[j], 401) for j in (0, 1)]
        kd, f0 = np.meshgrid(*ax, indexing="ij")
        rows = np.column_stack([kd.ravel(), np.full(kd.size, alpha), f0.ravel()])
        dens = np.exp(full(full.coordinates(rows)) - got).reshape(kd.shape)
        val = integrate.simpson(integrate.simpson(dens, x=ax[1], axis=1), x=ax[0])
        assert np.log(val) == pytest.approx(0.0, abs=1e-6)
        # the conditional mean against the grid's first moments
        np.testing.assert_allclose([np.sum(kd * dens) / dens.sum(), np.sum(f0 * dens) / dens.sum()],
                                   mean[0], rtol=1e-6)


def test_marginal_with_a_truncated_amplitude_and_its_conditional_draws():
    """An albedo near its bound 0: the truncation term (exact in one dimension) and the
    draws' mean and sd against quadrature of the full conditional."""
    model = M.create("lambert", albedo=0.004) + M.create("ggx", alpha=0.3)
    d = _data(model, 60, 0.02, 5, floor=0.02)
    marg, full = _posteriors(model, d, ["ggx.eta", "ggx.k"])
    theta = np.array([0.004, 0.3])
    s_m = marg.coordinates(theta)[None]
    got = marg(s_m)[0]

    def dens(kd):
        return np.exp(full(full.coordinates(np.array([kd, 0.3]))[None])[0] - got)

    z, _ = integrate.quad(dens, 0.0, 1.0, points=[0.0, 0.01, 0.05], limit=200)
    m1, _ = integrate.quad(lambda x: x * dens(x), 0.0, 1.0, points=[0.0, 0.01, 0.05], limit=200)
    m2, _ = integrate.quad(lambda x: x * x * dens(x), 0.0, 1.0, points=[0.0, 0.01, 0.05],
                           limit=200)
    assert np.log(z) == pytest.approx(0.0, abs=1e-7)
    mean, sdv = m1 / z, np.sqrt(m2 / z - (m1 / z) ** 2)
    draws = marg._batch.draw(np.tile(marg.natural(s_m), (20000, 1)), np.random.default_rng(6))
    kd = draws[:, 0]
    assert kd.min() >= 0.0
    assert kd.mean() == pytest.approx(mean, abs=4 * sdv / np.sqrt(20000))
    assert kd.std() == pytest.approx(sdv, rel=0.03)


@pytest.mark.slow
def test_demo_sized_posterior_converges_with_per_band_albedo():
    """16 per-band albedos + Schlick f0 integrated out, alpha and the discrepancy walked."""
    wl = np.linspace(400.0, 700.0, 16)
    alb = 0.2 + 0.5 * (wl - 400) / 300
    model = M.create("lambert", albedo=alb.tolist()) + M.create("ggx", alpha=0.12,
                                                                 fresnel="schlick", f0=0.04)
    d = _data(model, 150, 0.02, 8, wl=wl)
    post = sample(model, d, spectral=["lambert.albedo"], discrepancy=True, max_steps=3000,
                  progress=False, seed=3)
    assert post.converged, post.reason
    assert len(post.labels) == 19
    assert post.options["sampled"] == ["ggx.alpha", "discrepancy"]
    s = [post.summary[lab] for lab in post.labels[:16]]
    assert all(p["q05"] - 3 * p["sd"] <= a <= p["q95"] + 3 * p["sd"]
               for p, a in zip(s, alb, strict=True))


# --------------------------------------------------------------- instrument
@pytest.mark.parametrize("likelihood", ["gaussian", "student_t"])
def test_instrument_forward_model_equals_the_simulator(likelihood):
    from brdf import measure
    from brdf.measure import Instrument, plans

    model = M.create("ggx", alpha=0.08, eta=1.7, k=2.2)
    plan = plans.in_plane(np.deg2rad([20.0, 45.0]), np.deg2rad(np.arange(0.0, 75.0, 5.0)))
    ins = Instrument(wavelengths=[500.0, 600.0], arm_jitter=0.0)
    ds = measure.simulate(model, plan, ins, noise="none", seed=1)
    fd = as_fit_data(ds)
    fwd = from_data(fd)
    assert fwd is not None and fwd.points_per_sample == 64
    np.testing.assert_allclose(instrument_values(model, ds), ds.values, rtol=1e-12)
    ideal = np.asarray(model.eval(fd.wi, fd.wo, wavelength=fd.wavelengths))
    assert np.max(np.abs(ideal - ds.values) / ds.values) > 1e-4  # the apertures matter
    # the compiled likelihood with the instrument: noise-free data sit at the maximum
    lay = Layout(model, fd.wavelengths, fixed=["eta", "k"], spectral="shared")
    pri = resolve_priors(lay.decls, lay.free_names(), None)
    fd = as_fit_data({"wi": fd.wi, "wo": fd.wo, "values": fd.values, "wavelengths": fd.wavelengths,
                      "sigma": np.full_like(fd.values, 1e-4)})
    post = LogPosterior(lay, fd, pri, forward=fwd, likelihood=likelihood)
    slow = LogPosterior(lay, fd, pri, forward=fwd, batched=False, likelihood=likelihood)
    assert post._batch is not None and slow._batch is None  # compiled for both likelihoods
    s = post.coordinates(np.array([[0.079], [0.08], [0.081]]))
    np.testing.assert_allclose(post(s), slow(s), rtol=1e-10)
    assert np.argmax(post(s)) == 1


# ------------------------------------------------------------------ verdict
@pytest.mark.slow
def test_a_model_that_does_not_fit_is_said_so():
    model = M.create("lambert", albedo=0.3) + M.create("ggx", alpha=0.1, fresnel="schlick",
                                                       f0=0.2)
    d = _data(model, 400, 0.01, 9, floor=1e-4)
    post = sample("lambert", d, max_steps=400, progress=False, holdout=0.25)
    assert post.fits is False
    assert "model does not fit the data" in post.status
    assert "model does not fit the data" in post.report().splitlines()[0]
    js = post.to_dict()
    assert js["model_fits"] is False and "does not fit" in js["status"]
    good = sample(model, d, max_steps=1500, progress=False, holdout=0.25)
    assert good.fits is True and "does not fit" not in good.status


@pytest.mark.slow
def test_rerun_returns_the_stored_result_and_more_steps_continues(tmp_path):
    model = M.create("lambert", albedo=0.4) + M.create("ggx", alpha=0.25)
    d = _data(model, 150, 0.05, 10)
    kw = dict(fixed=["ggx.eta", "ggx.k"], progress=False, backend=tmp_path / "c.h5", seed=2)
    first = sample(model, d, **kw)
    again = sample(model, d, **kw)
    assert again.n_steps == first.n_steps
    assert again.to_dict() == first.to_dict()
    more = sample(model, d, more_steps=100, **kw)
    assert more.n_steps >= first.n_steps + 100


def test_option_groups_and_unknown_options():
    model = M.create("lambert", albedo=0.4)
    d = _data(model, 80, 0.05, 11)
    p = sample(model, d, sampler=SamplerOptions(n_walkers=8, max_steps=50, n_ensembles=2),
               progress=False, ess_target=10)
    assert p.n_walkers == 8 and p.n_ensembles == 2
    with pytest.raises(BRDFTypeError, match="n_walker"):
        sample(model, d, n_walker=8)
    with pytest.raises(BRDFTypeError, match="SamplerOptions"):
        sample(model, d, sampler={"n_walkers": 8})


@pytest.mark.slow
def test_cli_sample_is_idempotent_and_reports_the_instrument(tmp_path, capsys):
    import json

    from brdf import measure
    from brdf.cli import main
    from brdf.measure import Instrument, plans

    model = M.create("ggx", alpha=0.2, eta=1.7, k=2.2)
    plan = plans.grid(np.deg2rad([20.0, 40.0]), np.deg2rad(np.arange(0.0, 71.0, 10.0)),
                      np.deg2rad([0.0, 90.0, 180.0]))
    with pytest.warns(BRDFWarning, match="outside the goniometer's limits"):
        ds = measure.simulate(model, plan, Instrument(wavelengths=None), seed=3)
    path = ds.save(tmp_path / "d.h5")
    argv = ["sample", str(path), "--model", "ggx", "--fix", "eta=1.7", "--fix", "k=2.2",
            "-o", str(tmp_path / "c.h5"), "--max-steps", "1000", "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["options"]["instrument"].startswith("apertures")
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out) == first
    assert main(argv[:-1] + ["--more-steps", "50", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["n_steps"] >= first["n_steps"] + 50


def test_compiled_rg_paths_equal_the_numpy_ones():
    rng = np.random.default_rng(13)
    r, g = rng.uniform(-0.1, 1.1, 5000), rng.uniform(-0.5, 2.0, 5000)
    e1, k1 = fresnel_rg.rg_to_eta_k(r, g)
    e2, k2 = fresnel_rg.rg_to_eta_k_fast(r, g)
    np.testing.assert_array_equal(np.isnan(e1), np.isnan(e2))
    np.testing.assert_allclose(e2, e1, rtol=1e-14, equal_nan=True)
    np.testing.assert_allclose(k2, k1, rtol=1e-14, equal_nan=True)
    ok = np.isfinite(e1)
    ref = np.where((e1 >= 0.5) & (e1 <= 3.0) & (k1 >= 1.0) & (k1 <= 5.0),
                   -np.log(2.5) - np.log(4.0) + fresnel_rg.log_jacobian(r, e1, k1), -np.inf)
    got = fresnel_rg.uniform_log_prior(r[ok], e1[ok], k1[ok], (0.5, 3.0), (1.0, 5.0))
    np.testing.assert_allclose(got, ref[ok], rtol=1e-12)
    assert np.isfinite(got).sum() > 100


def test_status_says_which_side_of_the_coverage_range_misfits():
    from types import SimpleNamespace

    from brdf.fit.bayes.posterior import Posterior

    def status(cov):
        ns = SimpleNamespace(converged=True, reason="", coverage={
            "coverage": cov, "range": (0.86, 0.938), "fits": 0.86 <= cov <= 0.938})
        ns.fits = Posterior.fits.fget(ns)
        return Posterior.status.fget(ns)

    assert status(0.9) == "converged"
    assert "noise over-states the scatter" in status(0.946) and "above" in status(0.946)
    low = status(0.006)
    assert "model does not fit the data" in low and "below" in low and "noise" not in low
