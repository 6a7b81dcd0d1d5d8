"""``rgb(r, g, b)`` values in the model spec grammar (brdf.materials.spec).

References: the render of an RGB Lambert under D65 against its own channel values (sRGB)
and against colour-science's ``RGB_to_RGB`` (Bradford) for values given in ACEScg; the
round trip spec -> material -> spec against the material's own evaluation.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf.cli import main
from brdf.errors import BRDFValueError
from brdf.materials import load
from brdf.materials.spec import parse_material, spec_text
from brdf.render import DirectionalLight, default_scene, render
from tests.conftest import random_hemisphere

SPECS = [
    "lambert:albedo=rgb(0.5,0.3,0.2)",
    "lambert:albedo=rgb(0.59,0.65,0.64)+ggx:fresnel=dielectric,shadowing=separable,"
    "anisotropic=false,alpha=0.15,eta=rgb(2.0,1.83,1.79)",
    "ggx:fresnel=conductor,shadowing=correlated,anisotropic=true,alpha_x=0.1,alpha_y=0.3,"
    "eta=rgb(0.2,0.9,1.1),k=rgb(3.5,2.6,2.3)",
    "oren_nayar:variant=fujii,albedo=rgb(0.1,0.2,0.3),sigma=0.4",
]


@pytest.mark.parametrize("spec", SPECS)
def test_round_trip_spec_material_spec(spec):
    m = load(spec)
    assert m.traits.colour == "rgb" and m.traits.colour_space == "sRGB"
    text = spec_text(m)
    assert text == spec  # canonical specs come back as they were written
    again = load(text)
    assert again.model.to_dict() == m.model.to_dict()
    rng = np.random.default_rng(3)
    wi, wo = random_hemisphere(rng, 40), random_hemisphere(rng, 40)
    np.testing.assert_array_equal(again.eval(wi, wo), m.eval(wi, wo))
    assert m.eval(wi, wo).shape == (40, 3)


def test_short_specs_come_back_complete_and_stable():
    m = load("lambert:albedo=rgb( 0.5, 0.3 ,0.2 )+ggx:alpha=0.1,eta=rgb(1.6,1.5,1.45)")
    text = spec_text(m)
    assert "fresnel=dielectric" in text and "eta=rgb(1.6,1.5,1.45)" in text
    assert spec_text(load(text)) == text
    # a model without rgb(...) values is written back as what it is
    grey = "lambert:albedo=0.25+ggx:fresnel=dielectric,shadowing=correlated," \
           "anisotropic=false,alpha=0.1,eta=1.5"
    assert load(grey).traits.colour == "grey" and spec_text(load(grey)) == grey
    per_band = load("lambert:albedo=[0.1,0.2,0.3]")  # a bare 3-list is per band, not RGB
    assert per_band.traits.colour == "spectral"
    assert spec_text(per_band) == "lambert:albedo=[0.1,0.2,0.3]"


def _centre_rgb(material):
    scene = default_scene(material, [DirectionalLight("D65", 1.0, (0, 0, 1))], width=5,
                          height=5)
    img, _ = render(scene, wavelengths=np.arange(380.0, 781.0, 5.0))
    return img[2, 2]


def test_an_rgb_lambert_renders_to_its_channels_under_d65():
    np.testing.assert_allclose(_centre_rgb(load("lambert:albedo=rgb(0.5,0.3,0.2)")),
                               [0.5, 0.3, 0.2], rtol=2e-3)


def test_colour_space_of_rgb_values():
    import colour

    v = np.array([0.5, 0.3, 0.2])
    m = load("lambert:albedo=rgb(0.5,0.3,0.2)", colour_space="ACEScg")
    assert m.traits.colour_space == "ACEScg"
    ref = colour.RGB_to_RGB(v, colour.RGB_COLOURSPACES["ACEScg"],
                            colour.RGB_COLOURSPACES["sRGB"],
                            chromatic_adaptation_transform="Bradford")
    np.testing.assert_allclose(_centre_rgb(m), ref, rtol=3e-3)
    assert np.max(np.abs(ref - v)) > 0.05  # the space does change the colour


@pytest.mark.parametrize("bad, match", [
    ("lambert:albedo=rgb(0.5,0.3)", r"'rgb\(0.5,0.3\)' must be rgb\(R, G, B\) with three"),
    ("lambert:albedo=rgb(a,b,c)", r"'rgb\(a,b,c\)' must be rgb\(R, G, B\)"),
    ("lambert:albedo=rgb(inf,1,1)", "three finite numbers"),
    ("lambert:albedo=rgb(0.5,0.3,0.2", r"unbalanced brackets in .*expected every '\('"),
    ("lambert:albedo=rgb(0.5,0.3,0.2)+ggx:eta=[1.5,1.4,1.3]",
     r"ggx.eta must be a number or rgb\(R, G, B\) in a spec with rgb"),
    ("lambert:albedo=rgb(1.5,0.3,0.2)", r"lambert.albedo.*\[0.0, 1.0\]"),
])
def test_parse_errors_name_the_text_and_what_was_expected(bad, match):
    with pytest.raises(BRDFValueError, match=match) as info:
        parse_material(bad, "--material")
    assert str(info.value).startswith("--material") and "\n" not in str(info.value)


def test_cli_colour_space(tmp_path, capsys):
    out = str(tmp_path / "a.exr")
    assert main(["render", "--material", "lambert:albedo=rgb(0.5,0.3,0.2)", "--light", "D65",
                 "--size", "8x8", "--no-compare", "--colour-space", "ACEScg", "-o", out,
                 "-q"]) == 0
    assert main(["render", "--material", "lambert:albedo=rgb(0.5,0.3,0.2)", "--light", "D65",
                 "--size", "8x8", "--colour-space", "sRBG", "-o", out]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--colour-space" in err and "'sRBG'" in err
    assert "did you mean 'sRGB'" in err
