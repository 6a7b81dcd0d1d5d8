"""Issue 15 items 2 and 3: ``converged`` means what a user reads it as.

Before: Lambert + GGX with the truth alpha = 1e-4 (the lower bound) fitted with the
cosine loss returned converged=True with albedo 1.0 (truth 0.3); Blinn-Phong
exponents 1e4 and 1e6 on the default 15/10/30 degree grid were "converged" although
the plan cannot resolve the lobe (1e6: ks 0.85 for a truth of 0.5, rank 2 of 3).
References: the truth the data were made from, and the closed-form half width of
cos^n θh, arccos(2^(-1/n)).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdf import measure, models
from brdf.cli import main
from brdf.fit import fit
from brdf.fit.diagnose import lobe_hwhm
from brdf.measure.specs import plan_from_spec
from brdf.measure.truth import lobe_plan, noisy


def _grid_data(exponent, seed=1):
    p = plan_from_spec("grid")  # the CLI's default plan: θi 0:60:15, θo 0:80:10, φo 0:330:30
    true = models.create("blinn_phong", kd=0.3, ks=0.5, exponent=exponent)
    y, s = noisy(true.eval(p.wi, p.wo), seed)
    return {"wi": p.wi, "wo": p.wo, "values": y, "sigma": s}


@pytest.mark.parametrize("n", [30.0, 1e2, 1e4, 1e6])
def test_lobe_hwhm_matches_the_closed_form(n):
    w = lobe_hwhm(models.create("blinn_phong", kd=0.2, ks=0.5, exponent=n))
    assert w == pytest.approx(np.arccos(0.5 ** (1.0 / n)), rel=1e-3)


def test_lobe_hwhm_edges():
    assert lobe_hwhm(models.create("lambert")) is None  # no lobe: nothing to resolve
    assert lobe_hwhm(models.create("blinn_phong", exponent=1.0)) == np.inf  # wider than the sweep


def test_lobe_seen_on_its_flank_on_the_grid_is_converged():
    # exponent 1e4 (HWHM 0.67°): the grid's θh = 2.5° level sees the lobe's flank at
    # 0.05 sr^-1, ~10 sigma; with θh = 0 that is 2 levels: width and height are measured
    # (issue 27 item 5: counting only θh within 2 HWHM called this recovery unresolved)
    res = fit("blinn_phong", _grid_data(1e4), measure_eval=False)
    assert res.converged and res.fit_status == "converged", res.message
    se = res.stderr
    assert abs(res.params["exponent"] - 1e4) < 3 * se["exponent"]
    assert abs(res.params["ks"] - 0.5) < 3 * se["ks"]
    assert res.diagnosis["peak_levels"] == 2


@pytest.mark.parametrize("exponent", [1e6])
def test_unresolvable_blinn_phong_lobe_is_not_converged(exponent):
    res = fit("blinn_phong", _grid_data(exponent), measure_eval=False)
    assert not res.converged and "unresolved_lobe" in res.fit_status
    assert "half width at half maximum" in res.message and "2.5°" in res.message
    d = res.to_dict()
    assert d["converged"] is False and d["fit_status"] == res.fit_status
    assert d["diagnosis"]["peak_levels"] == 1
    assert f"[{res.fit_status}]" in res.report() and "NOT CONVERGED" in res.report()


def test_resolvable_lobe_on_the_same_plan_is_converged():
    res = fit("blinn_phong", _grid_data(30.0), measure_eval=False)
    assert res.converged and res.fit_status == "converged", res.message
    assert res.params["exponent"] == pytest.approx(30.0, rel=0.05)
    assert res.diagnosis["peak_levels"] >= 2


@pytest.fixture
def grid_file(tmp_path):
    d = _grid_data(1e6)
    path = tmp_path / "bp.h5"
    measure.Dataset(d["wi"], d["wo"], d["values"], d["sigma"]).save(path)
    return path


def test_cli_summary_line_names_the_status(grid_file, capsys):
    rc = main(["fit", str(grid_file), "--model", "blinn_phong"])
    line = capsys.readouterr().out.strip()
    assert rc == 3 and "NOT CONVERGED (rank_deficient,unresolved_lobe)" in line


@pytest.mark.slow
def test_cli_json_carries_the_status(grid_file, capsys):
    path = grid_file
    assert main(["fit", str(path), "--model", "blinn_phong", "--json"]) == 3
    out = json.loads(capsys.readouterr().out)
    assert "unresolved_lobe" in out["fit_status"] and out["converged"] is False


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_at_a_bound_is_not_converged_and_names_a_better_loss(seed):
    true = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=1e-4, fresnel="schlick", f0=0.04)
    wi, wo = lobe_plan(300, 1e-4, seed=seed)
    data = {"wi": wi, "wo": wo, "values": true.eval(wi, wo)}
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    for loss in ("cosine", "l2"):
        res = fit(start, data, loss, measure_eval=False)
        assert not res.converged and "at_bound" in res.fit_status
        assert "lambert.albedo" in res.message and "loss='relative'" in res.message
        # named only because it was tried here and freed the albedo (issue 27 item 5)
        assert res.diagnosis["better_loss"] == ["relative"]
        assert res.diagnosis["tried_losses"]["relative"] is not None
    good = fit(start, data, "relative", measure_eval=False)
    assert good.params["lambert.albedo"] == pytest.approx(0.3, rel=1e-6)
    # the truth sits on alpha's lower bound: reported, but the diffuse part is free
    assert good.fit_status in ("at_bound", "converged") and "lambert" not in str(good.at_bounds)
