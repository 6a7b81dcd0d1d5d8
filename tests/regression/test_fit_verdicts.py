"""Issue 27 item 5: verdicts that mean what they say.

Before: Blinn-Phong exponent 1e6 (truth ks 0.6) on 400 uniform random pairs came
back ``converged`` with exponent 10 ± 1.6 and ks 4e-11 (no sample near the peak:
the unresolved-lobe check counted only grid levels within 2 HWHM of a lobe the fit
had flattened); exact recoveries on the same kind of plan (GGX alpha 0.01, Blinn-
Phong 1e3) were labelled ``unresolved_lobe``; ``brdf sample`` printed
``NOT CONVERGED (R-hat max 1.003 >= 1.01)`` when one R-hat was NaN at a bound;
"try loss='relative'" was printed without being tried; a 1-sample fit returned NaN
standard errors without a word; data all below the horizon returned the start.
References: the truth the data were made from; the closed-form Lambert albedo
π f_r; rank-normalised R-hat of constant chains (undefined: zero variance).
"""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from brdf import models
from brdf.errors import BRDFValueError, BRDFWarning
from brdf.fit import fit
from brdf.fit.bayes.mcmc import rhat_verdict
from brdf.fit.bayes.posterior import Posterior
from brdf.fit.diagnose import Diagnosis, loss_hint


def _uniform_pairs(n, seed):
    """``n`` (wi, wo) pairs, each uniform in solid angle over the upper hemisphere."""
    rng = np.random.default_rng(seed)

    def dirs():
        z = rng.uniform(0.0, 1.0, n)
        phi = rng.uniform(0.0, 2.0 * np.pi, n)
        s = np.sqrt(1.0 - z * z)
        return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=-1)

    return dirs(), dirs()


@pytest.mark.parametrize("seed", [1, 2])
def test_narrow_lobe_between_scattered_samples_is_unresolved(seed):
    # no pair lands within the 0.07° (HWHM) peak: the data are the diffuse 0.3/π alone
    wi, wo = _uniform_pairs(400, seed)
    true = models.create("blinn_phong", kd=0.3, ks=0.6, exponent=1e6)
    v = true.eval(wi, wo)
    assert np.max(np.abs(v - 0.3 / np.pi)) < 1e-12  # the premise: the lobe is unseen
    res = fit("blinn_phong", {"wi": wi, "wo": wo, "values": v}, measure_eval=False)
    assert not res.converged and "unresolved_lobe" in res.fit_status, res.message
    assert res.diagnosis["peak_levels"] == 0
    assert "half-vector angles" in res.message and "nearest the peak" in res.message
    assert res.params["kd"] == pytest.approx(0.3, rel=1e-9)  # what the data do show


def test_noisy_narrow_lobe_between_scattered_samples_is_unresolved():
    from brdf.measure.truth import noisy

    wi, wo = _uniform_pairs(400, 0)
    y, s = noisy(models.create("blinn_phong", kd=0.3, ks=0.6, exponent=1e6).eval(wi, wo), 0)
    res = fit("blinn_phong", {"wi": wi, "wo": wo, "values": y, "sigma": s},
              measure_eval=False)
    assert not res.converged and "unresolved_lobe" in res.fit_status, res.message


def _sum(lobe, alpha):
    truth = {"lambert.albedo": 0.3, f"{lobe}.alpha": alpha, f"{lobe}.f0": 0.04}
    true = models.create("lambert", albedo=0.3) + models.create(
        lobe, alpha=alpha, fresnel="schlick", f0=0.04)
    return models.create("lambert") + models.create(lobe, fresnel="schlick"), true, truth


def _bp(n):
    truth = {"kd": 0.3, "ks": 0.6, "exponent": n}
    return "blinn_phong", models.create("blinn_phong", **truth), truth


@pytest.mark.parametrize("case", [_bp(1e3), _bp(3e3), _sum("ggx", 0.05), _sum("ggx", 0.01),
                                  _sum("beckmann", 0.05)],
                         ids=["bp1e3", "bp3e3", "ggx0.05", "ggx0.01", "beckmann0.05"])
def test_exact_recoveries_on_a_uniform_plan_are_converged(case):
    # seed 0: the nearest θh is 4.4° and no sample lies within 2 HWHM of any of these
    # lobes (the old rule's false alarm); the samples on their flanks measure them
    start, true, truth = case
    wi, wo = _uniform_pairs(400, 0)
    res = fit(start, {"wi": wi, "wo": wo, "values": true.eval(wi, wo)}, measure_eval=False)
    for label, value in truth.items():
        assert res.params[label] == pytest.approx(value, rel=1e-6), label
    assert res.converged and res.fit_status == "converged", res.message
    assert res.diagnosis["peak_levels"] >= 2


def test_nan_rhat_of_a_constant_chain_is_named_not_a_failure():
    rng = np.random.default_rng(0)
    d = rng.normal(size=(4, 200, 3))
    d[..., 2] = 1e-4  # pinned at its bound in every ensemble
    reasons, notes = rhat_verdict(np.array([1.003, 1.002, np.nan]), d, ["a", "b", "ggx.alpha"],
                                  1.01)
    assert reasons == []
    assert notes == ["R-hat undefined for ggx.alpha: its chain is constant (at a bound?); "
                     "the finite R-hat max 1.003 < 1.01"]
    # a finite R-hat above the target still fails; a NaN of varying draws fails
    reasons, _ = rhat_verdict(np.array([1.02, 1.0, np.nan]), d, ["a", "b", "c"], 1.01)
    assert reasons == ["R-hat max 1.02 >= 1.01"]
    reasons, _ = rhat_verdict(np.array([1.0, np.nan, 1.0]), d, ["a", "b", "c"], 1.01)
    assert reasons and "R-hat undefined for b" in reasons[0]
    # the headline says converged and carries the note (not "NOT CONVERGED (R-hat max ...)")
    head = Posterior.status.fget(SimpleNamespace(
        converged=True, reason="; ".join(["converged"] + notes), fits=None, coverage=None))
    assert head.startswith("converged (R-hat undefined for ggx.alpha: its chain is constant")


def test_a_loss_is_named_only_when_tried_and_helping():
    diag = Diagnosis("at_bound", at_bound=["lambert.albedo"])
    # tried, still at the same bound: named nowhere
    assert loss_hint(diag, "cosine", {"relative": Diagnosis("at_bound",
                                                            at_bound=["lambert.albedo"])}) is None
    assert diag.better_loss == []
    # not applicable (None), then one that frees the albedo: that one, and only it
    hint = loss_hint(diag, "cosine", {"log": None, "relative": Diagnosis(
        "at_bound", at_bound=["ggx.alpha"])})
    assert "loss='relative' was tried" in hint and "lambert.albedo" in hint
    assert diag.better_loss == ["relative"]


def test_fit_at_a_bound_names_the_loss_it_tried():
    # Lambert + GGX alpha 1e-4 under the cosine loss: the peak pins the albedo at 1
    from brdf.measure.truth import lobe_plan

    true = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=1e-4, fresnel="schlick", f0=0.04)
    wi, wo = lobe_plan(300, 1e-4, seed=0)
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    res = fit(start, {"wi": wi, "wo": wo, "values": true.eval(wi, wo)}, "cosine",
              measure_eval=False)
    assert "at_bound" in res.fit_status and "lambert.albedo" in res.diagnosis["at_bound"]
    assert res.diagnosis["tried_losses"] == {"relative": "converged"}  # stopped at the first
    assert res.diagnosis["better_loss"] == ["relative"]
    assert "loss='relative' was tried on these data: it frees lambert.albedo" in res.message
    assert "'log'" not in res.message and "'cbrt'" not in res.message  # untried: unnamed


def test_one_sample_fit_names_its_undetermined_standard_error():
    data = {"wi": [[0.0, 0.0, 1.0]], "wo": [[0.3, 0.0, np.sqrt(1 - 0.09)]], "values": [0.1]}
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        res = fit("lambert", data, measure_eval=False)
    assert res.params["albedo"] == pytest.approx(0.1 * np.pi, rel=1e-9)  # albedo = π f_r
    assert np.isnan(res.stderr["albedo"])
    lines = [str(w.message) for w in got if issubclass(w.category, BRDFWarning)]
    assert any("standard errors undetermined for albedo" in s for s in lines), lines
    assert "standard errors undetermined for albedo" in res.message
    assert "no residual degrees of freedom" in res.diagnosis["notes"][0]


def test_data_all_below_the_horizon_are_refused():
    wi = np.array([[0.0, 0.6, -0.8], [0.6, 0.0, -0.8]])
    wo = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    with pytest.raises(BRDFValueError, match="above the horizon") as e:
        fit("lambert", {"wi": wi, "wo": wo, "values": [0.1, 0.1]}, measure_eval=False)
    assert "2 wi" in str(e.value)
    # one usable pair is enough to fit
    wi[0] = [0.0, 0.6, 0.8]
    res = fit("lambert", {"wi": wi, "wo": wo, "values": [0.1, 0.0]}, measure_eval=False)
    assert np.isfinite(res.params["albedo"])


def test_wide_lobe_rising_off_specular_is_not_judged_unresolved():
    # the paper_white Lambert + Beckmann fit (alpha 0.635): f_r at normal incidence is
    # lowest at the mirror direction (0.408, rising to 0.549 at θh = 0.7): no peak there
    # to resolve, and it varies by 26 %, far from a flattened lobe
    from brdf.fit.diagnose import diagnose

    m = models.create("lambert", albedo=0.75) + models.create("beckmann", alpha=0.635, eta=1.85)
    wi, wo = _uniform_pairs(400, 0)
    d = diagnose(m, wi, wo, m.eval(wi, wo), loss="cosine", solver_converged=True,
                 at_bounds=[], rank=3, n_free=3)
    assert d.status == "converged" and d.peak_levels is None and d.lobe_hwhm is None
