"""``brdf convert MATERIAL scene.xml`` writes a scene Mitsuba 3 renders as it is.

Reference: Mitsuba 3 itself loads and renders the written file (scalar_rgb, and
scalar_spectral for a spectral material); the lit centre of a Lambertian sphere is checked
against the closed form rho (E cos / pi + L_sky) of a directional light and a uniform sky.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdf import cli
from brdf.io.mitsuba_export import SKY, to_mitsuba_xml

mi = pytest.importorskip("mitsuba")
pytestmark = pytest.mark.mitsuba

RES = 32
# the sphere (radius 1, camera 5 away, 30 degree field of view) covers the image disc of
# radius tan(asin(1/5)) / tan(15 deg) = 0.762 (image half-widths); pixels clear of its rim
_R_DISC = np.tan(np.arcsin(1 / 5)) / np.tan(np.radians(15))


def _masks(res: int):
    c = (np.arange(res) + 0.5) / res * 2 - 1
    r = np.hypot(*np.meshgrid(c, c))
    return r < _R_DISC - 2.5 / res, r > _R_DISC + 2.5 / res  # sphere, background


def _render(path, variant: str, spp: int):
    mi.set_variant(variant)
    scene = mi.load_file(str(path), res=RES, spp=spp)
    return np.array(mi.render(scene, seed=1), dtype=float)


def _convert(argv, capsys) -> dict:
    assert cli.main(["convert", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_scene_renders_the_material_on_a_lit_sphere(tmp_path, capsys):
    out = tmp_path / "scene.xml"
    rep = _convert(["lambert:albedo=0.5", str(out)], capsys)
    assert rep["scene"] == "render" and rep["plugin"] == "diffuse"
    text = out.read_text()
    for element in ('<shape type="sphere">', '<sensor type="perspective">', '<film type="hdrfilm">',
                    '<integrator type="path">', '<emitter type="directional">'):
        assert element in text
    img = _render(out, "scalar_rgb", 256)
    assert img.shape == (RES, RES, 3) and np.all(np.isfinite(img))
    sphere, background = _masks(RES)
    # every sphere pixel is lit (the sky reaches the side the light does not)
    assert np.all(img[sphere] > 0.2 * 0.5 * SKY)
    # the background is the sky's radiance (float32 film)
    np.testing.assert_allclose(img[background], SKY, rtol=1e-5)
    # the centre 4 x 4 pixels: normals within 4 deg of the view axis, n.l = 1/sqrt(3) +- 0.05
    # for the light from (1, 1, 1); a white diffuser facing the light has radiance 1 and the
    # sky adds rho L_sky: rho (cos + L_sky); Monte Carlo (the integrator picks one of the two
    # emitters a sample): +- 3 % at 256 spp over 16 pixels
    centre = img[RES // 2 - 2:RES // 2 + 2, RES // 2 - 2:RES // 2 + 2].mean(axis=(0, 1))
    np.testing.assert_allclose(centre, 0.5 * (1 / np.sqrt(3) + SKY), rtol=0.08)
    # the side towards the light is the brighter one (light from +y: the upper rows)
    top, bottom = img[: RES // 2][sphere[: RES // 2]], img[RES // 2:][sphere[RES // 2:]]
    assert top.mean() > 1.5 * bottom.mean()


def test_bsdf_only_writes_the_element_alone(tmp_path, capsys):
    out = tmp_path / "bsdf.xml"
    rep = _convert(["lambert:albedo=0.5", str(out), "--bsdf-only"], capsys)
    assert rep["scene"] == "bsdf"
    text = out.read_text()
    assert text.startswith('<scene version="3.0.0">') and "<shape" not in text
    assert "<sensor" not in text and "<emitter" not in text
    mi.set_variant("scalar_rgb")
    assert mi.load_file(str(out)) is not None


def test_summary_says_which_it_wrote(tmp_path, capsys):
    assert cli.main(["convert", "lambert:albedo=0.5", str(tmp_path / "s.xml")]) == 0
    line = capsys.readouterr().out.strip()
    assert "scene" in line and "sphere" in line and line.count("\n") == 0
    assert cli.main(["convert", "lambert:albedo=0.5", str(tmp_path / "b.xml"), "--bsdf-only"]) == 0
    line = capsys.readouterr().out.strip()
    assert "<bsdf> alone" in line and "sphere" not in line


def test_a_spectral_material_renders_in_scalar_spectral(tmp_path, capsys):
    if "scalar_spectral" not in mi.variants():
        pytest.skip("this Mitsuba 3 build has no scalar_spectral variant")
    spec = {"type": "lambert", "albedo": {"wavelengths": [400, 500, 600, 700],
                                          "values": [0.2, 0.4, 0.6, 0.8]}}
    out = tmp_path / "spectral.xml"
    rep = _convert([json.dumps(spec), str(out), "--variant", "scalar_spectral"], capsys)
    assert rep["scene"] == "render" and rep["exact"]
    assert '<spectrum name="reflectance"' in out.read_text()
    img = _render(out, "scalar_spectral", 64)
    assert np.all(np.isfinite(img))
    sphere, background = _masks(RES)
    assert np.all(img[sphere] > 0)
    # the sky's rgb radiance is upsampled to an illuminant spectrum (D65-shaped) and read
    # back as linear sRGB, 4 random wavelengths a sample: one pixel is within +-20 % of
    # grey SKY, the mean of the ~300 background pixels within 2 % (noise ~0.5 %)
    assert np.all(np.abs(img[background] / SKY - 1) < 0.5)
    np.testing.assert_allclose(img[background].mean(axis=0), SKY, rtol=0.02)
    # albedo rising with wavelength: a red sphere (R > G > B) in the lit centre
    r, g, b = img[RES // 2 - 2:RES // 2 + 2, RES // 2 - 2:RES // 2 + 2].mean(axis=(0, 1))
    assert r > 1.2 * g > 1.2 * 1.2 * b > 0


def test_render_needs_a_scene():
    from brdf.errors import BRDFValueError

    with pytest.raises(BRDFValueError, match="render=True needs scene=True"):
        to_mitsuba_xml({"type": "lambert", "albedo": 0.5}, render=True)
