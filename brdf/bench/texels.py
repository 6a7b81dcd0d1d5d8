"""Measurement: per-texel fitting throughput (texels/s) and its scaling with workers.

A synthetic spatially varying Lambert + GGX material (Schlick f0; albedo and f0 per
channel, alpha per texel: 7 parameters a texel), 114 direction pairs x 3 channels a
texel with 1 % Gaussian noise (sigma known: the ``wls`` loss), is fitted by
:func:`brdf.fit.texels.fit_texels`:

- **one core**: the synchronous scheduler, one numba thread; the blocks go through the
  compiled block solver (:mod:`brdf.fit.texels.batched`).  The peer is the same job
  texel by texel with scipy's ``least_squares`` and finite differences
  (``solver="scipy", jac="2-point"``, what every fit did before), on a subset;
  ``ratio`` = its seconds per texel over the block path's (higher is better is
  *not* the schema's sense, so the ratio is block / peer: <= 1 is faster);
- **agreement**: the block path's maps against one :func:`brdf.fit.fit` per texel
  (the compiled single-problem solver, same algorithm) and against the scipy path
  (a different local method: agreement to its convergence tolerance);
- **stages**: one block of 1024 texels timed stage by stage (:func:`breakdown`);
- **scaling**: texels/s of the synchronous scheduler, the local process pool (1 and 2
  workers) and a ``distributed.LocalCluster`` (2 workers, 1 thread each) on 4096
  texels (``--quick``) or 16 384, wall time including the pool or cluster start, and
  the per-task overhead.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from ._schema import make_entry

__all__ = ["measure", "synthetic_texels", "model_values", "N_SAMPLES", "MODEL"]

N_SAMPLES = 114
WAVELENGTHS = np.array([450.0, 550.0, 650.0])
MODEL = "lambert+ggx"
FIT_MODEL = {"type": "sum", "components": [{"type": "lambert"},
                                           {"type": "ggx", "fresnel": "schlick"}]}


def synthetic_texels(nx: int, ny: int, seed: int = 0) -> tuple[dict, np.ndarray]:
    """(data dict with positions, truth (T, 7): albedo[3], alpha, f0[3]) of the module doc.

    The values are :func:`brdf.models.create` Lambert + GGX (Schlick) evaluated
    through the kernels: per texel, the GGX geometry term g = D G / (4 cos cos) and
    cos θd at its alpha (:func:`brdf.models.kernels.mf_geometry_grad`), then
    f = albedo / π + g (f0 + (1 - f0) (1 - cos θd)^5) over the channels
    (:func:`model_values` checks this against the models).
    """
    from ..measure.truth import lobe_plan

    rng = np.random.default_rng(seed)
    wi, wo = lobe_plan(N_SAMPLES, 0.2, seed=seed)
    n = nx * ny
    truth = np.column_stack([rng.uniform(0.05, 0.8, (n, 3)),
                             np.exp(rng.uniform(np.log(0.05), np.log(0.5), n)),
                             rng.uniform(0.02, 0.08, (n, 3))])
    values = model_values(wi, wo, truth)
    sigma = 0.01 * values + 1e-4
    noisy = values + sigma * rng.normal(size=values.shape)
    xs, ys = np.meshgrid(np.linspace(0.0, 1.0, nx), np.linspace(0.0, 1.0, ny), indexing="ij")
    pos = np.repeat(np.column_stack([xs.ravel(), ys.ravel()]), N_SAMPLES, axis=0)
    data = {"wi": np.tile(wi, (n, 1)), "wo": np.tile(wo, (n, 1)),
            "values": noisy.reshape(-1, 3), "sigma": sigma.reshape(-1, 3),
            "wavelengths": WAVELENGTHS, "positions": pos}
    return data, truth


def model_values(wi: np.ndarray, wo: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(T, N, 3) Lambert + GGX (Schlick, correlated Smith) values of the truth rows
    (albedo[3], alpha, f0[3]) at the direction pairs (N, 3) above the horizon."""
    from ..models import kernels

    K = kernels.constants(np.float64)
    n = wi.shape[0]
    g, c, d1, d2 = (np.empty(n) for _ in range(4))
    geo = np.empty((truth.shape[0], n))
    cos_d = np.empty((truth.shape[0], n))
    for t, alpha in enumerate(truth[:, 3]):  # one compiled call a texel (setup, not timed)
        kernels.mf_geometry_grad(wi, wo, alpha, alpha, 0, 1, K, g, c, d1, d2)
        geo[t], cos_d[t] = g, c
    m5 = (1.0 - cos_d)[..., None] ** 5
    f0 = truth[:, None, 4:]
    return truth[:, None, :3] / np.pi + geo[..., None] * (f0 + (1.0 - f0) * m5)


def _subset(data: dict, n_texels: int) -> dict:
    k = n_texels * N_SAMPLES
    return {key: (v[:k] if key != "wavelengths" else v) for key, v in data.items()}


def _run(data: dict, folder: Path, name: str, **kw):
    from ..fit.texels import fit_texels, load_maps

    out = folder / f"{name}.h5"
    c0 = time.process_time()
    t0 = time.perf_counter()
    res = fit_texels(FIT_MODEL, data, out, progress=False, overwrite=True, **kw)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0  # this process only (not a pool's workers)
    return res, wall, load_maps(out), cpu


def _params(maps) -> np.ndarray:
    """(T, P) parameter rows in the flat texel order of the maps."""
    p = np.asarray(maps.params)
    return p.reshape(-1, p.shape[-1])


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-12)))


def breakdown(data: dict, n_texels: int) -> dict:
    """Seconds of each stage of one block of ``n_texels`` through the block path, in
    this process: reading the samples (``BlockSpec.load_rows``), checking them
    (:func:`brdf.fit.data.as_fit_data` over the block's rows), packing the padded
    arrays and weights, the solver's initial guess alone (grid, polish and race: the
    final iterations cut to 0), the whole solver,
    the maps' post-processing (change of variables, standard errors) and writing the
    block to a maps file (flush + fsync)."""
    from ..fit import compiled
    from ..fit.layout import Layout
    from ..fit.least_squares import resolve_model
    from ..fit.texels import batched, maps
    from ..fit.texels.sources import open_texels

    sub = _subset(data, n_texels)
    src = open_texels(sub)
    spec = src.spec(0, n_texels)
    out: dict = {}

    def clock(name, fn, *a, **k):
        t0 = time.perf_counter()
        r = fn(*a, **k)
        out[name] = time.perf_counter() - t0
        return r

    clock("read", spec.load_rows)
    offsets, fd, counts = clock("group", batched._load, spec, "raise")
    out["group"] = max(out["group"] - out["read"], 0.0)  # _load reads, then checks
    (wi, wo, y, w), n_used = clock("pack", batched._pack, "wls", fd, counts)
    layout = Layout(resolve_model(FIT_MODEL), fd.wavelengths)
    pl = compiled.plan(layout, "wls")
    clock("initial_guess", compiled.solve_many, pl, wi, wo, y, w, counts, max_it=0)
    r = clock("solver", compiled.solve_many, pl, wi, wo, y, w, counts,
              max_it=100 * (layout.n_free + 1))
    res = clock("post", batched._maps_of, n_texels, offsets, layout, "wls", {}, *r, n_used,
                0.0)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "b.h5"
        labels = list(layout.labels)
        maps.create(path, x=src.x, y=src.y, labels=labels, names=labels, model=FIT_MODEL,
                    loss="wls", options={}, source={}, block=n_texels, has_data=src.has_data,
                    units="1")
        with maps.MapsWriter(path) as wr:
            clock("write", wr.write_block, 0, res)
    out["iterations"] = float(np.mean(r[2]))
    return out


def _scaling(data: dict, folder: Path, n_texels: int) -> list[dict]:
    """texels/s of fit_texels against schedulers and workers; the per-task overhead =
    (workers x (wall - start) - seconds inside the compiled block fits) / tasks: what a
    task costs beyond its fit (the run's setup spread over its tasks, the spec,
    pickling, result transfer, writing the maps, idle workers at the end)."""
    rows = []
    configs = [("synchronous", 1, {"scheduler": "synchronous"}),
               ("processes", 1, {"scheduler": "processes", "workers": 1}),
               ("processes", 2, {"scheduler": "processes", "workers": 2})]

    def row(sched, workers, res, wall, start, maps_):
        busy = float(np.nansum(np.asarray(maps_.fit_seconds, float)))
        return {"scheduler": sched, "workers": workers, "texels": n_texels,
                "blocks": res.n_blocks, "block": -(-n_texels // res.n_blocks),
                "wall_seconds": wall, "start_seconds": start,
                "texels_per_second": n_texels / wall,
                "texels_per_second_after_start": n_texels / (wall - start),
                "task_overhead_seconds": (workers * (wall - start) - busy) / res.n_blocks,
                "task_fit_seconds": busy / res.n_blocks}

    for sched, workers, kw in configs:
        res, wall, maps_, _ = _run(data, folder, f"scale-{sched}-{workers}", **kw)
        rows.append(row(sched, workers, res, wall, res.start_seconds, maps_))
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        rows.append({"scheduler": "distributed", "workers": 2, "skipped": "no distributed"})
        return rows
    from ..fit.texels.schedulers import warm_worker

    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        client.run(warm_worker)
        start = time.perf_counter() - t0
        res, wall, maps_, _ = _run(data, folder, "scale-distributed-2", scheduler=client)
    r = row("distributed LocalCluster", 2, res, wall + start, start, maps_)
    r["start_note"] = "cluster start and the workers' imports, before fit_texels"
    rows.append(r)
    return rows


def measure(quick: bool = False, progress: bool = False) -> dict:
    """Run the measurement of the module docstring and return its record."""
    from .. import fit
    from .._threads import numba_threads

    nx = 32 if quick else 64
    n = nx * nx
    n_peer = 8 if quick else 24
    n_side = 64 if quick else 128
    data, _ = synthetic_texels(nx, nx)
    big, _ = synthetic_texels(n_side, n_side, seed=1)
    notes = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        # the same job once untimed: every kernel variant it takes is compiled or loaded
        # (an 8-texel warm-up missed the large-block variants: 633 texels/s on a cold cache)
        _run(data, folder, "warm", scheduler="synchronous")
        res, wall, maps, cpu = _run(data, folder, "block", scheduler="synchronous")
        rate = n / wall
        cpu_rate = n / cpu
        fitted = _params(maps)
        stages = breakdown(data, min(n, 1024))
        # peer: texel by texel with scipy's least_squares and finite differences
        one = _subset(data, n_peer)
        with numba_threads(1):
            t0 = time.perf_counter()
            ref = [fit.fit(FIT_MODEL, _texel(one, t), measure_eval=False, solver="scipy",
                           jac="2-point").theta for t in range(n_peer)]
            peer_s = (time.perf_counter() - t0) / n_peer
            same = [fit.fit(FIT_MODEL, _texel(one, t), measure_eval=False).theta
                    for t in range(n_peer)]
        diff_same = _rel(fitted[:n_peer], np.array(same))
        diff_scipy = _rel(fitted[:n_peer], np.array(ref))
        scaling = _scaling(big, folder, n_side * n_side)
    ratio = (wall / n) / peer_s
    head = (f"{rate:.0f} texels/s on one core ({cpu_rate:.0f} a CPU-second; Lambert + GGX, "
            f"{N_SAMPLES} samples x 3 "
            f"channels, {fitted.shape[1]} parameters a texel) against {1 / peer_s:.1f} texels/s "
            f"texel by texel with scipy finite differences; maps equal to per-texel brdf.fit.fit "
            f"to {diff_same:.1e} relative, to the scipy path to {diff_scipy:.1e}")
    notes.append("texels/s = texels / wall time of fit_texels (reading, fitting, writing the "
                 "maps file); a CPU-second = the process's CPU time of that call (one "
                 "thread: what one free core would give, less the cache and memory "
                 "contention of a shared machine); the scaling rows include the pool or "
                 "cluster start (start_seconds: a pool's every worker spawned and through "
                 "its initializer, timed inside the run; the cluster's start and imports)")
    notes.append(f"converged {res.texels_converged} of {res.texels_fitted}")
    sb = stages
    notes.append("one block of {} texels: read {:.3f} s, group {:.3f} s, pack {:.3f} s, "
                 "solver {:.3f} s (initial guess alone {:.3f} s), post {:.3f} s, write {:.3f} "
                 "s".format(min(n, 1024), sb["read"], sb["group"], sb["pack"], sb["solver"],
                            sb["initial_guess"], sb["post"], sb["write"]))
    return make_entry(
        "texels", "per-texel fitting, texels/s on one core and against workers",
        ratio=ratio, ratio_definition="seconds per texel, compiled block path / texel by "
        "texel with scipy least_squares and finite differences (<= 1: faster)",
        peer="scipy.optimize.least_squares (trf, 2-point) texel by texel",
        peer_status="present", target=">= 1000 texels/s on one core", met=bool(rate >= 1000),
        headline=head,
        figures={"texels": n, "samples_per_texel": N_SAMPLES, "channels": 3,
                 "texels_per_second": rate, "wall_seconds": wall,
                 "texels_per_cpu_second": cpu_rate, "cpu_seconds": cpu,
                 "peer_texels_per_second": 1 / peer_s, "peer_texels": n_peer,
                 "max_rel_diff_vs_fit": diff_same, "max_rel_diff_vs_scipy": diff_scipy,
                 "blocks": res.n_blocks, "stage_seconds": stages, "scaling": scaling},
        notes=notes)


def _texel(data: dict, t: int) -> dict:
    sl = slice(t * N_SAMPLES, (t + 1) * N_SAMPLES)
    return {"wi": data["wi"][sl], "wo": data["wo"][sl], "values": data["values"][sl],
            "sigma": data["sigma"][sl], "wavelengths": data["wavelengths"]}
