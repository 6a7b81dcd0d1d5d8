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
