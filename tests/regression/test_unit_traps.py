"""Issue 15 item 7: unit and meaning traps are refused with one clear line.

Before: spherical_to_direction(45.0, 0) (degrees) returned a vector silently,
wavelengths in micrometres were accepted, and a list-valued spectral parameter of
the wrong length gave no hint that lists match bands by position.
Reference: the closed forms (numpy.radians, the unit conversions).
"""

from __future__ import annotations

import numpy as np
import pytest

import spectra
from brdf import geometry as g
from brdf import models
from brdf.errors import BRDFError, BRDFValueError
from brdf.store import Axis


@pytest.mark.parametrize("call", [
    lambda: g.spherical_to_direction(45.0, 0.0),
    lambda: g.spherical_to_direction(-0.1, 0.0),
    lambda: g.spherical_to_direction(0.5, 90.0 * 4),
    lambda: g.isotropic_to_directions(30.0, 0.2, 0.0),
    lambda: g.half_diff_to_directions(10.0, 0.0, 0.1, 0.0),
    lambda: g.angles_to_directions(0.1, 0.0, 60.0, 0.0),
])
def test_angles_in_degrees_are_refused(call):
    with pytest.raises(BRDFValueError, match="radians") as err:
        call()
    assert isinstance(err.value, ValueError) and "\n" not in str(err.value)


def test_angles_at_the_edges_of_the_domain_are_accepted():
    w = g.spherical_to_direction(np.array([0.0, np.pi / 2, np.pi]),
                                 np.array([0.0, -np.pi, 4 * np.pi]))
    np.testing.assert_allclose(w[:, 2], [1.0, np.cos(np.pi / 2), -1.0], atol=0)
    assert np.isnan(g.spherical_to_direction(np.nan, 0.0)).all()  # NaN is not a unit trap
    d = g.spherical_to_direction(np.radians(45.0), 0.0)
    np.testing.assert_allclose(d, [np.sqrt(0.5), 0.0, np.sqrt(0.5)], rtol=1e-15)


@pytest.mark.parametrize("call", [
    lambda: models.create("lambert", albedo=0.5).eval([0, 0, 1.0], [0, 0, 1.0], [0.45, 0.55]),
    lambda: models.create("lambert").eval_pointwise([[0, 0, 1.0]], [[0, 0, 1.0]], [5.5e-7]),
    lambda: Axis("wavelength", [0.4, 0.5, 0.6]),
    lambda: spectra.Spectrum([0.4, 0.5, 0.6], [1.0, 1.0, 1.0]),
    lambda: models.create("lambert", albedo={"wavelengths": [0.4, 0.7], "values": [0.2, 0.3]}),
    lambda: models.create("lambert").eval([0, 0, 1.0], [0, 0, 1.0], [5000.0]),
])
def test_wavelengths_outside_200_3000_nm_are_refused(call):
    with pytest.raises(BRDFError, match="nanometres") as err:
        call()
    assert "\n" not in str(err.value)


def test_micrometre_hint_and_edges():
    with pytest.raises(BRDFValueError, match=r"micrometres\? multiply by 1000"):
        Axis("wavelength", [0.45, 0.55])
    assert len(Axis("wavelength", [200.0, 3000.0])) == 2  # the closed range is accepted
    m = models.create("lambert", albedo=0.4)
    assert m.eval([0, 0, 1.0], [0, 0, 1.0], [200.0, 3000.0]) == pytest.approx(0.4 / np.pi)


def test_list_valued_spectral_parameters_must_match_the_bands():
    m = models.create("lambert", albedo=[0.2, 0.5, 0.3])
    with pytest.raises(BRDFValueError, match="by position.*'wavelengths'"):
        m.eval([0, 0, 1.0], [0, 0, 1.0], [450.0, 550.0, 650.0, 750.0])
    # a spectrum carries its wavelengths: interpolated, whatever the band order or count
    s = models.create("lambert", albedo={"wavelengths": [450.0, 550.0, 650.0],
                                         "values": [0.2, 0.5, 0.3]})
    got = s.eval([0, 0, 1.0], [0, 0, 1.0], [650.0, 500.0, 450.0]) * np.pi
    np.testing.assert_allclose(got, [0.3, np.interp(500.0, [450, 550], [0.2, 0.5]), 0.2],
                               rtol=1e-14)
