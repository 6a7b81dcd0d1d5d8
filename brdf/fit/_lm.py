"""The compiled Levenberg-Marquardt core of :mod:`brdf.fit.compiled`.

The change of variables of :mod:`brdf.fit.transforms` in numba, the residuals of
Lambert + GGX/Beckmann with their analytic Jacobian accumulated straight into the
normal equations (:func:`_accumulate`), a small Cholesky solver and the
Levenberg-Marquardt loop (:func:`_lm`).  Every function is ``nogil``.
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..models.kernels import constants
from ..models.primitives import fresnel_term_grad, geometry_term_grad

_OPTS = dict(error_model="numpy", fastmath=False, cache=True)
KD, ALPHA, PA, PB = 0, 1, 2, 3  # the roles of the parameters
#: the loss transform of meta[7]: the residual of a value is r = w (f - y) (LINEAR:
#: wls, l2, cosine, relative), ln(1 + w f) - ln(1 + w y) (LOG) or
#: (w f)^(1/3) - (w y)^(1/3) (CBRT), w the cosine for the last two
#: (brdf.fit.losses.residual_function)
LINEAR, LOG, CBRT = 0, 1, 2
#: the row of the plan's rf that holds the cube root's derivative floor (sr^-1):
#: d (x^(1/3)) / dx is infinite at x = 0, so |x| is bounded below there at
#: 1e-9 of the largest |y| (brdf.fit.objective.residual_derivative's floor)
FLOOR = 4
_LOG_EDGE = -1.0 + 1e-12  # the clamp of brdf.fit.losses._log1p_safe
#: termination: the cost changed by < FTOL relative, or the step was < XTOL of |u|
#: (100 x tighter than brdf.fit.fit's default scipy tolerances of 1e-10)
FTOL = 1e-12
XTOL = 1e-12
#: ... or, over the last CREEP_WINDOW iterations, the cost fell by less than
#: CREEP_FTOL relative an iteration on average: the loop is creeping along directions
#: the data hardly determine (a lobe narrower than the sampling of svbrdf-spots.h5:
#: 10 525 iterations from cost 174.370 to 174.365, 5e-9 relative an iteration, where
#: a converging Levenberg-Marquardt loop gains orders of magnitude within a few)
CREEP_WINDOW = 10
CREEP_FTOL = 1e-8
_K = constants(np.float64)  # a global array: numba freezes it into the kernels


# ------------------------------------------------------------------- losses
@njit(inline="always", **_OPTS)
def _cbrt(x):
    """The real cube root (odd)."""
    return math.copysign(abs(x) ** (1.0 / 3.0), x)


@njit(inline="always", **_OPTS)
def _residual(tr, wv, f, yv, floor):
    """(r, dr/df) of one value under the loss transform ``tr`` (:data:`LINEAR`,
    :data:`LOG`, :data:`CBRT`); ``wv`` its weight (the cosine for LOG, CBRT), ``floor``
    the lower bound of |w f| in the cube root's derivative."""
    if tr == LINEAR:
        return wv * (f - yv), wv
    x = wv * f
    if tr == LOG:
        ty = math.log1p(max(wv * yv, _LOG_EDGE))
        if x > _LOG_EDGE:
            return math.log1p(x) - ty, wv / (1.0 + x)
        return math.log1p(_LOG_EDGE) - ty, 0.0
    c = _cbrt(max(abs(x), floor))
    return _cbrt(x) - _cbrt(wv * yv), wv / (3.0 * c * c)


@njit(inline="always", **_OPTS)
def _linear_weight(tr, wv, yv, floor):
    """The weight of a value in the linear amplitude solve: dr/df at f = y (the loss
    linearised about the data), |w y| bounded below at ``floor``."""
    if tr == LINEAR:
        return wv
    x = max(wv * yv, floor)
    if tr == LOG:
        return wv / (1.0 + x)
    c = _cbrt(x)
    return wv / (3.0 * c * c)


def derivative_floor(y: np.ndarray) -> float:
    """:data:`FLOOR`'s value for the targets ``y`` (0 where masked): 1e-9 of the largest
    |y|, at least 1e-300 (as :func:`brdf.fit.losses.relative_floor`)."""
    return max(1e-9 * float(np.max(np.abs(y), initial=0.0)), 1e-300)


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
    tr = meta[7]
    floor = rf[FLOOR, 0]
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
            gg, cc, dgx, dgy = geometry_term_grad(wi[n, 0], wi[n, 1], wi[n, 2], wo[n, 0],
                                                  wo[n, 1], wo[n, 2], alpha, alpha, dist, corr, K)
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
                    F, d1, d2 = fresnel_term_grad(kind, cc, fr[0, j], fr[1, j], K)
                    f += gg * F
            res, wv = _residual(tr, wv, f, y[n, j], floor)  # wv: dr/df from here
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
    1 the scaled gradient vanished, 4 the cost fell by < CREEP_FTOL relative an
    iteration over the last CREEP_WINDOW ones, 0 the iteration budget ran out.
    """
    A, A2, M, L, g, g2, step, un, D2, th, dth, cols, fr = work
    p = u.shape[0]
    cost = _accumulate(u, wi, wo, y, w, meta, ri, rf, fixed, True, A, g, th, dth, cols, fr)
    window = np.full(CREEP_WINDOW, np.inf)  # the costs of the last iterations (a ring)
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
        old = window[it % CREEP_WINDOW]  # the cost CREEP_WINDOW iterations ago
        window[it % CREEP_WINDOW] = cost
        cost = new
        lam = max(lam * 0.25, 1e-15)
        if drop <= FTOL * cost:
            status = 2
            break
        if old - cost <= CREEP_WINDOW * CREEP_FTOL * cost:
            status = 4
            break
        if math.sqrt(sn) <= XTOL * (XTOL + math.sqrt(un_)):
            status = 3
            break
    return cost, it, status, n_acc


def lm_refine(u0, max_it, wi, wo, y, w, meta, ri, rf, fixed):
    """:func:`_lm` from ``u0`` (not modified) with its work arrays allocated:
    ``(u, cost, iterations, status, evaluations)``.  The arrays are those of a
    :class:`brdf.fit.compiled.Plan` and of :func:`brdf.fit.compiled.weights`."""
    p, lw = u0.shape[0], int(meta[5])
    work = (np.zeros((p, p)), np.zeros((p, p)), np.zeros((p, p)), np.zeros((p, p)),
            np.zeros(p), np.zeros(p), np.zeros(p), np.zeros(p), np.zeros(p),
            np.zeros((4, lw)), np.zeros((4, lw)), np.zeros((4, lw), np.int64),
            np.zeros((6, lw)))
    u = np.array(u0, dtype=float, copy=True)
    rf = np.array(rf, dtype=float, copy=True)
    rf[FLOOR, 0] = derivative_floor(y)
    cost, it, status, ev = _lm(u, int(max_it), wi, wo, y, w, meta, ri, rf, fixed, work)
    return u, float(cost), int(it), int(status), int(ev)
