"""RGB data as colour: Mallett-Yuksel 2019 upsampling against colour-science's integration."""

from __future__ import annotations

import colour
import numpy as np
import pytest

from brdf.errors import BRDFValueError
from brdf.materials import rgb

WL = np.arange(380.0, 781.0, 1.0)


def _srgb_under(illuminant: str, spectrum: np.ndarray) -> np.ndarray:
    """Linear sRGB of a reflectance spectrum (1 nm, 380-780) under ``illuminant``, with
    colour-science alone; a perfect white diffuser has Y = 1 (no adaptation)."""
    shape = colour.SpectralShape(380, 780, 1)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    ill = colour.SDS_ILLUMINANTS[illuminant].copy().align(shape)
    sd = colour.SpectralDistribution(dict(zip(WL, spectrum, strict=True)))
    xyz = colour.sd_to_XYZ(sd, cmfs, ill, method="Integration") / 100.0
    white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    return colour.XYZ_to_RGB(xyz, "sRGB", illuminant=white, chromatic_adaptation_transform=None,
                             apply_cctf_encoding=False)


@pytest.mark.parametrize("value", [[0.2, 0.5, 0.3], [0.9, 0.1, 0.05], [0.03, 0.04, 0.6],
                                   [0.83, 0.83, 0.83]])
def test_d65_render_of_upsampled_rgb_is_the_rgb(value):
    s = rgb.rgb_to_spectral(np.array(value), WL)
    got = _srgb_under("D65", s)
    # A 1 nm 380-780 grid is a band grid: the basis is corrected for the renderer's
    # integration there (spectra, 360-830 nm, the reflectance held beyond the grid; exact
    # to 1e-6 in tests/regression/test_rgb_d65_grid.py), which differs from this 380-780
    # colour-science integration by < 1e-4 (measured 8.1e-5).
    np.testing.assert_allclose(got, value, rtol=0, atol=2e-4)  # the issue asks 1e-3


def test_linear_in_magnitude_and_sign():
    # a glossy peak of 1e3 sr^-1 and a negative (out-of-gamut) channel upsample linearly
    v = np.array([[1e3, 2e2, -0.01], [0.5, 0.5, 0.5]])
    s = rgb.rgb_to_spectral(v, WL)
    np.testing.assert_allclose(s[0], 1e3 * rgb.basis(WL)[0] + 2e2 * rgb.basis(WL)[1]
                               - 0.01 * rgb.basis(WL)[2], rtol=1e-12)
    np.testing.assert_allclose(s[1], 0.5, atol=1e-3)  # the basis sums to 1: grey stays flat
    # the 2e-4 (of the largest channel) integration difference of the test above
    np.testing.assert_allclose(_srgb_under("D65", s[0]), v[0], rtol=0,
                               atol=2e-4 * np.abs(v[0]).max())


def test_fl11_shows_metamerism_a_d65_white_does_not():
    """Under FL11 a grey stays grey (flat spectrum) but a saturated colour shifts against
    the von Kries expectation: the metamerism the chosen spectra imply."""
    grey = rgb.rgb_to_spectral(np.array([0.5, 0.5, 0.5]), WL)
    red = rgb.rgb_to_spectral(np.array([0.7, 0.1, 0.1]), WL)
    g_fl, r_fl = _srgb_under("FL11", grey), _srgb_under("FL11", red)
    # relative to the grey under the same light, the red's ratios differ from D65's
    ratio_fl, ratio_d65 = r_fl / g_fl, np.array([0.7, 0.1, 0.1]) / 0.5
    assert np.max(np.abs(ratio_fl / ratio_d65 - 1)) > 0.02


def test_other_spaces_convert_to_srgb_first():
    v = np.array([0.3, 0.4, 0.5])
    m = colour.matrix_RGB_to_RGB(colour.RGB_COLOURSPACES["Display P3"],
                                 colour.RGB_COLOURSPACES["sRGB"])
    np.testing.assert_allclose(rgb.rgb_to_spectral(v, WL, "Display P3"),
                               rgb.rgb_to_spectral(m @ v, WL), rtol=1e-12)
    with pytest.raises(BRDFValueError, match="did you mean"):
        rgb.basis(WL, "sRBG")
    with pytest.raises(BRDFValueError, match="3 channels"):
        rgb.rgb_to_spectral(np.ones(4), WL)
