"""Issue 27 item 7: asking outside a material's domain says so; NaN directions are refused.

Before: a material with stored bands 450-650 nm answered at 300 nm with its 450 nm value
and an RGB file at 100 nm with the basis' 380 nm value, silently;
``directions_to_half_diff`` of a NaN direction returned NaN angles.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from brdf.errors import BRDFDomainWarning, BRDFValueError, BRDFWarning
from brdf.geometry import directions_to_half_diff, spherical_to_direction
from brdf.materials import Traits, at_wavelengths, load

WI = np.array([[0.0, 0.0, 1.0]])


class _Banded:
    """A sampled spectral material on 450, 550, 650 nm (f_r = 0.1, 0.2, 0.3 sr^-1)."""

    traits = Traits(colour="spectral", wavelengths=(450.0, 550.0, 650.0))

    def eval(self, wi, wo, wavelength=None, x=None, y=None):
        v = np.tile([0.1, 0.2, 0.3], (len(np.atleast_2d(wi)), 1))
        return v if wavelength is None else at_wavelengths(v, self.traits, wavelength, owner=self)


def _caught(fn):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        out = fn()
    return out, [w for w in rec if issubclass(w.category, BRDFDomainWarning)]


def test_band_material_warns_once_naming_domain_and_range():
    m = _Banded()
    out, rec = _caught(lambda: m.eval(WI, WI, np.array([300.0, 500.0])))
    assert issubclass(BRDFDomainWarning, BRDFWarning)
    assert len(rec) == 1
    text = str(rec[0].message)
    assert "450-650 nm" in text and "300-500 nm" in text and "_Banded" in text
    # the held rule itself is unchanged: 300 nm answers the 450 nm value; 500 nm interpolates
    np.testing.assert_allclose(out, [[0.1, 0.15]], rtol=1e-15)
    _, again = _caught(lambda: m.eval(WI, WI, np.array([300.0])))
    assert again == []  # once per material
    _, other = _caught(lambda: _Banded().eval(WI, WI, np.array([700.0])))
    assert len(other) == 1  # a second material warns for itself


def test_inside_domain_is_silent():
    _, rec = _caught(lambda: _Banded().eval(WI, WI, np.linspace(450.0, 650.0, 21)))
    assert rec == []
    rgb = load("lambert:albedo=rgb(0.2,0.5,0.3)")
    _, rec = _caught(lambda: rgb.eval(WI, WI, np.arange(380.0, 781.0, 10.0)))
    assert rec == []


def test_rgb_material_at_100nm_warns():
    rgb = load("lambert:albedo=rgb(0.2,0.5,0.3)")
    _, rec = _caught(lambda: rgb.eval(WI, WI, np.array([100.0, 550.0])))
    assert len(rec) == 1 and "360-830 nm" in str(rec[0].message)
    assert "100-550 nm" in str(rec[0].message)


def test_shared_rgl_file_at_100nm_warns(shared_data):
    path = shared_data / "rgl" / "paper_white_rgb.bsdf"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    m = load(str(path))
    _, rec = _caught(lambda: m.eval(WI, WI, np.array([100.0])))
    assert len(rec) == 1 and "paper_white_rgb.bsdf" in str(rec[0].message)


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_half_diff_refuses_non_finite_directions(bad):
    wi = np.array([[0.0, 0.0, 1.0], [bad, 0.0, 1.0]])
    wo = spherical_to_direction(np.array([0.3, 0.3]), np.array([0.0, 0.0]))
    with pytest.raises(BRDFValueError, match=r"wi must be finite.*index 1"):
        directions_to_half_diff(wi, wo)
    with pytest.raises(BRDFValueError, match=r"wo must be finite"):
        directions_to_half_diff(wo, wi)
    # finite input still gives the closed form: wi = z, wo at 0.3 rad -> theta_h = 0.15
    th, _, td, _ = directions_to_half_diff(wi[:1], wo[:1])
    np.testing.assert_allclose([th[0], td[0]], [0.15, 0.15], atol=1e-15)
