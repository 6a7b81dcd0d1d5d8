"""The dask engine of :mod:`brdf.fit.texels`: local pools, distributed clusters, dask checks.

- :func:`run_tasks` runs ``fn(spec, *args)`` for every ``(id, spec)`` and calls
  ``finished(id, result)`` in the calling process as each task completes;
- local schedulers (``"processes"``, ``"threads"``, ``"synchronous"``): the tasks on
  one :mod:`concurrent.futures` pool kept for the run (its workers import the fitting
  code once, as the pool starts), twice the workers in flight, each result handed
  over in the calling process the moment its task finishes; ``"synchronous"`` runs
  them in this process;
- a ``distributed.Client``: futures with :func:`distributed.as_completed` and a
  bounded number in flight (twice the cluster's threads).
"""

from __future__ import annotations

import contextlib
import os
import time
from typing import Any

from ..._checks import describe
from ...errors import BRDFError, BRDFTypeError, BRDFValueError

__all__ = ["SCHEDULERS", "EXTRA", "MissingDependencyError", "require_dask", "connect",
           "check_scheduler", "run_tasks", "warm_worker"]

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
    client = distributed.Client.__new__(distributed.Client)
    try:
        try:
            client.__init__(address, timeout=timeout, set_as_default=False)
        except BaseException:
            _abandon(client)
            raise
        return client
    except (OSError, TimeoutError, ValueError) as exc:
        raise BRDFValueError(
            f"scheduler {address!r}: no dask scheduler answered within {timeout:g} s "
            f"({str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__}); "
            "give the address of a running `dask scheduler` (tcp://host:8786) or leave "
            "scheduler unset for the local process pool") from exc
    except (MemoryError, TypeError, KeyError, IndexError, EOFError) as exc:
        # something answered, but not in dask's protocol: its bytes read as frame
        # lengths give "Unable to allocate 3.07 EiB" (a server replying "HTTP/1.1 400")
        raise BRDFValueError(
            f"scheduler {address!r} answered, but not as a dask scheduler "
            f"({type(exc).__name__}); give the address of a running `dask scheduler` "
            "(tcp://host:8786)") from exc


def _abandon(client) -> None:
    """Stop a ``Client`` whose constructor failed, so that its ``__del__`` does not try to
    close a connection that never opened (a second timeout and a traceback at exit)."""
    import contextlib

    with contextlib.suppress(Exception):
        client._loop_runner.stop()
    with contextlib.suppress(Exception):
        client.status = "closed"


def check_scheduler(scheduler: Any) -> None:
    if scheduler is None or hasattr(scheduler, "submit"):
        return
    if not isinstance(scheduler, str):
        raise BRDFTypeError(f"scheduler must be one of {SCHEDULERS}, an address or a "
                            f"distributed.Client; got {describe(scheduler)}")
    if scheduler not in SCHEDULERS and ":" not in scheduler:
        raise BRDFValueError(f"scheduler must be one of {SCHEDULERS} or a scheduler address "
                             f"such as 'tcp://host:8786'; got {scheduler!r}")


def run_tasks(client, name, workers, fn, items, args, finished, prefix) -> float:
    """Run the tasks (see the module doc); returns the seconds the local process pool
    took to start (every worker spawned and through its initializer; 0 otherwise)."""
    if client is None:
        return _run_local(fn, items, args, finished, name, workers, prefix)
    with client.as_current():  # as_completed looks the client up
        _run_distributed(client, fn, items, args, finished, prefix)
    return 0.0


_BARRIER = None  # a worker's copy of its pool's start barrier (set by warm_worker)


def warm_worker(barrier=None) -> None:
    """Pool initializer: import the fitting code and run one tiny Lambert + GGX block
    fit (checks, layout, the compiled solver loaded from numba's cache, the standard
    errors) once per worker process, while the pool starts, rather than inside its
    first task.

    The workers start together: on a cold cache the first compiles the kernels while
    the others wait (:func:`brdf._jit.compiling_alone`), then load them from the cache
    instead of compiling the same code each; the cache is safe for concurrent
    processes either way (:mod:`brdf._kernel_cache`)."""
    import numpy as np

    from ..._jit import compiling_alone
    from ..least_squares import resolve_model
    from .fit import _labels_and_names, fit_block
    from .sources import open_texels

    global _BARRIER
    _BARRIER = barrier
    rng = np.random.default_rng(0)
    wo = np.abs(rng.normal(size=(12, 3))) + 0.2
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    data = {"wi": np.tile([0.0, 0.0, 1.0], (12, 1)), "wo": wo,
            "values": np.full((12, 3), 0.1), "sigma": np.full((12, 3), 0.01),
            "wavelengths": np.array([450.0, 550.0, 650.0]), "positions": np.zeros((12, 2))}
    model = {"type": "sum", "components": [{"type": "lambert"},
                                           {"type": "ggx", "fresnel": "schlick"}]}
    options = {"measure_eval": False, "threads": 1}
    spec = open_texels(data).spec(0, 1)
    spec.meta = dict(spec.meta, ny=1)
    labels, _ = _labels_and_names(resolve_model(model), data["wavelengths"], options)
    with compiling_alone():
        fit_block(spec, model, labels, options)


def _ready(timeout: float) -> int:
    """A start task: returns once every worker of the pool runs one (the barrier)."""
    import threading

    if _BARRIER is not None:
        try:
            _BARRIER.wait(timeout)
        except threading.BrokenBarrierError:  # a worker late: start anyway
            pass
    return os.getpid()


@contextlib.contextmanager
def _pool(name: str, workers: int | None):
    """``(pool, start seconds)``: ``None`` for synchronous; a process pool is started
    (every worker spawned and through :func:`warm_worker`) before it is handed over."""
    from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

    if name == "synchronous":
        yield None, 0.0
        return
    n = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    if name == "threads":
        pool = ThreadPoolExecutor(n)
    else:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        pool = ProcessPoolExecutor(n, mp_context=ctx, initializer=warm_worker,
                                   initargs=(ctx.Barrier(n),))
    try:
        if name != "threads":
            for fut in [pool.submit(_ready, 120.0) for _ in range(n)]:
                fut.result()
        yield pool, time.perf_counter() - t0
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_local(fn, specs, args, finished, name: str, workers: int | None,
               prefix: str) -> float:
    """Blocks on one local pool kept for the run (in this process when synchronous),
    at most two a worker in flight; each is handed to ``finished`` as it completes.
    Returns the pool's start seconds.

    The tasks go straight to the pool (:mod:`concurrent.futures`): dask's local
    scheduler would add a graph walk over every block's arrays (~10 ms a block on the
    ``texels`` benchmark) and a barrier per batch, and brings nothing for
    independent tasks.
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    with _pool(name, workers) as (pool, start):
        if pool is None:
            for b, spec in specs:
                finished(b, fn(spec, *args))
            return start
        window = 2 * (workers or os.cpu_count() or 1)
        it = iter(specs)
        inflight: dict[Any, int] = {}
        try:
            while True:
                for b, spec in it:
                    inflight[pool.submit(fn, spec, *args)] = b
                    if len(inflight) >= window:
                        break
                if not inflight:
                    return start
                done, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                for fut in done:
                    finished(inflight.pop(fut), fut.result())  # a task's error is raised here
        finally:
            for fut in inflight:
                fut.cancel()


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
