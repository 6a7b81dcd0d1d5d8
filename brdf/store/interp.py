"""The one multilinear interpolation routine of the store.

Two stages:

1. :func:`axis_weights` turns query coordinates on one axis into the lower and
   upper sample indices and the weight of the upper one, vectorised with numpy
   (a uniform-grid fast path, ``searchsorted`` otherwise; periodic axes wrap
   from the last sample to the first + 2π).
2. :func:`gather` runs one compiled (numba) kernel that visits the 2^D corners
   of each query's cell and accumulates all channels, which are contiguous in
   memory because the channel (wavelength) axis is the last, C-ordered axis.

:func:`interpolate` (used by ``Table.eval`` on in-memory tables) fuses both
stages in one compiled pass with the same rules (``_locate`` is the scalar twin
of :func:`axis_weights`; a test checks they agree); for many queries of a large
table it first counting-sorts the queries by cell so that the corner reads of
neighbouring queries share cache lines.  Coordinate conversion stays in numpy
(:mod:`brdf.geometry`): numpy's vectorised atan2/hypot measured faster than
scalar libm calls inside the kernel.

Out-of-range policy (non-periodic axes): ``bounds="clamp"`` (default) uses the
nearest end sample (constant extension); ``bounds="raise"`` raises a
:class:`~brdf.errors.BRDFValueError` naming the axis, the value and the stored
range.  Periodic axes are never out of range.
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from ..errors import BRDFValueError
from .axes import Axis

__all__ = ["axis_weights", "gather", "interpolate", "BOUNDS"]

BOUNDS = ("clamp", "raise")
_TWO_PI = 2.0 * np.pi
# Tolerance (radians / axis units, relative to the span) for the "raise" policy, so a
# query exactly on an end sample that went through a trig round trip is not rejected.
_EDGE_TOL = 1e-9


def _grid(axis: Axis) -> tuple[np.ndarray, int, float | None]:
    """The (possibly wrap-extended) grid, its number of cells and its uniform step."""
    v = axis.values
    grid = np.append(v, v[0] + _TWO_PI) if axis.periodic else v
    d = np.diff(grid)
    h = float(d[0])
    uniform = bool(np.all(np.abs(d - h) <= 1e-9 * h))
    return grid, grid.size - 1, (h if uniform else None)


def axis_weights(axis: Axis, c: np.ndarray, bounds: str = "clamp"):
    """Lower index, upper index and upper weight of coordinates ``c`` on ``axis``.

    Parameters
    ----------
    axis : Axis
    c : ndarray, shape (N,)
        Query coordinates in the axis units (finite).
    bounds : {"clamp", "raise"}
        Out-of-range policy of a non-periodic axis (see the module docstring).

    Returns
    -------
    i0, i1 : ndarray of int64, shape (N,)
    w : ndarray of float64, shape (N,)
        The interpolated value is ``(1 - w) * f[i0] + w * f[i1]``.

    Raises
    ------
    BRDFValueError
        ``bounds="raise"`` and a coordinate outside the stored range.
    """
    c = np.asarray(c, dtype=np.float64)
    n = len(axis)
    if n == 1:
        i0 = np.zeros(c.shape, dtype=np.int64)
        return i0, i0, np.zeros(c.shape)
    v = axis.values
    if axis.periodic:
        c = v[0] + np.mod(c - v[0], _TWO_PI)
    elif bounds == "raise":
        tol = _EDGE_TOL * max(1.0, float(v[-1] - v[0]))
        bad = (c < v[0] - tol) | (c > v[-1] + tol)
        if np.any(bad):
            first = int(np.argmax(bad))
            raise BRDFValueError(
                f"query coordinate {axis.name} = {float(c[first])!r} (query {first}) lies outside "
                f"the stored range [{float(v[0])!r}, {float(v[-1])!r}] {axis.units}; "
                f"{int(bad.sum())} queries are out of range (use bounds='clamp' to clamp)"
            )
    elif bounds != "clamp":
        raise BRDFValueError(f"bounds must be one of {BOUNDS}; got {bounds!r}")
    grid, ncell, h = _grid(axis)
    if h is not None:
        t = (c - grid[0]) * (1.0 / h)
        np.clip(t, 0.0, float(ncell), out=t)
        i0 = t.astype(np.int64)
        np.minimum(i0, ncell - 1, out=i0)
        w = t - i0
    else:
        i0 = np.searchsorted(grid, c, side="right") - 1
        np.clip(i0, 0, ncell - 1, out=i0)
        w = (c - grid[i0]) / np.diff(grid)[i0]
        np.clip(w, 0.0, 1.0, out=w)
    i1 = i0 + 1
    if axis.periodic:
        i1[i1 == n] = 0
    return i0, i1, w


@njit(cache=True, fastmath=False)
def _gather_kernel(vals, off0, off1, w, nch, out):  # pragma: no cover - compiled
    ndim, nq = off0.shape
    ncorner = 1 << ndim
    for q in range(nq):
        for corner in range(ncorner):
            wt = 1.0
            off = 0
            for d in range(ndim):
                if (corner >> d) & 1:
                    wt *= w[d, q]
                    off += off1[d, q]
                else:
                    wt *= 1.0 - w[d, q]
                    off += off0[d, q]
            if wt != 0.0:
                for k in range(nch):
                    out[q, k] += wt * vals[off + k]
    return out


def gather(values: np.ndarray, weights: list, nch: int) -> np.ndarray:
    """Multilinear combination of the corner samples of every query.

    Parameters
    ----------
    values : ndarray, C-contiguous, float32 or float64
        The samples; its first ``len(weights)`` axes are interpolated, the
        remaining trailing axes (product ``nch``) are channels returned whole.
    weights : list of (i0, i1, w)
        One :func:`axis_weights` triple per interpolated axis, in axis order.
    nch : int
        Number of channels (product of the trailing axes; 1 if none).

    Returns
    -------
    ndarray, shape (N, nch), float64
    """
    vals = np.ascontiguousarray(values)
    if vals.dtype not in (np.float32, np.float64):
        vals = vals.astype(np.float64)
    strides = [s // vals.itemsize for s in vals.strides[: len(weights)]]
    nq = weights[0][0].size if weights else 1
    ndim = len(weights)
    off0 = np.empty((ndim, nq), dtype=np.int64)
    off1 = np.empty((ndim, nq), dtype=np.int64)
    wts = np.empty((ndim, nq), dtype=np.float64)
    for d, ((i0, i1, w), s) in enumerate(zip(weights, strides, strict=True)):
        np.multiply(i0, s, out=off0[d])
        np.multiply(i1, s, out=off1[d])
        wts[d] = w
    out = np.zeros((nq, nch), dtype=np.float64)
    return _gather_kernel(vals.reshape(-1), off0, off1, wts, nch, out)


def _pack_axes(axes: list[Axis]):
    """Per-axis parameters of the fused kernel (grids concatenated)."""
    d = len(axes)
    lo = np.zeros(d)
    inv_h = np.zeros(d)
    ncell = np.zeros(d, dtype=np.int64)
    nsamp = np.zeros(d, dtype=np.int64)
    periodic = np.zeros(d, dtype=np.bool_)
    gstart = np.zeros(d, dtype=np.int64)
    grids = []
    pos = 0
    for k, a in enumerate(axes):
        nsamp[k] = len(a)
        periodic[k] = a.periodic
        lo[k] = a.values[0]
        if len(a) > 1:
            grid, nc, h = _grid(a)
        else:
            grid, nc, h = a.values, 0, None
        ncell[k] = nc
        inv_h[k] = 0.0 if h is None else 1.0 / h
        gstart[k] = pos
        grids.append(grid)
        pos += grid.size
    return lo, inv_h, ncell, nsamp, periodic, np.concatenate(grids), gstart


@njit(cache=True, fastmath=False)
def _locate(c, lo, inv_h, nc, ns, per, grids, g0):  # pragma: no cover - compiled
    """(i0, i1, w) of one coordinate on one axis (same rules as :func:`axis_weights`)."""
    if ns == 1:
        return 0, 0, 0.0
    if per:
        # azimuths arrive within one turn of the grid: one shift by 2pi gives the same
        # bits as numpy's floored modulo (fmod is exact, then one signed correction)
        # and is much cheaper; anything further out takes the modulo
        two_pi = 2.0 * np.pi
        t = c - lo
        if t < 0.0:
            t += two_pi
        elif t >= two_pi:
            t -= two_pi
        if t < 0.0 or t >= two_pi:
            t = (c - lo) % two_pi
        c = lo + t
    if inv_h > 0.0:
        t = (c - lo) * inv_h
        if t < 0.0:
            t = 0.0
        elif t > nc:
            t = float(nc)
        i0 = int(t)
        if i0 > nc - 1:
            i0 = nc - 1
        w = t - i0
    else:
        a = 0
        b = nc  # bisection: grids[g0 + a] <= c < grids[g0 + b]
        while b - a > 1:
            m = (a + b) >> 1
            if grids[g0 + m] <= c:
                a = m
            else:
                b = m
        i0 = a
        w = (c - grids[g0 + i0]) / (grids[g0 + i0 + 1] - grids[g0 + i0])
        if w < 0.0:
            w = 0.0
        elif w > 1.0:
            w = 1.0
    i1 = i0 + 1
    if per and i1 == ns:
        i1 = 0
    return i0, i1, w


@njit(cache=True, fastmath=False)
def _locality_order(coords, lo, inv_h, ncell, nsamp, periodic, grids, gstart):  # pragma: no cover
    """A stable counting sort of the queries by the cell of their two outermost axes.

    Visiting queries in this order makes the corner reads of neighbouring queries
    fall in the same few kilobytes of the table, which matters once the table is
    larger than the caches (random order: one DRAM miss per corner row).
    Returns the order and the coordinates moved into it, (D, N).
    """
    nq = coords.shape[1]
    n1 = nsamp[1] if coords.shape[0] > 1 else 1
    nkey = nsamp[0] * n1
    keys = np.empty(nq, dtype=np.int64)
    for q in range(nq):
        k0, _, _ = _locate(
            coords[0, q], lo[0], inv_h[0], ncell[0], nsamp[0], periodic[0], grids, gstart[0]
        )
        k1 = 0
        if coords.shape[0] > 1:
            k1, _, _ = _locate(
                coords[1, q], lo[1], inv_h[1], ncell[1], nsamp[1], periodic[1], grids, gstart[1]
            )
        keys[q] = k0 * n1 + k1
    count = np.zeros(nkey + 1, dtype=np.int64)
    for q in range(nq):
        count[keys[q] + 1] += 1
    for k in range(nkey):
        count[k + 1] += count[k]
    order = np.empty(nq, dtype=np.int64)
    moved = np.empty_like(coords)
    for q in range(nq):
        k = keys[q]
        j = count[k]
        order[j] = q
        for d in range(coords.shape[0]):
            moved[d, j] = coords[d, q]
        count[k] += 1
    return order, moved


@njit(cache=True, fastmath=False)
def _interp_kernel(
    vals, coords, lo, inv_h, ncell, nsamp, periodic, grids, gstart, strides, nch, out
):  # pragma: no cover - compiled
    ndim, nq = coords.shape
    ncorner = 1 << ndim
    o0 = np.empty(ndim, dtype=np.int64)
    o1 = np.empty(ndim, dtype=np.int64)
    wd = np.empty(ndim)
    for q in range(nq):
        for d in range(ndim):
            i0, i1, w = _locate(
                coords[d, q], lo[d], inv_h[d], ncell[d], nsamp[d], periodic[d], grids, gstart[d]
            )
            o0[d] = i0 * strides[d]
            o1[d] = i1 * strides[d]
            wd[d] = w
        for corner in range(ncorner):
            wt = 1.0
            off = 0
            for d in range(ndim):
                if (corner >> d) & 1:
                    wt *= wd[d]
                    off += o1[d]
                else:
                    wt *= 1.0 - wd[d]
                    off += o0[d]
            if wt != 0.0:
                for k in range(nch):
                    out[q, k] += wt * vals[off + k]
    return out


@njit(cache=True, fastmath=False)
def _interp3_kernel(
    vals, c0, c1, c2, lo, inv_h, ncell, nsamp, periodic, grids, gstart, strides, nch, rows, out
):  # pragma: no cover - compiled
    """:func:`_interp_kernel` specialised to 3 interpolated axes (the isotropic and MERL
    layouts): the 8 corners unrolled, weights formed once per query.  Corners, weight
    products and sums run in the generic kernel's order, so both give the same bits.
    Query ``q`` is written to row ``rows[q]`` of ``out`` (row ``q`` when ``rows`` is
    empty): a locality-sorted batch lands straight in the caller's order."""
    s0, s1, s2 = strides[0], strides[1], strides[2]
    permuted = rows.shape[0] > 0
    for q in range(c0.shape[0]):
        r = rows[q] if permuted else q
        a0, a1, wa = _locate(c0[q], lo[0], inv_h[0], ncell[0], nsamp[0], periodic[0], grids,
                             gstart[0])
        b0, b1, wb = _locate(c1[q], lo[1], inv_h[1], ncell[1], nsamp[1], periodic[1], grids,
                             gstart[1])
        d0, d1, wc = _locate(c2[q], lo[2], inv_h[2], ncell[2], nsamp[2], periodic[2], grids,
                             gstart[2])
        ua, ub, uc = 1.0 - wa, 1.0 - wb, 1.0 - wc
        pa0, pa1 = a0 * s0, a1 * s0
        pb0, pb1 = b0 * s1, b1 * s1
        pc0, pc1 = d0 * s2, d1 * s2
        # corner bit d set = upper sample on axis d; visited 0..7 as the generic kernel does
        w0 = ua * ub * uc
        w1 = wa * ub * uc
        w2 = ua * wb * uc
        w3 = wa * wb * uc
        w4 = ua * ub * wc
        w5 = wa * ub * wc
        w6 = ua * wb * wc
        w7 = wa * wb * wc
        o0 = pa0 + pb0 + pc0
        o1 = pa1 + pb0 + pc0
        o2 = pa0 + pb1 + pc0
        o3 = pa1 + pb1 + pc0
        o4 = pa0 + pb0 + pc1
        o5 = pa1 + pb0 + pc1
        o6 = pa0 + pb1 + pc1
        o7 = pa1 + pb1 + pc1
        for k in range(nch):
            acc = 0.0
            acc += w0 * vals[o0 + k]
            acc += w1 * vals[o1 + k]
            acc += w2 * vals[o2 + k]
            acc += w3 * vals[o3 + k]
            acc += w4 * vals[o4 + k]
            acc += w5 * vals[o5 + k]
            acc += w6 * vals[o6 + k]
            acc += w7 * vals[o7 + k]
            out[r, k] = acc
    return out


# Sort queries for locality when there are many and the table is large (measured, CPU time,
# 1e6 random queries: 172 MiB table 1.8x faster sorted; 17 MiB table: no gain).
_SORT_MIN_QUERIES = 1 << 15
_SORT_MIN_BYTES = 32 << 20


def interpolate(
    values: np.ndarray, axes: list[Axis], coords: list[np.ndarray], bounds: str = "clamp"
) -> np.ndarray:
    """Interpolate in-memory ``values`` at ``coords`` on its first ``len(coords)`` axes.

    The fused path: index, weight and corner gather in one compiled pass (no
    per-axis temporaries).  The trailing axes not given in ``coords`` are
    returned as channels, shape (N, product of trailing sizes), float64.
    Identical results to :func:`axis_weights` + :func:`gather` (tested).
    """
    axes = list(axes)[: len(coords)]
    if bounds == "raise":
        for a, c in zip(axes, coords, strict=True):
            axis_weights(a, np.asarray(c[:0] if a.periodic else c, dtype=np.float64), "raise")
    elif bounds != "clamp":
        raise BRDFValueError(f"bounds must be one of {BOUNDS}; got {bounds!r}")
    vals = np.ascontiguousarray(values)
    if vals.dtype not in (np.float32, np.float64):
        vals = vals.astype(np.float64)
    nq = np.asarray(coords[0]).size if coords else 1
    sort = nq >= _SORT_MIN_QUERIES and vals.nbytes >= _SORT_MIN_BYTES and len(axes) >= 1
    if len(axes) == 3:
        strides = np.array([s // vals.itemsize for s in vals.strides[:3]], dtype=np.int64)
        nch = int(np.prod(vals.shape[3:], dtype=np.int64))
        packed = _pack_axes(axes)
        out = np.empty((nq, nch))
        if not sort:
            cs = [np.ascontiguousarray(ck, dtype=np.float64).reshape(-1) for ck in coords]
            return _interp3_kernel(vals.reshape(-1), *cs, *packed, strides, nch,
                                   np.empty(0, dtype=np.int64), out)
        order, moved = _locality_order(np.stack([np.asarray(ck, dtype=np.float64).reshape(-1)
                                                 for ck in coords]), *packed)
        return _interp3_kernel(vals.reshape(-1), moved[0], moved[1], moved[2], *packed,
                               strides, nch, order, out)
    c = np.empty((len(axes), nq))
    for d, ck in enumerate(coords):
        c[d] = ck
    strides = np.array([s // vals.itemsize for s in vals.strides[: len(axes)]], dtype=np.int64)
    nch = int(np.prod(vals.shape[len(axes) :], dtype=np.int64))
    out = np.zeros((nq, nch))
    packed = _pack_axes(axes)
    if nq >= _SORT_MIN_QUERIES and vals.nbytes >= _SORT_MIN_BYTES and len(axes) >= 1:
        order, moved = _locality_order(c, *packed)
        del c
        _interp_kernel(vals.reshape(-1), moved, *packed, strides, nch, out)
        result = np.empty_like(out)
        result[order] = out  # back to the caller's order (sequential kernel writes are cheaper)
        return result
    return _interp_kernel(vals.reshape(-1), c, *packed, strides, nch, out)
