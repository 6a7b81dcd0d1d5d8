"""Bad input: one clear brdf.errors exception naming the argument and the value."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from brdf import models
from brdf.errors import BRDFError, BRDFKeyError, BRDFTypeError, BRDFValueError, BRDFWarning
from brdf.fit import as_fit_data, fit
from tests.conftest import random_hemisphere


@pytest.fixture
def sample(rng):
    wi, wo = random_hemisphere(rng, 40), random_hemisphere(rng, 40)
    return {"wi": wi, "wo": wo, "values": np.full(40, 0.1)}


def test_empty_dataset():
    with pytest.raises(BRDFValueError, match="empty"):
        fit("lambert", {"wi": np.zeros((0, 3)), "wo": np.zeros((0, 3)), "values": []})


def test_nan_values_raise_by_default_and_omit_on_request(sample):
    sample["values"] = sample["values"].copy()
    sample["values"][[3, 7]] = np.nan
    with pytest.raises(BRDFValueError, match=r"2 NaN/Inf .* index \(3,\).*nan_policy='omit'"):
        fit("lambert", sample)
    res = fit("lambert", sample, nan_policy="omit")
    assert res.n_values == 38
    assert res.params["albedo"] == pytest.approx(0.1 * np.pi, rel=1e-9)
    with pytest.raises(BRDFValueError, match="nan_policy must be one of"):
        fit("lambert", sample, nan_policy="ignore")


def test_all_nan_is_an_error_even_when_omitted(sample):
    sample["values"] = np.full(40, np.nan)
    with pytest.raises(BRDFValueError, match="no usable values"):
        fit("lambert", sample, nan_policy="omit")


def test_model_dataset_wavelength_mismatch(sample):
    wl = np.array([450.0, 550.0, 650.0])
    spec = dict(sample, values=np.full((40, 3), 0.1), wavelengths=wl)
    five = models.create("lambert", albedo=[0.1, 0.2, 0.3, 0.4, 0.5])
    with pytest.raises(BRDFValueError, match="wavelength mismatch.*5 values.*3 wavelengths"):
        fit(five, spec)
    with pytest.raises(BRDFValueError, match="no wavelengths"):
        fit(five, sample)  # spectral model, monochrome data
    with pytest.raises(BRDFValueError, match=r"shape \(N, L\) = \(40, 3\)"):
        as_fit_data(dict(sample, values=np.full((40, 4), 0.1), wavelengths=wl))
    with pytest.raises(BRDFValueError, match="wavelengths is None"):
        as_fit_data(dict(sample, values=np.full((40, 3), 0.1)))


def test_fixed_and_initial_values_outside_bounds(sample):
    with pytest.raises(BRDFValueError, match=r"fixed value of parameter 'ggx.alpha' must lie in"):
        fit("lambert+ggx", sample, fixed={"ggx.alpha": 5.0})
    with pytest.raises(BRDFValueError, match=r"initial value of parameter 'albedo'.*1.5"):
        fit("lambert", sample, initial={"albedo": 1.5})
    with pytest.raises(BRDFValueError, match="nothing to fit"):
        fit("lambert", sample, fixed={"albedo": 0.3})


def test_unknown_names(sample):
    with pytest.raises(BRDFKeyError, match="'rho'.*parameters are \\['albedo'\\]"):
        fit("lambert", sample, fixed={"rho": 0.3})
    with pytest.raises(BRDFKeyError, match="unknown model 'glossy'"):
        fit("glossy", sample)
    with pytest.raises(BRDFValueError, match="loss must be one of"):
        fit("lambert", sample, loss="l1")
    with pytest.raises(BRDFValueError, match="init must be one of"):
        fit("lambert", sample, init="random")


def test_not_a_dataset_or_model(sample):
    with pytest.raises(BRDFTypeError, match="data must be a measurement dataset"):
        fit("lambert", [1, 2, 3])
    with pytest.raises(BRDFTypeError, match="model_or_name must be"):
        fit(42, sample)


def test_bad_directions_and_sigma(sample):
    bad = dict(sample, wi=sample["wi"] * 2)
    with pytest.raises(BRDFValueError, match="unit vectors"):
        fit("lambert", bad)
    with pytest.raises(BRDFValueError, match="sigma must be >= 0"):
        fit("lambert", dict(sample, sigma=np.full(40, -1.0)))
    with pytest.raises(BRDFValueError, match="same length"):
        fit("lambert", dict(sample, wo=sample["wo"][:10]))


def test_missing_file(tmp_path):
    with pytest.raises(BRDFError, match="does not exist"):
        fit("lambert", tmp_path / "nope.h5")
    junk = tmp_path / "junk.h5"
    junk.write_text("not hdf5")
    with pytest.raises(BRDFError, match="unrecognised format"):
        fit("lambert", junk)


def test_noise_free_measure_dataset_sigma_zero_means_no_weights(sample):
    # brdf.measure stores sigma = 0 for exact data: the default loss is then not wls
    res = fit("lambert", dict(sample, sigma=np.zeros(40)))
    assert res.loss == "cosine"
    # sigma = inf marks ignored samples (saturated)
    s = np.full(40, 0.01)
    s[:5] = np.inf
    vals = sample["values"].copy()
    vals[:5] = 100.0
    res = fit("lambert", dict(sample, values=vals, sigma=s))
    assert res.n_values == 35 and res.params["albedo"] == pytest.approx(0.1 * np.pi, rel=1e-9)


def test_relative_loss_on_all_zero_data(sample):
    with pytest.raises(BRDFValueError, match="every value is 0"):
        fit("lambert", dict(sample, values=np.zeros(40)), loss="relative")


def test_degenerate_sizes_give_nan_stderr_not_warnings(sample):
    one = {k: v[:1] for k, v in sample.items()}
    # 1 value, 1 parameter: no residual variance; said by a BRDFWarning (issue 27), not
    # by numpy's RuntimeWarnings
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        res = fit("lambert", one, loss="l2")
    assert [w.category for w in got] == [BRDFWarning]
    assert "standard errors undetermined for albedo" in str(got[0].message)
    assert np.isnan(res.stderr["albedo"]) and np.isfinite(res.params["albedo"])


def test_spectral_option_errors(sample):
    spec = dict(sample, values=np.full((40, 2), 0.1), wavelengths=[500.0, 600.0])
    with pytest.raises(BRDFValueError, match="not a spectral parameter"):
        fit("lambert+ggx", spec, spectral=["ggx.alpha"])
    with pytest.raises(BRDFValueError, match="spectral must be 'per_band', 'shared'"):
        fit("lambert", spec, spectral="bands")
    with pytest.raises(BRDFKeyError, match="spectral names parameter 'rho'"):
        fit("lambert", spec, spectral=["rho"])
    res = fit("lambert+ggx:fresnel=conductor", spec, spectral=["lambert.albedo"],
              fixed={"ggx.k": 0.0},
              measure_eval=False)
    assert res.labels[:2] == ["lambert.albedo[500nm]", "lambert.albedo[600nm]"]
    assert isinstance(res.params["ggx.eta"], float)
