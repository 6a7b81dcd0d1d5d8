"""Spatially varying materials fitted per texel, on dask: :func:`fit_texels`.

A texel is one unique sample position (x, y).  The flat texel range
``ix * ny + iy`` is cut into blocks of ``block`` texels; each block is one dask
task that reads its samples lazily (:mod:`brdf.fit.texels.sources`) and runs
:func:`brdf.fit.fit` on every texel.  The client process is the only writer of
the maps file (:mod:`brdf.fit.texels.maps`): it writes each block as soon as its task
finishes and marks it done *after* the data, so a crash or kill loses at most
the blocks in flight and a rerun skips the done blocks.

Schedulers (:mod:`brdf.fit.texels.schedulers`)
---------------------------------------
- ``"processes"``, ``"threads"`` or ``"synchronous"``: a local pool kept for the
  whole run (default: a process pool when there are 64 texels or more to fit, else
  synchronous, in this process); each block is written the moment it finishes;
- an address (``"tcp://host:8786"``) or a ``distributed.Client``: the tasks run on
  that cluster; :func:`distributed.as_completed` hands results back as they
  finish, with a bounded number of blocks in flight.

MCMC (:func:`brdf.fit.sample`) for a chosen subset of texels: :mod:`brdf.fit.texels.mcmc`.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..._checks import describe
from ...errors import BRDFValueError
from . import maps as _maps
from .run import TexelRun, _fit_all, _Job, _jsonable_options, _RunOptions
from .schedulers import (
    SCHEDULERS,
    MissingDependencyError,
    check_scheduler,
    connect,
    require_dask,
)
from .sources import BlockSpec, open_texels

__all__ = ["fit_texels", "fit_block", "TexelRun", "MissingDependencyError", "SCHEDULERS",
           "require_dask", "connect"]


def fit_block(spec: BlockSpec, model: dict, labels: list[str], options: dict) -> dict:
    """Fit every texel of one block (the body of a dask task).

    Models, layouts and losses covered by :mod:`brdf.fit.compiled` are fitted in one
    compiled call for the whole block (:mod:`brdf.fit.texels.batched`); any other
    texel by texel with :func:`brdf.fit.fit`.

    Returns
    -------
    dict
        Per-texel arrays ``params``, ``stderr`` (T, P), ``cost``, ``rmse``, ``status``,
        ``converged``, ``rank``, ``nfev``, ``fit_seconds`` (T,) and ``errors``
        (``[[ix, iy, message]]`` of texels whose fit raised).
    """
    from ..least_squares import fit
    from .batched import fit_block_compiled

    done = fit_block_compiled(spec, model, labels, options)  # one compiled call, or None
    if done is not None:
        return done
    n, p = spec.hi - spec.lo, len(labels)
    out = {k: np.full((n, p) if per else n, fill, dtype=dt)
           for k, (dt, fill, per) in _maps.FIELDS.items()}
    out["status"][:] = _maps.NO_DATA
    errors = []
    for k, data in spec.load():
        t0 = time.perf_counter()
        try:
            res = fit(model, data, **options)
            if list(res.labels) != list(labels):
                raise BRDFValueError(f"the texel's fit has parameters {res.labels}; the maps "
                                     f"hold {labels}")
        except Exception as exc:  # noqa: BLE001 - one bad texel must not end the run
            out["status"][k] = _maps.FAILED
            out["fit_seconds"][k] = time.perf_counter() - t0
            errors.append([int(x) for x in divmod(spec.lo + k, spec.meta.get("ny", 1))]
                          + [f"{type(exc).__name__}: {exc}"])
            continue
        out["params"][k] = res.theta
        out["stderr"][k] = np.sqrt(np.abs(np.diag(res.covariance)))
        out["cost"][k] = res.metrics["cost"]
        out["rmse"][k] = res.metrics["rmse"]
        out["status"][k] = res.status
        out["converged"][k] = res.converged
        out["rank"][k] = res.rank
        out["nfev"][k] = res.nfev
        out["fit_seconds"][k] = res.fit_seconds
    out["errors"] = errors
    return out


#: the largest default block (texels per task) of a texel-by-texel fit (~0.05 s a texel)
MAX_BLOCK = 64
#: the largest default block of the compiled block path (~1 ms a texel: ~1 s a task, so
#: the per-task cost of a pool or cluster, ~5-50 ms, stays under 10 %)
MAX_BLOCK_COMPILED = 1024


def _auto_block(output: Path, resume: bool, overwrite: bool, src, client, workers,
                largest: int = MAX_BLOCK) -> int:
    """The default block size (see :func:`fit_texels`)."""
    if output.exists() and resume and not overwrite:
        try:
            return int(_maps.read_meta(output)["block"])
        except Exception:  # noqa: BLE001 - not a maps file: the run reports it
            pass
    if client is not None:
        n_workers = max(1, sum(client.nthreads().values()))
    else:
        n_workers = workers or os.cpu_count() or 1
    n = max(1, int(np.sum(src.has_data)))
    return int(max(1, min(largest, -(-n // (4 * n_workers)))))


def _check_block(block: Any) -> int:
    if isinstance(block, bool) or not isinstance(block, int | np.integer) or block <= 0:
        raise BRDFValueError(f"block must be a positive number of texels per task; got "
                             f"{describe(block)}")
    return int(block)


def _labels_and_names(model, wavelengths, options: dict) -> tuple[list[str], list[str]]:
    from ..layout import Layout

    lay = Layout(model, None if wavelengths is None else np.asarray(wavelengths, float),
                 fixed=options.get("fixed"), spectral=options.get("spectral", "per_band"),
                 initial=options.get("initial"))
    names = []
    for e in lay.entries:
        names.extend([e.name] * e.size)
    return list(lay.labels), names


def fit_texels(
    model: Any,
    data: Any,
    output: str | os.PathLike,
    *,
    loss: str | None = None,
    block: int | None = None,
    scheduler: Any = None,
    workers: int | None = None,
    resume: bool = True,
    overwrite: bool = False,
    progress: bool = True,
    timeout: float = 10.0,
    fsync: bool = True,
    on_block: Callable[[int, int], None] | None = None,
    mcmc: Any = None,
    mcmc_options: dict | None = None,
    **fit_options: Any,
) -> TexelRun:
    """Fit ``model`` to every texel of a spatially varying dataset; write parameter maps.

    Parameters
    ----------
    model : str, dict or model
        As for :func:`brdf.fit.fit` (``"blinn_phong"``, ``"lambert+ggx"``, a dict).
    data : path, Dataset, dict or Table
        A measurement dataset with positions (texel = unique (x, y)) or a store
        table with ``x``, ``y`` axes (:func:`brdf.fit.texels.sources.open_texels`).
    output : path
        The maps file (:mod:`brdf.fit.texels.maps`); created atomically, then filled block
        by block.
    loss : str, optional
        As for :func:`brdf.fit.fit`.
    block : int, optional
        Texels per dask task (and per done mark).  Default: the block size of the
        output being resumed, else enough blocks for every worker to have four
        (``ceil(texels / (4 * workers))``, at most :data:`MAX_BLOCK_COMPILED` when
        the compiled block path covers the model and options, else :data:`MAX_BLOCK`),
        so that a 9-texel job on 2 workers runs on both.
    scheduler : {"processes", "threads", "synchronous"}, str address or Client, optional
        Default: dask's local process pool (``"processes"``) when there are 64 texels
        or more to fit and more than one CPU, else ``"synchronous"`` (a pool costs
        seconds to start).  An address such as ``"tcp://10.0.0.1:8786"`` or a
        ``distributed.Client`` runs the tasks on that cluster.  A process pool needs
        the calling script to guard its entry point (``if __name__ == "__main__":``).
    workers : int, optional
        Local pool size (default: the CPU count); with a cluster, ignored.
    resume : bool
        An existing output of the same run is continued (done blocks skipped).
    overwrite : bool
        Start a new output even if one exists.
    progress : bool
        tqdm progress bar over the texels.
    timeout : float
        Seconds to wait for a scheduler address to answer.
    fsync : bool
        fsync the maps file after each block (see :class:`brdf.fit.texels.maps.MapsWriter`).
    on_block : callable, optional
        ``on_block(block_index, n_done)`` after each block is written and marked done.
    mcmc : int or list of (ix, iy), optional
        Also sample the posterior (:func:`brdf.fit.sample`) of these texels (an int:
        that many texels spread evenly over those with data), after the least
        squares; results in the maps file's ``mcmc`` group (:mod:`brdf.fit.texels.mcmc`).
    mcmc_options : dict, optional
        Passed to :func:`brdf.fit.sample` (``max_steps``, ``n_walkers``, ``spectral``...).
    **fit_options
        Passed to :func:`brdf.fit.fit` (``fixed``, ``spectral``, ``init``, ``n_starts``,
        ...); ``measure_eval`` defaults to False and ``threads`` to 1.

    Returns
    -------
    TexelRun
        Counts, wall time and texels/s of this call; read the maps with
        :func:`brdf.fit.texels.maps.load_maps`.

    Raises
    ------
    BRDFValueError
        ``block <= 0``, data without positions, an output of another run, an
        unreachable scheduler.
    BRDFKeyError
        An unknown model name.
    MissingDependencyError
        dask (or distributed, for a cluster) is not installed.
    BRDFFileLockedError
        Another run held ``output`` for longer than the lock wait
        (:func:`brdf.fit.texels.maps.run_lock`; a shorter run is waited for, then
        resumed).

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> from brdf.fit.texels import fit_texels
    >>> from brdf.fit.texels.maps import load_maps
    >>> rng = np.random.default_rng(0)
    >>> wo = rng.normal(size=(40, 3)); wo[:, 2] = np.abs(wo[:, 2]) + 0.1
    >>> wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    >>> wi = np.tile([0.0, 0.0, 1.0], (80, 1)); wo = np.concatenate([wo, wo])
    >>> pos = np.repeat([[0.0, 0.0], [1.0, 0.0]], 40, axis=0)
    >>> vals = np.repeat([0.2, 0.6], 40) / np.pi
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "maps.h5"
    >>> run = fit_texels("lambert", {"wi": wi, "wo": wo, "values": vals, "positions": pos},
    ...                  out, scheduler="synchronous", progress=False)
    >>> np.round(load_maps(out).param("albedo")[:, 0], 6).tolist()
    [0.2, 0.6]
    """
    t_start = time.perf_counter()
    if block is not None:
        block = _check_block(block)
    check_scheduler(scheduler)
    require_dask()
    from ..least_squares import resolve_model

    mdl = resolve_model(model)
    src = open_texels(data)
    options = {"measure_eval": False, "threads": 1, **fit_options}
    if loss is not None:
        options["loss"] = loss
    labels, names = _labels_and_names(mdl, src.wavelengths, options)
    model_dict = json.loads(json.dumps(_jsonable_options(mdl.to_dict())))  # as stored
    mc = None
    if mcmc is not None:
        from .mcmc import plan_mcmc

        mc = plan_mcmc(mcmc, src, mdl, mcmc_options or {}, fit_options)
    client = None if scheduler is None or scheduler in SCHEDULERS else connect(scheduler,
                                                                               timeout)
    job = _Job(Path(output), src, model_dict, labels, names, loss, options, block or 0, mc)
    run = _RunOptions(scheduler, workers, resume, overwrite, progress, fsync, on_block)
    try:
        with _maps.run_lock(job.output):  # a second run into this file waits, then resumes
            if block is None:
                from .batched import covers

                largest = MAX_BLOCK_COMPILED if covers(mdl, options) else MAX_BLOCK
                job.block = _auto_block(job.output, resume, overwrite, src, client, workers,
                                        largest)
            return _fit_all(job, run, client, t_start)
    finally:
        if client is not None and client is not scheduler:  # a client we opened
            client.close()
