"""Per-texel fitting on a dask.distributed LocalCluster and on the local process pool, and the
MCMC subset: the same maps as the synchronous run."""

from __future__ import annotations

import numpy as np
import pytest

from brdf.fit.texels import fit_texels
from brdf.fit.texels import maps as maps_mod
from brdf.fit.texels.maps import load_maps

from .test_texels_helpers import NX, NY, sv_dataset, sv_file, truth_maps

SAME = [f for f in maps_mod.FIELDS if f != "fit_seconds"]


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return sv_file(tmp_path_factory.mktemp("tx") / "sv.h5")


@pytest.fixture(scope="module")
def reference(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ref.h5"
    fit_texels("blinn_phong", data, out, block=2, scheduler="synchronous", progress=False)
    return load_maps(out)


def _same(a, b):
    for name in SAME:
        np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cl:
        yield cl


def test_local_cluster_by_client_and_by_address(cluster, data, reference, tmp_path):
    import distributed

    with distributed.Client(cluster) as client:
        run = fit_texels("blinn_phong", data, tmp_path / "a.h5", block=2, scheduler=client,
                         progress=False)
        assert run.scheduler == "distributed" and run.texels_fitted == NX * NY
        assert client.status == "running"  # a client the caller gave is left open
    _same(load_maps(tmp_path / "a.h5"), reference)
    fit_texels("blinn_phong", data, tmp_path / "b.h5", block=2,
               scheduler=cluster.scheduler_address, progress=False)
    _same(load_maps(tmp_path / "b.h5"), reference)


def test_local_cluster_resume(cluster, data, reference, tmp_path):
    out = tmp_path / "m.h5"

    def hook(b, n_done):
        if n_done == 1:
            raise RuntimeError("crash")

    with pytest.raises(RuntimeError, match="crash"):
        fit_texels("blinn_phong", data, out, block=2, scheduler=cluster.scheduler_address,
                   on_block=hook, progress=False)
    assert load_maps(out).done.sum() == 1
    run = fit_texels("blinn_phong", data, out, block=2, scheduler=cluster.scheduler_address,
                     progress=False)
    assert run.blocks_skipped == 1
    _same(load_maps(out), reference)


@pytest.mark.slow
def test_process_pool(data, reference, tmp_path):
    run = fit_texels("blinn_phong", data, tmp_path / "p.h5", block=2, scheduler="processes",
                     workers=2, progress=False)
    assert run.scheduler == "processes"
    # both workers spawned and through their initializer before the first block
    assert 0.0 < run.start_seconds < run.seconds
    _same(load_maps(tmp_path / "p.h5"), reference)


@pytest.mark.slow
def test_mcmc_subset(tmp_path):
    """Posterior of two chosen texels of a noisy campaign: the truth within the 5-95 % band
    widened by 3 sd, stored with its diagnostics; a rerun does not sample them again."""
    truth = truth_maps(5)
    ds = sv_dataset(noise=None, seed=6, maps=truth)
    out = tmp_path / "m.h5"
    chosen = [(0, 0), (2, 1)]
    opts = {"max_steps": 300, "check_every": 100, "n_ensembles": 2, "n_walkers": 12}
    run = fit_texels("blinn_phong", ds, out, block=3, scheduler="synchronous", progress=False,
                     mcmc=chosen, mcmc_options=opts)
    assert run.mcmc_texels == 2
    m = load_maps(out)
    mc = m.meta["mcmc"]
    assert mc["labels"] == ["kd", "ks", "exponent"] and mc["done"].tolist() == [1, 1]
    assert mc["texels"].tolist() == [list(t) for t in chosen] and not mc["failed"].any()
    assert np.all(mc["n_steps"] <= 300) and np.all(mc["acceptance"] > 0.1)  # may converge sooner
    for r, (ix, iy) in enumerate(chosen):
        for q, lab in enumerate(mc["labels"]):
            t = truth[lab][iy, ix]
            sd = mc["sd"][r, q]
            assert mc["q05"][r, q] - 3 * sd < t < mc["q95"][r, q] + 3 * sd
            # least squares and posterior mean agree to a fraction of the posterior sd
            assert abs(mc["mean"][r, q] - m.param(lab)[ix, iy]) < 1.0 * sd + 1e-12
    again = fit_texels("blinn_phong", ds, out, block=3, scheduler="synchronous",
                       progress=False, mcmc=chosen, mcmc_options=opts)
    assert again.mcmc_texels == 0 and again.blocks_run == 0
    plain = fit_texels("blinn_phong", ds, out, block=3, scheduler="synchronous",
                       progress=False)  # without mcmc=: resumes, the MCMC group is kept
    assert plain.blocks_run == 0 and load_maps(out).meta["mcmc"]["done"].all()


def test_mcmc_bad_selection(tmp_path):
    from brdf.errors import BRDFValueError

    ds = sv_dataset()
    for bad, msg in (([(5, 0)], "outside the grid"), (0, "count >= 1"),
                     ([(0, 0), (0, 0)], "twice"), ("x", "count or a list")):
        with pytest.raises(BRDFValueError, match=msg):
            fit_texels("blinn_phong", ds, tmp_path / "m.h5", scheduler="synchronous",
                       progress=False, mcmc=bad)
    assert not (tmp_path / "m.h5").exists()


def test_mcmc_cannot_be_added_to_maps_made_without(tmp_path):
    from brdf.errors import BRDFValueError

    ds = sv_dataset()
    out = tmp_path / "m.h5"
    fit_texels("blinn_phong", ds, out, scheduler="synchronous", progress=False)
    with pytest.raises(BRDFValueError, match="another run .*mcmc"):
        fit_texels("blinn_phong", ds, out, scheduler="synchronous", progress=False, mcmc=1)
