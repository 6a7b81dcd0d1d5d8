"""Issue 27 item 3: 8-bit output keeps the hue of out-of-gamut spectral lights.

Before: each component was clipped to [0, 1] on its own, so the docs' blue LED
sphere, linear (0.711, -0.878, 10.565), became (219, 0, 255): magenta, an Oklab
hue error of 42 deg.  Now ``map_to_gamut`` reduces Oklab chroma at constant
lightness and hue, then divides by the largest component above 1.

Reference: colour-science's own Rec.709 -> XYZ -> Oklab conversion (the mapping
uses Ottosson's published direct matrices; the two agree to ~0.01 deg in hue,
so the hue tolerance is 0.05 deg).
"""

from __future__ import annotations

import colour
import numpy as np
import pytest

from brdf.errors import BRDFValueError
from brdf.render import read_exr, write_exr
from brdf.render.images import map_to_gamut, to_display

HUE_TOL_DEG = 0.05


def _oklab(rgb):
    xyz = colour.RGB_to_XYZ(np.asarray(rgb, float), "sRGB", apply_cctf_decoding=False)
    return colour.XYZ_to_Oklab(xyz)


def _hue_deg(lab):
    return np.degrees(np.arctan2(lab[..., 2], lab[..., 1]))


def _hue_diff(a, b):
    return np.abs((a - b + 180.0) % 360.0 - 180.0)


def _spectral_lights():
    """Linear Rec.709 of 20 nm Gaussian LEDs 400-680 nm, alone and on a D65 grey, at 3 levels."""
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    wl = cmfs.wavelengths
    rows = []
    for peak in np.arange(400.0, 681.0, 10.0):
        spd = np.exp(-0.5 * ((wl - peak) / (20.0 / 2.3548)) ** 2)
        xyz = spd @ cmfs.values / (np.ones_like(wl) @ cmfs.values[:, 1])
        rgb = colour.XYZ_to_RGB(xyz, "sRGB", apply_cctf_encoding=False)
        rgb = rgb / np.abs(rgb).max()
        for grey in (0.0, 0.05):
            for level in (0.3, 1.0, 10.0):
                rows.append(level * (rgb + grey))
    return np.array(rows)


def test_docs_blue_led_stays_blue():
    pixel = np.array([[[0.711, -0.878, 10.565]]])
    clipped = to_display(pixel, gamut="clip")
    mapped = to_display(pixel)
    h0 = _hue_deg(_oklab(pixel))
    # The old rule is off by tens of degrees (the check can fail).
    assert _hue_diff(_hue_deg(_oklab(np.clip(pixel, 0, 1))), h0).item() > 30.0
    assert clipped.tolist() == [[[219, 0, 255]]]
    assert _hue_diff(_hue_deg(_oklab(map_to_gamut(pixel))), h0).item() < HUE_TOL_DEG
    assert mapped[0, 0, 2] == 255 and mapped[0, 0, 0] < 128


def test_spectral_lights_keep_hue_and_come_inside():
    rgb = _spectral_lights()
    out_of_gamut = np.any((rgb < 0) | (rgb > 1), axis=-1)
    assert out_of_gamut.sum() > 0.8 * len(rgb)
    mapped = map_to_gamut(rgb)
    assert mapped.min() >= 0.0 and mapped.max() <= 1.0
    lab0, lab1 = _oklab(rgb), _oklab(mapped)
    chroma0 = np.hypot(lab0[:, 1], lab0[:, 2])
    chroma1 = np.hypot(lab1[:, 1], lab1[:, 2])
    # Hue is defined where the mapped colour keeps some chroma.
    keep = (chroma1 > 1e-3) & (lab0[:, 0] > 0)
    assert keep.sum() > 0.8 * len(rgb)
    diff = _hue_diff(_hue_deg(lab1[keep]), _hue_deg(lab0[keep]))
    assert diff.max() < HUE_TOL_DEG, diff.max()
    # Old per-component clipping on the same pixels: far larger hue errors.
    lab_clip = _oklab(np.clip(rgb, 0, 1))
    diff_clip = _hue_diff(_hue_deg(lab_clip[keep]), _hue_deg(lab0[keep]))
    assert diff_clip.max() > 10.0
    # Where no component exceeds 1, only chroma is reduced: Oklab lightness is kept
    # (to 1e-4: colour-science's Oklab via XYZ and the direct matrices differ by 3e-5).
    dim = keep & (rgb.max(-1) <= 1) & (rgb.min(-1) < 0)
    assert dim.sum() > 10
    np.testing.assert_allclose(lab1[dim, 0], lab0[dim, 0], atol=1e-4)
    assert np.all(chroma1[dim] < chroma0[dim])


def test_in_gamut_pixels_unchanged():
    rng = np.random.default_rng(27)
    rgb = rng.uniform(0.0, 1.0, (500, 3))
    np.testing.assert_array_equal(map_to_gamut(rgb), rgb)  # untouched: no arithmetic applied
    enc = colour.cctf_encoding(rgb, function="sRGB")
    np.testing.assert_array_equal(to_display(rgb[None]), np.round(enc * 255)[None].astype(np.uint8))


def test_exr_keeps_linear_values(tmp_path):
    pixel = np.array([[[0.711, -0.878, 10.565], [0.2, 0.3, 0.4]]])
    path = write_exr(tmp_path / "led.exr", pixel)
    back, _ = read_exr(path)
    # float32 storage: relative error <= 2^-24.
    np.testing.assert_allclose(back, pixel, rtol=2.0**-23, atol=0)


def test_dark_and_bad_input():
    assert map_to_gamut([[-0.5, -0.1, -0.2]]).tolist() == [[0.0, 0.0, 0.0]]
    with pytest.raises(BRDFValueError, match="gamut"):
        map_to_gamut([[0.1, 0.2, 0.3]], gamut="nearest")
    with pytest.raises(BRDFValueError, match="finite"):
        map_to_gamut([[np.nan, 0.2, 0.3]])
