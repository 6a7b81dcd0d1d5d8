"""Per-band fits (brdf.fit.perband): the band-by-band search of the per-band Fresnel at
the shared lobe shape, against the generating parameters of seeded synthetic campaigns
and against the cost at the truth."""

from __future__ import annotations

import numpy as np
import pytest

from brdf import fit, models
from brdf.fit import perband
from brdf.fit.data import as_fit_data
from brdf.fit.diagnose import name_labels
from brdf.fit.layout import Layout
from brdf.fit.objective import Objective
from brdf.measure.truth import lobe_plan, noisy

WL = np.linspace(400.0, 700.0, 16)
# (n, k) at 400, 550, 700 nm, roughly gold's and aluminium's (Johnson & Christy, Rakic)
METALS = {"gold": ([1.47, 0.43, 0.13], [1.95, 2.45, 4.0]),
          "aluminium": ([0.49, 0.96, 2.0], [4.86, 6.69, 8.3])}
START = models.create("lambert") + models.create("ggx", fresnel="conductor")


def _truth(metal="gold", alpha=0.15):
    n, k = METALS[metal]
    return models.create("lambert", albedo=np.linspace(0.05, 0.3, WL.size)) + models.create(
        "ggx", fresnel="conductor", alpha=alpha, eta=np.interp(WL, [400, 550, 700], n),
        k=np.interp(WL, [400, 550, 700], k))


def _campaign(truth, alpha, seed, noise):
    wi, wo = lobe_plan(400, alpha, seed=seed)
    f = truth.eval(wi, wo, wavelength=WL)
    if not noise:
        return {"wi": wi, "wo": wo, "values": f, "wavelengths": WL}
    y, s = noisy(f, seed)
    return {"wi": wi, "wo": wo, "values": y, "sigma": s, "wavelengths": WL}


@pytest.mark.parametrize(("metal", "alpha", "seed"), [("gold", 0.15, 1), ("gold", 0.05, 2),
                                                      ("aluminium", 0.3, 3)])
def test_noise_free_conductor_per_band_recovers_the_truth_from_the_defaults(metal, alpha,
                                                                           seed):
    truth = _truth(metal, alpha)
    data = _campaign(truth, alpha, seed, noise=False)
    res = fit.fit(START, data, loss="l2", measure_eval=False)
    assert res.converged, res.message
    assert len(res.labels) == 3 * WL.size + 1  # 49 free parameters
    for name, v in truth.values.items():
        np.testing.assert_allclose(res.params[name], v, rtol=1e-8, err_msg=name)
    # the cost at the truth is ~0: the fit reaches it (not a local minimum of cost 8-45,
    # where the joint refinement alone stops)
    at_truth = fit.fit(truth, data, loss="l2", init="model", measure_eval=False)
    assert res.metrics["cost"] <= max(at_truth.metrics["cost"], 0.0) + 1e-20


def test_the_joint_refinement_alone_stops_in_a_local_minimum():
    # what the band-by-band search is for: without it (one round of 0), the same problem
    # ends far from the truth
    truth = _truth("gold", 0.15)
    data = as_fit_data(_campaign(truth, 0.15, 1, noise=False))
    from brdf.fit import least_squares

    saved = least_squares.RELEASE_ROUNDS
    try:
        least_squares.RELEASE_ROUNDS = 0
        alone = fit.fit(START, data, loss="l2", measure_eval=False)
    finally:
        least_squares.RELEASE_ROUNDS = saved
    assert alone.metrics["cost"] > 1.0
    assert fit.fit(START, data, loss="l2", measure_eval=False).metrics["cost"] < 1e-18


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_noisy_conductor_per_band_recovers_the_truth_within_its_standard_errors(seed):
    truth = _truth("gold", 0.15)
    data = _campaign(truth, 0.15, seed, noise=True)
    res = fit.fit(START, data, measure_eval=False)  # wls
    assert res.converged, res.message
    z = np.concatenate([np.atleast_1d(np.abs(res.params[n] - v) / res.stderr[n])
                        for n, v in truth.values.items()])
    assert np.all(np.isfinite(z))
    assert z.max() < 5.0 and np.sqrt(np.mean(z ** 2)) < 2.0
    # the optimum is the one the truth's basin leads to, not a higher local one
    at_truth = fit.fit(truth, data, init="model", measure_eval=False)
    assert res.metrics["cost"] <= at_truth.metrics["cost"] * (1 + 1e-9)


def test_scipy_path_gets_the_same_per_band_optimum():
    truth = _truth("aluminium", 0.2)
    data = _campaign(truth, 0.2, 4, noise=False)
    for solver in ("scipy", "compiled"):  # scipy's trf, and the compiled cube-root loss
        res = fit.fit(START, data, loss="cbrt", measure_eval=False, solver=solver)
        assert res.options["solver"] == solver
        for name, v in truth.values.items():
            np.testing.assert_allclose(res.params[name], v, rtol=1e-6, err_msg=name)


def test_release_bands_finds_each_band_at_the_true_shape():
    # at the true alpha, the band-by-band search alone puts every band next to its truth
    truth = _truth("gold", 0.15)
    fd = as_fit_data(_campaign(truth, 0.15, 5, noise=False))
    lay = Layout(START, fd.wavelengths, initial={"ggx.alpha": 0.15})
    obj = Objective(lay, fd, "l2")
    u = perband.release_bands(obj, lay.to_free(lay.start_values))
    assert u is not None
    got = lay.values(u)
    for name in ("ggx.eta", "ggx.k"):  # grid spacing: 20 points over ~3 decades
        ratio = got[name] / truth.values[name]
        assert np.all((ratio > 0.6) & (ratio < 1.6)), (name, ratio)
    u0 = lay.to_free(lay.start_values)
    cost = [0.5 * np.sum(obj.residuals(x) ** 2) for x in (u0, u)]
    assert cost[1] < 1e-2 * cost[0]  # the albedos absorb what the grid spacing leaves
    # nothing to search: a shared fit, or only linear per-band parameters (Schlick f0)
    shared = Layout(START, fd.wavelengths, spectral="shared")
    assert perband.release_bands(Objective(shared, fd, "l2"),
                                 shared.to_free(shared.start_values)) is None
    schlick = Layout(models.create("lambert") + models.create("ggx", fresnel="schlick"),
                     fd.wavelengths)
    assert perband.release_bands(Objective(schlick, fd, "l2"),
                                 schlick.to_free(schlick.start_values)) is None


def test_band_axis_stays_inside_the_bounds_and_includes_zero_absorption():
    lay = Layout(START, WL)
    e = {x.name: x for x in lay.entries}
    k = perband.band_axis(e["ggx.k"], lay.start_values["ggx.k"], 20)
    assert e["ggx.k"].transform.lo < k[0] <= 1e-4 and np.all(np.diff(k) > 0)
    eta = perband.band_axis(e["ggx.eta"], lay.start_values["ggx.eta"], 20)
    assert eta.size == 20 and eta[0] > e["ggx.eta"].transform.lo
    assert np.all(eta < e["ggx.eta"].transform.hi)


def test_rank_deficient_message_names_the_undetermined_parameters():
    # a Lambertian sample sampled away from any specular peak: a GGX lobe is not
    # determined; the message names the lobe's parameters, not "some"
    rng = np.random.default_rng(3)
    wi = np.tile([np.sin(0.5), 0.0, np.cos(0.5)], (40, 1))
    th = rng.uniform(0.2, 1.2, 40)
    ph = rng.uniform(0.5 * np.pi, 1.5 * np.pi, 40)  # the backward half: no mirror direction
    wo = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)
    wl = WL[:4]
    f = models.create("lambert", albedo=[0.2, 0.3, 0.4, 0.5]).eval(wi, wo, wavelength=wl)
    res = fit.fit("lambert+ggx:fresnel=conductor", {"wi": wi, "wo": wo, "values": f,
                                                    "wavelengths": wl},
                  loss="l2", measure_eval=False)
    assert "rank_deficient" in res.fit_status and not res.converged
    assert "not determined by the data: " in res.message
    assert "ggx." in res.message.split("not determined by the data: ")[1]
    assert name_labels(["a", "b[1nm]", "b[2nm]"]) == "a, b[1nm, 2nm]"


@pytest.mark.slow
def test_svbrdf_spots_texel_gets_an_honest_verdict_not_a_crash():
    # the shipped sample is Lambertian (its provenance: model lambert, an albedo map) and
    # samples nothing within 7.5 deg of a mirror direction: a per-band conductor lobe is
    # not determined.  The scipy fallback of this texel used to step to NaN and raise.
    from pathlib import Path

    from brdf import measure

    path = Path(__file__).resolve().parents[2] / "datasets/generated/samples/svbrdf-spots.h5"
    d = measure.open(path)
    sel = np.all(d.positions == [0.0, 1.0], axis=1)
    data = {"wi": d.wi[sel], "wo": d.wo[sel], "values": d.values[sel], "sigma": d.sigma[sel],
            "wavelengths": d.wavelengths}
    res = fit.fit("lambert+ggx:fresnel=conductor", data, measure_eval=False)
    assert not res.converged
    assert "rank_deficient" in res.fit_status and "unresolved_lobe" in res.fit_status
    assert "not determined by the data: ggx." in res.message
    lam = fit.fit("lambert", data, measure_eval=False)
    # 63 more parameters buy a chi^2 drop (2 x cost) of about their number: noise
    assert 2 * (lam.metrics["cost"] - res.metrics["cost"]) < 2 * 63
