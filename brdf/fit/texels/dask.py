"""The dask engine of :mod:`brdf.fit.texels`: local pools, distributed clusters, dask checks.

- :func:`run_tasks` runs ``fn(spec, *args)`` for every ``(id, spec)`` and calls
  ``finished(id, result)`` in the calling process as each task completes;
- local schedulers (``"processes"``, ``"threads"``, ``"synchronous"``): batches of
  ``dask.delayed`` tasks through :func:`dask.compute` on one pool kept for the run,
  with a dask ``posttask`` callback (it runs in the calling thread) that hands each
  result over the moment its task finishes;
- a ``distributed.Client``: futures with :func:`distributed.as_completed` and a
  bounded number in flight (twice the cluster's threads).
"""

from __future__ import annotations

import contextlib
import os
import time
import uuid
from typing import Any

from ..._checks import describe
from ...errors import BRDFError, BRDFTypeError, BRDFValueError

__all__ = ["SCHEDULERS", "EXTRA", "MissingDependencyError", "require_dask", "connect",
           "check_scheduler", "run_tasks"]

SCHEDULERS = ("processes", "threads", "synchronous")
EXTRA = "dask[array,distributed]"


class MissingDependencyError(BRDFError, ImportError):
    """An optional dependency (dask, distributed) is not installed."""


def require_dask(distributed: bool = False):
    """Import dask (and distributed); a clear error naming the extra when missing."""
    try:
        import dask

        if distributed:
            import distributed as _d  # noqa: F401
    except ImportError as exc:
        what = "dask.distributed" if distributed else "dask"
        raise MissingDependencyError(
            f"per-texel fitting needs {what} ({exc}); install it with "
            f"`python3 -m pip install '{EXTRA}'`") from exc
    return dask


def connect(address: Any, timeout: float = 10.0):
    """A ``distributed.Client`` for ``address`` (or ``address`` itself when it is one).

    Raises
    ------
    BRDFValueError
        When no scheduler answers at ``address`` within ``timeout`` seconds.
    """
    require_dask(distributed=True)
    import distributed

    if isinstance(address, distributed.Client):
        return address
    try:
        return distributed.Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise BRDFValueError(
            f"scheduler {address!r}: no dask scheduler answered within {timeout:g} s ({exc}); "
            "give the address of a running `dask scheduler` (tcp://host:8786) or leave "
            "scheduler unset for the local process pool") from exc


def check_scheduler(scheduler: Any) -> None:
    if scheduler is None or hasattr(scheduler, "submit"):
        return
    if not isinstance(scheduler, str):
        raise BRDFTypeError(f"scheduler must be one of {SCHEDULERS}, an address or a "
                            f"distributed.Client; got {describe(scheduler)}")
    if scheduler not in SCHEDULERS and ":" not in scheduler:
        raise BRDFValueError(f"scheduler must be one of {SCHEDULERS} or a scheduler address "
                             f"such as 'tcp://host:8786'; got {scheduler!r}")


def run_tasks(client, name, workers, fn, items, args, finished, prefix) -> None:
    if client is None:
        _run_local(fn, items, args, finished, name, workers, prefix)
    else:
        with client.as_current():  # as_completed looks the client up
            _run_distributed(client, fn, items, args, finished, prefix)


@contextlib.contextmanager
def _pool(name: str, workers: int | None):
    from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

    if name == "synchronous":
        yield None
        return
    n = workers or os.cpu_count() or 1
    if name == "threads":
        pool = ThreadPoolExecutor(n)
    else:
        import multiprocessing

        pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn"))
    try:
        yield pool
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_local(fn, specs, args, finished, name: str, workers: int | None, prefix: str) -> None:
    """Batches of blocks through dask's local scheduler; each written when it finishes."""
    import dask
    from dask.callbacks import Callback

    keys: dict[str, int] = {}
    token = uuid.uuid4().hex[:12]  # dask callbacks are process-wide: keys unique to this run

    def posttask(key, result, dsk, state, worker_id):  # runs in the calling thread
        if key in keys:
            finished(keys.pop(key), result)

    n = workers or os.cpu_count() or 1
    batch = max(32 * n, 64)  # blocks per dask.compute: few barriers, results written as they come
    with _pool(name, workers) as pool, Callback(posttask=posttask):
        it = iter(specs)
        while True:
            tasks = []
            for b, spec in it:
                key = f"{prefix}-{token}-{b}"
                keys[key] = b
                tasks.append(dask.delayed(fn, pure=False)(spec, *args, dask_key_name=key))
                if len(tasks) >= batch:
                    break
            if not tasks:
                return
            kw = {} if pool is None else {"pool": pool, "num_workers": n}
            dask.compute(*tasks, scheduler=name, **kw)


def _run_distributed(client, fn, specs, args, finished, prefix: str) -> None:
    """Futures on a distributed cluster, collected with ``as_completed``, bounded in flight."""
    from distributed import as_completed

    nthreads = sum(client.nthreads().values()) or 1
    window = max(2 * nthreads, 4)
    it = iter(specs)
    inflight: dict[Any, int] = {}

    def submit_next() -> bool:
        for b, spec in it:
            fut = client.submit(fn, spec, *args, key=f"{prefix}-{b}-{time.time_ns()}",
                                pure=False)
            inflight[fut] = b
            return True
        return False

    for _ in range(window):
        if not submit_next():
            break
    if not inflight:
        return
    ac = as_completed(list(inflight))
    try:
        for fut in ac:
            b = inflight.pop(fut)
            result = fut.result()  # a task's error is raised here
            fut.release()
            finished(b, result)
            if submit_next():
                ac.add(list(inflight)[-1])
    finally:
        for fut in list(inflight):
            fut.cancel()
