"""Measurement 4: fit error against fit time per model and loss, the Pareto front.

- Synthetic: a ``brdf.measure`` campaign (default instrument and noise, three
  14 nm bands, a 3 x 9 x 12 grid plan) of Lambert 0.3 + GGX alpha 0.15 (Schlick
  f0 0.04); every model fitted with every loss by :func:`brdf.fit.compare`; the
  error is the RMSE of the fitted model against the noise-free truth on 2000
  fresh random direction pairs (so losses are compared on one scale).
- Real: the RGL files (``../shared/data/rgl``, Dupuy & Jakob 2018), 1000 random
  pairs of the green channel (:func:`brdf.io.resample.random_samples`), the
  default loss; the error is the RMSE against the measured values.  Skipped
  with a note when the data folder is absent.

The Pareto front is over (error, fit seconds) for each data set.  There is no
external peer for this measurement (no ratio): the models and losses are
compared with each other.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ._schema import make_entry, series

__all__ = ["measure", "synthetic_campaign", "DATA"]

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
QUICK_MODELS = ["lambert", "lambert+ggx", "lambert+beckmann", "lambert+blinn_phong"]


def _all_models() -> list[str]:
    from .. import models

    single = [n for n in models.available() if n != "sum"]
    return single + [f"lambert+{n}" for n in single if n not in ("lambert", "oren_nayar")]


def synthetic_campaign(seed: int = 1):
    """(truth model, dataset): the campaign described in the module docstring."""
    from .. import measure, models
    from ..measure import Instrument, NoiseModel, plans

    truth = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=0.15, fresnel="schlick", f0=0.04)
    plan = plans.grid(np.deg2rad([0, 30, 60]), np.deg2rad(np.arange(0, 81, 10)),
                      np.deg2rad(np.arange(0, 360, 30)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the retro-reflection geometries are dropped
        ds = measure.simulate(truth, plan, Instrument(wavelengths=[450.0, 550.0, 650.0]),
                              NoiseModel(), seed=seed)
    return truth, ds


def _test_pairs(n: int, seed: int = 5):
    rng = np.random.default_rng(seed)

    def cap():
        v = rng.normal(size=(n, 3))
        v[:, 2] = np.abs(v[:, 2]) + 0.2
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    return cap(), cap()


def _rows(comp, dataset: str, loss: str, truth=None, test=None, wavelengths=None) -> list[dict]:
    out = []
    for row, res in zip(comp.rows, comp.results, strict=True):
        r = {"dataset": dataset, "loss": loss, "model": row["model"],
             "failed": row.get("failed")}
        if res is not None:
            r.update(n_params=row["n_params"], rmse_data=row["rmse"],
                     rel_error_data=row["rel_error"], bic=row["bic"],
                     fit_seconds=row["fit_seconds"], eval_ns_per_sample=row["eval_ns_per_sample"],
                     converged=row["converged"])
            if truth is not None:
                wi, wo = test
                diff = res.model.eval(wi, wo, wavelengths) - truth.eval(wi, wo, wavelengths)
                r["error"] = float(np.sqrt(np.mean(diff**2)))
            else:
                r["error"] = row["rmse"]
        out.append(r)
    return out


def measure(quick: bool = False, progress: bool = False) -> dict:
    """Run measurement 4 and return its record (:mod:`brdf.bench._schema`)."""
    from ..fit import compare
    from ..fit.comparison import pareto_front

    names = QUICK_MODELS if quick else _all_models()
    losses = ["wls", "l2"] if quick else ["wls", "l2", "log", "relative"]
    truth, ds = synthetic_campaign()
    test = _test_pairs(2000)
    rows, notes = [], []
    for loss in losses:
        comp = compare(names, ds, loss, progress=progress)
        rows += _rows(comp, "synthetic", loss, truth, test, ds.wavelengths)
    rgl = DATA / "rgl"
    files = sorted(rgl.glob("*.bsdf")) if rgl.is_dir() else []
    if quick:
        files = files[:1]
    if files:
        import brdf.io
        from brdf.io.resample import random_samples

        real_models = names if not quick else ["lambert", "lambert+ggx", "oren_nayar"]
        for path in files:
            data = random_samples(brdf.io.load(path), 1000, channel="G", seed=0)
            comp = compare(real_models, data, progress=progress)
            rows += _rows(comp, path.stem, comp.loss)
    else:
        notes.append(f"real data skipped: {rgl} is absent")
    ok = [r for r in rows if not r.get("failed")]
    fronts = {}
    for dataset in dict.fromkeys(r["dataset"] for r in ok):
        sub = [r for r in ok if r["dataset"] == dataset]
        mask = pareto_front(np.array([[r["error"], r["fit_seconds"]] for r in sub]))
        for r, on in zip(sub, mask, strict=True):
            r["pareto"] = bool(on)
        fronts[dataset] = sorted(f"{r['model']} ({r['loss']})" for r in sub if r["pareto"])
    failed = [f"{r['dataset']}/{r['model']}/{r['loss']}: {r['failed']}" for r in rows
              if r.get("failed")]
    if failed:
        notes.append("failed fits: " + "; ".join(failed))
    plot_series = []
    for dataset in fronts:
        for loss in dict.fromkeys(r["loss"] for r in ok if r["dataset"] == dataset):
            sub = sorted((r for r in ok if r["dataset"] == dataset and r["loss"] == loss),
                         key=lambda r: r["fit_seconds"])
            plot_series.append(series(f"{dataset} ({loss})", [r["fit_seconds"] for r in sub],
                                      [r["error"] for r in sub], [r["model"] for r in sub]))
    best = min((r for r in ok if r["dataset"] == "synthetic"), key=lambda r: r["error"])
    head = (f"synthetic: best {best['model']} ({best['loss']}) RMSE vs truth "
            f"{best['error']:.3g} sr^-1 in {best['fit_seconds']:.2f} s; front "
            f"{', '.join(fronts['synthetic'])}")
    notes.append("error = RMSE against the noise-free truth on 2000 fresh pairs (synthetic), "
                 "against the measured values (RGL, green channel, 1000 pairs); fit time = "
                 "brdf.fit's wall time of initialisation + optimisation")
    notes.append("no external peer (no ratio): models, losses and data sets are compared "
                 "with each other")
    return make_entry(
        "fit", "fit error vs fit time per model and loss (Pareto front)",
        peer=None, peer_status=None, target="Pareto front reported (no numeric target)",
        met=None, headline=head,
        figures={"n_samples_synthetic": int(ds.n_samples), "losses": losses, "models": names,
                 "real_files": [p.name for p in files], "rows": rows, "pareto_front": fronts},
        plot={"title": "error vs fit time (Pareto front in the JSON)", "x_label": "fit seconds",
              "y_label": "RMSE (sr^-1): vs truth (synthetic), vs data (RGL)",
              "series": plot_series},
        notes=notes)
