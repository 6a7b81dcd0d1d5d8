"""Posterior verbs: save / load give the same object back; the arviz export."""

from __future__ import annotations

import json

import numpy as np
import pytest

import brdf.models as M
from brdf.errors import BRDFFormatError, BRDFKeyError, BRDFValueError
from brdf.fit import sample
from brdf.fit.bayes import Posterior
from brdf.fit.bayes.likelihood import LogPosterior
from brdf.fit.bayes.priors import resolve_priors
from tests.conftest import random_hemisphere

MODEL = M.create("lambert", albedo=0.4) + M.create("ggx", alpha=0.25)
FIXED = ["ggx.eta", "ggx.k"]


def _data(n=100, seed=12):
    rng = np.random.default_rng(seed)
    wi, wo = random_hemisphere(rng, n), random_hemisphere(rng, n)
    f = MODEL.eval(wi, wo)
    sig = 0.05 * f + 1e-3
    return {"wi": wi, "wo": wo, "values": f + sig * rng.standard_normal(n), "sigma": sig}


@pytest.fixture(scope="module")
def post():
    return sample(MODEL, _data(), fixed=FIXED, max_steps=200, progress=False)


def test_save_and_load_give_the_same_result_back(post, tmp_path):
    path = post.save(tmp_path / "chains.h5")
    back = Posterior.load(path)
    assert isinstance(back, Posterior)
    assert back.to_dict() == post.to_dict()
    assert back.report() == post.report()
    np.testing.assert_array_equal(back.draws, post.draws)
    np.testing.assert_array_equal(back.chains, post.chains)
    for key in ("tau", "ess", "ess_tail", "rhat"):
        np.testing.assert_array_equal(getattr(back, key), getattr(post, key))
    # the rebuilt likelihood is the saved one: same log posterior of the same draws
    s = post.post.coordinates(post.chains[0, :20])
    np.testing.assert_array_equal(back.post(s), post.post(s))
    # saved twice (another run name beside it): both load, each its own
    post.run = "second"
    try:
        post.save(path)
    finally:
        post.run = "default"
    assert Posterior.load(path, "second").run == "second"
    assert Posterior.load(path).to_dict() == post.to_dict()


def test_save_and_load_errors(post, tmp_path):
    with pytest.raises(BRDFValueError, match="path must be given"):
        post.save()  # no backend: nowhere to write by default
    path = post.save(tmp_path / "c.h5")
    with pytest.raises(BRDFKeyError, match="no saved posterior of run 'other'.*'default'"):
        Posterior.load(path, "other")
    other = tmp_path / "not_chains.h5"
    other.write_bytes(b"not an HDF5 file at all")
    with pytest.raises(BRDFFormatError):
        Posterior.load(other)


def test_a_loaded_posterior_has_no_default_save_path(post, tmp_path):
    """The backend stored in a chain file is a record: editing it must not choose where
    save() writes (the same rule as FitResult.default_path)."""
    import h5py

    path = post.save(tmp_path / "chains.h5")
    elsewhere = tmp_path / "elsewhere" / "planted.h5"
    with h5py.File(path, "r+") as f:  # a hostile edit of the stored backend
        summ = json.loads(f["runs/default"].attrs["summary"])
        summ["backend"] = str(elsewhere)
        f["runs/default"].attrs["summary"] = json.dumps(summ)
    back = Posterior.load(path)
    assert back.backend == str(elsewhere)  # still reported as the record it is
    with pytest.raises(BRDFValueError, match=r"path must be given: this posterior was read "
                                             r"from .*chains\.h5") as err:
        back.save()
    assert "\n" not in str(err.value)
    assert not elsewhere.exists() and not elsewhere.parent.exists()
    # an explicit path still works, and what it writes loads back the same
    again = back.save(tmp_path / "copy.h5")
    assert Posterior.load(again).to_dict() == back.to_dict()


def test_save_refuses_a_target_that_is_not_a_chain_file(post, tmp_path):
    target = tmp_path / "fit.h5"
    target.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 200)  # an HDF5 signature, no file
    with pytest.raises(BRDFFormatError, match="fit.h5"):
        post.save(target)
    folder = tmp_path / "folder.h5"
    folder.mkdir()
    with pytest.raises(BRDFFormatError, match="folder.h5.* is a folder"):
        post.save(folder)


def test_sample_with_a_backend_saves_a_loadable_result(tmp_path):
    path = tmp_path / "run.h5"
    post = sample(MODEL, _data(60, 3), fixed=FIXED, max_steps=60, check_every=30,
                  n_ensembles=2, backend=path, progress=False)
    back = Posterior.load(path)
    assert back.to_dict() == post.to_dict()
    assert json.loads(back.to_json())["backend"] == str(path)


def test_to_inference_data_matches_the_chain_and_round_trips_through_netcdf(post, tmp_path):
    import arviz as az  # installed with the test extra: this test must run

    idata = post.to_inference_data()
    assert set(idata.groups()) >= {"posterior", "sample_stats", "observed_data"}
    ch = post.chains
    for j, lab in enumerate(post.labels):
        np.testing.assert_array_equal(idata.posterior[lab.replace(".", "_")].values,
                                      ch[:, :, j])
    # lp: the log posterior of each draw, against the walker-by-walker model path
    lay = post.start.layout
    slow = LogPosterior(lay, post.post.data, resolve_priors(lay.decls, lay.free_names(), None),
                        batched=False, fresnel=post.options["fresnel"])
    ref = slow(slow.coordinates(ch.reshape(-1, ch.shape[-1]))).reshape(ch.shape[:2])
    np.testing.assert_allclose(idata.sample_stats["lp"].values, ref, rtol=1e-11)
    np.testing.assert_array_equal(idata.sample_stats["acceptance"].values,
                                  np.full(ch.shape[:2], post.acceptance))
    d = post.post.data
    np.testing.assert_array_equal(idata.observed_data["values"].values, d.values)
    np.testing.assert_array_equal(idata.observed_data["sigma"].values, d.sigma)
    back = az.from_netcdf(idata.to_netcdf(str(tmp_path / "p.nc")))
    for group in ("posterior", "sample_stats", "observed_data"):
        a, b = getattr(idata, group), getattr(back, group)
        assert set(a.data_vars) == set(b.data_vars)
        for name in a.data_vars:
            np.testing.assert_array_equal(b[name].values, a[name].values)
    assert back.attrs["labels"] == ",".join(post.labels)
    # arviz's own R-hat on the exported draws agrees with the result's
    assert float(az.rhat(back).ggx_alpha) == pytest.approx(post.rhat[1], abs=2e-3)
