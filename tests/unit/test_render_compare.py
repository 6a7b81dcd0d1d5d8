"""brdf.render.compare: one pixel set and one dE00 for `brdf render --reference` and `brdf plot`.

References: colour-science's ``XYZ_to_Lab`` and ``delta_E(method="CIE 2000")`` applied
directly to a hand-built XYZ image pair; the lit pixels of a unit sphere under a
directional light from the closed form (orthographic pixel centre (u, v) -> normal
(u, v, sqrt(1 - u^2 - v^2)), lit where n . l > 0).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdf.cli import main
from brdf.errors import BRDFValueError
from brdf.materials import load
from brdf.render import DirectionalLight, compare_images, compare_renders, default_scene, render
from brdf.render.compare import PIXELS


def _lab(xyz, white):
    import colour

    return colour.XYZ_to_Lab(xyz / white[1], colour.XYZ_to_xy(white / white[1]))


def test_hand_built_pair_matches_colour_science():
    import colour

    rng = np.random.default_rng(7)
    h, w = 9, 11
    a = rng.uniform(0.02, 0.9, (h, w, 3))
    b = a * rng.uniform(0.7, 1.3, (h, w, 3))
    pixels = rng.random((h, w)) < 0.6
    white = np.asarray(colour.xy_to_XYZ(colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard "
                                                                 "Observer"]["D65"])) * 2.0
    cmp = compare_images(a, b, white, pixels)
    ref = colour.delta_E(_lab(a[pixels], white), _lab(b[pixels], white), method="CIE 2000")
    np.testing.assert_allclose(cmp.de00[pixels], ref, rtol=1e-10)
    assert np.all(np.isnan(cmp.de00[~pixels]))
    s = cmp.stats
    assert s["pixels"] == pixels.sum() and s["pixel_set"] == PIXELS
    assert s["median"] == pytest.approx(np.median(ref), rel=1e-10)
    assert s["p95"] == pytest.approx(np.percentile(ref, 95), rel=1e-10)
    assert s["max"] == pytest.approx(ref.max(), rel=1e-10)
    # the unlit pixels would have counted as 0 (both black): the median moves without them
    zeros = np.where(pixels[..., None], a, 0.0), np.where(pixels[..., None], b, 0.0)
    everything = compare_images(*zeros, white, np.ones((h, w), bool)).stats
    assert everything["median"] < s["median"]


def test_bad_shapes_are_refused():
    a = np.zeros((4, 4, 3))
    with pytest.raises(BRDFValueError, match="pixels must be an"):
        compare_images(a, a, [0.95, 1.0, 1.09], np.ones((4, 5), bool))
    with pytest.raises(BRDFValueError, match="xyz_a and xyz_b"):
        compare_images(a, np.zeros((4, 4)), [0.95, 1.0, 1.09], np.ones((4, 4), bool))


def test_lit_pixels_of_a_sphere_under_an_off_axis_light_are_the_closed_form():
    n = 40
    light = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    scene = default_scene(load("lambert:albedo=0.5"),
                          [DirectionalLight("D65", 1.0, tuple(light))], width=n, height=n)
    _, rep = render(scene, space="XYZ")
    u = (np.arange(n) + 0.5) / n * 2 - 1
    uu, vv = np.meshgrid(u, -u)
    r2 = uu ** 2 + vv ** 2
    on = r2 < 1.0
    normal_z = np.sqrt(np.clip(1.0 - r2, 0.0, None))
    lit = on & (uu * light[0] + normal_z * light[2] > 0)
    # the sphere's silhouette and terminator pixels are decided by float rounding: skip them
    edge = np.abs(r2 - 1.0) < 0.05
    edge |= np.abs(uu * light[0] + normal_z * light[2]) < 0.05
    np.testing.assert_array_equal(rep.lit[~edge], lit[~edge])
    assert 0.70 * on.sum() < rep.lit.sum() < 0.95 * on.sum()  # a quarter moon is unlit
    # with an ambient term every object pixel is lit
    from brdf.render import Ambient

    scene_a = default_scene(scene.objects[0].material, scene.lights,
                            ambient=Ambient("D65", 0.1, 1.0), width=n, height=n)
    _, rep_a = render(scene_a, space="XYZ")
    np.testing.assert_array_equal(rep_a.lit[~edge], on[~edge])


def test_lit_pixels_do_not_depend_on_the_material_or_the_plan():
    lights = [DirectionalLight("A", 1.0, (0.0, 1.0, 0.6))]
    reps = []
    for spec, plan in (("lambert:albedo=0.5", True), ("lambert:albedo=0", True),
                       ("lambert:albedo=0.5", False)):
        _, rep = render(default_scene(load(spec), lights, width=24, height=24), plan=plan)
        reps.append(rep)
    for rep in reps[1:]:
        np.testing.assert_array_equal(rep.lit, reps[0].lit)
    cmp = compare_renders(reps[0], reps[1])
    assert cmp.stats["pixels"] == reps[0].lit.sum() and cmp.stats["median"] > 10


def test_render_reference_and_plot_report_the_same_de00(tmp_path, capsys):
    """An off-axis light: both commands compare the same (lit) pixels, so the same numbers."""
    a, b = "lambert:albedo=0.5", "lambert:albedo=0.3+ggx:alpha=0.3"
    light = "D65:1:1,0.4,0.8"
    assert main(["render", "--material", b, "--reference", a, "--light", light, "--size",
                 "32x32", "--no-compare", "-o", str(tmp_path / "r.exr"), "--json"]) == 0
    rendered = json.loads(capsys.readouterr().out)["dE00_vs_reference"]
    assert main(["plot", a, b, "--light", light, "--size", "32x32", "-o",
                 str(tmp_path / "p.png"), "--json"]) == 0
    plotted = next(iter(json.loads(capsys.readouterr().out)["dE00"].values()))
    assert rendered["pixel_set"] == plotted["pixel_set"] == PIXELS
    assert rendered["pixels"] == plotted["pixels"]
    for key in ("median", "p95", "max"):
        assert rendered[key] == pytest.approx(plotted[key], rel=1e-9)
    sphere = np.pi / 4 * 32 * 32
    assert rendered["pixels"] < 0.95 * sphere  # the unlit side is not counted
