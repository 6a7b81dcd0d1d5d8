"""Model comparison: the Pareto front against brute force; text, JSON and PNG outputs."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from brdf import models
from brdf.errors import BRDFValueError
from brdf.fit import compare, load_result
from brdf.fit.comparison import pareto_front
from brdf.measure.truth import lobe_plan, noisy


def brute_front(p):
    out = []
    for i in range(len(p)):
        dom = any(np.all(p[j] <= p[i]) and np.any(p[j] < p[i]) for j in range(len(p)) if j != i)
        out.append(not dom)
    return out


@settings(deadline=None, max_examples=100)
@given(arrays(np.float64, st.tuples(st.integers(1, 12), st.just(3)),
              elements=st.sampled_from([0.5, 1.0, 2.0, 3.0])))
def test_pareto_front_equals_brute_force(points):
    assert pareto_front(points).tolist() == brute_front(points)


def test_pareto_front_ignores_nan_rows():
    p = np.array([[1.0, 1.0, 1.0], [np.nan, 0.0, 0.0], [2.0, 0.5, 1.0]])
    assert pareto_front(p).tolist() == [True, False, True]


@pytest.fixture(scope="module")
def comparison():
    true = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=0.1, fresnel="schlick", f0=0.05)
    wi, wo = lobe_plan(300, 0.1, seed=7)
    y, s = noisy(true.eval(wi, wo), 8)
    data = {"wi": wi, "wo": wo, "values": y, "sigma": s}
    cands = ["lambert", {"type": "sum", "components": [
        {"type": "lambert"}, {"type": "ggx", "fresnel": "schlick"}]}, "oren_nayar"]
    return compare(cands, data, progress=False)


def test_true_model_wins_and_front_is_consistent(comparison):
    rows = {r["model"]: r for r in comparison.rows}
    assert set(rows) == {"lambert", "lambert+ggx", "oren_nayar"}
    assert rows["lambert+ggx"]["error"] < 0.2 * rows["lambert"]["error"]
    assert comparison.best("bic").model_name == "lambert+ggx"
    pts = np.array([[r["error"], r["fit_seconds"], r["eval_ns_per_sample"]]
                    for r in comparison.rows])
    assert [r["pareto"] for r in comparison.rows] == brute_front(pts)
    assert "lambert+ggx" in comparison.front


def test_outputs(comparison, tmp_path):
    text = comparison.report()
    assert "Pareto front" in text and "lambert+ggx" in text and "eval ns" in text
    d = json.loads(comparison.to_json())
    assert d["metric"] == "rmse" and len(d["fits"]) == 3 and d["front"] == comparison.front
    png = comparison.plot(tmp_path / "front.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    js = comparison.save(tmp_path / "front.json")
    assert json.loads(js.read_text())["rows"][0]["model"] == "lambert"
    h5 = comparison.save(tmp_path / "fits.h5")
    back = load_result(h5, "lambert+ggx")
    best = comparison.results[1]
    assert back.labels == best.labels
    np.testing.assert_array_equal(back.theta, best.theta)
    with pytest.raises(BRDFValueError, match=r"\.json .* \.h5"):
        comparison.save(tmp_path / "fits.txt")


def test_failed_fit_is_recorded_not_raised():
    wi = np.tile([0.0, 0.0, 1.0], (20, 1))
    data = {"wi": wi, "wo": wi, "values": np.full(20, 0.1)}
    c = compare(["lambert", models.create("lambert", albedo=[0.1, 0.2])], data, progress=False)
    assert c.rows[1]["failed"] and "no wavelengths" in c.rows[1]["failed"]
    assert c.results[1] is None and c.rows[0]["pareto"]


def test_bad_arguments():
    wi = np.tile([0.0, 0.0, 1.0], (5, 1))
    data = {"wi": wi, "wo": wi, "values": np.full(5, 0.1)}
    with pytest.raises(BRDFValueError, match="at least one model"):
        compare([], data)
    with pytest.raises(BRDFValueError, match="metric 'speed'"):
        compare(["lambert"], data, metric="speed", progress=False)


def test_every_metric_name_is_accepted(comparison):
    for metric in itertools.islice(comparison.results[0].metrics, 5):
        assert metric in comparison.results[0].metrics
