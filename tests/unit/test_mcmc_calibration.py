"""Calibration of the posterior: 90 % intervals contain the truth ~90 % of the time."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

import brdf.models as M
from brdf.fit import sample
from tests.conftest import random_hemisphere


@pytest.mark.slow
def test_ninety_percent_intervals_are_calibrated():
    """20 seeded synthetic datasets, 2 parameters each: 40 interval checks.

    Under calibration the number of intervals containing the truth is
    Binomial(40, 0.9); the test accepts its central 99.8 % range.  The intervals
    must also not be inflated: their width matches 2 x 1.645 least-squares
    standard errors (a near-Gaussian problem) within 25 %.
    """
    truth = {"lambert.albedo": 0.35, "ggx.alpha": 0.2}
    model = M.create("lambert", albedo=0.35) + M.create("ggx", alpha=0.2)
    hits, widths = 0, []
    for seed in range(20):
        rng = np.random.default_rng(100 + seed)
        wi, wo = random_hemisphere(rng, 150), random_hemisphere(rng, 150)
        f = model.eval(wi, wo)
        sig = 0.05 * f + 2e-3
        y = f + sig * rng.standard_normal(f.size)
        post = sample(model, {"wi": wi, "wo": wo, "values": y, "sigma": sig},
                      fixed=["ggx.eta", "ggx.k"], max_steps=700, n_ensembles=2, holdout=0,
                      progress=False, seed=seed)
        for name, true in truth.items():
            s = post.summary[name]
            hits += s["q05"] <= true <= s["q95"]
            widths.append((s["q95"] - s["q05"]) / (2 * 1.645 * post.start.stderr[name]))
    lo, hi = stats.binom.ppf([0.001, 0.999], 40, 0.9)
    assert lo <= hits <= hi, f"{hits} of 40 intervals contain the truth"
    assert np.median(widths) == pytest.approx(1.0, abs=0.25)


@pytest.mark.slow
def test_calibration_over_forty_datasets_with_per_band_albedo():
    """40 seeded datasets of lambert (3 per-band albedos, integrated out) + ggx (alpha walked,
    Schlick f0 integrated out): 200 interval checks.

    The count of 90 % intervals containing the truth must lie inside the central 99 %
    range of Binomial(200, 0.9), and every run must converge (R-hat < 1.01, bulk and
    tail ESS >= 400).
    """
    wl = np.array([450.0, 550.0, 650.0])
    alb = np.array([0.15, 0.35, 0.55])
    model = M.create("lambert", albedo={"wavelengths": wl.tolist(), "values": alb.tolist()}) \
        + M.create("ggx", alpha=0.2, fresnel="schlick", f0=0.05)
    truth = dict(zip([f"lambert.albedo[{w:g}nm]" for w in wl], alb, strict=True))
    truth.update({"ggx.alpha": 0.2, "ggx.f0": 0.05})
    hits, n, unconverged = 0, 0, []
    for seed in range(40):
        rng = np.random.default_rng(500 + seed)
        wi, wo = random_hemisphere(rng, 120), random_hemisphere(rng, 120)
        f = np.asarray(model.eval(wi, wo, wavelength=wl))
        sig = 0.05 * f + 2e-3
        y = f + sig * rng.standard_normal(f.shape)
        post = sample(model, {"wi": wi, "wo": wo, "values": y, "sigma": sig, "wavelengths": wl},
                      spectral=["lambert.albedo"], max_steps=3000, n_ensembles=4, holdout=0,
                      progress=False, seed=seed)
        if not post.converged:
            unconverged.append((seed, post.reason))
        assert post.options["sampled"] == ["ggx.alpha"]
        for name, true in truth.items():
            s = post.summary[name]
            hits += s["q05"] <= true <= s["q95"]
            n += 1
    assert not unconverged, unconverged
    lo, hi = stats.binom.ppf([0.005, 0.995], n, 0.9)
    assert lo <= hits <= hi, f"{hits} of {n} intervals contain the truth ([{lo}, {hi}])"
