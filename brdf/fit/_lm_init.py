"""The compiled initialisation of :mod:`brdf.fit.compiled`: the grid over the
non-linear parameters with the linear amplitudes (albedo, Schlick f0) solved exactly
within their bounds at each point (:func:`_grid_cost`, :func:`_amplitudes`), and the
golden-section variable projection of a chosen start (:func:`_polish`).
"""

from __future__ import annotations

import math

import numpy as np

from .._jit import njit
from ..models.primitives import fresnel_term_grad, geometry_term
from ._lm import _K, _OPTS, ALPHA, FLOOR, KD, PA, PB, _fresnel_chain, _linear_weight, _residual

#: golden-section steps of the polish: the bracket (two grid steps) shrinks 0.618^20 =
#: 7e-5 of it, a start well inside the refinement's quadratic convergence
GOLDEN_STEPS = 20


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
    as brdf.fit.initial.solve_linear), else one joint system.  Under the log and
    cube-root losses the residual is linearised about the data
    (:func:`brdf.fit._lm._linear_weight`, its floor 1e-3 of the largest |w y|), so the
    amplitudes are those of a weighted least squares that weights the small values as
    the compressed loss does.
    """
    has_d, has_s, kind, lw = meta[0], meta[1], meta[4], meta[5]
    K = _K
    lin_d = has_d and ri[KD, 0] == 1
    lin_f = has_s and kind == 1 and ri[PA, 0] == 1
    if not lin_d and not lin_f:
        return
    per_band = (lin_d and ri[KD, 2] == 1) or (lin_f and ri[PA, 2] == 1)
    tr = meta[7]
    floor = 0.0
    if tr != 0:
        for n in range(wi.shape[0]):
            for j in range(lw):
                floor = max(floor, abs(w[n, j] * y[n, j]))
        floor = max(1e-3 * floor, 1e-300)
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
                    off += gg[n] * fresnel_term_grad(kind, cc[n], th[4, j], th[5, j], K)[0]
            t = y[n, j] - off
            wl = _linear_weight(tr, wv, y[n, j], floor)
            w2 = wl * wl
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
            gg[n], cc[n] = geometry_term(wi[n, 0], wi[n, 1], wi[n, 2], wo[n, 0], wo[n, 1],
                                         wo[n, 2], a2, a2, 1.0 / a2, 1.0 / a2, K[5] / a2, dist,
                                         corr, K)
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
                    f += gg[n] * fresnel_term_grad(kind, cc[n], th[4, j], th[5, j], K)[0]
            r = _residual(meta[7], w[n, j], f, y[n, j], rf[FLOOR, 0])[0]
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
