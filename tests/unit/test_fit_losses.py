"""Losses, metrics, information criteria and standard errors against independent references."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from scipy.optimize import curve_fit

from brdf import models
from brdf.errors import BRDFValueError
from brdf.fit import fit
from brdf.fit.data import as_fit_data
from brdf.fit.losses import LOSSES, check_loss, metrics, residuals
from brdf.fit.uncertainty import information_criteria
from brdf.measure.truth import lobe_plan, noisy
from tests.conftest import random_hemisphere


@pytest.fixture
def data(rng):
    wi, wo = random_hemisphere(rng, 50), random_hemisphere(rng, 50)
    y = rng.uniform(0.01, 3.0, 50)
    return as_fit_data({"wi": wi, "wo": wo, "values": y, "sigma": 0.1 * y})


def test_each_loss_is_its_formula(data, rng):
    f = data.values * rng.uniform(0.5, 1.5, data.values.shape)
    y, c, s = data.values, data.wi[:, 2], data.sigma
    expected = {
        "wls": (f - y) / s,
        "l2": f - y,
        "cosine": (f - y) * c,
        "log": np.log(1 + f * c) - np.log(1 + y * c),
        "cbrt": (f * c) ** (1 / 3) - (y * c) ** (1 / 3),
        "relative": (f - y) / y,
    }
    assert set(expected) == set(LOSSES)
    for name, want in expected.items():
        np.testing.assert_allclose(residuals(name, f, data), want, rtol=1e-13, err_msg=name)


def test_metrics_by_hand(data):
    f = data.values * 1.1
    m = metrics(f, data)
    d = f - data.values
    assert m["rmse"] == pytest.approx(np.sqrt(np.mean(d**2)), rel=1e-14)
    assert m["rel_error_mean"] == pytest.approx(0.1, rel=1e-12)
    assert m["max_abs_error"] == pytest.approx(np.max(np.abs(d)))
    assert m["chi2"] == pytest.approx(np.sum((d / data.sigma) ** 2), rel=1e-13)
    assert m["rms_log"] > 0 and m["rms_cbrt"] > 0


def test_default_loss_and_wls_without_sigma(data):
    assert check_loss(None, data) == "wls"
    nosig = as_fit_data({"wi": data.wi, "wo": data.wo, "values": data.values})
    assert check_loss(None, nosig) == "cosine"
    with pytest.raises(BRDFValueError, match="sigma is None"):
        check_loss("wls", nosig)
    with pytest.raises(BRDFValueError, match="loss must be one of"):
        check_loss("huber", data)


def test_information_criteria_match_scipy_loglikelihood(rng):
    y = rng.normal(size=200)
    f = y + rng.normal(scale=0.3, size=200)
    sigma = np.full(200, 0.3)
    ic = information_criteria((f - y) / sigma, 4, loss="wls", sigma=sigma)
    ll = np.sum(stats.norm.logpdf(y, loc=f, scale=sigma))
    assert ic["log_likelihood"] == pytest.approx(ll, rel=1e-12)
    assert ic["aic"] == pytest.approx(-2 * ll + 2 * 4, rel=1e-12)
    assert ic["bic"] == pytest.approx(-2 * ll + 4 * np.log(200), rel=1e-12)
    # unknown variance: the maximum-likelihood sigma^2 = RSS / m and one more parameter
    r = f - y
    s_ml = np.sqrt(np.mean(r**2))
    ic2 = information_criteria(r, 4, loss="l2")
    ll2 = np.sum(stats.norm.logpdf(r, scale=s_ml))
    assert ic2["log_likelihood"] == pytest.approx(ll2, rel=1e-12)
    assert ic2["bic"] == pytest.approx(-2 * ll2 + 5 * np.log(200), rel=1e-12)


def test_lambert_albedo_and_stderr_closed_form(rng):
    n = 300
    wi, wo = random_hemisphere(rng, n), random_hemisphere(rng, n)
    sigma = rng.uniform(0.005, 0.05, n)
    y = 0.4 / np.pi + sigma * rng.normal(size=n)
    res = fit("lambert", {"wi": wi, "wo": wo, "values": y, "sigma": sigma})
    w = 1 / sigma**2
    a_hat = np.pi * np.sum(w * y) / np.sum(w)  # weighted mean of pi * y
    se = 1.0 / np.sqrt(np.sum(w / np.pi**2))
    assert res.params["albedo"] == pytest.approx(a_hat, rel=1e-9)
    assert res.stderr["albedo"] == pytest.approx(se, rel=1e-6)


def test_stderr_and_correlation_match_curve_fit():
    """Standard errors via the change of variables + chain rule equal scipy's curve_fit
    (which works in the natural parameters, with its own Jacobian and inverse)."""
    true = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=0.08, fresnel="schlick", f0=0.05)
    wi, wo = lobe_plan(600, 0.08, seed=4)
    y, sigma = noisy(true.eval(wi, wo), seed=5)
    res = fit(true, {"wi": wi, "wo": wo, "values": y, "sigma": sigma})
    names = ["lambert.albedo", "ggx.alpha", "ggx.f0"]

    def f(_x, a, alpha, f0):
        return true.with_values(**dict(zip(names, (a, alpha, f0), strict=True))).eval(wi, wo)

    p0 = [res.params[k] for k in names]
    popt, pcov = curve_fit(f, np.zeros(len(y)), y, p0=p0, sigma=sigma, absolute_sigma=True,
                           epsfcn=1e-12)
    np.testing.assert_allclose([res.params[k] for k in names], popt, rtol=1e-6)
    np.testing.assert_allclose([res.stderr[k] for k in names], np.sqrt(np.diag(pcov)),
                               rtol=2e-3)
    corr = pcov / np.outer(np.sqrt(np.diag(pcov)), np.sqrt(np.diag(pcov)))
    np.testing.assert_allclose(res.correlation, corr, atol=2e-3)
