"""Tabulate a callable on the grid of a set of axes."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from .._checks import describe
from ..errors import BRDFTypeError, BRDFValueError
from .axes import Axis, coords_to_directions
from .horizon import edge_points, edge_values, fill_divergent, ghost_support
from .table import Table, check_axes

__all__ = ["from_function", "grid_coords"]


def grid_coords(axes: Sequence[Axis], flat_index: np.ndarray) -> dict[str, np.ndarray]:
    """Coordinates of the grid points with C-order flat indices ``flat_index``."""
    shape = tuple(len(a) for a in axes)
    multi = np.unravel_index(flat_index, shape)
    return {a.name: a.values[m] for a, m in zip(axes, multi, strict=True)}


def _describe_function(f: Callable) -> str:
    owner = getattr(f, "__self__", None)
    if owner is not None and hasattr(owner, "to_dict"):
        try:
            return f"{type(owner).__name__}.{f.__name__} {owner.to_dict()!r}"
        except Exception:  # noqa: BLE001 - provenance must never break tabulation
            pass
    return getattr(f, "__qualname__", None) or repr(f)


def from_function(
    f: Callable,
    axes: Sequence[Axis],
    *,
    quantity: str = "brdf",
    provenance: dict | None = None,
    symmetry: dict | None = None,
    dtype: Any = np.float64,
    block_size: int = 1 << 16,
    progress: bool | None = None,
) -> Table:
    """Tabulate ``f(wi, wo, wavelength, x, y)`` on every grid point of ``axes``.

    Parameters
    ----------
    f : callable
        Vectorised: ``wi``, ``wo`` are unit vectors (N, 3); ``wavelength``,
        ``x``, ``y`` are arrays (N,) (nm, axis units) or None when the axes
        have no such axis.  Returns an array (N,).  For the isotropic sets the
        representative directions have φi = 0 (resp. φh = 0).  A grid point
        whose wi or wo is at the horizon (a polar node at π/2: |cos θ| <=
        ``geometry.HORIZON_COS``) holds the limit of ``f`` as that direction rises
        to the horizon from above (``f`` is called there at elevations 1.5e-8,
        3e-8, 6e-8 rad instead; where it has no finite limit, the node holds the
        linear extrapolation from the two nodes before it on a polar axis); one
        strictly below the horizon (half/difference grids) holds the reflection of
        ``f`` across it where it closes a cell a query can reach (else 0), so
        interpolation next to the horizon keeps its accuracy.
        Queries at or below the horizon still read 0 (:meth:`Table.eval`).  See
        :mod:`brdf.store.horizon`.
    axes : sequence of Axis
        As for :class:`Table` (wavelength last).
    quantity, provenance, symmetry
        Passed to :class:`Table`; ``provenance["source"]`` defaults to a
        description of ``f``.
    dtype : float32 or float64
        Storage type of the values.
    block_size : int
        Grid points per call of ``f``: memory stays bounded by ~block_size x
        (a few hundred bytes) whatever the size of the table.
    progress : bool, optional
        Show a tqdm bar; by default only for tables of more than 16 blocks.

    Returns
    -------
    Table

    Raises
    ------
    BRDFTypeError
        ``f`` not callable, or it returns something non-numeric.
    BRDFValueError
        ``f`` returns the wrong shape or NaN/Inf above the horizon, NaN approaching
        it (naming the first bad grid point), or has no finite limit at a horizon
        node with no node before it to extrapolate from.

    Examples
    --------
    >>> import numpy as np
    >>> from brdf.store import Axis, from_function
    >>> axes = [Axis("theta_i", np.linspace(0, 1.5, 5)), Axis("theta_o", np.linspace(0, 1.5, 5)),
    ...         Axis("phi_d", np.linspace(0, 2 * np.pi, 8, endpoint=False))]
    >>> t = from_function(lambda wi, wo, lam, x, y: wi[:, 2] * 0 + 1 / np.pi, axes)
    >>> t.shape
    (5, 5, 8)
    """
    if not callable(f):
        raise BRDFTypeError(f"f must be callable f(wi, wo, wavelength, x, y); got {describe(f)}")
    if np.dtype(dtype) not in (np.float32, np.float64):
        raise BRDFValueError(f"dtype must be float32 or float64; got {dtype!r}")
    if not isinstance(block_size, int) or block_size < 1:
        raise BRDFValueError(f"block_size must be a positive int; got {block_size!r}")
    axes, axis_set, sym = check_axes(axes, symmetry)
    shape = tuple(len(a) for a in axes)
    out = np.empty(shape, dtype=dtype)
    flat = out.reshape(-1)
    total = flat.size
    nblocks = -(-total // block_size)
    show = nblocks > 16 if progress is None else bool(progress)
    names = tuple(a.name for a in axes)
    divergent = False
    support = None  # half/difference grids: the below-horizon nodes a query may read
    if axis_set in ("half_diff", "half_diff_isotropic"):
        support = ghost_support(axes)
        hdp = [names.index(n) for n in ("theta_h", "theta_d", "phi_d")]
    with tqdm(total=total, disable=not show, desc="tabulate", unit="pt") as bar:
        for start in range(0, total, block_size):
            stop = min(total, start + block_size)
            c = grid_coords(axes, np.arange(start, stop))
            wi, wo = coords_to_directions(axis_set, c)
            wi = np.ascontiguousarray(np.broadcast_to(wi, (stop - start, 3)))
            wo = np.ascontiguousarray(np.broadcast_to(wo, (stop - start, 3)))
            extra = [c.get(k) if k in names else None for k in ("wavelength", "x", "y")]
            try:
                r = np.asarray(f(wi, wo, *extra), dtype=np.float64)
            except (TypeError, ValueError) as exc:
                if isinstance(exc, BRDFValueError):
                    raise
                raise BRDFTypeError(
                    f"f must return a numeric array; calling it failed: {exc}"
                ) from exc
            if r.shape != (stop - start,):
                raise BRDFValueError(
                    f"f must return shape (N,) = ({stop - start},) for N queries; got {r.shape}"
                )
            bad = ~np.isfinite(r)
            edge = edge_points(wi, wo)
            bad &= ~edge
            if bad.any():
                j = int(np.argmax(bad))
                point = {k: float(v[j]) for k, v in c.items()}
                raise BRDFValueError(
                    f"f returned {float(r[j])!r} (not finite) at grid point {point}"
                )
            if support is not None and edge.any():  # nodes no query reaches hold 0
                multi = np.unravel_index(np.arange(start, stop), shape)
                unread = edge & ~support[tuple(multi[k] for k in hdp)]
                r = np.where(unread, 0.0, r)
                edge &= ~unread
            if edge.any():  # the horizon rule of nodes: limits and ghosts (store.horizon)
                e = np.flatnonzero(edge)
                r = np.array(r)  # f's own array may be read-only or reused
                r[e] = edge_values(
                    f,
                    wi[e],
                    wo[e],
                    [None if v is None else v[e] for v in extra],
                    lambda j, e=e, c=c: {k: float(v[e[j]]) for k, v in c.items()},
                )
                divergent = divergent or bool(np.isnan(r[e]).any())
            flat[start:stop] = r
            bar.update(stop - start)
    if divergent:
        fill_divergent(
            out,
            axes,
            lambda idx: {a.name: float(a.values[i]) for a, i in zip(axes, idx, strict=True)},
        )
    prov = dict(provenance or {})
    prov.setdefault("source", f"from_function({_describe_function(f)})")
    return Table(axes, out, quantity, prov, sym)
