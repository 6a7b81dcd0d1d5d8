"""``brdf fit``: one summary line, --json objects, --all lists, -o stores HDF5."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdf import measure, models
from brdf.cli import main
from brdf.fit import load_result
from brdf.measure.truth import lobe_plan, noisy

KEYS = {"model", "params", "stderr", "metrics", "fit_seconds", "eval_ns_per_sample", "converged"}


@pytest.fixture(scope="module")
def data_file(tmp_path_factory):
    true = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=0.1, fresnel="schlick", f0=0.05)
    wi, wo = lobe_plan(200, 0.1, seed=1)
    y, s = noisy(true.eval(wi, wo), 2)
    path = tmp_path_factory.mktemp("cli") / "d.h5"
    measure.Dataset(wi, wo, y, s, provenance={"source": true.to_dict()}).save(path)
    return path


def test_single_model_json(data_file, capsys):
    rc = main(["fit", str(data_file), "--model", "lambert", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and KEYS <= set(out)
    assert out["model"] == "lambert" and out["converged"] is True
    assert set(out["stderr"]) == {"albedo"}


def test_summary_line_and_output_file(data_file, tmp_path, capsys):
    res = tmp_path / "res.h5"
    rc = main(["fit", str(data_file), "--model",
               '{"type": "sum", "components": [{"type": "lambert"}, '
               '{"type": "ggx", "fresnel": "schlick"}]}', "-o", str(res), "--loss", "l2"])
    line = capsys.readouterr().out.strip()
    assert rc == 0 and len(line.splitlines()) == 1
    assert line.startswith("lambert+ggx [ggx schlick]: rmse") and "ns/sample" in line
    assert str(res) in line  # the Fresnel used is named in the summary line
    d = load_result(res).to_dict()
    assert d["loss"] == "l2" and d["params"]["ggx.alpha"] == pytest.approx(0.1, rel=0.05)


def test_fix_and_init_options(data_file, capsys):
    rc = main(["fit", str(data_file), "--model", "lambert+ggx:fresnel=conductor",
               "--fix", "ggx.k=0",
               "--init", "ggx.alpha=0.2", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert out["fixed"] == ["ggx.k"] and out["params"]["ggx.k"] == 0.0
    assert rc in (0, 3)


def test_several_models_give_a_list(data_file, tmp_path, capsys):
    png = tmp_path / "p.png"
    rc = main(["fit", str(data_file), "--model", "lambert", "--model", "oren_nayar",
               "--json", "--plot", str(png)])
    out = json.loads(capsys.readouterr().out)
    # oren_nayar lands at sigma = 0 (a bound) on these specular data: honestly rc 3
    assert rc == 3 and [o["model"] for o in out] == ["lambert", "oren_nayar"]
    assert out[1]["fit_status"] == "at_bound,rank_deficient"
    assert all(KEYS <= set(o) for o in out)
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.slow
def test_all_models(data_file, capsys):
    rc = main(["fit", str(data_file), "--all", "--json", "-q"])
    out = json.loads(capsys.readouterr().out)
    names = [o["model"] for o in out]
    assert "lambert" in names and "lambert+ggx" in names
    assert all(KEYS <= set(o) or "failed" in o for o in out)
    assert rc in (0, 3)


def test_user_errors_are_one_line(data_file, tmp_path, capsys):
    rc = main(["fit", str(tmp_path / "missing.h5"), "--model", "lambert"])
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("brdf fit: error:") and "does not exist" in err
    rc = main(["fit", str(data_file), "--model", "lambert", "--fix", "albedo"])
    assert rc == 1 and "NAME=VALUE" in capsys.readouterr().err
    rc = main(["fit", str(data_file), "--model", "nope"])
    assert rc == 1 and "unknown model 'nope'" in capsys.readouterr().err
    rc = main(["fit", str(data_file), "--model", "lambert", "--fix", "albedo=2"])
    assert rc == 1 and "must lie in" in capsys.readouterr().err


def test_noise_free_dataset_from_measure(tmp_path, capsys):
    wi, wo = lobe_plan(100, 0.3, seed=3)
    m = models.create("lambert", albedo=0.42)
    p = tmp_path / "exact.h5"
    measure.Dataset(wi, wo, m.eval(wi, wo)).save(p)  # sigma = 0: exact data
    assert main(["fit", str(p), "--model", "lambert", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert abs(out["params"]["albedo"] - 0.42) < 1e-12 and np.isfinite(out["fit_seconds"])


def test_measured_rgl_file_is_sampled(shared_data, capsys):
    path = shared_data / "rgl" / "paper_white_rgb.bsdf"
    rc = main(["fit", str(path), "--model", "lambert", "--samples", "1500", "--json",
               "--channel", "G"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and abs(out["params"]["albedo"] - 0.83) < 0.03  # data README: ~0.83
    # without --channel every channel is fitted at once (one albedo per channel)
    rc = main(["fit", str(path), "--model", "lambert", "--samples", "1500", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["channels"] == ["R", "G", "B"] and out["colour_space"] == "sRGB"
    albedo = np.array(out["params"]["albedo"])
    assert albedo.shape == (3,) and abs(albedo[1] - 0.83) < 0.03 and np.all(albedo > 0.7)
