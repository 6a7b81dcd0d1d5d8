"""Global illumination through Mitsuba 3: the hand-off check and the Cornell box.

Reference: Mitsuba 3 itself.  The same sphere under the same directional light, rendered
by Mitsuba with direct light only (``max_depth=2``) and by ``brdf.render``, must agree to
within Mitsuba's Monte Carlo noise (measured from two seeds); the full path-traced box
must show colour bleeding from the red and green walls that the direct-only render lacks.
"""

from __future__ import annotations

import runpy
import sys

import numpy as np
import pytest

from brdf.render import DirectionalLight
from tests.conftest import ROOT

SCRIPT = ROOT / "scripts" / "cornell_box.py"


def _assert_within_noise(r, slack: float = 1e-3) -> None:
    """A compare_direct result whose X, Y, Z differences are Mitsuba's noise."""
    for c in "XYZ":
        s = r["stats"][c]
        # per pixel: the difference is Mitsuba's noise, nothing more
        assert s["rms_rel_diff"] <= 1.25 * s["mc_noise_rms"] + slack, (c, s)
        # on average: Mitsuba's spectral pipeline reads ~1e-3 high against the closed form
        # (docs/global_illumination.md); anything larger is a broken hand-off
        assert abs(s["mean_rel_diff"]) < 3e-3 + 3 * s["stderr"], (c, s)


def _spectral_material(spectra_dir):
    """Lambert with the red wall's measured reflectance + a GGX conductor (exact in Mitsuba)."""
    import spectra

    red = spectra.Spectrum.from_csv(spectra_dir / "cornell_box_reflectance_400_700_4nm.csv",
                                    column="red")
    return {"type": "sum", "components": [
        {"type": "lambert", "albedo": {"wavelengths": red.wavelengths.tolist(),
                                       "values": red.values.tolist()}},
        {"type": "ggx", "alpha": 0.25, "fresnel": "conductor", "eta": 1.5, "k": 2.0,
         "shadowing": "separable"}]}


@pytest.mark.mitsuba
@pytest.mark.slow
def test_direct_light_agrees_with_brdf_render_within_mitsuba_noise(shared_data):
    pytest.importorskip("mitsuba")
    from brdf.render.mitsuba_cornell import cornell_spectra
    from brdf.render.mitsuba_scene import compare_direct

    spectra_dir = shared_data / "spectra"
    light = DirectionalLight(cornell_spectra(spectra_dir)["light"], 1.0, (0.5, 0.4, 1.0))
    r = compare_direct(_spectral_material(spectra_dir), light, width=32, height=32, spp=32)
    assert r["variant"] == "scalar_spectral" and r["pixels"] > 300
    _assert_within_noise(r)


def _per_band_fit():
    """A fit's material on three bands (as a per-band spectral fit gives it)."""
    from brdf.materials.adapters import FittedMaterial
    from brdf.models import create

    model = create("lambert", albedo=[0.2, 0.5, 0.7]) + create(
        "ggx", alpha=0.3, fresnel="conductor", eta=[1.2, 1.4, 1.6], k=[2.0, 2.5, 3.0],
        shadowing="separable")
    return FittedMaterial(model, wavelengths=[450.0, 550.0, 650.0], name="fit")


def test_a_per_band_fit_is_handed_over_with_its_end_bands_held():
    from brdf.render.mitsuba_scene import material_bsdf

    bsdf, needs_rgb, notes = material_bsdf(_per_band_fit())
    assert bsdf["type"] == "blendbsdf" and not needs_rgb
    refl = bsdf["bsdf_0"]["reflectance"]["value"]
    assert [w for w, _ in refl] == [360.0, 450.0, 550.0, 650.0, 830.0]
    assert refl[0][1] == refl[1][1] and refl[-1][1] == refl[-2][1]
    eta = bsdf["bsdf_1"]["eta"]["value"]
    assert eta[0] == (360.0, 1.2) and eta[-1] == (830.0, 1.6)
    assert any("end values" in n for n in notes)


@pytest.mark.mitsuba
@pytest.mark.slow
def test_a_per_band_fit_agrees_with_brdf_render(shared_data):
    pytest.importorskip("mitsuba")
    from brdf.render.mitsuba_cornell import cornell_spectra
    from brdf.render.mitsuba_scene import compare_direct

    light = DirectionalLight(cornell_spectra(shared_data / "spectra")["light"], 1.0,
                             (0.5, 0.4, 1.0))
    _assert_within_noise(compare_direct(_per_band_fit(), light, width=32, height=32, spp=32))


def _rgb_fit():
    """A fit to RGB data: per-channel albedo and dielectric eta (as `brdf fit` gives)."""
    from brdf.materials.adapters import FittedMaterial
    from brdf.models import create

    model = create("lambert", albedo=[0.59, 0.65, 0.64]) + create(
        "ggx", alpha=0.15, fresnel="dielectric", eta=[2.0, 1.83, 1.79], shadowing="separable")
    return FittedMaterial(model, channels=("R", "G", "B"), name="rgb fit")


def test_an_rgb_fit_hands_its_eta_over_as_a_spectrum():
    from brdf.materials.rgb import CHANNEL_WAVELENGTHS
    from brdf.render.mitsuba_scene import material_bsdf

    bsdf, needs_rgb, notes = material_bsdf(_rgb_fit())
    eta = bsdf["bsdf_1"]["eta"]
    assert eta["type"] == "spectrum" and not needs_rgb
    r, g, b = CHANNEL_WAVELENGTHS
    assert eta["value"] == [(360.0, 1.79), (b, 1.79), (g, 1.83), (r, 2.0), (830.0, 2.0)]
    assert bsdf["bsdf_0"]["reflectance"]["type"] == "rgb"  # a colour stays a colour
    assert any("eta/k" in n for n in notes) and any("Mallett" in n for n in notes)


@pytest.mark.mitsuba
@pytest.mark.slow
def test_an_rgb_fit_agrees_with_brdf_render_under_d65():
    pytest.importorskip("mitsuba")
    from brdf.render.mitsuba_scene import compare_direct

    light = DirectionalLight("D65", 1.0, (0.5, 0.4, 1.0))
    r = compare_direct(_rgb_fit(), light, width=32, height=32, spp=32)
    _assert_within_noise(r, slack=2e-3)  # per-channel eta vs eta(λ): docs


@pytest.mark.mitsuba
@pytest.mark.slow
def test_measured_file_hand_off_and_its_non_reciprocity(shared_data):
    pytest.importorskip("mitsuba")
    from brdf.render.mitsuba_scene import compare_direct

    path = shared_data / "rgl" / "satin_rosaline_rgb.bsdf"
    light = DirectionalLight("D65", 1.0, (0.5, 0.4, 1.0))
    as_is = compare_direct(path, light, width=32, height=32, spp=32)
    swapped = compare_direct(path, light, width=32, height=32, spp=32, view_as_incident=True)
    assert as_is["variant"] == "scalar_rgb"
    y, ys = as_is["stats"]["Y"], swapped["stats"]["Y"]
    # Mitsuba's renderer looks the table up with the view direction as wi: exchanged, the
    # toolkit agrees to within the noise; as the toolkit looks it up (light as wi), the
    # table's non-reciprocity shows, far above the noise
    assert ys["rms_rel_diff"] <= 2.0 * ys["mc_noise_rms"] + 2e-3, ys
    assert abs(ys["mean_rel_diff"]) < 3e-3 + 3 * ys["stderr"], ys
    assert y["rms_rel_diff"] > 3 * ys["rms_rel_diff"], (y, ys)


@pytest.mark.mitsuba
@pytest.mark.slow
def test_cornell_box_script_shows_colour_bleeding(shared_data, tmp_path, capsys):
    pytest.importorskip("mitsuba")
    main = runpy.run_path(str(SCRIPT))["main"]
    code = main(["-o", str(tmp_path), "--spectra", str(shared_data / "spectra"), "--size", "32",
                 "--spp", "16", "--check-size", "24", "--check-spp", "16", "--json"])
    assert code == 0
    import json

    payload = json.loads(capsys.readouterr().out)
    bleed = payload["box"]["bleeding"]
    assert bleed["full"]["red_side_r_over_g"] > 1.1 * bleed["direct"]["red_side_r_over_g"]
    assert bleed["full"]["green_side_g_over_r"] > 1.05 * bleed["direct"]["green_side_g_over_r"]
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["cornell_box.exr", "cornell_box.png", "cornell_box_compare.png",
                     "cornell_box_direct.exr", "cornell_box_direct.png"]
    from brdf.render import read_exr

    img = np.asarray(read_exr(tmp_path / "cornell_box.exr")[0])
    assert img.shape[:2] == (32, 32) and np.all(np.isfinite(img)) and img.max() > 0


def test_without_mitsuba_the_script_says_how_to_get_it(shared_data, tmp_path, capsys,
                                                        monkeypatch):
    from brdf.render.mitsuba_scene import MitsubaMissingError, require_mitsuba

    monkeypatch.setitem(sys.modules, "mitsuba", None)  # import mitsuba -> ImportError
    with pytest.raises(MitsubaMissingError, match="pip install mitsuba"):
        require_mitsuba("scalar_spectral")
    main = runpy.run_path(str(SCRIPT))["main"]
    code = main(["-o", str(tmp_path / "out"), "--spectra", str(shared_data / "spectra")])
    assert code == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "pip install mitsuba" in err
    assert not (tmp_path / "out").exists()


def test_a_material_mitsuba_does_not_have_is_refused_in_one_line():
    from brdf.errors import BRDFValueError
    from brdf.render.mitsuba_scene import material_bsdf

    with pytest.raises(BRDFValueError, match="no Mitsuba 3"):
        material_bsdf("phong:kd=0.5,ks=0.3")
