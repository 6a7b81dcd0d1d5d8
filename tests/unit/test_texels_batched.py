"""The compiled block path of per-texel fitting (brdf.fit.texels.batched): the same maps
as one brdf.fit.fit per texel, blocks sized so that every worker has work."""

from __future__ import annotations

import numpy as np
import pytest

from brdf import fit
from brdf.bench.texels import FIT_MODEL, N_SAMPLES, synthetic_texels
from brdf.fit.texels import fit_texels, load_maps


def _texel(data, t):
    sl = slice(t * N_SAMPLES, (t + 1) * N_SAMPLES)
    return {"wi": data["wi"][sl], "wo": data["wo"][sl], "values": data["values"][sl],
            "sigma": data["sigma"][sl], "wavelengths": data["wavelengths"]}


@pytest.fixture(scope="module")
def texels():
    return synthetic_texels(3, 3, seed=2)


def test_block_maps_equal_per_texel_fits(texels, tmp_path):
    data, truth = texels
    run = fit_texels(FIT_MODEL, data, tmp_path / "m.h5", scheduler="synchronous", workers=2,
                     progress=False)
    assert run.n_blocks >= 2  # 9 texels, 2 workers: more than one task
    maps = load_maps(tmp_path / "m.h5")
    got = maps.params.reshape(9, -1)
    for t in range(9):
        one = fit.fit(FIT_MODEL, _texel(data, t), measure_eval=False)
        np.testing.assert_allclose(got[t], one.theta, rtol=1e-12)
        np.testing.assert_allclose(maps.stderr.reshape(9, -1)[t],
                                   np.sqrt(np.diag(one.covariance)), rtol=1e-6)
        assert maps.cost.reshape(9)[t] == pytest.approx(one.metrics["cost"], rel=1e-12)
        assert maps.rmse.reshape(9)[t] == pytest.approx(one.metrics["rmse"], rel=1e-9)
        assert maps.rank.reshape(9)[t] == one.rank
    sc = fit.fit(FIT_MODEL, _texel(data, 4), measure_eval=False, solver="scipy", jac="2-point")
    np.testing.assert_allclose(got[4], sc.theta, rtol=1e-6)  # another local method
    np.testing.assert_allclose(got[:, 3], truth[:, 3], rtol=0.05)  # alpha, 1 % noise


def test_threads_scheduler_runs_the_blocks_without_the_gil(texels, tmp_path):
    data, _ = texels
    a = fit_texels(FIT_MODEL, data, tmp_path / "a.h5", scheduler="synchronous", block=2,
                   progress=False)
    b = fit_texels(FIT_MODEL, data, tmp_path / "b.h5", scheduler="threads", workers=2,
                   block=2, progress=False)
    assert a.texels_fitted == b.texels_fitted == 9
    np.testing.assert_array_equal(load_maps(tmp_path / "a.h5").params,
                                  load_maps(tmp_path / "b.h5").params)


def _scipy_texel(data, t, start):
    """The independent reference: scipy's least_squares (trf, bounds in the natural
    parameters, 3-point differences) on brdf.models' own evaluation of the texel."""
    from scipy.optimize import least_squares

    from brdf import models

    d = _texel(data, t)

    def residual(x):
        m = models.create("lambert", albedo=x[:3]) + models.create(
            "ggx", fresnel="schlick", alpha=x[3], f0=x[4:])
        return ((m.eval(d["wi"], d["wo"], wavelength=d["wavelengths"]) - d["values"])
                / d["sigma"]).ravel()

    lo = [0.0] * 3 + [1e-4] + [0.0] * 3
    r = least_squares(residual, start, bounds=(lo, [1.0] * 7), jac="3-point", x_scale="jac",
                      ftol=1e-14, xtol=1e-14, gtol=1e-14)
    return r.x, 0.5 * float(r.fun @ r.fun)


def test_block_solver_maps_equal_scipy_least_squares_per_texel(tmp_path):
    """A small seeded job: every texel of the block path's maps is the optimum that
    scipy's least_squares finds from the truth on the models' own evaluation."""
    data, truth = synthetic_texels(2, 2, seed=5)
    fit_texels(FIT_MODEL, data, tmp_path / "m.h5", scheduler="synchronous", progress=False)
    maps = load_maps(tmp_path / "m.h5")
    got = maps.params.reshape(4, -1)
    for t in range(4):
        x, cost = _scipy_texel(data, t, truth[t])
        np.testing.assert_allclose(got[t], x, rtol=1e-6)
        assert maps.cost.reshape(4)[t] == pytest.approx(cost, rel=1e-9)
        assert maps.converged.reshape(4)[t]


def test_model_values_of_the_bench_equal_the_models():
    from brdf import models
    from brdf.bench.texels import WAVELENGTHS, model_values
    from brdf.measure.truth import lobe_plan

    wi, wo = lobe_plan(N_SAMPLES, 0.2, seed=3)
    _, truth = synthetic_texels(1, 3, seed=4)
    got = model_values(wi, wo, truth)
    for t in range(3):
        m = models.create("lambert", albedo=truth[t, :3]) + models.create(
            "ggx", fresnel="schlick", alpha=truth[t, 3], f0=truth[t, 4:])
        np.testing.assert_allclose(got[t], m.eval(wi, wo, wavelength=WAVELENGTHS), rtol=1e-13)



def test_relative_loss_weights_follow_each_texel():
    """The relative loss floors |y| at 1e-9 of the texel's own largest value: in a
    block, a zero in a dim texel weighs as in that texel's own fit (compiled.weights
    on its data alone), not as the block's brightest texel would set it."""
    from brdf.fit import compiled
    from brdf.fit.data import as_fit_data
    from brdf.fit.texels.batched import _pack

    data, _ = synthetic_texels(1, 2, seed=6)
    values = data["values"].copy()
    values[N_SAMPLES:] *= 1e-3  # the second texel 1000x dimmer, with a zero
    values[N_SAMPLES + 5, 1] = 0.0
    joined = {"wi": data["wi"], "wo": data["wo"], "values": values,
              "wavelengths": data["wavelengths"]}
    (_, _, y, w), n_used = _pack("relative", as_fit_data(joined), np.array([N_SAMPLES] * 2))
    for t in range(2):
        one = as_fit_data({k: (v[t * N_SAMPLES:(t + 1) * N_SAMPLES] if k != "wavelengths"
                               else v) for k, v in joined.items()})
        y1, w1 = compiled.weights("relative", one)
        np.testing.assert_array_equal(w[t], w1)
        np.testing.assert_array_equal(y[t], y1)
        assert n_used[t] == one.mask.sum()
    assert w[1, 5, 1] > 100 * compiled.weights("relative", as_fit_data(joined))[1][
        N_SAMPLES + 5, 1]  # the block-wide floor would weigh it 1000x less


def test_texels_with_different_sample_counts_are_padded(tmp_path):
    """Texels of one block with 114, 80 and 114 samples: each map row equals the
    texel's own fit (padding rows carry weight 0)."""
    data, _ = synthetic_texels(1, 3, seed=7)
    keep = np.ones(3 * N_SAMPLES, bool)
    keep[N_SAMPLES + 80:2 * N_SAMPLES] = False
    cut = {k: (v[keep] if k != "wavelengths" else v) for k, v in data.items()}
    fit_texels(FIT_MODEL, cut, tmp_path / "m.h5", scheduler="synchronous", block=3,
               progress=False)
    got = load_maps(tmp_path / "m.h5")
    edges = [0, N_SAMPLES, N_SAMPLES + 80, 2 * N_SAMPLES + 80]
    for t in range(3):
        sl = slice(edges[t], edges[t + 1])
        one = fit.fit(FIT_MODEL, {k: cut[k][sl] for k in ("wi", "wo", "values", "sigma")}
                      | {"wavelengths": cut["wavelengths"]}, measure_eval=False)
        np.testing.assert_allclose(got.params.reshape(3, -1)[t], one.theta, rtol=1e-12)
        assert got.rmse.reshape(3)[t] == pytest.approx(one.metrics["rmse"], rel=1e-9)
