#!/usr/bin/env python3
"""Fit models to data and measure what the fits cost: recovery, coverage, stiff cases.

Usage
-----
    python3 scripts/fit_models.py --quick            # ~30 s: a sample of every section
    python3 scripts/fit_models.py                    # all 100 MERL-derived materials
    python3 scripts/fit_models.py DATA.h5 [--plot front.png] [-o results.json]
                                                     # compare every model on a dataset

Sections (synthetic ground truth; see brdf/measure/truth.py for the MERL mapping):

1. recovery: noise-free Lambert + GGX/Beckmann data of the MERL-derived materials
   (three RGB pseudo-bands, per-band albedo and f0), fitted from the defaults; the
   worst relative parameter error, fit time and evaluation time per sample.
2. coverage: 100 seeded noisy datasets (3 % + 2e-3 sr^-1 Gaussian noise, wls):
   the share of true values inside 3 standard errors, and the z-score RMS.
3. stiff cases (Blinn-Phong exponent 1e4, GGX alpha 0.01, data over six decades):
   the default initialisation against a start from the model defaults only.
4. with DATA: brdf.fit.compare over every available model (and lambert + each
   glossy lobe): the Pareto table, JSON and a PNG.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from brdf import models  # noqa: E402
from brdf.fit import compare, fit  # noqa: E402
from brdf.measure.truth import (  # noqa: E402
    WAVELENGTHS_RGB,
    lobe_plan,
    material_model,
    merl_materials,
    noisy,
)

ABC = ROOT.parent / "shared" / "data" / "fits" / "merl_abc_low2012_from_dj_brdf.csv"


def _rel(found, true):
    return max(float(np.max(np.abs(np.asarray(found[k]) / np.asarray(true[k]) - 1))) for k in true)


def recovery(n_materials: int, n_samples: int, progress: bool) -> dict:
    from tqdm.auto import tqdm

    mats = merl_materials(ABC)[:n_materials]
    errs, times, evals, ns = [], [], [], []
    worst = ("", 0.0)
    for i, mat in enumerate(tqdm(mats, desc="recovery", disable=not progress)):
        for lobe in ("ggx", "beckmann"):
            true = material_model(mat, lobe, spectral=True)
            wi, wo = lobe_plan(n_samples, mat["alpha_ggx"], seed=i)
            y = true.eval(wi, wo, wavelength=WAVELENGTHS_RGB)
            start = models.create("lambert") + models.create(lobe, fresnel="schlick")
            res = fit(start, {"wi": wi, "wo": wo, "values": y, "wavelengths": WAVELENGTHS_RGB},
                      loss="l2")
            e = _rel(res.params, true.values)
            errs.append(e)
            times.append(res.fit_seconds)
            evals.append(res.n_evaluations)
            ns.append(res.eval_ns_per_sample)
            if e > worst[1]:
                worst = (f"{mat['name']}/{lobe}", e)
    return {"fits": len(errs), "samples": n_samples, "bands": 3,
            "max_rel_error": float(np.max(errs)), "median_rel_error": float(np.median(errs)),
            "worst": worst[0], "n_above_1e-6": int(np.sum(np.array(errs) > 1e-6)),
            "fit_seconds_median": float(np.median(times)), "fit_seconds_max": float(np.max(times)),
            "evaluations_median": float(np.median(evals)),
            "eval_ns_per_sample_median": float(np.median(ns))}


def coverage(n_sets: int, n_samples: int) -> dict:
    true = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=0.1, fresnel="schlick", f0=0.05)
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    wi, wo = lobe_plan(n_samples, 0.1, seed=99)
    f = true.eval(wi, wo)
    z, times = [], []
    for seed in range(n_sets):
        y, s = noisy(f, seed, relative=0.03, floor=2e-3)
        res = fit(start, {"wi": wi, "wo": wo, "values": y, "sigma": s}, measure_eval=False)
        times.append(res.fit_seconds)
        z.append([(res.params[k] - true.values[k]) / res.stderr[k] for k in true.values])
    z = np.abs(np.array(z))
    return {"datasets": n_sets, "samples": n_samples, "params": list(true.values),
            "coverage_3sigma": float(np.mean(z < 3)), "coverage_1sigma": float(np.mean(z < 1)),
            "z_rms": float(np.sqrt(np.mean(z**2))), "fit_seconds_median": float(np.median(times))}


def stiff() -> list[dict]:
    cases = [
        ("blinn_phong n=1e4", models.create("blinn_phong", kd=0.2, ks=0.5, exponent=1e4),
         "blinn_phong", np.sqrt(2 / 1e4), "l2"),
        ("ggx alpha=0.01", models.create("ggx", alpha=0.01, fresnel="schlick", f0=0.9),
         {"type": "ggx", "fresnel": "schlick"}, 0.01, "l2"),
        ("six decades (log loss)", models.create("lambert", albedo=1e-3)
         + models.create("ggx", alpha=0.003, fresnel="schlick", f0=0.9),
         models.create("lambert") + models.create("ggx", fresnel="schlick"), 0.003, "log"),
    ]
    out = []
    for label, true, start, width, loss in cases:
        wi, wo = lobe_plan(1000, width, seed=1)
        y = true.eval(wi, wo)
        row = {"case": label, "decades": float(np.log10(y.max() / y[y > 0].min()))}
        for init in ("auto", "model"):
            res = fit(start, {"wi": wi, "wo": wo, "values": y}, loss=loss, init=init)
            row[init] = {"rel_error": _rel(res.params, true.values), "converged": res.converged,
                         "fit_seconds": res.fit_seconds, "evaluations": res.n_evaluations}
        out.append(row)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("data", nargs="?", help="a dataset to compare every model on")
    p.add_argument("--quick", action="store_true", help="small sample of every section")
    p.add_argument("--loss", default=None)
    p.add_argument("--plot", help="PNG of the comparison (with DATA)")
    p.add_argument("-o", "--output", help="write the JSON summary here")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    args = p.parse_args(argv)
    summary: dict = {}
    if args.data:
        single = [n for n in models.available() if n != "sum"]
        names = single + [f"lambert+{n}" for n in single if n not in ("lambert", "oren_nayar")]
        comp = compare(names, args.data, args.loss, progress=not args.quiet)
        print(comp.report())
        if args.plot:
            comp.plot(args.plot)
        summary["comparison"] = comp.to_dict()
    else:
        if ABC.is_file():
            summary["recovery"] = recovery(10 if args.quick else 100, 400, not args.quiet)
            print("recovery:", json.dumps(summary["recovery"]))
        else:
            print(f"recovery: skipped ({ABC} is absent)")
        summary["coverage"] = coverage(20 if args.quick else 100, 300)
        print("coverage:", json.dumps(summary["coverage"]))
        summary["stiff"] = stiff()
        for row in summary["stiff"]:
            print("stiff:", json.dumps(row))
    if args.output:
        from brdf._atomic import atomic_path

        with atomic_path(args.output) as tmp:
            tmp.write_text(json.dumps(summary, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
