"""values (N, L) @ W (L, 3) in one pass over memory.

BLAS handles the skinny (L x 3) right-hand side poorly (it is memory-bound and
NumPy's matmul streams the data more than once); this kernel reads each
reflectance once and keeps the three sums in registers.  Summation order is the
plain left-to-right one (``fastmath=False``), so results equal ``values @ W`` to
rounding (tests check 1e-13 relative).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from brdf.jit import njit

__all__ = ["matmul_n3", "MIN_ELEMENTS"]

#: below this many input elements NumPy's matmul is used (no thread start-up cost)
MIN_ELEMENTS = 200_000


@njit(cache=True, fastmath=False, parallel=True)
def _kernel(values: np.ndarray, w: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    n, L = values.shape
    for i in prange(n):
        x = 0.0
        y = 0.0
        z = 0.0
        for j in range(L):
            r = values[i, j]
            x += r * w[j, 0]
            y += r * w[j, 1]
            z += r * w[j, 2]
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = z


def matmul_n3(values: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``values @ w`` for float64 ``values`` (..., L) and ``w`` (L, 3)."""
    if values.size < MIN_ELEMENTS or values.dtype != np.float64:
        return values @ w
    lead = values.shape[:-1]
    flat = np.ascontiguousarray(values.reshape(-1, values.shape[-1]))
    out = np.empty((flat.shape[0], 3))
    _kernel(flat, np.ascontiguousarray(w, dtype=np.float64), out)
    return out.reshape(*lead, 3)
