"""The time budget of one fit (``fit(..., max_seconds=)``, ``brdf fit --max-seconds``):
the lowest-cost point evaluated so far is kept and the result says it is unfinished."""

from __future__ import annotations

import numpy as np
import pytest

from brdf import fit, models
from brdf.errors import BRDFValueError
from brdf.measure.truth import lobe_plan, noisy

WL = np.array([450.0, 550.0, 650.0])


@pytest.fixture(scope="module")
def data():
    truth = models.create("lambert", albedo=[0.2, 0.3, 0.4]) + models.create(
        "ggx", alpha=0.3, fresnel="schlick", f0=0.04) + models.create(
        "ggx", alpha=0.05, fresnel="schlick", f0=0.05)
    wi, wo = lobe_plan(80, 0.2, seed=4)
    y, s = noisy(truth.eval(wi, wo, wavelength=WL), 4)
    return {"wi": wi, "wo": wo, "values": y, "sigma": s, "wavelengths": WL}


def test_a_spent_budget_keeps_the_best_point_and_says_unfinished(data):
    full = fit.fit("lambert+ggx+ggx", data, measure_eval=False)  # also compiles the kernels
    assert full.options["solver"] == "scipy"  # a sum of two lobes
    assert not full.fit_status.startswith("time_budget")
    res = fit.fit("lambert+ggx+ggx", data, max_seconds=0.05, measure_eval=False)
    assert res.fit_status.split(",")[0] == "time_budget" and not res.converged
    assert "time budget" in res.message
    # the budget is checked at every evaluation: the spent run stops after a fraction of
    # the full fit's evaluations (counted, not timed: a timed bound fails on a fast or a
    # loaded machine)
    assert res.nfev < full.nfev
    assert np.all(np.isfinite(res.theta))
    assert full.metrics["cost"] <= res.metrics["cost"] * (1 + 1e-12)


def test_max_seconds_must_be_positive(data):
    for bad in (0, -1.0, float("nan"), "5", True):
        with pytest.raises(BRDFValueError, match="max_seconds"):
            fit.fit("lambert", data, max_seconds=bad, measure_eval=False)
