"""Benchmark of per-texel fitting (brdf.fit.texels): texels/s by scheduler and worker count.

A synthetic spatially varying Blinn-Phong campaign (noise-free, ideal instrument,
known maps) is fitted with

- the synchronous scheduler (one core, no pool: the baseline),
- the local process pool with 1 and 2 workers,
- a ``distributed.LocalCluster`` (2 worker processes, 1 thread each),

and each run's texels/s (wall time including the pool or cluster start) and the
maximum relative error of the recovered maps are printed.

Usage::

    python3 scripts/bench_texels.py [--quick] [--json] [--nx N] [--block N]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def _dataset(nx: int, ny: int, folder: Path) -> tuple[Path, dict]:
    from brdf import measure
    from brdf.errors import BRDFWarning
    from brdf.measure import Instrument, plans

    rng = np.random.default_rng(0)
    truth = {"kd": rng.uniform(0.1, 0.6, (ny, nx)), "ks": rng.uniform(0.05, 0.4, (ny, nx)),
             "exponent": np.exp(rng.uniform(np.log(5.0), np.log(150.0), (ny, nx)))}
    sv = measure.SpatiallyVarying("blinn_phong", truth)
    plan = plans.grid(np.deg2rad([0.0, 30.0, 55.0]), np.deg2rad(np.linspace(0.0, 70.0, 8)),
                      np.deg2rad([0.0, 45.0, 90.0, 135.0, 180.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BRDFWarning)
        ds = measure.simulate(sv, plan.at_positions(np.linspace(0, 1, nx), np.linspace(0, 1, ny)),
                              Instrument.ideal(None), "none", seed=1, progress=False)
    path = folder / "svbrdf.h5"
    ds.save(path)
    return path, truth


def _samples_per_texel(path: Path, n: int) -> float:
    import h5py

    with h5py.File(path, "r") as f:
        return f["values"].shape[0] / n


def _check(out: Path, truth: dict) -> dict:
    """Max relative error of the maps against the truth, and the median fit time per texel."""
    from brdf.fit.texels.maps import load_maps

    m = load_maps(out)
    err = max(float(np.nanmax(np.abs(m.param(k) - v.T) / v.T)) for k, v in truth.items())
    return {"max_rel_error": err, "fit_seconds_median": float(np.median(m.fit_seconds))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="8 x 8 texels instead of 16 x 16")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--nx", type=int, default=None, help="texels per side")
    ap.add_argument("--block", type=int, default=8, help="texels per task (default 8)")
    args = ap.parse_args(argv)
    from brdf.fit.texels import fit_texels

    nx = args.nx or (8 if args.quick else 16)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        data, truth = _dataset(nx, nx, folder)
        spt = _samples_per_texel(data, nx * nx)
        configs = [("synchronous", 1, "synchronous"), ("processes", 1, "processes"),
                   ("processes", 2, "processes")]
        for label, workers, sched in configs:
            out = folder / f"{label}{workers}.h5"
            run = fit_texels("blinn_phong", data, out, block=args.block, scheduler=sched,
                             workers=workers, progress=False)
            rows.append({"scheduler": label, "workers": workers, "texels": run.texels_fitted,
                         "seconds": run.seconds, "texels_per_second": run.texels_per_second,
                         **_check(out, truth)})
        try:
            import distributed
        except ImportError:  # pragma: no cover
            distributed = None
        if distributed is not None:
            t0 = time.perf_counter()
            with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                          dashboard_address=None) as cl, \
                    distributed.Client(cl) as client:
                start = time.perf_counter() - t0
                out = folder / "cluster.h5"
                run = fit_texels("blinn_phong", data, out, block=args.block, scheduler=client,
                                 progress=False)
            rows.append({"scheduler": "LocalCluster", "workers": 2, "texels": run.texels_fitted,
                         "seconds": run.seconds, "texels_per_second": run.texels_per_second,
                         "cluster_start_seconds": start, **_check(out, truth)})
    result = {"texels": nx * nx, "block": args.block, "model": "blinn_phong",
              "samples_per_texel": spt, "cpus": os.cpu_count(),
              "load_average_1min": os.getloadavg()[0], "runs": rows}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{nx} x {nx} texels ({spt:.0f} samples each), block {args.block}, blinn_phong, "
              f"noise-free; {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f}")
        for r in rows:
            print(f"  {r['scheduler']:<12} workers {r['workers']}: {r['texels_per_second']:7.2f} "
                  f"texels/s ({r['seconds']:.2f} s wall), max rel. error "
                  f"{r['max_rel_error']:.1e}, median fit {r['fit_seconds_median']:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
