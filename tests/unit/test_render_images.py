"""Image output: EXR metadata, PNG encoding, spectral EXR round trip; CLI; geometry."""

from __future__ import annotations

import json

import colour
import numpy as np
import OpenImageIO as oiio
import pytest

from brdf.cli import main
from brdf.errors import BRDFFormatError, BRDFValueError
from brdf.geometry import stable_tangent
from brdf.render import read_exr, read_spectral_exr, to_display, write_exr, write_png
from brdf.render.images import spectral_channel_name, write_spectral_exr

pytestmark = pytest.mark.filterwarnings("ignore::colour.utilities.ColourRuntimeWarning")


def test_exr_float32_linear_with_metadata(tmp_path, rng):
    img = rng.normal(size=(5, 7, 3))
    path = write_exr(tmp_path / "a.exr", img, {"observer": "CIE 1931 2", "lights": [{"a": 1}]},
                     exposure=1.0)
    pixels, attrs = read_exr(path)
    np.testing.assert_allclose(pixels, (img * 2).astype(np.float32), rtol=0, atol=0)
    assert attrs["oiio:ColorSpace"] == "lin_rec709_scene"
    assert attrs["brdf:observer"] == "CIE 1931 2"
    assert json.loads(attrs["brdf:lights"]) == [{"a": 1}]
    assert attrs["brdf:exposure"] == 1.0
    spec = oiio.ImageInput.open(str(path)).spec()
    assert spec.format == oiio.FLOAT and spec.nchannels == 3
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_png_srgb_encoding_exposure_and_clip(tmp_path):
    lin = np.array([[[0.0, 0.18, 1.0], [-0.2, 0.5, 3.0]]])
    out = to_display(lin, gamut="clip")  # per-component rule; the hue-keeping default is
    # tested in tests/regression/test_png_gamut.py
    enc = colour.cctf_encoding(np.clip(lin, 0, 1), function="sRGB")
    np.testing.assert_array_equal(out, np.round(enc * 255).astype(np.uint8))
    assert out[0, 1, 0] == 0 and out[0, 1, 2] == 255  # negative clipped, highlight saturated
    brighter = to_display(lin, exposure=1.0, gamut="clip")
    assert brighter[0, 0, 1] > out[0, 0, 1]
    grey = np.full((1, 1, 3), 3.0)
    tm = to_display(grey, tonemap="reinhard")  # Y / (1 + Y) = 0.75
    expect = np.round(colour.cctf_encoding(0.75, function="sRGB") * 255)
    assert to_display(grey)[0, 0, 0] == 255 and tm[0, 0, 0] == expect
    path = write_png(tmp_path / "a.png", lin, gamut="clip")
    back = oiio.ImageInput.open(str(path))
    assert back.spec().format == oiio.UINT8
    np.testing.assert_array_equal(back.read_image("uint8"), out)
    with pytest.raises(BRDFValueError, match="tonemap"):
        to_display(lin, tonemap="filmic")
    with pytest.raises(BRDFValueError, match="NaN"):
        to_display(np.full((1, 1, 3), np.nan))


def test_spectral_exr_round_trip_parses_sorted_channel_names(tmp_path, rng):
    wl = np.array([400.0, 455.5, 700.0, 1000.0])
    cube = rng.random((3, 4, wl.size))
    path = write_spectral_exr(tmp_path / "s.exr", cube, wl)
    raw = oiio.ImageInput.open(str(path)).spec().channelnames
    assert raw[0] == "S0.1000,000000nm"  # EXR sorts by name, not by wavelength
    got_wl, got, attrs = read_spectral_exr(path)
    np.testing.assert_array_equal(got_wl, wl)
    np.testing.assert_allclose(got, cube.astype(np.float32), rtol=0, atol=0)
    assert spectral_channel_name(455.5) == "S0.455,500000nm"
    write_exr(tmp_path / "rgb.exr", cube[..., :3])
    with pytest.raises(BRDFFormatError, match="spectral"):
        read_spectral_exr(tmp_path / "rgb.exr")


def test_stable_tangent_orthonormal_everywhere(rng):
    n = rng.normal(size=(1000, 3))
    n = np.concatenate([n, [[0, 0, 1.0], [0, 0, -1.0], [1e-12, 0, -1.0], [1, 0, 0]]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = stable_tangent(n)
    assert np.all(np.isfinite(t))
    np.testing.assert_allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", t, n), 0.0, atol=1e-12)


def test_cli_render_json_exr_png_spectral(tmp_path, capsys):
    exr, png, spec = tmp_path / "o.exr", tmp_path / "o.png", tmp_path / "s.exr"
    code = main(["render", "--material", "lambert:albedo=0.5+ggx:alpha=0.2",
                 "--light", "D65:1:0,0,1", "--light", "led@450/20:0.5:-1,0,1",
                 "--light", "A:1e-6", "--ambient", "D65:0.05", "--size", "32x24",
                 "-o", str(exr), "--png", str(png), "--spectral", str(spec), "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("path", "size", "wavelengths_used", "lights_used", "left_out", "seconds",
                "dE00_vs_full"):
        assert key in out, key
    assert out["size"] == [32, 24] and out["path"] == str(exr)
    assert len(out["lights_used"]) == 2
    pixels, attrs = read_exr(exr)
    assert pixels.shape == (24, 32, 3)
    assert attrs["oiio:ColorSpace"] == "lin_rec709_scene"
    wl, cube, _ = read_spectral_exr(spec)
    assert wl.tolist() == out["wavelengths_used"] and cube.shape == (24, 32, len(wl))
    assert png.is_file()


def test_cli_default_sphere_fills_frame(tmp_path, capsys):
    exr = tmp_path / "o.exr"
    assert main(["render", "--material", "lambert:albedo=1", "--light", "D65",
                 "--size", "16x16", "-o", str(exr), "--no-plan"]) == 0
    assert "rendered 16x16" in capsys.readouterr().out
    pixels, _ = read_exr(exr)
    y = pixels @ np.array([0.2126, 0.7152, 0.0722])
    assert y[8, 0] > 0 and y[0, 8] > 0 and y[0, 0] == 0  # touches the edges, not the corners


def test_cli_bad_input(tmp_path, capsys):
    exr = str(tmp_path / "o.exr")
    assert main(["render", "--material", "nosuch:a=1", "--light", "D65", "-o", exr]) == 1
    assert "unknown model" in capsys.readouterr().err
    assert main(["render", "--material", "lambert", "--light", "D65:x", "-o", exr]) == 1
    assert "intensity" in capsys.readouterr().err
    assert main(["render", "--material", "lambert", "--light", "D65", "--size", "9",
                 "-o", exr]) == 1
    assert "--size" in capsys.readouterr().err


def test_written_files_get_the_usual_mode(tmp_path):
    import os

    path = write_exr(tmp_path / "m.exr", np.zeros((2, 2, 3)))
    umask = os.umask(0)
    os.umask(umask)
    assert (path.stat().st_mode & 0o777) == (0o666 & ~umask)


def test_spectral_cube_integrates_to_the_rendered_y():
    import spectra
    from brdf import models
    from brdf.render import DirectionalLight, default_scene, render

    wl = np.arange(380.0, 781.0, 5.0)
    scene = default_scene(models.create("lambert", albedo=0.7),
                          [DirectionalLight("D65", 2.0, (0, 0, 1))], width=9, height=9)
    xyz, rep = render(scene, wavelengths=wl, space="XYZ", spectral=True, plan=False)
    cube = rep.spectral
    assert cube.shape == (9, 9, wl.size)
    cmf = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(
        colour.SpectralShape(380, 780, 5))
    y = cube[4, 4] @ cmf.values[:, 1] * 5.0  # rectangle rule at 5 nm, independent of spectra
    assert y == pytest.approx(xyz[4, 4, 1], rel=2e-3)
    assert xyz[4, 4, 1] == pytest.approx(1.4, rel=1e-9)
    e = spectra.light("D65").interp(wl)
    np.testing.assert_allclose(cube[4, 4] / cube[4, 4].max(), e / e.max(), rtol=1e-9)
