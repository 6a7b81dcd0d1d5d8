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
- the analytic Jacobian (:func:`brdf.models.kernels._geometry_grad`,
  :func:`brdf.models.kernels._fresnel_grad`), accumulated straight into the normal
  equations: a residual row touches at most four columns (albedo[band], alpha,
  eta[band], k[band]), so a per-band fit costs one pass over the samples per
  iteration whatever the number of bands (the block-sparse structure);
- Levenberg-Marquardt steps with Marquardt's scaling (scipy's ``x_scale="jac"``),
  solved by a Cholesky factorisation of the small normal matrix.

It differs from the scipy path of :func:`brdf.fit.fit` in three places: the polish is
a golden-section search rather than scipy's least squares on the tied parameters;
only the starts within :data:`RACE_FACTOR` of the best polished cost are raced; and
the local method is Levenberg-Marquardt instead of scipy's trust-region reflective.
Both converge to the same optimum, to
which this solver iterates until the cost stops changing at 1e-12 relative (tighter
than scipy's 1e-10).  Where the data admit several optima, the two may pick
different ones.  :func:`plan` returns ``None`` for every other model, layout or loss.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from ..models.kernels import FRESNEL_KINDS, _fresnel_grad, _geometry, _geometry_grad, constants

__all__ = ["Plan", "plan", "solve", "solve_many", "LOSSES"]

_OPTS = dict(error_model="numpy", fastmath=False, cache=True)

#: losses whose residual is weights * (f - y), which the compiled solver covers
LOSSES = ("wls", "l2", "cosine", "relative")
#: the lobes it covers (alone, or lambert + one microfacet lobe)
MODELS = ("lambert", "ggx", "beckmann")
KD, ALPHA, PA, PB = 0, 1, 2, 3  # the roles of the parameters
RACE_ITERATIONS = 15
#: golden-section steps of the polish: the bracket (two grid steps) shrinks 0.618^20 =
#: 7e-5 of it, a start well inside the refinement's quadratic convergence
GOLDEN_STEPS = 20
#: starts whose polished cost exceeds the best's by more than this factor are not
#: raced (brdf.fit.fit's scipy path races every start): a start that far behind after
#: variable projection of its non-linear parameters seldom wins
RACE_FACTOR = 2.0
#: termination: the cost changed by < FTOL relative, or the step was < XTOL of |u|
#: (100 x tighter than brdf.fit.fit's default scipy tolerances of 1e-10)
FTOL = 1e-12
XTOL = 1e-12
MAX_GRID = 400
_K = constants(np.float64)  # a global array: numba freezes it into the kernels


# --------------------------------------------------------------- transforms
@njit(inline="always", **_OPTS)
def _logistic(x):
    if x >= 0.0:
        return 1.0 / (1.0 + math.exp(-x))
    e = math.exp(x)
    return e / (1.0 + e)


@njit(inline="always", **_OPTS)
def _softplus(x):
    return max(x, 0.0) + math.log1p(math.exp(-abs(x)))


@njit(inline="always", **_OPTS)
def _softplus_inv(y):
    y = max(y, 1e-300)
    if y > 30.0:
        return y + math.log1p(-math.exp(-min(y, 700.0)))
    return math.log(math.expm1(y))


@njit(inline="always", **_OPTS)
def _natural(u, tkind, a, b, tlog):
    """(theta, dtheta/du) of the maps of brdf.fit.transforms.Transform."""
    if tkind == 0:
        v, dv = u, 1.0
    elif tkind == 1:
        v, dv = a + _softplus(u), _logistic(u)
    elif tkind == 2:
        v, dv = b - _softplus(-u), _logistic(-u)
    else:
        s = _logistic(u)
        v, dv = a + (b - a) * s, (b - a) * s * (1.0 - s)
    if tlog:
        e = math.exp(v)
        return e, dv * e
    return v, dv


@njit(inline="always", **_OPTS)
def _free(theta, tkind, a, b, tlog, margin):
    """u of theta, kept ``margin`` of the interval inside finite bounds (as
    brdf.fit.initial.inside) and at least 1e-9 of it (as Transform.to_free)."""
    v = math.log(max(theta, 1e-300)) if tlog else theta
    if tkind == 3:
        span = b - a
        v = min(max(v, a + margin * span), b - margin * span)
        p = (v - a) / span
        p = min(max(p, 1e-15), 1.0 - 1e-15)
        return math.log(p) - math.log1p(-p)
    if tkind == 1:
        return _softplus_inv(max(v - a, 1e-9))
    if tkind == 2:
        return -_softplus_inv(max(b - v, 1e-9))
    return v


# ------------------------------------------------------------ model pieces
@njit(inline="always", **_OPTS)
def _params(u, ri, rf, fixed, kind, lw, th, dth, cols):
    """Natural values th[r, l], dtheta/du dth[r, l] and columns cols[r, l] (-1: fixed)."""
    for r in range(4):
        for j in range(lw):
            if ri[r, 0]:
                c = ri[r, 1] + (j if ri[r, 2] else 0)
                th[r, j], dth[r, j] = _natural(u[c], ri[r, 3], rf[r, 0], rf[r, 1], ri[r, 4])
                cols[r, j] = c
            else:
                th[r, j], dth[r, j], cols[r, j] = fixed[r, j], 0.0, -1


@njit(inline="always", **_OPTS)
def _fresnel_chain(kind, eta, k):
    """(p1, p2, dp1/dpa, dp2/dpa, dp1/dpb, dp2/dpb) of the kernels' Fresnel convention."""
    if kind == 3:
        return (eta * eta - k * k, 4.0 * eta * eta * k * k, 2.0 * eta, 8.0 * eta * k * k,
                -2.0 * k, 8.0 * eta * eta * k)
    if kind == 2:
        return eta, 1.0 / (eta * eta), 1.0, -2.0 / (eta * eta * eta), 0.0, 0.0
    if kind == 1:
        return eta, 0.0, 1.0, 0.0, 0.0, 0.0
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


@njit(nogil=True, **_OPTS)
def _accumulate(u, wi, wo, y, w, meta, ri, rf, fixed, want, A, g, th, dth, cols, fr):
    """0.5 * sum r^2 at u; with ``want`` also A = J^T J and g = J^T r (J in u)."""
    has_d, has_s, dist, corr, kind, lw, p = (meta[0], meta[1], meta[2], meta[3], meta[4],
                                              meta[5], meta[6])
    K = _K
    _params(u, ri, rf, fixed, kind, lw, th, dth, cols)
    for j in range(lw):
        q = _fresnel_chain(kind, th[PA, j], th[PB, j])
        for t in range(6):
            fr[t, j] = q[t]
    if want:
        for i in range(p):
            g[i] = 0.0
            for k in range(p):
                A[i, k] = 0.0
    alpha = th[ALPHA, 0]
    cost = 0.0
    idx = np.empty(4, np.int64)
    val = np.empty(4)
    for n in range(wi.shape[0]):
        above = wi[n, 2] > 0.0 and wo[n, 2] > 0.0
        gg = 0.0
        cc = 1.0
        dg = 0.0
        if above and has_s:
            gg, cc, dgx, dgy = _geometry_grad(wi[n, 0], wi[n, 1], wi[n, 2], wo[n, 0], wo[n, 1],
                                              wo[n, 2], alpha, alpha, dist, corr, K)
            dg = dgx + dgy
        for j in range(lw):
            wv = w[n, j]
            if wv == 0.0:
                continue
            f = 0.0
            F = 1.0
            d1 = 0.0
            d2 = 0.0
            if above:
                if has_d:
                    f += th[KD, j] * K[5]
                if has_s:
                    F, d1, d2 = _fresnel_grad(kind, cc, fr[0, j], fr[1, j], K)
                    f += gg * F
            res = wv * (f - y[n, j])
            cost += res * res
            if not want or not above:
                continue
            m = 0
            if has_d and cols[KD, j] >= 0:
                idx[m] = cols[KD, j]
                val[m] = wv * K[5] * dth[KD, j]
                m += 1
            if has_s:
                if cols[ALPHA, 0] >= 0:
                    idx[m] = cols[ALPHA, 0]
                    val[m] = wv * dg * F * dth[ALPHA, 0]
                    m += 1
                if cols[PA, j] >= 0:
                    idx[m] = cols[PA, j]
                    val[m] = wv * gg * (d1 * fr[2, j] + d2 * fr[3, j]) * dth[PA, j]
                    m += 1
                if cols[PB, j] >= 0:
                    idx[m] = cols[PB, j]
                    val[m] = wv * gg * (d1 * fr[4, j] + d2 * fr[5, j]) * dth[PB, j]
                    m += 1
            for a in range(m):
                g[idx[a]] += val[a] * res
                for b in range(m):
                    A[idx[a], idx[b]] += val[a] * val[b]
    return 0.5 * cost


@njit(inline="always", **_OPTS)
def _cholesky_solve(M, rhs, out, L):
    """Solve M out = rhs (M symmetric positive definite); False when it is not."""
    p = M.shape[0]
    for i in range(p):
        for k in range(i + 1):
            s = M[i, k]
            for t in range(k):
                s -= L[i, t] * L[k, t]
            if i == k:
                if not s > 0.0:
                    return False
                L[i, i] = math.sqrt(s)
            else:
                L[i, k] = s / L[k, k]
    for i in range(p):
        s = rhs[i]
        for t in range(i):
            s -= L[i, t] * out[t]
        out[i] = s / L[i, i]
    for i in range(p - 1, -1, -1):
        s = out[i]
        for t in range(i + 1, p):
            s -= L[t, i] * out[t]
        out[i] = s / L[i, i]
    return True


@njit(nogil=True, **_OPTS)
def _lm(u, max_it, wi, wo, y, w, meta, ri, rf, fixed, work):
    """Levenberg-Marquardt from u (modified in place): (cost, iterations, status,
    evaluations).

    status: 2 the cost changed by < FTOL relative, 3 the step was < XTOL of |u|,
    1 the scaled gradient vanished, 0 the iteration budget ran out.
    """
    A, A2, M, L, g, g2, step, un, D2, th, dth, cols, fr = work
    p = u.shape[0]
    cost = _accumulate(u, wi, wo, y, w, meta, ri, rf, fixed, True, A, g, th, dth, cols, fr)
    n_acc = 1
    lam = 1e-3
    for i in range(p):
        D2[i] = 0.0
    status = 0
    it = 0
    while it < max_it:
        it += 1
        gmax = 0.0
        for i in range(p):
            D2[i] = max(D2[i], A[i, i])
            if D2[i] <= 0.0:
                D2[i] = 1.0
            gmax = max(gmax, abs(g[i]) / math.sqrt(D2[i]))
        if gmax <= 1e-15 * max(math.sqrt(2.0 * cost), 1e-300):
            status = 1
            break
        accepted = False
        while not accepted:
            for i in range(p):
                for k in range(p):
                    M[i, k] = A[i, k]
                M[i, i] += lam * D2[i]
                g2[i] = -g[i]
            if not _cholesky_solve(M, g2, step, L):
                lam *= 4.0
                if lam > 1e30:
                    break
                continue
            for i in range(p):
                un[i] = u[i] + step[i]
            new = _accumulate(un, wi, wo, y, w, meta, ri, rf, fixed, True, A2, g2, th, dth,
                              cols, fr)
            n_acc += 1
            if new <= cost and math.isfinite(new):
                accepted = True
            else:
                lam *= 4.0
                if lam > 1e30:
                    break
        if not accepted:
            status = 3
            break
        drop = cost - new
        sn = 0.0
        un_ = 0.0
        for i in range(p):
            sn += step[i] * step[i]
            un_ += un[i] * un[i]
            u[i] = un[i]
            g[i] = g2[i]
            for k in range(p):
                A[i, k] = A2[i, k]
        cost = new
        lam = max(lam * 0.25, 1e-15)
        if drop <= FTOL * cost:
            status = 2
            break
        if math.sqrt(sn) <= XTOL * (XTOL + math.sqrt(un_)):
            status = 3
            break
    return cost, it, status, n_acc


# ---------------------------------------------------------- initialisation
@njit(inline="always", **_OPTS)
def _box2(a11, a12, a22, h1, h2, lo1, hi1, lo2, hi2):
    """argmin x^T A x - 2 h^T x over the box, two unknowns (exact: faces enumerated)."""
    det = a11 * a22 - a12 * a12
    if det > 1e-14 * max(a11 * a22, 1e-300):
        x1 = (h1 * a22 - h2 * a12) / det
        x2 = (h2 * a11 - h1 * a12) / det
        if lo1 <= x1 <= hi1 and lo2 <= x2 <= hi2:
            return x1, x2
    best = np.inf
    b1 = lo1
    b2 = lo2
    for face in range(4):
        if face < 2:
            x1 = lo1 if face == 0 else hi1
            x2 = (h2 - a12 * x1) / a22 if a22 > 0.0 else lo2
            x2 = min(max(x2, lo2), hi2)
        else:
            x2 = lo2 if face == 2 else hi2
            x1 = (h1 - a12 * x2) / a11 if a11 > 0.0 else lo1
            x1 = min(max(x1, lo1), hi1)
        q = a11 * x1 * x1 + 2.0 * a12 * x1 * x2 + a22 * x2 * x2 - 2.0 * (h1 * x1 + h2 * x2)
        if q < best:
            best, b1, b2 = q, x1, x2
    return b1, b2


@njit(nogil=True, **_OPTS)
def _amplitudes(wi, wo, y, w, meta, ri, rf, th, gg, cc, sums):
    """Solve the linear amplitudes (albedo, Schlick f0) into th at the other th values.

    Per band when either is per band (a shared one then takes the mean over bands,
    as brdf.fit.initial.solve_linear), else one joint system.
    """
    has_d, has_s, kind, lw = meta[0], meta[1], meta[4], meta[5]
    K = _K
    lin_d = has_d and ri[KD, 0] == 1
    lin_f = has_s and kind == 1 and ri[PA, 0] == 1
    if not lin_d and not lin_f:
        return
    per_band = (lin_d and ri[KD, 2] == 1) or (lin_f and ri[PA, 2] == 1)
    for j in range(lw):
        for t in range(5):
            sums[j, t] = 0.0
    for n in range(wi.shape[0]):
        if not (wi[n, 2] > 0.0 and wo[n, 2] > 0.0):
            continue
        m5 = 0.0
        if has_s and kind == 1:
            m = 1.0 - cc[n]
            m5 = m * m * m * m * m
        for j in range(lw):
            wv = w[n, j]
            if wv == 0.0:
                continue
            # f = off + x1 b1 + x2 b2 (x1 albedo, x2 f0)
            off = 0.0
            b1 = K[5] if lin_d else 0.0
            b2 = 0.0
            if has_d and not lin_d:
                off += th[KD, j] * K[5]
            if has_s:
                if lin_f:
                    off += gg[n] * m5
                    b2 = gg[n] * (1.0 - m5)
                else:
                    off += gg[n] * _fresnel_grad(kind, cc[n], th[4, j], th[5, j], K)[0]
            t = y[n, j] - off
            w2 = wv * wv
            jj = j if per_band else 0
            sums[jj, 0] += w2 * b1 * b1
            sums[jj, 1] += w2 * b1 * b2
            sums[jj, 2] += w2 * b2 * b2
            sums[jj, 3] += w2 * b1 * t
            sums[jj, 4] += w2 * b2 * t
    nb = lw if per_band else 1
    md = 0.0
    mf = 0.0
    for jj in range(nb):
        s = sums[jj]
        if lin_d and lin_f:
            x1, x2 = _box2(s[0], s[1], s[2], s[3], s[4], rf[KD, 2], rf[KD, 3], rf[PA, 2],
                           rf[PA, 3])
        elif lin_d:
            x1 = s[3] / s[0] if s[0] > 0.0 else th[KD, jj]
            x1, x2 = min(max(x1, rf[KD, 2]), rf[KD, 3]), 0.0
        else:
            x2 = s[4] / s[2] if s[2] > 0.0 else th[PA, jj]
            x1, x2 = 0.0, min(max(x2, rf[PA, 2]), rf[PA, 3])
        md += x1
        mf += x2
        for j in range(lw):
            if jj == j or not per_band:
                if lin_d and (ri[KD, 2] == 1 or not per_band):
                    th[KD, j] = x1
                if lin_f and (ri[PA, 2] == 1 or not per_band):
                    th[PA, j] = x2
    if per_band:
        for j in range(lw):
            if lin_d and ri[KD, 2] == 0:
                th[KD, j] = md / nb
            if lin_f and ri[PA, 2] == 0:
                th[PA, j] = mf / nb


@njit(nogil=True, **_OPTS)
def _grid_cost(wi, wo, y, w, meta, ri, rf, th0, gvals, point, th, gg, cc, sums):
    """Cost at one grid point (amplitudes solved); th holds its natural values."""
    vals = np.full(4, np.nan)
    for r in range(4):
        if point[r] >= 0:
            vals[r] = gvals[r, point[r]]
    return _point_cost(wi, wo, y, w, meta, ri, rf, th0, vals, th, gg, cc, sums)


@njit(nogil=True, **_OPTS)
def _point_cost(wi, wo, y, w, meta, ri, rf, th0, vals, th, gg, cc, sums):
    """Cost with the non-linear roles at ``vals`` (NaN: th0's) and the amplitudes solved
    (variable projection); th holds the natural values."""
    has_s, dist, corr, kind, lw = meta[1], meta[2], meta[3], meta[4], meta[5]
    K = _K
    for r in range(4):
        for j in range(lw):
            th[r, j] = th0[r, j]
    for r in range(4):  # the non-linear roles, tied across bands
        if not math.isnan(vals[r]):
            for j in range(lw):
                th[r, j] = vals[r]
    for j in range(lw):
        q = _fresnel_chain(kind, th[PA, j], th[PB, j])
        th[4, j], th[5, j] = q[0], q[1]
    a = th[ALPHA, 0]
    a2 = a * a
    for n in range(wi.shape[0]):
        if has_s and wi[n, 2] > 0.0 and wo[n, 2] > 0.0:
            gg[n], cc[n] = _geometry(wi[n, 0], wi[n, 1], wi[n, 2], wo[n, 0], wo[n, 1], wo[n, 2],
                                     a2, a2, 1.0 / a2, 1.0 / a2, K[5] / a2, dist, corr, K)
        else:
            gg[n], cc[n] = 0.0, 1.0
    _amplitudes(wi, wo, y, w, meta, ri, rf, th, gg, cc, sums)
    for j in range(lw):  # Schlick's f0 may have been solved
        th[4, j] = _fresnel_chain(kind, th[PA, j], th[PB, j])[0]
    cost = 0.0
    for n in range(wi.shape[0]):
        above = wi[n, 2] > 0.0 and wo[n, 2] > 0.0
        for j in range(lw):
            if w[n, j] == 0.0:
                continue
            f = 0.0
            if above:
                if meta[0]:
                    f += th[KD, j] * K[5]
                if has_s:
                    f += gg[n] * _fresnel_grad(kind, cc[n], th[4, j], th[5, j], K)[0]
            r = w[n, j] * (f - y[n, j])
            cost += r * r
    return 0.5 * cost


@njit(nogil=True, **_OPTS)
def _polish(wi, wo, y, w, meta, ri, rf, th0, gvals, gsize, point, th, gg, cc, sums):
    """Variable projection from a grid point: each non-linear role in turn minimised by
    golden section between its grid neighbours (in log space for log parameters), the
    amplitudes re-solved at every trial (as brdf.fit.initial's polish).  Returns the
    cost and the number of evaluations; th holds the polished natural values."""
    vals = np.full(4, np.nan)
    n_nl = 0
    for r in range(4):
        if point[r] >= 0:
            vals[r] = gvals[r, point[r]]
            n_nl += 1
    invphi = 0.6180339887498949
    n_ev = 1
    for _sweep in range(2 if n_nl > 1 else 1):
        for r in range(4):
            if point[r] < 0 or gsize[r] < 2:
                continue
            i = point[r]
            lo = gvals[r, max(i - 1, 0)]
            hi = gvals[r, min(i + 1, gsize[r] - 1)]
            lg = ri[r, 4] == 1 and lo > 0.0
            a = math.log(lo) if lg else lo
            b = math.log(hi) if lg else hi
            c = b - invphi * (b - a)
            d = a + invphi * (b - a)
            vals[r] = math.exp(c) if lg else c
            fc = _point_cost(wi, wo, y, w, meta, ri, rf, th0, vals, th, gg, cc, sums)
            vals[r] = math.exp(d) if lg else d
            fd = _point_cost(wi, wo, y, w, meta, ri, rf, th0, vals, th, gg, cc, sums)
            n_ev += GOLDEN_STEPS + 2
            for _ in range(GOLDEN_STEPS):
                if fc < fd:
                    b, d, fd = d, c, fc
                    c = b - invphi * (b - a)
                    vals[r] = math.exp(c) if lg else c
                    fc = _point_cost(wi, wo, y, w, meta, ri, rf, th0, vals, th, gg, cc, sums)
                else:
                    a, c, fc = c, d, fd
                    d = a + invphi * (b - a)
                    vals[r] = math.exp(d) if lg else d
                    fd = _point_cost(wi, wo, y, w, meta, ri, rf, th0, vals, th, gg, cc, sums)
            x = 0.5 * (a + b)
            vals[r] = math.exp(x) if lg else x
    return _point_cost(wi, wo, y, w, meta, ri, rf, th0, vals, th, gg, cc, sums), n_ev


@njit(nogil=True, **_OPTS)
def _solve_one(wi, wo, y, w, meta, ri, rf, fixed, th0, gvals, gsize, n_starts, max_it,
               u_out, A_out):
    """The whole fit of one problem: grid, polish, race, refinement.

    Returns (cost, iterations, status, model evaluations over the data)."""
    lw, p = meta[5], meta[6]
    n = wi.shape[0]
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
    # polish the chosen grid points (not the model's own start) by variable projection;
    # keep a polished point when it is better
    n_grid = 0
    for r in range(4):
        if gsize[r] > 0:
            n_grid += 1
    lin = (meta[0] and ri[KD, 0] == 1) or (meta[1] and meta[4] == 1 and ri[PA, 0] == 1)
    if lin and n_grid > 0:
        for t in range(n_ch):
            q = chosen[t]
            if q == 0:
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
        p = u_out.shape[1]
        A = np.zeros((p, p))
        g = np.zeros(p)
        ss_out[t] = 2.0 * _accumulate(u_out[t], wi[t, :m], wo[t, :m], y[t, :m], used, meta, ri,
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

    meta: np.ndarray  # has_d, has_s, dist, corr, kind, L, P
    ri: np.ndarray  # (4, 5) free, first column, per band, map kind, log
    rf: np.ndarray  # (4, 4) fitted-space bounds a, b; natural bounds lo, hi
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
    rf = np.zeros((4, 4))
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
    meta = np.array([has_d, has_s, dist, corr, kind, lw, layout.n_free], np.int64)
    return Plan(meta, ri, rf, fixed, th0, gvals, gsize, roles)


def weights(loss: str, data) -> tuple[np.ndarray, np.ndarray]:
    """(y, w), (N, L) C-contiguous: the residual is w * (f - y), 0 where masked."""
    from .losses import _relative_floor

    y = data.values if data.values.ndim == 2 else data.values[:, None]
    m = data.mask if data.mask.ndim == 2 else data.mask[:, None]
    if loss == "wls":
        s = data.sigma if data.sigma.ndim == 2 else data.sigma[:, None]
        w = 1.0 / np.where(m, s, 1.0)
    elif loss == "cosine":
        w = np.broadcast_to(np.maximum(data.wi[:, 2], 0.0)[:, None], y.shape)
    elif loss == "relative":
        w = 1.0 / np.maximum(np.abs(y), _relative_floor(data))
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
