"""spectra: Spectrum, CSV, observers, lights, bad input, caches (colour-science as reference)."""

from __future__ import annotations

import warnings

import colour
import numpy as np
import pytest

import spectra
from brdf.errors import (
    BRDFError,
    BRDFFileNotFoundError,
    BRDFFormatError,
    BRDFKeyError,
    BRDFValueError,
    BRDFWarning,
)
from spectra._cache import MAX_COLOUR_CACHE_ITEMS, colour_cache_size
from spectra.weights import _weights_cached

CMFS_2 = "CIE 1931 2 Degree Standard Observer"
GRID10 = np.arange(380.0, 781.0, 10.0)


# -- Spectrum -------------------------------------------------------------------------------
def test_spectrum_interp_matches_colour_sprague_and_is_zero_outside():
    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["dark skin"].copy()
    s = spectra.Spectrum.from_sd(sd)
    wl = np.arange(380.0, 781.0, 1.0)
    ref = sd.copy().align(colour.SpectralShape(380, 780, 1)).values
    np.testing.assert_allclose(s.interp(wl), ref, atol=1e-12)
    assert s.interp([300.0, 900.0]).tolist() == [0.0, 0.0]
    assert s.interp([300.0], extrapolate="constant")[0] == pytest.approx(sd.values[0])
    assert s.interp([300.0], extrapolate=0.5)[0] == 0.5


def test_spectrum_sd_roundtrip_keeps_interpolator_and_copies():
    src = colour.SDS_ILLUMINANTS["FL2"]
    before = np.array(src.values)
    s = spectra.Spectrum.from_sd(src)
    assert s.interpolation == "linear"  # colour ships FL tables with a linear interpolator
    sd = s.to_sd()
    sd.align(colour.SpectralShape(360, 830, 1))  # in place on the copy only
    np.testing.assert_array_equal(src.values, before)
    assert src.shape == colour.SpectralShape(380, 780, 5)
    back = spectra.Spectrum.from_sd(s.to_sd())
    assert back == s and hash(back) == hash(s)
    with pytest.raises(ValueError):
        s.values[0] = 1.0  # read-only


def test_csv_roundtrip_is_exact_and_atomic(tmp_path):
    rng = np.random.default_rng(3)
    s = spectra.Spectrum(np.sort(rng.uniform(300, 900, 50)), rng.uniform(0, 1, 50), "my light")
    path = tmp_path / "s.csv"
    s.to_csv(path)
    assert path.read_text().splitlines()[0] == "wavelength_nm,my light"
    back = spectra.Spectrum.from_csv(path)
    np.testing.assert_array_equal(back.wavelengths, s.wavelengths)
    np.testing.assert_array_equal(back.values, s.values)
    assert back.name == "my light"
    assert [p.name for p in tmp_path.iterdir()] == ["s.csv"]  # no temporary left behind


def test_csv_reads_the_shared_files(shared_data):
    d = shared_data / "spectra"
    walls = {c: spectra.Spectrum.from_csv(d / "cornell_box_reflectance_400_700_4nm.csv", c)
             for c in ("white", "red", "green")}
    assert len(walls["red"]) == 76 and walls["white"].wavelengths[-1] == 700.0
    spectralon = spectra.Spectrum.from_csv(
        d / "spectralon_8deg_hemispherical_reflectance.txt", column=1)
    assert spectralon.wavelengths[0] == 350 and len(spectralon) == 2151
    assert 0.95 < spectralon.interp(550.0) < 1.0
    with pytest.raises(BRDFFormatError, match="column="):
        spectra.Spectrum.from_csv(d / "cornell_box_reflectance_400_700_4nm.csv")
    with pytest.raises(BRDFKeyError, match="blue"):
        spectra.Spectrum.from_csv(d / "cornell_box_reflectance_400_700_4nm.csv", "blue")


def test_csv_bad_files(tmp_path):
    with pytest.raises(BRDFFileNotFoundError):
        spectra.Spectrum.from_csv(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("wavelength_nm,value\n400,0.1\n410,abc\n")
    with pytest.raises(BRDFFormatError, match="line 3"):
        spectra.Spectrum.from_csv(bad)


# -- observers ------------------------------------------------------------------------------
def test_observers_are_colour_science_cmfs():
    o2 = spectra.observer()
    o10 = spectra.observer("cie 1964 10°")
    assert o2.name == "CIE 1931 2" and o10.name == "CIE 1964 10"
    np.testing.assert_array_equal(o2.values, colour.MSDS_CMFS[CMFS_2].values)
    assert spectra.observer("2") is o2
    with pytest.raises(BRDFKeyError, match="CIE 1931 2"):
        spectra.observer("CIE 2015 2")


# -- lights ---------------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(colour.SDS_ILLUMINANTS))
def test_every_shipped_illuminant_by_case_insensitive_name(name):
    s = spectra.light(name.lower())
    ref = colour.SDS_ILLUMINANTS[name]
    np.testing.assert_array_equal(s.values, ref.values)
    np.testing.assert_array_equal(s.wavelengths, ref.wavelengths)


def test_daylight_at_cct_matches_published_d65_and_colour():
    # CIE D65 xy (CIE 015:2018 Table 1): 0.31271, 0.32902; D65 = 6500 * 1.4388/1.4380 K.
    xy = colour.XYZ_to_xy(spectra.white_point("D6504"))
    np.testing.assert_allclose(xy, [0.31271, 0.32902], atol=2e-4)
    d5000 = spectra.light("daylight", cct=5000)
    ref = colour.sd_CIE_illuminant_D_series(colour.temperature.CCT_to_xy_CIE_D(5000))
    np.testing.assert_allclose(d5000.values, ref.values)
    assert spectra.light("D5000") == d5000
    with pytest.raises(BRDFValueError, match="cct"):
        spectra.light("D3000")


def test_blackbody_2856K_is_illuminant_a_chromaticity():
    xy = colour.XYZ_to_xy(spectra.white_point(spectra.light("blackbody", T=2856)))
    np.testing.assert_allclose(xy, [0.44757, 0.40745], atol=3e-4)  # CIE A (CIE 015)


def test_led_is_ohno_2005_from_colour():
    s = spectra.light("led", peak=530, width=20)
    shape = colour.SpectralShape(360, 830, 1)
    ref = colour.colorimetry.sd_single_led_Ohno2005(530, 20, shape=shape)
    np.testing.assert_allclose(s.values[1:-1], ref.values[1:-1] / ref.values.max())
    two = spectra.light("led", peak=[450, 600], width=[10, 20], ratios=[1, 0.5])
    assert two.interp(450.0) == pytest.approx(1.0, rel=1e-3)
    assert two.interp(600.0) == pytest.approx(0.5, rel=1e-2)


def test_laser_white_point_is_on_the_spectral_locus():
    s = spectra.light("laser", peak=532, width=2)
    # A 2 nm FWHM Gaussian line: the area is right and the colour is (nearly) 532 nm's.
    area = np.trapezoid(s.values, s.wavelengths)
    assert area == pytest.approx(2 / (2 * np.sqrt(2 * np.log(2))) * np.sqrt(2 * np.pi), rel=1e-6)
    xy_line = colour.XYZ_to_xy(colour.wavelength_to_XYZ(532))
    np.testing.assert_allclose(colour.XYZ_to_xy(spectra.white_point(s)), xy_line, atol=2e-3)


def test_scaling_to_illuminance_and_relative_y():
    a = spectra.light("D65", illuminance=1000.0)
    cmf = colour.MSDS_CMFS[CMFS_2]
    wl = np.arange(360, 781)
    lux = 683.002 * np.sum(a.interp(wl) * cmf.values[: wl.size, 1])  # independent 1 nm sum
    assert lux == pytest.approx(1000.0, rel=2e-3)
    b = spectra.light("FL2", Y=1.0)
    assert spectra.light_tristimulus(b)[1] == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(BRDFValueError, match="at most one"):
        spectra.light("A", Y=1.0, illuminance=5.0)


def test_light_from_csv_path(tmp_path, shared_data):
    s = spectra.light(shared_data / "spectra" / "cornell_box_light_radiance.csv")
    assert s.interpolation == "linear" and s.interp(550.0) == pytest.approx(11.8)
    p = tmp_path / "mine.csv"
    spectra.Spectrum([400, 500, 600], [1, 2, 3]).to_csv(p)
    assert spectra.light(str(p)).values.tolist() == [1, 2, 3]


# -- bad input: one test each --------------------------------------------------------------
def test_bad_wavelengths_not_increasing():
    with pytest.raises(BRDFValueError, match="strictly increasing"):
        spectra.Spectrum([400, 500, 450], [1, 1, 1])
    with pytest.raises(BRDFValueError, match="wavelengths.*decreasing"):
        spectra.xyz_weights("D65", [400, 410, 405])


def test_bad_nan_values():
    with pytest.raises(BRDFValueError, match="values must be finite"):
        spectra.Spectrum([400, 500], [1, np.nan])
    r = np.full((2, GRID10.size), 0.5)
    r[1, 3] = np.nan
    with pytest.raises(BRDFValueError, match="values must be finite.*index \\(1, 3\\)"):
        spectra.to_xyz(r, GRID10, "D65")


def test_bad_negative_light_power():
    neg = spectra.Spectrum([400, 500, 600], [1.0, -0.2, 1.0], "bad lamp")
    with pytest.raises(BRDFValueError, match="negative spectral power.*500 nm"):
        spectra.light(neg)
    with pytest.raises(BRDFValueError, match="negative spectral power"):
        spectra.xyz_weights(neg, GRID10)


def test_bad_grid_not_overlapping_the_light():
    with pytest.raises(BRDFValueError, match="do not overlap"):
        spectra.xyz_weights("D65", np.arange(900.0, 1001.0, 10.0))
    with pytest.raises(BRDFValueError, match="do not overlap"):
        spectra.xyz_weights(spectra.light("laser", peak=450, width=2), np.arange(600., 701., 10.))


def test_zero_energy_light_is_black_with_a_warning():
    dark = spectra.Spectrum([380, 780], [0.0, 0.0], "off")
    with pytest.warns(BRDFWarning, match="zero energy"):
        xyz = spectra.to_xyz(np.full(GRID10.size, 0.7), GRID10, dark)
    assert xyz.tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(BRDFValueError, match="white point is undefined"):
        spectra.white_point(dark)
    with pytest.warns(BRDFWarning):  # every call warns, even from the cache
        spectra.xyz_weights(dark, GRID10)
    with pytest.warns(BRDFWarning):  # a laser the observer cannot see
        w = spectra.xyz_weights(spectra.light("laser", peak=950, width=2), GRID10)
    assert not w.any()


def test_unknown_light_name_suggests_the_closest():
    with pytest.raises(BRDFKeyError, match="did you mean 'FL3'.*'FL12'") as exc:
        spectra.light("FL13")
    assert isinstance(exc.value, BRDFError) and isinstance(exc.value, KeyError)
    with pytest.raises(BRDFKeyError, match="'blackbody'"):
        spectra.light("blakbody", T=3000)


def test_bad_misc_arguments():
    with pytest.raises(TypeError, match="unexpected keyword"):
        spectra.light("D65", colour="red")
    with pytest.raises(BRDFValueError, match="needs T="):
        spectra.light("blackbody")
    with pytest.raises(BRDFValueError, match="no finite power"):
        spectra.light("blackbody", T=10)
    with pytest.raises(BRDFValueError, match="T must lie"):
        spectra.light("blackbody", T=0)
    with pytest.raises(BRDFValueError, match="wavelength last"):
        spectra.to_xyz(np.ones((4, 5)), GRID10, "D65")
    with pytest.raises(BRDFValueError, match="interpolation"):
        spectra.xyz_weights("D65", GRID10, interpolation="quadratic")


# -- caches and colour-science traps --------------------------------------------------------
@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
def test_weights_are_cached_by_light_content_and_grid():
    _weights_cached.cache_clear()
    w1 = spectra.xyz_weights("FL2", GRID10)
    w1[0] = 99.0  # the caller's copy; the cache is unaffected
    w2 = spectra.xyz_weights(spectra.light("fl2"), GRID10.tolist())
    info = _weights_cached.cache_info()
    assert info.hits == 1 and info.misses == 1
    assert w2[0, 0] != 99.0
    for i in range(300):
        spectra.xyz_weights("D65", GRID10 + i * 1e-3)
    assert _weights_cached.cache_info().currsize <= 256


def test_colour_caches_stay_bounded():
    cmfs = colour.MSDS_CMFS[CMFS_2].copy()
    ill = colour.SDS_ILLUMINANTS["D65"].copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i in range(MAX_COLOUR_CACHE_ITEMS + 20):  # grow colour's caches on purpose
            colour.sd_to_XYZ(colour.sd_ones(cmfs.shape) * (1 + i * 1e-6), cmfs, ill)
    assert colour_cache_size() > MAX_COLOUR_CACHE_ITEMS
    spectra.xyz_weights(spectra.light("blackbody", T=4321.5), GRID10)
    assert colour_cache_size() <= MAX_COLOUR_CACHE_ITEMS
    spectra.clear_caches()
    assert _weights_cached.cache_info().currsize == 0


def test_shipped_datasets_are_never_modified():
    before = {k: (sd.shape, np.array(sd.values)) for k, sd in colour.SDS_ILLUMINANTS.items()}
    for name in ("FL2", "D65", "A", "LED-B3"):
        spectra.xyz_weights(name, np.arange(400.0, 701.0, 20.0))
        spectra.choose_grid(name, tol=1.0)
    for k, (shape, vals) in before.items():
        assert colour.SDS_ILLUMINANTS[k].shape == shape
        np.testing.assert_array_equal(colour.SDS_ILLUMINANTS[k].values, vals)


def test_bulk_product_equals_numpy_and_still_finds_nan(rng):
    wl = np.arange(380.0, 781.0, 5.0)
    r = rng.uniform(0, 1, (40, 100, wl.size))  # above the one-pass kernel's threshold
    w = spectra.xyz_weights("FL11", wl)
    got = spectra.to_xyz(r, wl, "FL11")
    assert got.shape == (40, 100, 3)
    np.testing.assert_allclose(got, r @ w, rtol=1e-13, atol=1e-15)
    r[7, 42, 3] = np.nan
    with pytest.raises(BRDFValueError, match=r"index \(7, 42, 3\)"):
        spectra.to_xyz(r, wl, "FL11")


def test_single_band_grid_and_zero_extrapolation():
    w = spectra.xyz_weights("FL2", [550.0])
    np.testing.assert_allclose(w[0], spectra.white_point("FL2"), rtol=1e-12)
    assert spectra.to_xyz([0.25], [550.0], "FL2")[1] == pytest.approx(0.25)
    # reflectance 1 on 400-700 nm and 0 elsewhere, against colour-science at 1 nm
    grid = np.arange(400.0, 701.0, 10.0)
    ours = spectra.to_xyz(np.ones(grid.size), grid, "D65", extrapolate="zero")
    wl1 = np.arange(360.0, 831.0, 1.0)
    box = colour.SpectralDistribution(((wl1 >= 400) & (wl1 <= 700)).astype(float), wl1)
    cmfs = colour.MSDS_CMFS[CMFS_2].copy()
    ill = colour.SDS_ILLUMINANTS["D65"].copy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = colour.sd_to_XYZ(box, cmfs, ill, method="Integration") / 100
    np.testing.assert_allclose(ours, ref, rtol=2e-3)
    assert ours[1] < 1 - 1e-4  # the 360-400 and 700-830 nm tails are left out
