"""The verdict in colour of a fit (brdf.verdict.colour) and ``brdf fit --model auto``
(brdf.verdict.ladder): the verdict against an independent render comparison, the ladder on a
generated campaign and a table, the fit file holding every fit with the chosen one."""

from __future__ import annotations

import json

import numpy as np
import pytest

import spectra
from brdf import geometry as geo
from brdf import measure, models
from brdf.cli import main
from brdf.fit import load_result
from brdf.materials import as_material
from brdf.render import DirectionalLight, compare_renders, default_scene, render
from brdf.store import Axis
from brdf.verdict.colour import reference_of, verdict
from brdf.verdict.ladder import run_ladder


def _truth():
    return models.create("lambert", albedo=0.3) + models.create("ggx", alpha=0.25, eta=1.5)


def _table_file(tmp_path):
    """lambert + ggx tabulated over (theta_i, theta_o, phi_d): a material that renders."""
    th = np.radians(np.linspace(0, 85, 18))
    pd = np.linspace(0, np.pi, 13)
    table = _truth().tabulate([Axis("theta_i", th), Axis("theta_o", th), Axis("phi_d", pd)])
    path = tmp_path / "table.h5"
    table.save(path)
    return path


def _campaign(tmp_path):
    """A scattered campaign of lambert + ggx (a dataset: no render, no verdict)."""
    ti = np.radians(np.arange(0.0, 81.0, 5.0))
    po = np.radians(np.arange(0.0, 181.0, 30.0))
    a, b, c = (x.ravel() for x in np.meshgrid(ti, ti, po, indexing="ij"))
    wi = geo.spherical_to_direction(a, np.zeros_like(a))
    wo = geo.spherical_to_direction(b, c)
    y = _truth().eval(wi, wo)
    path = tmp_path / "campaign.h5"
    measure.Dataset(wi, wo, y, np.zeros_like(y), provenance={"source": "test"}).save(path)
    return path


def test_verdict_equals_an_independent_render_comparison(tmp_path):
    path = _table_file(tmp_path)
    ref = reference_of(str(path), light="LED-B3", size=24)
    other = as_material(models.create("lambert", albedo=0.25) + models.create("ggx", alpha=0.4),
                        "m")
    v = verdict(other, ref)
    assert v["available"] and set(v["lights"]) == {"D65", "LED-B3"}
    from brdf.materials import load

    measured = load(path)
    for name in ("D65", "LED-B3"):
        light = [DirectionalLight(spectra.light(name), 1.0, (1.0, 1.0, 2.0))]
        _, a = render(default_scene(measured, light, width=24, height=24))
        _, b = render(default_scene(other, light, width=24, height=24))
        s = compare_renders(a, b).stats
        got = v["lights"][name]
        assert got["pixels"] == s["pixels"] == int(a.lit.sum()) > 100
        # the same renders in the same order: equal to float rounding of one pipeline
        for k in ("median", "p95", "max"):
            assert got[k] == pytest.approx(s[k], rel=1e-9, abs=1e-12)
        assert s["median"] > 0.1  # the two materials do differ
    # the material against itself: no difference
    same = verdict(measured, ref)
    assert same["lights"]["D65"]["max"] < 1e-6 and same["looks_like_data"]


def test_dataset_has_no_verdict(tmp_path, capsys):
    path = _campaign(tmp_path)
    ref = reference_of(str(path))
    assert isinstance(ref, str) and "scattered" in ref
    v = verdict(None, ref)
    assert v == {"available": False, "reason": ref}
    assert main(["fit", str(path), "--model", "lambert+ggx", "-q"]) == 0
    assert "no colour verdict (the data (campaign.h5) are scattered" in capsys.readouterr().out


def test_converged_but_far_says_so(tmp_path, capsys):
    path = _table_file(tmp_path)
    out = tmp_path / "fit.h5"
    # a coat of index 3 (F0 0.25, the truth's 0.04) converges on the rest, and looks wrong
    assert main(["fit", str(path), "--model", "lambert+ggx", "--fix", "ggx.eta=3.0",
                 "--samples", "1500", "-o", str(out), "-q"]) == 0
    text = capsys.readouterr().out
    r = load_result(out)
    med = r.verdict["lights"]["D65"]["median"]
    assert r.converged and med > 2.0 and not r.verdict["looks_like_data"]
    assert f"converged, but renders dE00 {med:.2f} from the data" in text
    assert main(["info", str(out)]) == 0
    assert "dE00 D65" in capsys.readouterr().out


def test_auto_on_a_table_picks_and_saves_every_fit(tmp_path, capsys):
    path = _table_file(tmp_path)
    out = tmp_path / "fit.h5"
    rc = main(["fit", str(path), "--model", "auto", "--samples", "1500",
               "--verdict-light", "FL11", "-o", str(out), "-q"])
    text = capsys.readouterr().out
    assert rc == 0
    assert "dE00 D65 med/p95" in text and "dE00 FL11 med/p95" in text
    import h5py

    with h5py.File(out, "r") as f:
        names = sorted(f["fits"])
        chosen = f["fits"].attrs["chosen"]
    assert "lambert+ggx" in names and "bivariate" in names and chosen in names
    assert f"* {chosen} " in text  # the table marks it
    default = load_result(out)  # the file's default: the chosen fit
    assert default.to_dict()["verdict"] == load_result(out, chosen).to_dict()["verdict"]
    # the truth is in the ladder: the chosen fit renders like the table
    back = load_result(out, chosen)
    assert back.verdict["lights"]["D65"]["median"] <= 1.0
    assert f"chosen: {chosen}" in text


def test_auto_on_a_campaign_json_and_budget(tmp_path, capsys):
    path = _campaign(tmp_path)
    rc = main(["fit", str(path), "--model", "auto", "--max-seconds", "0.001", "--json", "-q"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    # the first rung always runs (the budget is checked before each one), the rest skip
    assert [r["model"] for r in d["rows"]] == ["lambert+ggx"]
    assert d["chosen"] == "lambert+ggx" and "lambert+ggx+ggx" in d["skipped"]
    assert "scattered" in d["verdict_reason"]
    lad = run_ladder(str(path), models=(("lambert+ggx", "lambert+ggx"),
                                        ("lambert", "lambert"), ("bivariate", "bivariate")))
    assert lad.chosen == "lambert+ggx"  # by BIC: the truth's model
    assert "by BIC" in lad.table()


def test_bad_light_and_budget(tmp_path, capsys):
    path = _table_file(tmp_path)
    assert main(["fit", str(path), "--model", "lambert", "--verdict-light", "nolight",
                 "-q"]) == 1
    assert "--verdict-light" in capsys.readouterr().err
    assert main(["fit", str(path), "--model", "auto", "--max-seconds", "-1", "-q"]) == 1
    assert "max" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("name", ["satin_rosaline_rgb.bsdf", "paper_white_rgb.bsdf"])
def test_shared_rgl_auto_reaches_de1(name, shared_data, tmp_path, capsys):
    path = shared_data / "rgl" / name
    out = tmp_path / "fit.h5"
    assert main(["fit", str(path), "--model", "auto", "-o", str(out), "--json", "-q"]) == 0
    d = json.loads(capsys.readouterr().out)
    best = d["rows"][0]
    assert best["model"] == d["chosen"] and d["reproduces"]
    assert best["dE00"]["D65"]["median"] <= 1.0
    assert load_result(out).verdict["lights"]["D65"]["median"] <= 1.0
