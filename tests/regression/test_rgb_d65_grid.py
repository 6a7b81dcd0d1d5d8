"""Issue 27 item 2: an RGB material renders under D65 to its own RGB at any band grid.

Before: the Mallett-Yuksel basis was corrected to be exact at 1 nm only, so at the
renderer's default 10 nm bands ``rgb(0.115, 0.507, 0.411)`` rendered R = 0.11105 (3.4 %
low) and the worst of 100 random colours was off by 8.8e-3.  Now the basis is corrected
on the band grid it is sampled at.

Reference: colour-science given the band spectrum on its grid (``sd_to_XYZ(...,
method="Integration")``, CIE 1931 2°, D65: it interpolates the bands onto 1 nm with
Sprague, as the renderer's weights do, and holds the ends), converted by colour-science's
``XYZ_to_RGB`` (sRGB, no adaptation).  Tolerances: 1e-6 through the renderer's own
weights (``spectra.xyz_weights``, measured 5e-16); 3e-6 against colour-science, whose
integration of the same band spectrum differs from spectra's by 1.3e-6 on random
spectra (its D65 is tabulated at 5 nm and interpolated; spectra's white is (0.95047048,
1, 1.0888271), colour-science's (0.95047076, 1, 1.08882842)).
"""

from __future__ import annotations

import warnings

import colour
import numpy as np
import pytest

import spectra
from brdf.materials import load
from brdf.materials.rgb import rgb_to_spectral
from brdf.render import DirectionalLight, default_scene, render

TOL = 1e-6
TOL_COLOUR = 3e-6
CMFS = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
D65 = colour.SDS_ILLUMINANTS["D65"]
WHITE = colour.RGB_COLOURSPACES["sRGB"].whitepoint


def _colour_rgb(spectra_on_grid, grid):
    """Linear sRGB of band spectra (N, L) by colour-science, values held beyond the grid."""
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for s in spectra_on_grid:
            sd = colour.SpectralDistribution(s, grid)
            xyz = colour.sd_to_XYZ(sd, CMFS, D65, method="Integration") / 100.0
            out.append(
                colour.XYZ_to_RGB(
                    xyz,
                    "sRGB",
                    illuminant=WHITE,
                    chromatic_adaptation_transform=None,
                    apply_cctf_encoding=False,
                )
            )
    return np.array(out)


@pytest.mark.parametrize("step", [5.0, 10.0, 20.0])
def test_random_colours_are_their_own_colour_under_d65(step):
    grid = np.arange(380.0, 781.0, step)
    rgb = np.random.default_rng(27).uniform(0.0, 1.0, (100, 3))
    bands = rgb_to_spectral(rgb, grid)
    xyz = bands @ np.asarray(spectra.xyz_weights("D65", grid), dtype=float)
    own = spectra.xyz_to_rgb(xyz, space="linear Rec.709", adaptation=None, encode=False)
    assert np.abs(own - rgb).max() < TOL, np.abs(own - rgb).max()
    got = _colour_rgb(bands, grid)
    assert np.abs(got - rgb).max() < TOL_COLOUR, np.abs(got - rgb).max()
    # The basis exact at 1 nm only (what each single wavelength still gets) is not:
    pointwise = np.concatenate([rgb_to_spectral(rgb, [w]) for w in grid], axis=1)
    assert np.abs(_colour_rgb(pointwise, grid) - rgb).max() > 1e-4  # 9.7e-4 at 5 nm


def test_issue_colour_renders_to_itself_at_the_default_grid():
    rgb = np.array([0.115, 0.507, 0.411])
    m = load("lambert:albedo=rgb(0.115,0.507,0.411)")
    img, _ = render(
        default_scene(m, [DirectionalLight("D65", 1.0, (0.0, 0.0, 1.0))], width=9, height=9)
    )
    # Centre pixel: normal, light and view all on +z (cos = 1), so the pixel is the albedo.
    np.testing.assert_allclose(img[4, 4], rgb, rtol=0, atol=TOL)


def test_single_wavelengths_keep_the_1nm_basis():
    # Not a band grid: pointwise values, within 1e-2 of the grid-corrected ones.
    grid = np.arange(380.0, 781.0, 10.0)
    rgb = np.array([[0.115, 0.507, 0.411]])
    one = np.concatenate([rgb_to_spectral(rgb, [w]) for w in grid], axis=1)
    np.testing.assert_allclose(one, rgb_to_spectral(rgb, grid), atol=1e-2)
