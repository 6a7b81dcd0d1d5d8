"""Material steps of ``brdf demo``: generate -> fit -> estimate -> render.

A known material (the ground truth: a red Lambertian base, the ColorChecker
"red" patch of colour-science's N Ohta set, plus a GGX dielectric coat) is
measured by the synthetic goniometer with its default (NIST STARR-like)
instrument and noise, fitted by least squares, its posterior sampled with
emcee, and both the fitted and the true material rendered under several lights;
every step reports its error against its run time.
"""

from __future__ import annotations

import time

import numpy as np

__all__ = ["truth_model", "BANDS", "LIGHTS", "step_generate", "step_fit", "step_estimate",
           "step_render", "candidates"]

#: Spectrometer band centres of the demo campaign (nm).
BANDS = np.arange(400.0, 701.0, 20.0)
#: Lights the material is rendered under (spectra names).
LIGHTS = ("D65", "A", "FL11", "LED-B3")


def truth_model():
    """The demo's ground truth: lambert(ColorChecker red) + ggx(alpha 0.12, dielectric 1.5)."""
    import colour

    from .. import models

    sd = colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["red"]
    albedo = {"wavelengths": sd.wavelengths.tolist(), "values": sd.values.tolist()}
    return (models.create("lambert", albedo=albedo)
            + models.create("ggx", alpha=0.12, fresnel="dielectric", eta=1.5))


def step_generate(ctx) -> dict:
    """A full-hemisphere campaign of the truth with the default instrument and noise."""
    from .. import measure
    from ..measure import Instrument, plans

    t0 = time.perf_counter()
    plan = plans.grid(np.deg2rad([0.0, 20.0, 40.0, 60.0]), np.deg2rad(np.arange(0.0, 81.0, 10.0)),
                      np.deg2rad(np.arange(0.0, 360.0, 30.0)))
    import warnings

    with warnings.catch_warnings():  # the retro-reflection geometries are dropped: expected
        warnings.simplefilter("ignore")
        ds = measure.simulate(truth_model(), plan, Instrument(wavelengths=BANDS), "default",
                              seed=ctx.seed, progress=not ctx.quiet)
    path = ds.save(ctx.out / "campaign.h5")
    ctx.objects["campaign"] = ds
    rel = np.median(ds.sigma[np.isfinite(ds.sigma)] / np.maximum(np.abs(ds.values), 1e-12)[
        np.isfinite(ds.sigma)])
    return {"path": str(path), "n_samples": int(ds.n_samples), "n_bands": int(BANDS.size),
            "median_relative_sigma": float(rel), "seconds": time.perf_counter() - t0}


def _albedo_error(albedo: np.ndarray) -> float:
    truth = truth_model().components[0].values["albedo"]
    ref = np.interp(BANDS, truth.wavelengths, truth.values)
    return float(np.max(np.abs(albedo - ref) / ref))


def candidates():
    """The models the demo fits, each with its spectral layout: (label, model, spectral)."""
    from .. import models

    glossy = {name: models.create("lambert") + models.create(name, fresnel="schlick")
              for name in ("ggx", "beckmann")}
    return [("lambert", "lambert", "per_band"),
            ("lambert+ggx", glossy["ggx"], ["lambert.albedo"]),
            ("lambert+beckmann", glossy["beckmann"], ["lambert.albedo"])]


def step_fit(ctx) -> dict:
    """Least squares of three candidate models: error vs fit time vs eval time.

    The glossy candidates use Schlick's Fresnel (a free f0) where the truth has the
    exact dielectric factor: the small model error is part of what is measured.
    """
    from .. import fit

    ds = ctx.objects["campaign"]
    table, results = [], {}
    for label, model, spectral in candidates():
        r = fit.fit(model, ds, spectral=spectral)
        results[label] = r
        table.append({"model": label, "n_params": int(r.theta.size), "rmse": r.rmse,
                      "chi2_per_value": r.metrics.get("chi2_per_value"), "bic": r.bic,
                      "fit_seconds": r.fit_seconds, "eval_ns_per_sample": r.eval_ns_per_sample,
                      "converged": r.converged})
    best = results["lambert+ggx"]
    ctx.objects["fit"] = best
    best.save(ctx.out / "fit.h5")
    p = best.params
    return {"models": table, "best": "lambert+ggx",
            "alpha": p["ggx.alpha"], "alpha_stderr": best.stderr["ggx.alpha"],
            "alpha_rel_error": abs(p["ggx.alpha"] - 0.12) / 0.12, "f0": p["ggx.f0"],
            "albedo_max_rel_error": _albedo_error(np.asarray(p["lambert.albedo"])),
            "fit_seconds": best.fit_seconds, "path": str(ctx.out / "fit.h5")}


def step_estimate(ctx, max_steps: int = 5000) -> dict:
    """emcee posterior of the full model: 16 per-band albedos, alpha, f0 and a discrepancy.

    The 19-dimensional posterior converges because the sampler walks only alpha and
    the discrepancy term: the 16 albedos and Schlick's f0 enter f_r linearly and are
    integrated out exactly, then drawn from their Gaussian conditional for every
    stored draw (:mod:`brdf.fit.bayes.marginal`).  The instrument's apertures are in
    the forward model (:mod:`brdf.fit.forward`); the discrepancy term absorbs
    the candidate's remaining model error (Schlick for the exact dielectric factor),
    so the credible intervals are honest about it.
    """
    from ..fit import sample

    ds = ctx.objects["campaign"]
    fitted = ctx.objects["fit"]
    post = sample(fitted.model, ds, start=None, spectral=["lambert.albedo"], discrepancy=True,
                  max_steps=max_steps, n_ensembles=2, check_every=100, light="D65",
                  backend=ctx.out / "chains.h5", run="demo", resume=False, seed=ctx.seed,
                  progress=not ctx.quiet)
    ctx.objects["posterior"] = post
    post.corner(ctx.out / "corner.png", labels=["ggx.alpha", "ggx.f0", "discrepancy",
                                                "lambert.albedo[500nm]", "lambert.albedo[640nm]"])
    s = post.summary
    truth = truth_model().components[0].values["albedo"]
    ref = np.interp(BANDS, truth.wavelengths, truth.values)
    alb = [s[f"lambert.albedo[{w:g}nm]"] for w in BANDS]
    return {"converged": post.converged, "reason": post.reason, "status": post.status,
            "params": s, "n_params": len(post.labels), "sampled": post.options["sampled"],
            "integrated_out": post.options["linear"],
            "truth_in_90": {"ggx.alpha": bool(s["ggx.alpha"]["q05"] <= 0.12
                                              <= s["ggx.alpha"]["q95"]),
                            "lambert.albedo": int(sum(a["q05"] <= r <= a["q95"]
                                                      for a, r in zip(alb, ref, strict=True)))},
            "rhat_max": float(np.nanmax(post.rhat)), "ess_min": float(np.min(post.ess)),
            "ess_tail_min": float(np.min(post.ess_tail)),
            "tau": {lab: float(t) for lab, t in zip(post.labels, post.tau, strict=True)},
            "steps_per_second": post.steps_per_second, "wall_seconds": post.wall_seconds,
            "instrument": post.options["instrument"],
            "predictive_check": post.coverage, "colour": post.colour,
            "chains": str(ctx.out / "chains.h5"), "corner_png": str(ctx.out / "corner.png")}


def step_render(ctx, size: int = 192) -> dict:
    """The fitted and the true material on a sphere under each light; dE00 between them."""
    from .. import render as rd
    from ..render.pipeline import delta_e00

    fitted = ctx.objects["fit"].model
    truth = truth_model()
    out, t0 = {}, time.perf_counter()
    for name in LIGHTS:
        lights = [rd.DirectionalLight(name, 1.0, (0.5, 0.4, 0.77))]
        amb = rd.Ambient(name, 0.05)
        images = {}
        for label, material in (("fitted", fitted), ("truth", truth)):
            scene = rd.default_scene(material, lights, ambient=amb, width=size, height=size)
            rgb, rep = rd.render(scene, wavelengths=BANDS)
            images[label] = (rgb, rep)
        rgb, rep = images["fitted"]
        stem = ctx.out / f"render_{name.lower()}"
        rd.write_exr(stem.with_suffix(".exr"), rgb, rep.metadata())
        rd.write_png(stem.with_suffix(".png"), rgb, tonemap="reinhard")
        mask = np.any(images["truth"][1].xyz > 0, axis=-1)
        de = delta_e00(rep.xyz[mask], images["truth"][1].xyz[mask], rep.white_xyz)
        out[name] = {"png": str(stem.with_suffix(".png")), "seconds": rep.seconds,
                     "dE00_fitted_vs_truth_median": float(np.median(de)),
                     "dE00_fitted_vs_truth_p99": float(np.quantile(de, 0.99)),
                     "left_out": rep.left_out}
    return {"lights": out, "size": size, "seconds": time.perf_counter() - t0}
