"""The result object: report, to_dict/JSON, HDF5 beside the data (atomic), timings."""

from __future__ import annotations

import json
import time

import h5py
import numpy as np
import pytest

from brdf import measure, models
from brdf.errors import BRDFFormatError, BRDFKeyError, BRDFValueError
from brdf.fit import fit, load_result
from brdf.measure.truth import lobe_plan, noisy

REQUIRED = ("model", "params", "stderr", "metrics", "fit_seconds", "eval_ns_per_sample",
            "converged")


@pytest.fixture
def dataset_file(tmp_path):
    true = models.create("lambert", albedo=[0.2, 0.3, 0.4]) + models.create(
        "ggx", alpha=0.1, fresnel="schlick", f0=0.05)
    wl = np.array([450.0, 550.0, 650.0])
    wi, wo = lobe_plan(300, 0.1, seed=1)
    y, s = noisy(true.eval(wi, wo, wavelength=wl), 2)
    path = tmp_path / "campaign.h5"
    measure.Dataset(wi, wo, y, s, wavelengths=wl,
                    provenance={"source": true.to_dict()}).save(path)
    return path


@pytest.fixture
def result(dataset_file):
    return fit(models.create("lambert") + models.create("ggx", fresnel="schlick"), dataset_file)


def test_to_dict_is_json_and_complete(result):
    d = json.loads(result.to_json())
    for k in REQUIRED:
        assert k in d
    assert d["loss"] == "wls" and d["converged"] is True
    assert len(d["params"]["lambert.albedo"]) == 3
    assert set(d["stderr"]) == {"lambert.albedo", "ggx.alpha", "ggx.f0"}
    for k in ("rmse", "rel_error_mean", "chi2_per_value", "rms_log", "rms_cbrt", "aic", "bic"):
        assert np.isfinite(d["metrics"][k])
    assert d["n_evaluations"] >= d["nfev"] > 0
    assert np.array(d["correlation"]).shape == (7, 7)
    assert d["data"]["source"]["type"] == "sum" and d["model"] == "lambert+ggx"
    # chi2 per value near 1: the stored sigma is the true noise level
    assert 0.8 < d["metrics"]["chi2_per_value"] < 1.2


def test_timings_are_measured(dataset_file):
    t0 = time.perf_counter()
    res = fit("lambert", dataset_file)
    wall = time.perf_counter() - t0
    assert 0 < res.fit_seconds <= wall
    assert np.isfinite(res.eval_ns_per_sample) and res.eval_ns_per_sample > 0
    assert res.eval_ns_per_value == pytest.approx(res.eval_ns_per_sample / 3)


def test_report_text(result):
    text = result.report()
    assert "converged" in text and "ggx.alpha" in text and "±" in text
    assert "lambert.albedo[550nm]" in text
    assert "ns/sample" in text and "AIC" in text and "BIC" in text


def test_save_beside_the_data_and_load(result, dataset_file):
    path = result.save()
    assert path == dataset_file.with_name("campaign.fit.h5")
    back = load_result(path)  # the saved object, not a dict
    assert isinstance(back, type(result))
    d = back.to_dict()
    assert d["params"] == json.loads(result.to_json())["params"]
    assert np.allclose(back.covariance, result.covariance, equal_nan=True)
    assert back.labels == result.labels and back.report() == result.report()
    wi, wo = np.array([[0.0, 0.6, 0.8]]), np.array([[0.28, 0.0, 0.96]])
    wl = np.array([450.0, 550.0, 650.0])
    np.testing.assert_allclose(back.eval(wi, wo, wl), result.model.eval(wi, wo, wl), rtol=1e-15)
    with h5py.File(path) as f:
        g = f["fits/lambert+ggx"]
        assert json.loads(g["theta"].attrs["labels"])[0] == "lambert.albedo[450nm]"
        assert g["wavelengths"].attrs["units"] == "nm"
    # a second fit under another name keeps the first
    other = fit("lambert", dataset_file)
    other.save(path)
    with pytest.raises(BRDFKeyError, match="choose one"):
        load_result(path)
    assert load_result(path, "lambert").model_name == "lambert"
    assert load_result(path, "lambert+ggx").model_name == "lambert+ggx"


def test_save_is_atomic(result, tmp_path, monkeypatch):
    (tmp_path / "out").mkdir()
    path = tmp_path / "out" / "r.h5"
    result.save(path)
    before = path.read_bytes()

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(h5py.Group, "create_dataset", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        result.save(path, name="again")
    assert path.read_bytes() == before
    assert [p.name for p in path.parent.iterdir()] == ["r.h5"]  # no temporary left behind


def test_save_refuses_foreign_files_and_needs_a_path(result, dataset_file, rng):
    with pytest.raises(BRDFFormatError, match="not a fit-results file"):
        result.save(dataset_file)  # never write into the measurement itself
    wi = np.tile([0.0, 0.0, 1.0], (5, 1))
    res = fit("lambert", {"wi": wi, "wo": wi, "values": np.full(5, 0.1)})
    with pytest.raises(BRDFValueError, match="give save\\(\\) a path"):
        res.save()


def test_parameter_on_a_bound_is_reported():
    wi = np.tile([0.0, 0.0, 1.0], (5, 1))
    res = fit("lambert", {"wi": wi, "wo": wi, "values": np.zeros(5)}, loss="l2")
    assert res.at_bounds == ["albedo"] and "at a bound: albedo" in res.message
    assert res.params["albedo"] < 1e-4
    ok = fit("lambert", {"wi": wi, "wo": wi, "values": np.full(5, 0.1)}, loss="l2")
    assert ok.at_bounds == [] and json.loads(ok.to_json())["at_bounds"] == []
