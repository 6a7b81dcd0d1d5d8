"""Input validation shared by every module.

Each helper raises a :mod:`brdf.errors` exception whose message names the
argument, shows (a summary of) the value received and says what was expected.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._jit import njit
from .errors import BRDFTypeError, BRDFValueError

__all__ = [
    "describe",
    "as_float_array",
    "as_directions",
    "check_finite",
    "check_in_range",
    "check_strictly_increasing",
    "check_nanometres",
    "WAVELENGTH_RANGE_NM",
]

#: wavelengths the toolkit accepts (nm): UV to short-wave infrared.  Values outside
#: are almost always another unit (0.55 µm, 5.5e-7 m, 18182 cm^-1).
WAVELENGTH_RANGE_NM = (200.0, 3000.0)


def did_you_mean(word: Any, choices, n: int = 3, cutoff: float = 0.6,
                 ignore_case: bool = False) -> str:
    """``"did you mean 'ggx'?"`` for the closest of ``choices`` to ``word``, or ``""``.

    At most ``n`` names whose :func:`difflib.get_close_matches` ratio is >= ``cutoff``
    (in [0, 1]); ``ignore_case`` compares lower-cased names and suggests them as spelt in
    ``choices``.  The one "did you mean" of brdf and spectra.

    Examples
    --------
    >>> did_you_mean("lambrt", ["lambert", "ggx"])
    "did you mean 'lambert'?"
    """
    import difflib

    choices = [str(c) for c in choices]
    spelt = {c.lower() if ignore_case else c: c for c in choices}
    key = str(word).lower() if ignore_case else str(word)
    near = [spelt[c] for c in difflib.get_close_matches(key, list(spelt), n=n, cutoff=cutoff)]
    return f"did you mean {' or '.join(repr(x) for x in near)}?" if near else ""


def describe(value: Any, limit: int = 60) -> str:
    """A short, readable rendering of ``value`` for error messages."""
    if isinstance(value, np.ndarray):
        if value.size <= 6:
            text = np.array2string(value, separator=", ", threshold=6)
        else:
            text = f"array of shape {value.shape} and dtype {value.dtype}"
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def as_float_array(value: Any, name: str, *, dtype=np.float64, finite: bool = True) -> np.ndarray:
    """Convert ``value`` to a float array; reject non-numeric and (optionally) NaN/Inf."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise BRDFTypeError(
            f"{name} must be numeric (array-like of floats); got {describe(value)}"
        ) from exc
    if finite:
        check_finite(arr, name)
    return arr


def check_finite(arr: np.ndarray, name: str) -> None:
    """Raise when ``arr`` holds NaN or Inf, naming the first offending index."""
    bad = ~np.isfinite(arr)
    if bad.any():
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        index = first[0] if len(first) == 1 else first
        raise BRDFValueError(
            f"{name} must be finite; found {int(bad.sum())} NaN/Inf value(s), "
            f"the first at index {index} ({arr[first]!r})"
        )


@njit(cache=True, error_model="numpy")
def _all_unit(w, tol):  # pragma: no cover - compiled
    """True when every row of ``w`` (N, 3) is finite and |w|² is within ``tol`` of 1.

    One fused pass, 1024 rows at a time, that stops after the first chunk with a bad
    row (the numpy checks below make several passes); on False the caller runs them
    to build the error message.  Inside a chunk the good rows are counted without a
    branch, from a view indexed from 0, so LLVM vectorises the loop.
    """
    u = w.reshape(-1)
    n_rows = w.shape[0]
    for start in range(0, n_rows, 1024):
        m = min(1024, n_rows - start)
        c = u[3 * start:3 * (start + m)]
        good = 0
        for n in range(m):
            d = c[3 * n] * c[3 * n] + c[3 * n + 1] * c[3 * n + 1] + c[3 * n + 2] * c[3 * n + 2]
            good += abs(d - 1.0) <= tol  # False for NaN / Inf
        if good != m:
            return False
    return True


#: below this many vectors the numpy checks are cheaper than a compiled call
_FAST_MIN_VECTORS = 4096
#: |w|² must be within this of 1 (float64 / float32 directions)
UNIT_TOL64, UNIT_TOL32 = 2e-6, 1e-4


def fast_directions(value: Any, dtype) -> bool:
    """Whether ``value`` takes the compiled unit check of :func:`as_directions`: a
    C-contiguous ``dtype`` array of shape (..., 3) with at least 4096 vectors."""
    return (isinstance(value, np.ndarray) and value.dtype == dtype and value.ndim >= 2
            and value.shape[-1] == 3 and value.flags.c_contiguous
            and value.size >= 3 * _FAST_MIN_VECTORS)


def as_directions(value: Any, name: str, *, dtype=np.float64) -> np.ndarray:
    """Validate unit direction vectors: shape (..., 3), finite, non-zero.

    Returns the array as given in shape (..., 3).  The vectors are *not*
    renormalised; a vector whose length is further than 1e-6 from 1 (1e-4 in
    float32: |w|² within 2e-6, resp. 1e-4, of 1) is rejected so that a silent error
    in the caller's frame never reaches a model.
    """
    tol = UNIT_TOL64 if np.dtype(dtype) == np.float64 else UNIT_TOL32
    if fast_directions(value, dtype) and _all_unit(value.reshape(-1, 3), tol):
        return value
    arr = as_float_array(value, name, dtype=dtype)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise BRDFValueError(
            f"{name} must have shape (..., 3) (unit vectors, last axis x, y, z); "
            f"got shape {arr.shape}"
        )
    norm2 = np.einsum("...i,...i->...", arr, arr)
    bad = np.abs(norm2 - 1.0) > tol
    if np.any(bad):
        first = tuple(int(i) for i in np.argwhere(np.atleast_1d(bad))[0])
        vec = np.atleast_2d(arr)[first] if arr.ndim > 1 else arr
        raise BRDFValueError(
            f"{name} must hold unit vectors; {int(np.sum(bad))} vector(s) have |w| != 1, "
            f"the first is {describe(np.asarray(vec))} "
            f"(|w| = {float(np.sqrt(np.sum(vec * vec))):.6g})"
        )
    return arr


def check_in_range(
    value: Any,
    name: str,
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> None:
    """Raise unless every element of ``value`` lies in the interval [lo, hi]."""
    arr = np.asarray(value, dtype=float)
    bad = np.zeros(arr.shape, dtype=bool)
    if lo is not None:
        bad |= (arr <= lo) if lo_open else (arr < lo)
    if hi is not None:
        bad |= (arr >= hi) if hi_open else (arr > hi)
    bad |= np.isnan(arr)
    if np.any(bad):
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        interval = f"{left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"
        worst = arr[bad].ravel()[0] if arr.ndim else float(arr)
        raise BRDFValueError(f"{name} must lie in {interval}; got {describe(worst)}")


def check_strictly_increasing(arr: np.ndarray, name: str) -> None:
    """Raise unless a 1-D array is strictly increasing (no duplicates)."""
    if arr.ndim != 1:
        raise BRDFValueError(f"{name} must be one-dimensional; got shape {arr.shape}")
    step = np.diff(arr)
    if np.any(step <= 0):
        i = int(np.argmax(step <= 0))
        kind = "duplicate" if step[i] == 0 else "decreasing"
        raise BRDFValueError(
            f"{name} must be strictly increasing; {kind} values at index {i}, {i + 1}: "
            f"{arr[i]!r}, {arr[i + 1]!r}"
        )


def check_nanometres(wl: Any, name: str) -> None:
    """Raise unless every finite wavelength lies in 200-3000 nm (a unit trap guard).

    Examples
    --------
    >>> try:
    ...     check_nanometres([0.45, 0.55], "wl")
    ... except ValueError as exc:
    ...     print(exc)
    wl must be in nanometres, within [200, 3000] nm; got 0.45 (micrometres? multiply by 1000)
    """
    arr = np.asarray(wl, dtype=float)
    lo, hi = WAVELENGTH_RANGE_NM
    bad = (arr < lo) | (arr > hi)
    if np.any(bad):
        v = float(arr[bad].ravel()[0])
        hint = (" (micrometres? multiply by 1000)" if 0.2 <= v <= 3.0
                else " (metres? multiply by 1e9)" if 2e-7 <= v <= 3e-6 else "")
        raise BRDFValueError(
            f"{name} must be in nanometres, within [{lo:g}, {hi:g}] nm; got {v!r}{hint}")
