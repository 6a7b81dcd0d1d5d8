"""The material contract: every kind of material, one eval and declared traits."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdf import materials, models
from brdf.cli import main
from brdf.errors import BRDFError, BRDFFileNotFoundError, BRDFKeyError, BRDFValueError
from brdf.io.merl import MERL_SHAPE, MERLMaterial, write_merl
from brdf.materials import Traits
from brdf.store import Axis, Table

WL = np.array([450.0, 550.0, 650.0, 700.0])
WI = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -0.28, 0.96]])
WO = np.array([[0.0, 0.6, 0.8], [-0.6, 0.0, 0.8], [0.0, 0.0, 1.0]])


def _iso_axes():
    th = np.linspace(0.0, 1.4, 6)
    return [Axis("theta_i", th), Axis("theta_o", th),
            Axis("phi_d", np.linspace(0, 2 * np.pi, 12, endpoint=False))]


@pytest.fixture
def files(tmp_path, shared_data):
    lam = models.create("lambert", albedo=0.4)
    spec_table = lam.tabulate(_iso_axes() + [Axis("wavelength", [400.0, 500.0, 600.0, 700.0])])
    spec_table.save(tmp_path / "spectral.h5")
    rgb = Table(_iso_axes() + [Axis("channel", labels=("R", "G", "B"))],
                np.broadcast_to(np.array([0.1, 0.2, 0.3]) / np.pi, (6, 6, 12, 3)))
    rgb.save(tmp_path / "rgb.h5")
    write_merl(tmp_path / "m.binary", MERLMaterial(np.full((3,) + MERL_SHAPE, 0.25)))
    out = {"spectral": tmp_path / "spectral.h5", "rgb": tmp_path / "rgb.h5",
           "merl": tmp_path / "m.binary"}
    rgl = shared_data / "rgl" / "paper_white_rgb.bsdf"
    if rgl.is_file():
        out["rgl"] = rgl
    return out


def _check(material, colour):
    t = material.traits
    assert isinstance(t, Traits) and t.colour == colour
    f = material.eval(WI, WO, WL)
    assert f.shape == (3, 4) and np.all(np.isfinite(f))
    return t, f


def test_every_kind_satisfies_the_contract(files):
    _check(materials.load("lambert:albedo=0.5"), "grey")
    _check(materials.load("lambert:albedo=0.2+ggx:alpha=0.3"), "grey")
    _check(materials.load(str(files["spectral"])), "spectral")
    t, f = _check(materials.load(str(files["rgb"])), "rgb")
    assert t.channels == ("R", "G", "B") and t.colour_space == "sRGB"
    # the RGB table upsampled: f(λ) = rgb @ basis(λ) (the table is constant)
    basis = materials.rgb.basis(WL)
    np.testing.assert_allclose(f, np.tile(np.array([0.1, 0.2, 0.3]) / np.pi @ basis, (3, 1)),
                               rtol=1e-12)
    t, _ = _check(materials.load(str(files["merl"])), "rgb")
    if "rgl" in files:
        m = materials.load(str(files["rgl"]))
        _check(m, "rgb")
        assert m.eval(WI, WO).shape == (3, 3)  # native: the channels


def test_native_values_and_band_interpolation(files):
    m = materials.load(str(files["spectral"]))
    assert m.eval(WI, WO).shape == (3, 4)  # the stored bands
    np.testing.assert_allclose(m.eval(WI, WO, [450.0]), 0.4 / np.pi, rtol=1e-12)
    np.testing.assert_allclose(m.eval(WI, WO, [300.0, 900.0]), 0.4 / np.pi)  # end bands kept


def test_fit_result_is_a_material(tmp_path):
    from brdf.fit import fit, load_result

    rng = np.random.default_rng(0)
    wi = rng.normal(size=(300, 3))
    wo = rng.normal(size=(300, 3))
    wi[:, 2], wo[:, 2] = np.abs(wi[:, 2]) + 0.2, np.abs(wo[:, 2]) + 0.2
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    truth = np.array([0.2, 0.5, 0.3])
    data = {"wi": wi, "wo": wo, "values": np.tile(truth / np.pi, (300, 1)),
            "channels": ("R", "G", "B")}
    res = fit("lambert", data, measure_eval=False)
    np.testing.assert_allclose(res.params["albedo"], truth, rtol=1e-9)
    assert res.labels == ["albedo[R]", "albedo[G]", "albedo[B]"]
    assert res.traits.colour == "rgb"
    path = res.save(tmp_path / "fit.h5")
    m = materials.load(str(path))
    np.testing.assert_allclose(m.eval(WI, WO), np.tile(truth / np.pi, (3, 1)), rtol=1e-9)
    np.testing.assert_allclose(m.eval(WI, WO, WL), np.tile(truth / np.pi @
                                                           materials.rgb.basis(WL), (3, 1)))
    again = load_result(path)
    assert again.channels == ("R", "G", "B") and again.to_dict()["channels"] == ["R", "G", "B"]
    assert materials.model_of(str(path)).to_dict() == res.model.to_dict()


def test_spec_grammar_is_one_for_text_json_file_and_dict(tmp_path):
    text = "lambert:albedo=0.3+ggx:alpha=0.1,fresnel=schlick,f0=0.04"
    d = {"type": "sum", "components": [{"type": "lambert", "albedo": 0.3},
                                       {"type": "ggx", "alpha": 0.1, "fresnel": "schlick",
                                        "f0": 0.04}]}
    (tmp_path / "m.json").write_text(json.dumps(d))
    ref = models.from_dict(d).to_dict()
    for spec in (text, json.dumps(d), str(tmp_path / "m.json"), d):
        assert materials.parse_model(spec).to_dict() == ref
    m = materials.parse_model("lambert:albedo=[0.2,0.5,0.3]+ggx:alpha=1e+0")
    assert m.values["ggx.alpha"] == 1.0 and list(m.values["lambert.albedo"]) == [0.2, 0.5, 0.3]


def test_fresnel_defaults_are_the_ones_a_user_expects():
    assert materials.parse_model("ggx").options["fresnel"] == "conductor"
    coat = materials.parse_model("lambert+ggx")
    assert coat.components[1].options["fresnel"] == "dielectric"
    assert materials.parse_model("oren_nayar+beckmann").components[1].options["fresnel"] \
        == "dielectric"
    assert materials.parse_model("lambert+ggx:f0=0.04").components[1].options["fresnel"] \
        == "schlick"
    assert materials.parse_model("lambert+ggx:k=3").components[1].options["fresnel"] \
        == "conductor"
    assert materials.parse_model("lambert+ggx:fresnel=none").components[1].options[
        "fresnel"] == "none"


def test_misspellings_get_did_you_mean_and_name_the_flag():
    with pytest.raises(BRDFKeyError, match=r"--model: unknown model 'lambrt'; did you mean "
                                           r"'lambert'"):
        materials.parse_model("lambrt+ggx", what="--model")
    with pytest.raises(BRDFKeyError, match="did you mean 'alpha'"):
        materials.parse_model("ggx:alpah=0.1")
    with pytest.raises(BRDFValueError, match="--material: .* is not valid JSON"):
        materials.parse_model("{bad", what="--material")
    with pytest.raises(BRDFValueError, match="finite"):
        materials.parse_model("ggx:alpha=nan")
    with pytest.raises(BRDFFileNotFoundError, match="no such file"):
        materials.load("missing.h5")


def test_data_are_not_materials(tmp_path, capsys):
    from brdf.measure import Dataset

    ds = Dataset(wi=WI, wo=WO, values=np.full(3, 0.1))
    ds.save(tmp_path / "d.h5")
    with pytest.raises(BRDFValueError, match="data, not a material.*brdf fit"):
        materials.load(str(tmp_path / "d.h5"))
    rc = main(["render", "--material", str(tmp_path / "d.h5"), "--light", "D65",
               "--size", "8x8", "-o", str(tmp_path / "x.exr"), "-q"])
    err = capsys.readouterr().err
    assert rc == 1 and len(err.strip().splitlines()) == 1 and "brdf fit" in err


@pytest.mark.slow
def test_every_command_takes_every_material_kind(files, tmp_path, capsys):
    for name, path in files.items():
        rc = main(["render", "--material", str(path), "--light", "D65", "--size", "16x16",
                   "-o", str(tmp_path / f"{name}.exr"), "-q", "--json"])
        out = json.loads(capsys.readouterr().out)
        assert rc == 0 and out["path"].endswith(f"{name}.exr"), name
    rc = main(["info", str(files["rgb"])])
    assert rc == 0 and "channel" in capsys.readouterr().out
    with pytest.raises(BRDFError):
        materials.model_of(str(files["rgb"]))
