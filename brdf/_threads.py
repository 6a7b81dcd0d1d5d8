"""numba's thread count for a block of work, restored afterwards."""

from __future__ import annotations

import contextlib

__all__ = ["numba_threads", "auto_threads"]


@contextlib.contextmanager
def numba_threads(n: int | None):
    """Temporarily run numba kernels on ``n`` threads (``None``: leave the setting alone).

    The count is clamped to [1, NUMBA_NUM_THREADS].
    """
    if n is None:
        yield
        return
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(max(1, min(int(n), numba.config.NUMBA_NUM_THREADS)))
    try:
        yield
    finally:
        numba.set_num_threads(old)


def auto_threads(threads: int | None, n_values: int) -> int | None:
    """The thread count of a fit or a chain over ``n_values`` values: ``threads`` when given,
    else 1 below 2e5 values and None (numba's setting) above.

    The models' compiled kernels are numba ``parallel=True``.  On small problems the
    fork/join of each call dominates: measured here (2 cores, loaded machine) a GGX
    eval of 400 samples took 10-20 ms with 2 threads and 0.04 ms with one.  A fit
    makes hundreds of small calls, so below ~2e5 values it runs single-threaded.
    """
    if threads is not None:
        return threads
    return 1 if n_values < 200_000 else None
