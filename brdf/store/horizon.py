"""What a table node at or below the horizon holds (used by :func:`from_function`).

A polar node at θ = π/2 (``numpy.pi / 2``, cos = 6.1e-17) is at the horizon, where
every query reads 0 (``geometry.above_horizon``), but the node is the support of the
interpolant for the queries just above it.  So it holds the one-sided limit of f_r
as the grazing direction rises to the horizon from above; a node holding 0 made
every query in the last cell interpolate towards 0 (51 % off near grazing on a
19-node axis).

- **Limit** (a direction with ``|z| <= geometry.HORIZON_COS``): the source is
  evaluated with that direction lifted, at the same azimuth, to the elevations
  t = δ, 2δ, 4δ above the horizon (δ = 2^-26 rad ≈ 1.5e-8); the limit is the
  Richardson value ``2 g(δ) - g(2δ)`` (error O(δ²): δ² = 2.2e-16, one ulp, for a
  source whose features are ~1 rad wide; (δ/α)² for a lobe of width α).  The
  increments tell a limit from a divergence: they halve with t for a smooth source
  (ratio 1/2), stay equal for log t and double for 1/t.  Where the last increment
  exceeds 3/4 of the one before and 32 ulps of the values (GGX with both directions
  grazing diverges like 1/(cos θi + cos θo)),
  the node holds the linear extrapolation from the two nodes before it along a
  polar axis: finite, and no 1e14.
- **Ghost** (a direction strictly below the horizon: only half/difference
  layouts have such nodes, where θh + θd passes π/2): no query ever reads it, but
  an above-horizon query in a cell it closes does.  It holds the odd reflection of
  the source across the horizon, ``2 L(P w) - f(R w)``, with P w the horizon
  direction at w's azimuth, L the limit there, R w = (x, y, -z): a C1 extension,
  so multilinear interpolation keeps its O(h²) error in the cells the horizon
  cuts.  It is floored at 0 where the limit is >= 0 (a non-negative source gives a
  non-negative table); where the limit diverges it holds ``f(R w)``.  Only nodes
  that close a cell with a node at or above the horizon need it (:func:`ghost_support`:
  the height of wi and wo over a cell peaks at a corner, so no other cell holds a
  query above the horizon); the others hold 0 and cost no evaluation.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from ..errors import BRDFValueError
from ..geometry import HORIZON_COS, above_horizon, half_diff_to_directions
from .axes import Axis

__all__ = ["HORIZON_STEP", "edge_points", "edge_values", "fill_divergent", "ghost_support"]

#: Elevation (rad) of the first lifted evaluation: sqrt(float64 eps), so the
#: Richardson error δ² of a unit-width source is one ulp
HORIZON_STEP = 2.0**-26
# A last increment above this fraction of the one before (t halving): no finite limit
_CONVERGED_RATIO = 0.75
# Increments below this many ulps of the values are rounding, not a trend
_NOISE_ULPS = 32.0


def edge_points(wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """True where ``wi`` or ``wo`` (N, 3) is at or below the horizon: the node is an edge."""
    return ~(above_horizon(wi[:, 2]) & above_horizon(wo[:, 2]))


def _lift(w: np.ndarray, t: float | np.ndarray) -> np.ndarray:
    """Directions at elevation ``t`` above the horizon, at the azimuths of ``w`` (N, 3)."""
    x, y = w[:, 0], w[:, 1]
    r = np.hypot(x, y)
    pole = r < 1e-300  # the nadir (-z): any azimuth; take +x
    safe = np.where(pole, 1.0, r)
    cx = np.where(pole, 1.0, x / safe)
    cy = np.where(pole, 0.0, y / safe)
    c, s = np.cos(t), np.sin(t)
    return np.stack(np.broadcast_arrays(c * cx, c * cy, s), axis=-1)


def edge_values(
    f: Callable, wi: np.ndarray, wo: np.ndarray, extra: Sequence, describe_point: Callable
) -> np.ndarray:
    """Values of edge nodes (see the module docstring); NaN where the limit diverges.

    Parameters
    ----------
    f : callable
        ``f(wi, wo, wavelength, x, y)`` as in :func:`from_function`.
    wi, wo : ndarray, shape (M, 3)
        The edge nodes' representative directions (at least one at or below the
        horizon).
    extra : sequence of (ndarray (M,) or None)
        wavelength, x, y of those nodes.
    describe_point : callable
        ``describe_point(j)``: a description of edge node ``j`` for error messages.

    Returns
    -------
    ndarray, shape (M,)
        Limits and ghosts; NaN at horizon nodes whose limit does not exist
        (:func:`fill_divergent` replaces them).

    Raises
    ------
    BRDFValueError
        ``f`` returns NaN, or the wrong shape, on the lifted directions.
    """
    m = wi.shape[0]
    zi, zo = wi[:, 2], wo[:, 2]
    below_i = zi < -HORIZON_COS
    below_o = zo < -HORIZON_COS
    below = below_i | below_o
    low_i, low_o = ~above_horizon(zi), ~above_horizon(zo)
    pairs_i, pairs_o = [], []
    for t in (HORIZON_STEP, 2 * HORIZON_STEP, 4 * HORIZON_STEP):
        pairs_i.append(np.where(low_i[:, None], _lift(wi, t), wi))
        pairs_o.append(np.where(low_o[:, None], _lift(wo, t), wo))
    flip = np.array([1.0, 1.0, -1.0])
    nb = int(below.sum())
    if nb:  # the mirror images R w of the below-horizon directions
        pairs_i.append(np.where(below_i[below, None], wi[below] * flip, wi[below]))
        pairs_o.append(np.where(below_o[below, None], wo[below] * flip, wo[below]))
    args = [None if e is None else np.concatenate([e] * 3 + [e[below]]) for e in extra]
    g = np.asarray(f(np.concatenate(pairs_i), np.concatenate(pairs_o), *args), dtype=np.float64)
    if g.shape != (3 * m + nb,):
        raise BRDFValueError(
            f"f must return shape (N,) = ({3 * m + nb},) for N queries; got {g.shape}"
        )
    if np.isnan(g).any():
        j = int(np.argmax(np.isnan(g)))
        j = j % m if j < 3 * m else int(np.flatnonzero(below)[j - 3 * m])
        raise BRDFValueError(
            f"f returned nan approaching the horizon (elevation {HORIZON_STEP:.3g} rad) "
            f"from grid point {describe_point(j)}"
        )
    g1, g2, g4 = g[:m], g[m : 2 * m], g[2 * m : 3 * m]
    with np.errstate(invalid="ignore", over="ignore"):
        d1, d2 = g1 - g2, g2 - g4
        scale = np.maximum(np.maximum(np.abs(g1), np.abs(g2)), np.abs(g4))
        noise = _NOISE_ULPS * np.finfo(np.float64).eps * scale
        converged = np.isfinite(scale) & (
            (np.abs(d1) <= noise) | (np.abs(d1) <= _CONVERGED_RATIO * np.abs(d2))
        )
        limit = np.where(converged, g1 + d1, np.nan)  # Richardson: 2 g(δ) - g(2δ)
    if nb:
        mirror = g[3 * m :]
        lim_b = limit[below]
        ghost = 2.0 * lim_b - mirror
        ghost = np.where(lim_b >= 0.0, np.maximum(ghost, 0.0), ghost)
        limit[below] = np.where(np.isfinite(lim_b), ghost, mirror)
    return limit


def fill_divergent(values: np.ndarray, axes: Sequence[Axis], describe_index: Callable) -> None:
    """Replace NaN nodes (no finite limit) by linear extrapolation along a polar axis.

    In place.  Each NaN node takes ``f1 + (f1 - f2) (θ - θ1) / (θ1 - θ2)`` from the
    two nodes before it (θ1 > θ2) along the first polar axis where both are
    finite (floored at 0 when both are >= 0), or ``f1`` when the axis has only one
    node before it; passes repeat while they fill nodes (a corner node at θi = θo
    = π/2 fills from its filled edge neighbours).

    Raises
    ------
    BRDFValueError
        A node with no finite limit and no finite node before it on any polar axis.
    """
    polar = [k for k, a in enumerate(axes) if a.name.startswith("theta")]
    while True:
        missing = np.isnan(values)
        if not missing.any():
            return
        for k in polar:
            v = axes[k].values
            if v.size < 2:
                continue
            moved = np.moveaxis(values, k, 0)  # a view: writes go to ``values``
            miss = np.moveaxis(np.isnan(values), k, 0)
            for i in range(1, v.size):
                hole = miss[i]
                if not hole.any():
                    continue
                f1 = moved[i - 1]
                if i >= 2:
                    f2 = moved[i - 2]
                    s = (v[i] - v[i - 1]) / (v[i - 1] - v[i - 2])
                    est = f1 + (f1 - f2) * s
                    est = np.where((f1 >= 0) & (f2 >= 0), np.maximum(est, 0.0), est)
                else:
                    est = f1
                ok = hole & np.isfinite(est)
                moved[i][ok] = est[ok]
        if np.array_equal(np.isnan(values), missing):
            where = tuple(int(i[0]) for i in np.nonzero(missing))
            raise BRDFValueError(
                f"f has no finite limit at the horizon at grid point {describe_index(where)} "
                "and no finite node before it on a polar axis to extrapolate from"
            )


def ghost_support(axes: Sequence[Axis]) -> np.ndarray:
    """Which (θh, θd, φd) nodes of a half/difference grid may be read by a query.

    True where the node, or a node of one of the cells it closes, has both wi and wo
    at or above the horizon (``z >= -HORIZON_COS``).  Over a cell the heights of wi
    and wo peak at a corner: in θh and θd they fall monotonically where they can be
    negative (cos φd > 0 for wi, < 0 for wo), and in φd they are A -/+ B cos φd, whose
    maxima over an interval lie at its ends.  So a below-horizon node that is False
    here is never a corner of a cell holding an above-horizon query.  The heights do
    not depend on φh.

    Parameters
    ----------
    axes : sequence of Axis
        The table's axes, with ``theta_h``, ``theta_d`` and ``phi_d`` among them.

    Returns
    -------
    ndarray of bool, shape (len(theta_h), len(theta_d), len(phi_d))
    """
    by_name = {a.name: a for a in axes}
    th, td, pd = (by_name[n] for n in ("theta_h", "theta_d", "phi_d"))
    ok = np.empty((len(th), len(td), len(pd)), dtype=bool)
    d, p = td.values[:, None], pd.values[None, :]
    for i, h in enumerate(th.values):  # one θh slab at a time: bounded memory
        wi, wo = half_diff_to_directions(h, 0.0, d, p)
        ok[i] = (wi[..., 2] >= -HORIZON_COS) & (wo[..., 2] >= -HORIZON_COS)
    near = ok
    for k, a in enumerate((th, td, pd)):  # separable: the 3 x 3 x 3 neighbourhood
        grown = near.copy()
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[k], hi[k] = slice(None, -1), slice(1, None)
        grown[tuple(lo)] |= near[tuple(hi)]
        grown[tuple(hi)] |= near[tuple(lo)]
        if a.periodic and len(a) > 1:  # the cell from the last sample to the first
            first, last = [slice(None)] * 3, [slice(None)] * 3
            first[k], last[k] = 0, -1
            grown[tuple(first)] |= near[tuple(last)]
            grown[tuple(last)] |= near[tuple(first)]
        near = grown
    return near
