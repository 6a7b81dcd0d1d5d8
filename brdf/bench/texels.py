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
- **scaling**: texels/s of the synchronous scheduler, the local process pool (1 and 2
  workers) and a ``distributed.LocalCluster`` (2 workers, 1 thread each), wall time
  including the pool or cluster start.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from ._schema import make_entry

__all__ = ["measure", "synthetic_texels", "N_SAMPLES", "MODEL"]

N_SAMPLES = 114
WAVELENGTHS = np.array([450.0, 550.0, 650.0])
MODEL = "lambert+ggx"
FIT_MODEL = {"type": "sum", "components": [{"type": "lambert"},
                                           {"type": "ggx", "fresnel": "schlick"}]}


def synthetic_texels(nx: int, ny: int, seed: int = 0) -> tuple[dict, np.ndarray]:
    """(data dict with positions, truth (T, 7): albedo[3], alpha, f0[3]) of the module doc."""
    from .. import models
    from ..measure.truth import lobe_plan

    rng = np.random.default_rng(seed)
    wi, wo = lobe_plan(N_SAMPLES, 0.2, seed=seed)
    n = nx * ny
    truth = np.column_stack([rng.uniform(0.05, 0.8, (n, 3)),
                             np.exp(rng.uniform(np.log(0.05), np.log(0.5), n)),
                             rng.uniform(0.02, 0.08, (n, 3))])
    values = np.empty((n, N_SAMPLES, 3))
    for t in range(n):  # the ground truth, texel by texel (setup, not timed)
        m = models.create("lambert", albedo=truth[t, :3]) + models.create(
            "ggx", fresnel="schlick", alpha=truth[t, 3], f0=truth[t, 4:])
        values[t] = m.eval(wi, wo, wavelength=WAVELENGTHS)
    sigma = 0.01 * values + 1e-4
    noisy = values + sigma * rng.normal(size=values.shape)
    xs, ys = np.meshgrid(np.linspace(0.0, 1.0, nx), np.linspace(0.0, 1.0, ny), indexing="ij")
    pos = np.repeat(np.column_stack([xs.ravel(), ys.ravel()]), N_SAMPLES, axis=0)
    data = {"wi": np.tile(wi, (n, 1)), "wo": np.tile(wo, (n, 1)),
            "values": noisy.reshape(-1, 3), "sigma": sigma.reshape(-1, 3),
            "wavelengths": WAVELENGTHS, "positions": pos}
    return data, truth


def _subset(data: dict, n_texels: int) -> dict:
    k = n_texels * N_SAMPLES
    return {key: (v[:k] if key != "wavelengths" else v) for key, v in data.items()}


def _run(data: dict, folder: Path, name: str, **kw):
    from ..fit.texels import fit_texels, load_maps

    out = folder / f"{name}.h5"
    t0 = time.perf_counter()
    res = fit_texels(FIT_MODEL, data, out, progress=False, overwrite=True, **kw)
    wall = time.perf_counter() - t0
    return res, wall, load_maps(out)


def _params(maps) -> np.ndarray:
    """(T, P) parameter rows in the flat texel order of the maps."""
    p = np.asarray(maps.params)
    return p.reshape(-1, p.shape[-1])


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-12)))


def _scaling(data: dict, folder: Path, n_texels: int) -> list[dict]:
    rows = []
    configs = [("synchronous", 1, {"scheduler": "synchronous"}),
               ("processes", 1, {"scheduler": "processes", "workers": 1}),
               ("processes", 2, {"scheduler": "processes", "workers": 2})]
    for sched, workers, kw in configs:
        res, wall, _ = _run(data, folder, f"scale-{sched}-{workers}", **kw)
        rows.append({"scheduler": sched, "workers": workers, "texels": n_texels,
                     "blocks": res.n_blocks, "wall_seconds": wall,
                     "texels_per_second": n_texels / wall})
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        rows.append({"scheduler": "distributed", "workers": 2, "skipped": "no distributed"})
        return rows
    t0 = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        start = time.perf_counter() - t0
        res, wall, _ = _run(data, folder, "scale-distributed-2", scheduler=client)
    rows.append({"scheduler": "distributed LocalCluster", "workers": 2, "texels": n_texels,
                 "blocks": res.n_blocks, "wall_seconds": wall + start,
                 "cluster_start_seconds": start, "texels_per_second": n_texels / (wall + start),
                 "texels_per_second_after_start": n_texels / wall})
    return rows


def measure(quick: bool = False, progress: bool = False) -> dict:
    """Run the measurement of the module docstring and return its record."""
    from .. import fit
    from .._threads import numba_threads

    nx = 32 if quick else 64
    n = nx * nx
    n_peer = 8 if quick else 24
    data, _ = synthetic_texels(nx, nx)
    notes = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        small = _subset(data, 8)
        _run(small, folder, "warm", scheduler="synchronous")  # compile / load the kernels
        res, wall, maps = _run(data, folder, "block", scheduler="synchronous")
        rate = n / wall
        fitted = _params(maps)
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
        scaling = _scaling(_subset(data, min(n, 1024)), folder, min(n, 1024))
    ratio = (wall / n) / peer_s
    head = (f"{rate:.0f} texels/s on one core (Lambert + GGX, {N_SAMPLES} samples x 3 "
            f"channels, {fitted.shape[1]} parameters a texel) against {1 / peer_s:.1f} texels/s "
            f"texel by texel with scipy finite differences; maps equal to per-texel brdf.fit.fit "
            f"to {diff_same:.1e} relative, to the scipy path to {diff_scipy:.1e}")
    notes.append("texels/s = texels / wall time of fit_texels (reading, fitting, writing the "
                 "maps file); the scaling rows include the pool or cluster start")
    notes.append(f"converged {res.texels_converged} of {res.texels_fitted}")
    return make_entry(
        "texels", "per-texel fitting, texels/s on one core and against workers",
        ratio=ratio, ratio_definition="seconds per texel, compiled block path / texel by "
        "texel with scipy least_squares and finite differences (<= 1: faster)",
        peer="scipy.optimize.least_squares (trf, 2-point) texel by texel",
        peer_status="present", target=">= 1000 texels/s on one core", met=bool(rate >= 1000),
        headline=head,
        figures={"texels": n, "samples_per_texel": N_SAMPLES, "channels": 3,
                 "texels_per_second": rate, "wall_seconds": wall,
                 "peer_texels_per_second": 1 / peer_s, "peer_texels": n_peer,
                 "max_rel_diff_vs_fit": diff_same, "max_rel_diff_vs_scipy": diff_scipy,
                 "blocks": res.n_blocks, "scaling": scaling},
        notes=notes)


def _texel(data: dict, t: int) -> dict:
    sl = slice(t * N_SAMPLES, (t + 1) * N_SAMPLES)
    return {"wi": data["wi"][sl], "wo": data["wo"][sl], "values": data["values"][sl],
            "sigma": data["sigma"][sl], "wavelengths": data["wavelengths"]}
