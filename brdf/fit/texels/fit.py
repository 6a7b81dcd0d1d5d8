"""Spatially varying materials fitted per texel, on dask: :func:`fit_texels`.

A texel is one unique sample position (x, y).  The flat texel range
``ix * ny + iy`` is cut into blocks of ``block`` texels; each block is one dask
task that reads its samples lazily (:mod:`brdf.fit.texels.sources`) and runs
:func:`brdf.fit.fit` on every texel.  The client process is the only writer of
the maps file (:mod:`brdf.fit.texels.maps`): it writes each block as soon as its task
finishes and marks it done *after* the data, so a crash or kill loses at most
the blocks in flight and a rerun skips the done blocks.

Schedulers (:mod:`brdf.fit.texels.dask`)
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
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..._checks import describe
from ...errors import BRDFValueError
from . import maps as _maps
from .dask import (
    SCHEDULERS,
    MissingDependencyError,
    check_scheduler,
    connect,
    require_dask,
    run_tasks,
)
from .sources import BlockSpec, open_texels

__all__ = ["fit_texels", "fit_block", "TexelRun", "MissingDependencyError", "SCHEDULERS",
           "require_dask", "connect"]


@dataclass
class TexelRun:
    """What a :func:`fit_texels` call did."""

    path: Path
    n_texels: int
    n_blocks: int
    blocks_run: int
    blocks_skipped: int
    texels_fitted: int
    texels_converged: int
    texels_failed: int
    seconds: float
    scheduler: str
    workers: int | None
    mcmc_texels: int = 0

    @property
    def texels_per_second(self) -> float:
        return self.texels_fitted / self.seconds if self.seconds > 0 else float("nan")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["path"] = str(self.path)
        d["texels_per_second"] = self.texels_per_second
        return d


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


def _open_or_create(output: Path, src, model: dict, labels, names, loss, options: dict,
                    block: int, resume: bool, overwrite: bool, mc: dict | None) -> None:
    want = {"model": model, "labels": labels, "block": block, "loss": str(loss),
            "options": options}
    if mc is not None:  # a rerun without mcmc= resumes the least squares and skips the MCMC
        want["mcmc"] = mc["record"]
    if output.exists() and not overwrite:
        if not resume:
            raise BRDFValueError(f"output {str(output)!r} exists; pass resume=True to continue "
                                 "it or overwrite=True to start again")
        meta = _maps.read_meta(output)
        diff = [k for k, v in want.items() if meta.get(k) != v]
        if meta["x"].shape != src.x.shape or not np.array_equal(meta["x"], src.x) or \
                meta["y"].shape != src.y.shape or not np.array_equal(meta["y"], src.y):
            diff.append("texel grid (x, y)")
        if diff:
            raise BRDFValueError(
                f"output {str(output)!r} holds maps of another run (different {', '.join(diff)}); "
                "use another output path or overwrite=True")
        return
    _maps.create(output, x=src.x, y=src.y, labels=labels, names=names, model=model, loss=loss,
                 options=options, source=src.description, block=block, has_data=src.has_data,
                 units=str(src.description.get("position_units", "1")), mcmc=mc)


def _jsonable_options(options: dict) -> dict:
    from ..._json import to_jsonable

    return json.loads(json.dumps(to_jsonable(dict(sorted(options.items())))))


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
        if block is None:
            from .batched import covers

            largest = MAX_BLOCK_COMPILED if covers(mdl, options) else MAX_BLOCK
            job.block = _auto_block(job.output, resume, overwrite, src, client, workers,
                                    largest)
        return _fit_all(job, run, client, t_start)
    finally:
        if client is not None and client is not scheduler:  # a client we opened
            client.close()


@dataclass
class _Job:
    """What a :func:`fit_texels` call fits: the texels, the model and the maps file."""

    output: Path
    src: Any  # TexelSource
    model_dict: dict
    labels: list[str]
    names: list[str]
    loss: str | None
    options: dict  # passed to brdf.fit.fit
    block: int
    mc: dict | None  # the MCMC plan (brdf.fit.texels.mcmc.plan_mcmc) or None


@dataclass
class _RunOptions:
    """How a :func:`fit_texels` call runs (the arguments of the same names)."""

    scheduler: Any
    workers: int | None
    resume: bool
    overwrite: bool
    progress: bool
    fsync: bool
    on_block: Callable[[int, int], None] | None


@dataclass
class _Counts:
    fitted: int = 0
    converged: int = 0
    failed: int = 0
    run: int = 0
    mcmc: int = 0


def _fit_all(job: _Job, run: _RunOptions, client, t_start: float) -> TexelRun:
    """The body of :func:`fit_texels` once the inputs are checked and the cluster reached."""
    _open_or_create(job.output, job.src, job.model_dict, job.labels, job.names, job.loss,
                    _jsonable_options(job.options), job.block, run.resume, run.overwrite,
                    job.mc)
    counts = _Counts()
    with _maps.MapsWriter(job.output, fsync=run.fsync) as writer:
        todo, n_todo = _todo_blocks(writer)
        name = _scheduler_name(client, run, n_todo)
        _fit_blocks(job, run, client, name, writer, todo, n_todo, counts)
        if job.mc is not None:
            _sample_texels(job, run, client, name, writer, counts)
    return TexelRun(job.output, job.src.n_texels, writer.n_blocks, counts.run,
                    writer.n_blocks - len(todo), counts.fitted, counts.converged,
                    counts.failed, time.perf_counter() - t_start, name,
                    run.workers if client is None else None, counts.mcmc)


def _todo_blocks(writer) -> tuple[list[int], int]:
    """The blocks still to fit and their texels with data; blocks without data are
    marked done on the way."""
    has = writer.has_data()
    todo = []
    for b in np.flatnonzero(~writer.done()):
        lo, hi = writer.block_range(int(b))
        if has[lo:hi].any():
            todo.append(int(b))
        else:
            writer.mark_done(int(b))
    return todo, int(sum(has[slice(*writer.block_range(b))].sum() for b in todo))


def _scheduler_name(client, run: _RunOptions, n_todo: int) -> str:
    if client is not None:
        return "distributed"
    if run.scheduler is None:  # a process pool costs seconds to start: worth it past ~64 fits
        many = n_todo >= 64 and (run.workers or os.cpu_count() or 1) > 1
        return "processes" if many else "synchronous"
    return run.scheduler


def _fit_blocks(job: _Job, run: _RunOptions, client, name: str, writer, todo: list[int],
                n_todo: int, counts: _Counts) -> None:
    """Fit the blocks ``todo``, writing each (and calling ``on_block``) as it finishes."""
    ny = job.src.y.size
    n_done = int(writer.done().sum())

    def specs() -> Iterable[tuple[int, BlockSpec]]:
        for b in todo:
            spec = job.src.spec(*writer.block_range(b))
            spec.meta = dict(spec.meta or {}, ny=ny)
            yield b, spec

    def finished(b: int, result: dict) -> None:
        nonlocal n_done
        writer.write_block(b, result)
        n_done += 1
        st = result["status"]
        ok = (st >= -1)
        counts.fitted += int(ok.sum())
        counts.converged += int(result["converged"][ok].astype(bool).sum())
        counts.failed += int(np.sum(st == _maps.FAILED))
        counts.run += 1
        bar.update(int(ok.sum() + np.sum(st == _maps.FAILED)))
        if run.on_block is not None:
            run.on_block(b, n_done)

    with _bar(run.progress, n_todo, "fit texels") as bar:
        run_tasks(client, name, run.workers, fit_block, specs(),
                  (job.model_dict, job.labels, job.options), finished, "fit-block")


def _sample_texels(job: _Job, run: _RunOptions, client, name: str, writer,
                   counts: _Counts) -> None:
    """The MCMC of the planned texels not yet sampled (:mod:`brdf.fit.texels.mcmc`)."""
    from .mcmc import sample_texel

    mc, ny = job.mc, job.src.y.size
    m_done = writer.mcmc_done()
    m_todo = [i for i in range(m_done.size) if not m_done[i]]

    def m_specs():
        for i in m_todo:
            ix, iy = (int(v) for v in mc["texels"][i])
            t = ix * ny + iy
            spec = job.src.spec(t, t + 1)
            spec.meta = dict(spec.meta or {}, ny=ny)
            yield i, spec

    def m_finished(i: int, result: dict) -> None:
        writer.write_mcmc(i, result)
        counts.mcmc += 1
        mbar.update(1)

    with _bar(run.progress, len(m_todo), "mcmc texels") as mbar:
        run_tasks(client, name, run.workers, sample_texel, m_specs(),
                  (job.model_dict, mc["labels"], mc["options"]), m_finished, "mcmc-texel")


def _bar(progress: bool, total: int, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="texel", desc=desc, disable=not progress, leave=False)


