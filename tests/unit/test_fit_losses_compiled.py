"""The log and cube-root losses in the compiled solver (brdf.fit.compiled): the analytic
chain rule dr/du = g'(w f) w df/du against central finite differences of the numpy
residuals of brdf.fit.losses, and the compiled optimum against the scipy path's."""

from __future__ import annotations

import numpy as np
import pytest

from brdf import fit, models
from brdf.fit import compiled
from brdf.fit._lm import _accumulate
from brdf.fit.data import as_fit_data
from brdf.fit.layout import Layout
from brdf.fit.objective import Objective
from brdf.measure.truth import lobe_plan, noisy

WL = np.array([450.0, 550.0, 650.0])
TRUTH = models.create("lambert", albedo=[0.2, 0.3, 0.5]) + models.create(
    "ggx", fresnel="schlick", f0=[0.03, 0.04, 0.05], alpha=0.15)


def _data(n=200, seed=2):
    wi, wo = lobe_plan(n, 0.15, seed=seed)
    y, _ = noisy(TRUTH.eval(wi, wo, wavelength=WL), seed)
    return {"wi": wi, "wo": wo, "values": y, "wavelengths": WL}


@pytest.mark.parametrize("loss", ["log", "cbrt"])
@pytest.mark.parametrize("fresnel", ["schlick", "conductor", "dielectric"])
def test_chain_rule_matches_finite_differences(loss, fresnel):
    start = models.create("lambert") + models.create("ggx", fresnel=fresnel)
    fd = as_fit_data(_data(60))
    layout = Layout(start, WL, spectral="per_band")
    pl = compiled.plan(layout, loss)
    assert pl is not None and pl.meta[7] == {"log": 1, "cbrt": 2}[loss]
    obj = Objective(layout, fd, loss)
    u = layout.to_free(layout.start_values) + np.random.default_rng(3).normal(
        0.0, 0.2, layout.n_free)
    y, w = compiled.weights(loss, fd)
    rf = pl.rf.copy()
    rf[4, 0] = max(1e-9 * np.max(np.abs(y)), 1e-300)
    p, lw = layout.n_free, WL.size
    A, g = np.zeros((p, p)), np.zeros(p)
    cost = _accumulate(u, np.ascontiguousarray(fd.wi), np.ascontiguousarray(fd.wo), y, w,
                       pl.meta, pl.ri, rf, pl.fixed, True, A, g, np.zeros((4, lw)),
                       np.zeros((4, lw)), np.zeros((4, lw), np.int64), np.zeros((6, lw)))
    r = obj.residuals(u)  # the numpy residuals of brdf.fit.losses (the reference)
    # the cost: the same arithmetic up to rounding (pow vs cbrt, ~1e-16 a value)
    assert cost == pytest.approx(0.5 * float(r @ r), rel=1e-12)
    # central differences: truncation h^2 f''' ~ 1e-10, rounding eps |r| / h ~ 1e-10
    h = 1e-5
    jac = np.empty((r.size, p))
    for i in range(p):
        du = np.zeros(p)
        du[i] = h
        jac[:, i] = (obj.residuals(u + du) - obj.residuals(u - du)) / (2 * h)
    scale = np.sqrt(np.diag(jac.T @ jac))
    np.testing.assert_allclose(g / scale, (jac.T @ r) / scale, rtol=1e-6,
                               atol=1e-7 * np.sqrt(r @ r))
    np.testing.assert_allclose(A / np.outer(scale, scale),
                               (jac.T @ jac) / np.outer(scale, scale), rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("loss", ["log", "cbrt"])
def test_compiled_optimum_is_the_scipy_paths(loss):
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    data = _data()
    a = fit.fit(start, data, loss=loss, measure_eval=False)
    b = fit.fit(start, data, loss=loss, measure_eval=False, solver="scipy")
    assert a.options["solver"] == "compiled" and b.options["solver"] == "scipy"
    assert a.converged and b.converged
    ca, cb = a.metrics["cost"], b.metrics["cost"]
    # the compiled loop stops at 1e-12 relative change, scipy's trf at 1e-10
    assert ca <= cb * (1 + 1e-10)
    assert abs(ca - cb) <= 1e-9 * cb
    # a cost flat to 1e-10 moves parameters by ~sqrt(1e-10) relative at most
    np.testing.assert_allclose(a.theta, b.theta, rtol=1e-5)


def test_amplitude_solve_in_the_compressed_loss_finds_a_faint_diffuse():
    # a diffuse 10^3 below a narrow peak: the log loss's linearised amplitude solve
    # starts the albedo near its value, which the compiled fit then recovers
    truth = models.create("lambert", albedo=0.004) + models.create(
        "ggx", fresnel="schlick", f0=0.9, alpha=0.05)
    wi, wo = lobe_plan(400, 0.3, seed=5)
    data = {"wi": wi, "wo": wo, "values": truth.eval(wi, wo)}
    res = fit.fit(models.create("lambert") + models.create("ggx", fresnel="schlick"), data,
                  loss="log", measure_eval=False, solver="compiled")
    assert res.converged
    assert res.params["lambert.albedo"] == pytest.approx(0.004, rel=1e-4)
    assert res.params["ggx.alpha"] == pytest.approx(0.05, rel=1e-4)


@pytest.mark.parametrize("loss", ["log", "cbrt"])
def test_texel_blocks_under_the_compressed_losses_equal_one_fit_each(loss, tmp_path):
    # the block path (solve_many: each texel's own cube-root floor) against fit.fit
    from brdf.bench.texels import FIT_MODEL, N_SAMPLES, synthetic_texels
    from brdf.fit.texels import fit_texels, load_maps

    data, _ = synthetic_texels(1, 3, seed=2)
    fit_texels(FIT_MODEL, data, tmp_path / "m.h5", loss=loss, scheduler="synchronous",
               block=3, progress=False)
    maps = load_maps(tmp_path / "m.h5")
    got = maps.params.reshape(3, -1)
    for t in range(3):
        sl = slice(t * N_SAMPLES, (t + 1) * N_SAMPLES)
        one = fit.fit(FIT_MODEL, {k: (v[sl] if k != "wavelengths" else v)
                                  for k, v in data.items()}, loss=loss, measure_eval=False)
        assert one.options["solver"] == "compiled"
        # the same kernels on the same arrays: equal to rounding of the summation order
        np.testing.assert_allclose(got[t], one.theta, rtol=1e-9)
        assert maps.cost.reshape(3)[t] == pytest.approx(one.metrics["cost"], rel=1e-9)
