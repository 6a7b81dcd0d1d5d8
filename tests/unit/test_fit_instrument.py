"""Least squares through the instrument: the model averaged over the apertures as measured.

Reference: the generating parameters of a noise-free synthetic campaign whose apertures
(3 deg source, 4 deg detector) blur a narrow GGX lobe; the ideal-point fit is biased by the
blur, the fit through the same instrument recovers the truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import measure, models
from brdf.errors import BRDFValueError
from brdf.fit import fit


@pytest.fixture(scope="module")
def campaign():
    truth = models.create("ggx", alpha=0.08, eta=1.5, k=3.0)
    ins = measure.Instrument.ideal([550.0], source_half_angle=np.radians(3.0),
                                   detector_half_angle=np.radians(4.0))
    plan = measure.plans.in_plane(np.radians([20.0, 40.0]), np.radians(np.arange(-5, 76, 2.5)))
    ds = measure.simulate(truth, plan, ins, noise=None, seed=3)
    return truth, ds


def test_the_instrument_removes_the_aperture_bias(campaign):
    truth, ds = campaign
    data = {"wi": ds.wi, "wo": ds.wo, "values": ds.values, "wavelengths": ds.wavelengths,
            "provenance": ds.provenance}
    kw = dict(loss="l2", fixed={"eta": 1.5, "k": 3.0}, measure_eval=False)
    ideal = fit("ggx", data, **kw)
    through = fit("ggx", data, instrument=True, **kw)
    a_ideal, a_inst = float(ideal.params["alpha"]), float(through.params["alpha"])
    # measured: ideal 0.0921 (15 % wide: the blur widens the lobe it sees), through the
    # instrument 0.07997, cost 1500x lower; the 4e-4 left is a difference between the
    # forward model and the simulator at these wide (3-4 deg) cones, not traced yet
    assert a_ideal > 0.09
    assert a_inst == pytest.approx(0.08, rel=1e-3)
    assert through.metrics["cost"] < 1e-2 * ideal.metrics["cost"]
    assert "apertures" in through.options["instrument"]


def test_instrument_needs_a_declared_one():
    wi = np.tile([0.0, 0.0, 1.0], (5, 1))
    with pytest.raises(BRDFValueError, match="declares its instrument"):
        fit("lambert", {"wi": wi, "wo": wi, "values": np.full(5, 0.1)}, instrument=True)
