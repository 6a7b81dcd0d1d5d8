"""How a :func:`brdf.fit.texels.fit_texels` call runs once its inputs are checked: the
maps file opened or created, the blocks still to fit sent to the scheduler and
written as they finish, then the MCMC of the chosen texels (:class:`TexelRun` says
what it did)."""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import BRDFValueError
from . import maps as _maps
from .schedulers import run_tasks
from .sources import BlockSpec

__all__ = ["TexelRun"]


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
    #: seconds the local process pool took to start (spawn, imports, kernels; 0 else)
    start_seconds: float = 0.0

    @property
    def texels_per_second(self) -> float:
        return self.texels_fitted / self.seconds if self.seconds > 0 else float("nan")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["path"] = str(self.path)
        d["texels_per_second"] = self.texels_per_second
        return d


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
                 units=str(src.description.get("position_units", "1")), mcmc=mc,
                 wavelengths=src.wavelengths)


def _jsonable_options(options: dict) -> dict:
    from ..._json import to_jsonable

    return json.loads(json.dumps(to_jsonable(dict(sorted(options.items())))))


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
    start: float = 0.0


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
                    run.workers if client is None else None, counts.mcmc,
                    counts.start)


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
    from .fit import fit_block  # the task body lives with fit_texels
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
        counts.start = run_tasks(client, name, run.workers, fit_block, specs(),
                                 (job.model_dict, job.labels, job.options), finished,
                                 "fit-block")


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
