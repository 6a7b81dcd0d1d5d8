"""A compiled least-squares solver for the common lobes: Lambert + GGX/Beckmann.

:func:`brdf.fit.fit` spends most of a small fit in Python (model copies, input
checks, scipy's bookkeeping), not in the kernels.  For the models most fits use,
``lambert``, isotropic ``ggx`` / ``beckmann`` (any Fresnel, either Smith form) and
their sum, this module does the whole fit in one numba function that releases the
GIL, with what :func:`brdf.fit.fit` does:

- the same free variables: bounds by the change of variables of
  :mod:`brdf.fit.transforms` (log, softplus, logistic maps), never clipping;
- the same initialisation: a grid over the non-linear parameters (the axes of
  :func:`brdf.fit.initial._grid_axis`), the linear amplitudes (the diffuse albedo,
  Schlick's f0) solved exactly within their bounds at each grid point, the
  ``n_starts`` best distinct points polished by variable projection (golden section
  on each non-linear parameter, the amplitudes re-solved), raced for 15 iterations,
  the winner refined;
- the analytic Jacobian (:func:`brdf.models.primitives.geometry_term_grad`,
  :func:`brdf.models.primitives.fresnel_term_grad`), accumulated straight into the normal
  equations: a residual row touches at most four columns (albedo[band], alpha,
  eta[band], k[band]), so a per-band fit costs one pass over the samples per
  iteration whatever the number of bands (the block-sparse structure);
- Levenberg-Marquardt steps with Marquardt's scaling (scipy's ``x_scale="jac"``),
  solved by a Cholesky factorisation of the small normal matrix.

It differs from the scipy path of :func:`brdf.fit.fit` in four places: the polish is
a golden-section search rather than scipy's least squares on the tied parameters;
a start after the best is polished only when its grid cost is within
:data:`POLISH_FACTOR` of the lowest so far (on the ``texels`` benchmark this skips 29
of 75 model evaluations a texel and changes no result); only the starts within
:data:`RACE_FACTOR` of the best polished cost are raced; and the local method is
Levenberg-Marquardt instead of scipy's trust-region reflective.
Both converge to the same optimum, to
which this solver iterates until the cost stops changing at 1e-12 relative (tighter
than scipy's 1e-10).  Where the data admit several optima, the two may pick
different ones.  :func:`plan` returns ``None`` for every other model, layout or loss.

The kernels live in :mod:`brdf.fit._lm` (residuals, Jacobian, Levenberg-Marquardt)
and :mod:`brdf.fit._lm_init` (grid, amplitudes, polish); this module holds the whole
fit of one problem or of a block, and the Python side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from .._jit import njit
from ..models.kernels import FRESNEL_KINDS
from ._lm import (
    _OPTS,
    ALPHA,
    CBRT,
    FLOOR,
    FTOL,
    KD,
    LINEAR,
    LOG,
    PA,
    PB,
    XTOL,
    _accumulate,
    _free,
    _lm,
)
from ._lm_init import GOLDEN_STEPS, _grid_cost, _polish

__all__ = ["Plan", "plan", "solve", "solve_many", "weights", "LOSSES", "MODELS", "FTOL",
           "XTOL", "GOLDEN_STEPS", "RACE_FACTOR", "POLISH_FACTOR"]

#: the losses the compiled solver covers: those whose residual is weights * (f - y),
#: and the log and cube root of the cosine-weighted f_r (their transform in meta[7])
LOSSES = ("wls", "l2", "cosine", "relative", "log", "cbrt")
_TRANSFORM = {"log": LOG, "cbrt": CBRT}
#: the lobes it covers (alone, or lambert + one microfacet lobe)
MODELS = ("lambert", "ggx", "beckmann")
RACE_ITERATIONS = 15
#: starts whose polished cost exceeds the best's by more than this factor are not
#: raced (brdf.fit.fit's scipy path races every start): a start that far behind after
#: variable projection of its non-linear parameters seldom wins
RACE_FACTOR = 2.0
MAX_GRID = 400
#: a start after the best is polished only when its grid cost is within this factor of
#: the lowest cost so far (see _solve_one)
POLISH_FACTOR = 4.0

@njit(nogil=True, **_OPTS)
def _solve_one(wi, wo, y, w, meta, ri, rf, fixed, th0, gvals, gsize, n_starts, max_it,
               u_out, A_out):
    """The whole fit of one problem: grid, polish, race, refinement.

    Returns (cost, iterations, status, model evaluations over the data)."""
    lw, p = meta[5], meta[6]
    n = wi.shape[0]
    rf = rf.copy()  # the cube root's derivative floor, from this problem's data
    ymax = 0.0
    for i in range(n):
        for j in range(lw):
            if w[i, j] != 0.0:
                ymax = max(ymax, abs(y[i, j]))
    rf[FLOOR, 0] = max(1e-9 * ymax, 1e-300)
    th = np.zeros((6, lw))
    gg = np.zeros(n)
    cc = np.zeros(n)
    sums = np.zeros((lw, 5))
    # grid: the start itself, then every mesh point (row-major over the roles' axes)
    n_mesh = 1
    for r in range(4):
        if gsize[r] > 0:
            n_mesh *= gsize[r]
    n_pts = n_mesh + 1
    n_ev = n_pts
    costs = np.empty(n_pts)
    thetas = np.empty((n_pts, 4, lw))
    coords = np.full((n_pts, 4), -1.0)
    point = np.full(4, -1, np.int64)
    for q in range(n_pts):
        for r in range(4):
            point[r] = -1
        if q > 0:
            rem = q - 1
            for r in range(3, -1, -1):
                if gsize[r] > 0:
                    point[r] = rem % gsize[r]
                    rem //= gsize[r]
                    coords[q, r] = point[r] / max(gsize[r] - 1, 1)
        c = _grid_cost(wi, wo, y, w, meta, ri, rf, th0, gvals, point, th, gg, cc, sums)
        costs[q] = c if math.isfinite(c) else np.inf
        for r in range(4):
            for j in range(lw):
                thetas[q, r, j] = th[r, j]
    order = np.argsort(costs)
    chosen = np.empty(n_starts, np.int64)
    n_ch = 0
    for q in order:
        if n_ch >= n_starts or not math.isfinite(costs[q]):
            break
        far = True
        for t in range(n_ch):
            dmax = 0.0
            for r in range(4):
                dmax = max(dmax, abs(coords[q, r] - coords[chosen[t], r]))
            if dmax <= 0.15:
                far = False
        if far:
            chosen[n_ch] = q
            n_ch += 1
    if n_ch == 0:
        chosen[0] = 0
        n_ch = 1
    # polish the chosen grid points (not the model's own start) by variable projection,
    # best first; keep a polished point when it is better.  A later start is polished
    # only when its grid cost is within POLISH_FACTOR of the lowest cost so far: one
    # further behind seldom polishes to within RACE_FACTOR of it, so is seldom raced
    n_grid = 0
    for r in range(4):
        if gsize[r] > 0:
            n_grid += 1
    lin = (meta[0] and ri[KD, 0] == 1) or (meta[1] and meta[4] == 1 and ri[PA, 0] == 1)
    if lin and n_grid > 0:
        lowest = np.inf
        for t in range(n_ch):
            q = chosen[t]
            if q == 0 or costs[q] > POLISH_FACTOR * lowest:
                lowest = min(lowest, costs[q])
                continue
            rem = q - 1
            for r in range(3, -1, -1):
                point[r] = -1
                if gsize[r] > 0:
                    point[r] = rem % gsize[r]
                    rem //= gsize[r]
            c, ev = _polish(wi, wo, y, w, meta, ri, rf, th0, gvals, gsize, point, th, gg, cc,
                            sums)
            n_ev += ev
            if c < costs[q]:
                costs[q] = c
                for r in range(4):
                    for j in range(lw):
                        thetas[q, r, j] = th[r, j]
            lowest = min(lowest, costs[q])
    work = (np.zeros((p, p)), np.zeros((p, p)), np.zeros((p, p)), np.zeros((p, p)),
            np.zeros(p), np.zeros(p), np.zeros(p), np.zeros(p), np.zeros(p),
            np.zeros((4, lw)), np.zeros((4, lw)), np.zeros((4, lw), np.int64),
            np.zeros((6, lw)))
    starts = np.zeros((n_ch, p))
    for t in range(n_ch):
        for r in range(4):
            if ri[r, 0]:
                for j in range(lw if ri[r, 2] else 1):
                    starts[t, ri[r, 1] + j] = _free(thetas[chosen[t], r, j], ri[r, 3],
                                                    rf[r, 0], rf[r, 1], ri[r, 4], 1e-3)
    nit = 0
    best = 0
    # race the starts whose (polished) cost is within RACE_FACTOR of the best one's
    lowest = np.inf
    for t in range(n_ch):
        lowest = min(lowest, costs[chosen[t]])
    n_race = 0
    for t in range(n_ch):
        if costs[chosen[t]] <= RACE_FACTOR * lowest:
            n_race += 1
    if n_race > 1:
        best_cost = np.inf
        for t in range(n_ch):
            if not costs[chosen[t]] <= RACE_FACTOR * lowest:
                continue
            c, it, _, ev = _lm(starts[t], RACE_ITERATIONS, wi, wo, y, w, meta, ri, rf, fixed,
                               work)
            nit += it
            n_ev += ev
            if c < best_cost:
                best_cost, best = c, t
    else:
        for t in range(n_ch):
            if costs[chosen[t]] == lowest:
                best = t
                break
    for i in range(p):
        u_out[i] = starts[best, i]
    cost, it, status, ev = _lm(u_out, max_it, wi, wo, y, w, meta, ri, rf, fixed, work)
    nit += it
    n_ev += ev
    A = work[0]
    for i in range(p):
        for k in range(p):
            A_out[i, k] = A[i, k]
    return cost, nit, status, n_ev


@njit(nogil=True, **_OPTS)
def _solve_block(wi, wo, y, w, counts, meta, ri, rf, fixed, th0, gvals, gsize, n_starts,
                 max_it, u_out, A_out, cost_out, nit_out, status_out, ss_out):
    """:func:`_solve_one` for every texel t (rows [0, counts[t]) of its padded arrays);
    ``ss_out[t]`` = sum of (f - y)^2 over the values used (for the RMSE).  Serial and
    without the GIL: safe to call from several threads at once (dask ``"threads"``)."""
    lw = meta[5]
    for t in range(wi.shape[0]):
        m = counts[t]
        c, it, st, _ = _solve_one(wi[t, :m], wo[t, :m], y[t, :m], w[t, :m], meta, ri, rf,
                                  fixed, th0[t], gvals, gsize, n_starts, max_it, u_out[t],
                                  A_out[t])
        cost_out[t], nit_out[t], status_out[t] = c, it, st
        used = (w[t, :m] != 0.0).astype(np.float64)
        plain = meta.copy()
        plain[7] = LINEAR
        p = u_out.shape[1]
        A = np.zeros((p, p))
        g = np.zeros(p)
        ss_out[t] = 2.0 * _accumulate(u_out[t], wi[t, :m], wo[t, :m], y[t, :m], used, plain, ri,
                                      rf, fixed, False, A, g, np.zeros((4, lw)),
                                      np.zeros((4, lw)), np.zeros((4, lw), np.int64),
                                      np.zeros((6, lw)))


@njit(nogil=True, parallel=True, **_OPTS)
def _solve_block_parallel(wi, wo, y, w, counts, meta, ri, rf, fixed, th0, gvals, gsize,
                          n_starts, max_it, u_out, A_out, cost_out, nit_out, status_out,
                          ss_out):
    """:func:`_solve_block` over numba's threads (one caller at a time: numba's
    workqueue threading layer is not re-entrant)."""
    for t in prange(wi.shape[0]):
        _solve_block(wi[t:t + 1], wo[t:t + 1], y[t:t + 1], w[t:t + 1], counts[t:t + 1], meta,
                     ri, rf, fixed, th0[t:t + 1], gvals, gsize, n_starts, max_it,
                     u_out[t:t + 1], A_out[t:t + 1], cost_out[t:t + 1], nit_out[t:t + 1],
                     status_out[t:t + 1], ss_out[t:t + 1])


# ------------------------------------------------------------------ python
@dataclass
class Plan:
    """The arrays of one layout for the compiled solver (see :func:`plan`)."""

    meta: np.ndarray  # has_d, has_s, dist, corr, kind, L, P, loss transform
    ri: np.ndarray  # (4, 5) free, first column, per band, map kind, log
    rf: np.ndarray  # (5, 4) fitted-space bounds a, b; natural bounds lo, hi; FLOOR row
    fixed: np.ndarray  # (4, L) values of the roles not fitted
    th0: np.ndarray  # (4, L) start values
    gvals: np.ndarray  # (4, G) grid values of the non-linear roles
    gsize: np.ndarray  # (4,) grid sizes (0: no grid)
    roles: dict  # role -> parameter name

    @property
    def n_free(self) -> int:
        return int(self.meta[6])


_ROLE_NAMES = {"lambert": {"albedo": KD},
               "micro": {"alpha": ALPHA, "eta": PA, "f0": PA, "k": PB}}


def plan(layout, loss: str, *, per_decade: int = 4) -> Plan | None:
    """The compiled solver's arrays for ``layout`` and ``loss``, or ``None`` when it
    does not cover them (any model but lambert, ggx, beckmann and lambert + one of
    them; anisotropy; a loss outside :data:`LOSSES`; a grid over 400 points)."""
    from .initial import _grid_axis

    if loss not in LOSSES:
        return None
    model = layout.model
    is_sum = getattr(model, "name", "") == "sum"
    comps = model.components if is_sum else [model]
    prefixes = [f"{lab}." for lab in model.labels] if is_sum else [""]
    if not 1 <= len(comps) <= 2:
        return None
    wl = layout.wavelengths
    lw = 1 if wl is None else int(wl.size)
    has_d = has_s = 0
    dist, corr, kind = 0, 1, 0
    roles: dict[int, str] = {}
    for prefix, c in zip(prefixes, comps, strict=True):
        name = getattr(c, "name", "")
        if name == "lambert" and not has_d:
            has_d, table = 1, _ROLE_NAMES["lambert"]
        elif name in ("ggx", "beckmann") and not has_s:
            opts = c.options
            if opts.get("anisotropic"):
                return None
            has_s, table = 1, _ROLE_NAMES["micro"]
            dist = 0 if name == "ggx" else 1
            corr = int(opts.get("shadowing") == "correlated")
            kind = FRESNEL_KINDS[opts.get("fresnel")]
        else:
            return None
        for p in c.params:
            if p.name not in table:
                return None
            roles[table[p.name]] = prefix + p.name
    entries = {e.name: e for e in layout.entries}
    ri = np.zeros((4, 5), np.int64)
    rf = np.zeros((5, 4))
    fixed = np.zeros((4, lw))
    th0 = np.zeros((4, lw))
    gvals_list: dict[int, np.ndarray] = {}
    fixed[ALPHA] = 1.0
    th0[ALPHA] = 1.0
    for r, name in roles.items():
        if name in entries:
            e = entries[name]
            t = e.transform
            a, b = t._vbounds
            ri[r] = [1, e.start, int(e.size > 1 or name in layout.band_names),
                     ["identity", "lower", "upper", "interval"].index(t.kind), int(t.log)]
            if ri[r, 2] and e.size != lw:
                return None
            rf[r] = [a, b, t.lo, t.hi]
            start = layout.start_values[name]
            th0[r] = np.broadcast_to(np.asarray(start, float), (lw,))
            linear = (r == KD) or (r == PA and kind == 1)
            if not linear:
                gvals_list[r] = _grid_axis(e, start, per_decade, 3)
        else:
            v = layout.fixed.get(name)
            if v is None:
                return None
            fixed[r] = np.broadcast_to(np.asarray(v, float), (lw,))
            th0[r] = fixed[r]
    n_mesh = int(np.prod([g.size for g in gvals_list.values()])) if gvals_list else 1
    if n_mesh > MAX_GRID:
        return None
    gmax = max([g.size for g in gvals_list.values()], default=1)
    gvals = np.zeros((4, gmax))
    gsize = np.zeros(4, np.int64)
    for r, g in gvals_list.items():
        gvals[r, :g.size] = g
        gsize[r] = g.size
    meta = np.array([has_d, has_s, dist, corr, kind, lw, layout.n_free,
                     _TRANSFORM.get(loss, LINEAR)], np.int64)
    return Plan(meta, ri, rf, fixed, th0, gvals, gsize, roles)


def weights(loss: str, data) -> tuple[np.ndarray, np.ndarray]:
    """(y, w), (N, L) C-contiguous, w 0 where masked: the residual is w * (f - y), or for
    the log and cbrt losses g(w f) - g(w y) with w the cosine (see :data:`LOSSES`)."""
    from .losses import relative_floor

    y = data.values if data.values.ndim == 2 else data.values[:, None]
    m = data.mask if data.mask.ndim == 2 else data.mask[:, None]
    if loss == "wls":
        s = data.sigma if data.sigma.ndim == 2 else data.sigma[:, None]
        w = 1.0 / np.where(m, s, 1.0)
    elif loss in ("cosine", "log", "cbrt"):
        w = np.broadcast_to(np.maximum(data.wi[:, 2], 0.0)[:, None], y.shape)
    elif loss == "relative":
        w = 1.0 / np.maximum(np.abs(y), relative_floor(data))
    else:
        w = np.ones(y.shape)
    w = np.where(m, w, 0.0)
    return (np.ascontiguousarray(np.where(m, y, 0.0), dtype=float),
            np.ascontiguousarray(w, dtype=float))


def solve(pl: Plan, data, loss: str, *, n_starts: int = 3, max_it: int = 400):
    """Fit one problem: ``(u, cost, iterations, status, J^T J, model evaluations)``."""
    y, w = weights(loss, data)
    p = pl.n_free
    u = np.zeros(p)
    A = np.zeros((p, p))
    cost, nit, status, nev = _solve_one(
        np.ascontiguousarray(data.wi, dtype=float), np.ascontiguousarray(data.wo, dtype=float),
        y, w, pl.meta, pl.ri, pl.rf, pl.fixed, pl.th0, pl.gvals, pl.gsize, int(n_starts),
        int(max_it), u, A)
    return u, float(cost), int(nit), int(status), A, int(nev)


def solve_many(pl: Plan, wi, wo, y, w, counts, *, th0=None, n_starts: int = 3,
               max_it: int = 400, parallel: bool = False):
    """Fit T problems of one layout at once (padded (T, N, ...) arrays, ``counts`` rows
    each) without the GIL; over numba's threads with ``parallel=True`` (then from one
    Python thread at a time).

    Returns ``(u (T, P), cost, iterations, status, J^T J (T, P, P), sum (f - y)^2)``.
    """
    t = wi.shape[0]
    p = pl.n_free
    u = np.zeros((t, p))
    A = np.zeros((t, p, p))
    cost = np.zeros(t)
    nit = np.zeros(t, np.int64)
    status = np.zeros(t, np.int64)
    ss = np.zeros(t)
    th0 = np.broadcast_to(pl.th0, (t,) + pl.th0.shape) if th0 is None else th0
    run = _solve_block_parallel if parallel else _solve_block
    run(wi, wo, y, w, np.asarray(counts, np.int64), pl.meta, pl.ri, pl.rf, pl.fixed,
                 np.ascontiguousarray(th0), pl.gvals, pl.gsize, int(n_starts), int(max_it),
                 u, A, cost, nit, status, ss)
    return u, cost, nit, status, A, ss
