"""Noisy data: the true values lie within 3 standard errors in >= 95 % of 100 datasets.

The standard errors come from the Jacobian at the optimum, carried through the
change of variables by the chain rule.  Under correct Gaussian errors a 3-sigma
interval holds the truth with probability 99.73 %, so >= 95 % of the
100 x 3 parameter intervals is a loose but failing-capable bound (a stderr off
by a factor 2 gives ~87 %).  The same runs check the |error| / stderr
distribution: its RMS (a z-score) must be near 1.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import models
from brdf.fit import fit
from brdf.measure.truth import lobe_plan, noisy


@pytest.mark.slow
def test_three_sigma_coverage_over_100_seeded_datasets():
    true = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=0.1, fresnel="schlick", f0=0.05)
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    wi, wo = lobe_plan(300, 0.1, seed=99)
    f = true.eval(wi, wo)
    z = []
    for seed in range(100):
        y, sigma = noisy(f, seed, relative=0.03, floor=2e-3)
        res = fit(start, {"wi": wi, "wo": wo, "values": y, "sigma": sigma}, measure_eval=False)
        assert res.converged, res.message
        z.append([(res.params[k] - true.values[k]) / res.stderr[k] for k in true.values])
    z = np.abs(np.array(z))
    coverage = float(np.mean(z < 3.0))
    assert coverage >= 0.95, coverage
    rms = float(np.sqrt(np.mean(z**2)))
    assert 0.8 < rms < 1.25, rms
