"""Issue 15 item 4: NaN is never folded into a max; whites with Z = 0 are handled.

Before: choose_grid under a 700 nm laser (white Z = 0) scored every grid dE00 = NaN,
``max(0.0, nan)`` kept 0.0 and the coarsest grid (50 nm) was chosen while the real
relative Y error there is 1.05 %; render(compare_full=True) reported NaN.
"""

from __future__ import annotations

import warnings

import colour
import numpy as np
import pytest

import spectra
from brdf import models
from brdf.errors import BRDFValueError, BRDFWarning
from brdf.render import DirectionalLight, default_scene, render
from spectra.grids import choose_grid, delta_e00, lab_white, reference_reflectances

WL = np.arange(360.0, 831.0, 1.0)


def _colour_xyz(refl_1nm, light):
    """XYZ of 1 nm reflectances and of the white, by colour-science's own integration."""
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy()
    ill = light.to_sd()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        xyz = np.array([colour.sd_to_XYZ(colour.SpectralDistribution(r, WL), cmfs, ill,
                                         method="Integration") for r in refl_1nm])
        white = colour.sd_to_XYZ(colour.sd_ones(cmfs.shape), cmfs, ill, method="Integration")
    return xyz / white[1], white / white[1]


def _on_grid(refl, grid):
    """Reflectances sampled on ``grid`` and linearly interpolated back to 1 nm."""
    return np.stack([np.interp(WL, grid, np.interp(grid, WL, r)) for r in refl])


def test_delta_e00_refuses_zero_whites_and_nan():
    a = np.array([[0.2, 0.3, 0.0]])
    with pytest.raises(BRDFValueError, match="lab_white"):
        delta_e00(a, a, [2.77, 1.0, 0.0])
    with pytest.raises(BRDFValueError, match="not finite"):
        delta_e00(np.array([[np.nan, 0.3, 0.2]]), a + 0.1, [0.95, 1.0, 1.09])
    assert lab_white([2.77, 1.0, 0.0])[1] is not None
    assert lab_white([2.469, 1.0, 1.53e-4])[1] is None  # a 633 nm laser keeps its white


def test_choose_grid_under_a_700nm_laser_picks_a_finer_grid():
    laser = spectra.light("laser", peak=700, width=2)
    refl = reference_reflectances()  # the default test set (64 reflectances)
    with pytest.warns(BRDFWarning, match="equal-energy"):
        g = choose_grid(laser, tol=0.1, reflectances=refl)
    assert g.step < 50.0 and np.isfinite(g.max_de00) and g.max_de00 <= 0.1 and g.notes
    ref, white = _colour_xyz(refl, laser)
    assert white[2] == 0.0
    e_white = colour.XYZ_to_xy([1.0, 1.0, 1.0])
    lab_ref = colour.XYZ_to_Lab(ref, e_white)

    def scores(grid):
        xyz, _ = _colour_xyz(_on_grid(refl, grid), laser)
        de = colour.delta_E(lab_ref, colour.XYZ_to_Lab(xyz, e_white), method="CIE 2000")
        return np.max(de), np.max(np.abs(xyz[:, 1] - ref[:, 1]) / ref[:, 1])

    de_chosen, dy_chosen = scores(g.wavelengths)
    de_50, dy_50 = scores(np.arange(650.0, 751.0, 50.0))
    assert de_chosen <= 0.15  # the chosen grid holds against colour-science's own integration
    assert de_50 > 0.1 and dy_50 > 5e-3  # the 50 nm grid was never good enough
    assert dy_chosen < dy_50


def test_compare_full_under_a_700nm_laser_is_finite():
    laser = spectra.light("laser", peak=700, width=2)
    scene = default_scene(models.create("lambert", albedo=0.5),
                          [DirectionalLight(laser, 1.0, (0, 0, 1))], width=12, height=12)
    with pytest.warns(BRDFWarning, match="equal-energy"):
        _, rep = render(scene, compare_full=True, band_tol=1e-3)
    de = rep.dE00_vs_full
    assert de is not None and de["white"] == "equal-energy"
    assert np.isfinite(de["max"]) and de["max"] < 1e-6  # the plan left out only dark bands
