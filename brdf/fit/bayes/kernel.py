"""The log-likelihood of a batch of walkers in one compiled pass.

emcee hands the log-posterior all walkers at once (``vectorize=True``).  Everything
about a sample that does not depend on the parameters is computed ONCE per
dataset (:func:`geometry`): the renormalised directions, the squared components
of the half vector, |h|², cos θd, the cosines of the arms.  The kernel
(:func:`loglike`) then loops over samples (and their aperture points) with the
walkers innermost: per point it evaluates D, G and the Fresnel factor for a block
of walkers side by side (a loop the compiler vectorises: the walkers are
independent lanes), and per value it adds the weighted residual to each walker's
running sums.  No (walkers, samples) temporary is formed; one thread runs the
whole batch in blocks of :data:`BLOCK` walkers (``prange`` over blocks when numba
has more threads).

Per walker the arithmetic is that of :func:`brdf.models.primitives.geometry_term` and
:func:`~brdf.models.primitives.fresnel_term` in the same order (the same compiled
Fresnel function is called), and each walker's sums run over the samples in the
same order as the model path: the values are those of the model walker by walker
to float rounding (bitwise, for the Gaussian likelihood without the instrument,
against the per-walker kernel this replaced).

Likelihoods: Gaussian, with linear amplitudes (diffuse albedo, Schlick's f0)
integrated out exactly (:mod:`.marginal` states the algebra), or Student-t; both
with or without the instrument's aperture points (:mod:`.forward`) and the
discrepancy / noise variance terms (:mod:`.likelihood`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from ..._jit import njit
from ...models.primitives import beckmann_m, fresnel_term, unit_pair

__all__ = ["geometry", "loglike", "BLOCK", "N_GEO"]

_OPTS = dict(error_model="numpy", fastmath=False, cache=True)
_LOG_2PI = math.log(2.0 * math.pi)

#: walkers evaluated side by side (the inner, vectorised loop)
BLOCK = 16
#: columns of :func:`geometry`
N_GEO = 13


@njit(**_OPTS)
def geometry(wi, wo, K, out):
    """Parameter-free geometry of every direction pair into ``out`` (P, N_GEO).

    Columns: wi_x, wi_y, wi_z², wi_z, wo_x, wo_y, wo_z², wo_z (renormalised as in
    :func:`brdf.models.primitives.geometry_term`), h_x², h_y², h_z², |h|², cos θd
    (h = wi + wo).
    """
    for p in range(wi.shape[0]):
        wix, wiy, wiz = wi[p, 0], wi[p, 1], wi[p, 2]
        wox, woy, woz = wo[p, 0], wo[p, 1], wo[p, 2]
        # the renormalisation of brdf.models.primitives.geometry_term (the same function)
        wix, wiy, wiz, wox, woy, woz = unit_pair(wix, wiy, wiz, wox, woy, woz, K)
        hx = wix + wox
        hy = wiy + woy
        hz = wiz + woz
        h2 = hx * hx + hy * hy + hz * hz
        out[p, 0] = wix
        out[p, 1] = wiy
        out[p, 2] = wiz * wiz
        out[p, 3] = wiz
        out[p, 4] = wox
        out[p, 5] = woy
        out[p, 6] = woz * woz
        out[p, 7] = woz
        out[p, 8] = hx * hx
        out[p, 9] = hy * hy
        out[p, 10] = hz * hz
        out[p, 11] = h2
        out[p, 12] = K[1] * math.sqrt(h2)


@njit(inline="always", **_OPTS)
def _ggx_g(gp, a2, ia2, norm, corr, K, g):
    """D G / (4 cosθi cosθo) of one point for every walker (GGX); a branch-free loop."""
    wix, wiy, zi2, wiz = gp[0], gp[1], gp[2], gp[3]
    wox, woy, zo2, woz = gp[4], gp[5], gp[6], gp[7]
    hx2, hy2, hz2, h2 = gp[8], gp[9], gp[10], gp[11]
    tiny, two = K[7], K[3]
    for w in range(a2.shape[0]):
        ax2 = a2[w]
        iax2 = ia2[w]
        q = hx2 * iax2 + hy2 * iax2 + hz2
        r = h2 / max(q, tiny)
        ri = math.sqrt(zi2 + (ax2 * wix * wix + ax2 * wiy * wiy))
        ro = math.sqrt(zo2 + (ax2 * wox * wox + ax2 * woy * woy))
        # a select, not a branch: both shadowing forms cost a few flops
        den = two * (woz * ri + wiz * ro) if corr else (wiz + ri) * (woz + ro)
        g[w] = norm[w] * r * r / den


@njit(inline="always", **_OPTS)
def _beckmann_g(gp, a2, ia2, norm, corr, K, g):
    """D G / (4 cosθi cosθo) of one point for every walker (Beckmann)."""
    wix, wiy, wiz = gp[0], gp[1], gp[3]
    wox, woy, woz = gp[4], gp[5], gp[7]
    hx2, hy2, hz2, h2 = gp[8], gp[9], gp[10], gp[11]
    hzm = max(hz2, K[7])
    for w in range(a2.shape[0]):
        ax2 = a2[w]
        iax2 = ia2[w]
        tt = (hx2 * iax2 + hy2 * iax2) / hzm
        r = h2 / hzm
        d = norm[w] * math.exp(-tt) * r * r
        mi = beckmann_m(wiz, ax2 * wix * wix + ax2 * wiy * wiy, K)
        mo = beckmann_m(woz, ax2 * wox * wox + ax2 * woy * woy, K)
        if corr:
            den = K[4] * ((woz * mi + wiz * mo) - wiz * woz)
        else:
            den = K[4] * mi * mo
        g[w] = d / den


@njit(inline="always", **_OPTS)
def _conductor(c, p1, p2, K, wt, g, s_b):
    """s_b += wt g F_conductor(c) for every walker (:func:`fresnel_term` kind 3)."""
    for w in range(g.shape[0]):
        s_b[w] += wt * g[w] * fresnel_term(3, c, p1[w], p2[w], K)


@njit(inline="always", **_OPTS)
def _spec_point(gp, wt, a2, ia2, norm, p1, p2, fixed, dist, corr, kind, lin_f0, K, g, s_a,
                s_b):
    """Add one aperture point's specular term (weight ``wt``) to the walkers' sums.

    ``p1``, ``p2`` and ``s_b`` are (F, walkers): F = 1, or one Fresnel row per band when
    eta (and k) vary per band (the geometry ``g`` is shared by the rows).
    """
    c = gp[12]
    n = a2.shape[0]
    if dist == 0:
        _ggx_g(gp, a2, ia2, norm, corr, K, g)
    else:
        _beckmann_g(gp, a2, ia2, norm, corr, K, g)
    if lin_f0:  # Schlick with f0 integrated out: f = g (1 - t) f0 + g t
        t = K[2] - c
        t2 = t * t
        t = t2 * t2 * t
        for w in range(n):
            s_a[w] += wt * g[w] * (K[2] - t)
            s_b[0, w] += wt * g[w] * t
    elif fixed >= 0.0:
        for w in range(n):
            s_b[0, w] += wt * g[w] * fixed
    elif kind == 3:
        for f in range(s_b.shape[0]):
            _conductor(c, p1[f], p2[f], K, wt, g, s_b[f])
    else:
        for f in range(s_b.shape[0]):
            for w in range(n):
                s_b[f, w] += wt * g[w] * fresnel_term(kind, c, p1[f, w], p2[f, w], K)


@njit(inline="always", **_OPTS)
def _finish(A, r, c, slv, m, p0, mu0, lo, hi, want, mean_row, linv_row):
    """ln marginal likelihood of one walker from its sums (Cholesky of A, truncation)."""
    for jj in range(m):
        A[jj, jj] += p0[jj]
        r[jj] += p0[jj] * mu0[jj]
        c += p0[jj] * mu0[jj] * mu0[jj]
    total = -0.5 * c - 0.5 * slv
    if m == 0:
        return total
    L = np.zeros((m, m))
    for jj in range(m):
        s = A[jj, jj]
        for kk in range(jj):
            s -= L[jj, kk] * L[jj, kk]
        if not s > 0.0:
            return -math.inf
        L[jj, jj] = math.sqrt(s)
        for ii in range(jj + 1, m):
            s2 = A[ii, jj]
            for kk in range(jj):
                s2 -= L[ii, kk] * L[jj, kk]
            L[ii, jj] = s2 / L[jj, jj]
    Li = np.zeros((m, m))  # L⁻¹, lower triangular
    for jj in range(m):
        Li[jj, jj] = 1.0 / L[jj, jj]
        for ii in range(jj + 1, m):
            s3 = 0.0
            for kk in range(jj, ii):
                s3 -= L[ii, kk] * Li[kk, jj]
            Li[ii, jj] = s3 / L[ii, ii]
    quad = 0.0
    logdet = 0.0
    z = np.zeros(m)
    for ii in range(m):
        s4 = 0.0
        for kk in range(ii + 1):
            s4 += Li[ii, kk] * r[kk]
        z[ii] = s4
        quad += s4 * s4
        logdet += 2.0 * math.log(L[ii, ii])
    total += 0.5 * quad - 0.5 * logdet + 0.5 * m * _LOG_2PI
    for jj in range(m):  # mean = Liᵀ z; var_jj = Σ_k Li[k, jj]²
        mu = 0.0
        var = 0.0
        for kk in range(jj, m):
            mu += Li[kk, jj] * z[kk]
            var += Li[kk, jj] * Li[kk, jj]
        total += _mass(lo[jj], hi[jj], mu, math.sqrt(var))
        if want:
            mean_row[jj] = mu
    if want:
        for ii in range(m):
            for kk in range(m):
                linv_row[ii, kk] = Li[ii, kk]
    return total


@njit(inline="always", **_OPTS)
def _mass(lo, hi, mu, sd):
    """ln P(lo <= x <= hi) for x ~ N(mu, sd²), accurate in both tails."""
    a = (lo - mu) / sd
    b = (hi - mu) / sd
    r2 = math.sqrt(2.0)
    if a > 0.0:
        p = 0.5 * (math.erfc(a / r2) - math.erfc(b / r2))
    else:
        p = 0.5 * (math.erfc(-b / r2) - math.erfc(-a / r2))
    return math.log(p) if p > 0.0 else -math.inf


#: layout of the integer configuration of :func:`loglike`
ICFG = ("has_d", "has_s", "dist", "corr", "kind", "lin_kd", "lin_f0", "m", "student",
        "c_alpha", "c_eta", "c_k", "c_f0", "kd_mode", "kd_col", "kd_n", "c_disc", "c_noise",
        "eta_n", "k_n")
#: layout of its float configuration (the v_* are the values of roles without a column)
FCFG = ("slv0", "nu", "c_t", "v_alpha", "v_eta", "v_k", "v_f0")


@njit(inline="always", **_OPTS)
def _role(theta, w, col, value):
    return theta[w, col] if col >= 0 else value


@njit(parallel=True, **_OPTS)
def loglike(geo, pw, seg, dbase, y, sig2, iv0, lv0, fref2, mask, theta, icfg, fcfg, kd_fixed,
            fixed_f, p0, mu0, lo, hi, K, want, out, mean_out, linv_out):
    """ln likelihood of every walker (rows of natural values ``theta``) into ``out`` (W,).

    geo (P, N_GEO), pw (P,), seg (N + 1,): the aperture points of the samples, their
    weights (0 below the horizon) and which points belong to which sample; dbase (N,):
    Σ weights of a sample (the diffuse term's factor).  y, sig2, iv0 = 1/sig2,
    lv0 = ln sig2, fref2, mask: (N, L).  ``icfg`` / ``fcfg``: the model's kernel roles
    and the likelihood (:data:`ICFG`, :data:`FCFG`): the column of each role in
    ``theta`` (-1: the fixed value ``v_*``), the diffuse albedo's mode (0 none, 1 one
    column, 2 one column per band, 3 fixed ``kd_fixed``), the columns of the
    discrepancy and noise terms (-1: absent), ``slv0`` = Σ ln sig2 over the masked
    values (for walkers without extra variance).  ``fixed_f`` (P,): the points'
    Fresnel factors when no walker changes them (empty otherwise).  Gaussian: ``m``
    amplitudes integrated out (``lin_kd``: 1 shared or L per band, then ``lin_f0``),
    prior precisions p0, means mu0, bounds lo / hi; with ``want`` the conditional mean
    (W, m) and L⁻¹ (W, m, m).  Student-t (``student``): ``nu`` and the constant
    ``c_t``; no amplitudes.
    """
    has_d, has_s, dist, corr = icfg[0] != 0, icfg[1] != 0, icfg[2], icfg[3] != 0
    kind, lin_kd, lin_f0, m, student = icfg[4], icfg[5] != 0, icfg[6] != 0, icfg[7], icfg[8] != 0
    c_alpha, c_eta, c_k, c_f0 = icfg[9], icfg[10], icfg[11], icfg[12]
    kd_mode, kd_col, kd_n, c_disc, c_noise = icfg[13], icfg[14], icfg[15], icfg[16], icfg[17]
    eta_n, k_n = icfg[18], icfg[19]  # columns of eta and k: 1, or one per band
    fr_n = max(eta_n, k_n)
    slv0, nu, c_t = fcfg[0], fcfg[1], fcfg[2]
    v_alpha, v_eta, v_k, v_f0 = fcfg[3], fcfg[4], fcfg[5], fcfg[6]
    use_fixed = fixed_f.shape[0] > 0
    n_w = theta.shape[0]
    n = seg.shape[0] - 1
    n_l = y.shape[1]
    per_band = kd_n > 1 or (lin_kd and m - (1 if lin_f0 else 0) > 1)
    c_s = m - 1  # column of f0 when it is linear
    half_nu1 = 0.5 * (nu + 1.0)
    n_blocks = (n_w + BLOCK - 1) // BLOCK
    for b in prange(n_blocks):
        w0 = b * BLOCK
        nb = min(BLOCK, n_w - w0)
        a2 = np.empty(nb)
        ia2 = np.empty(nb)
        norm = np.empty(nb)
        bp1 = np.zeros((fr_n, nb))
        bp2 = np.zeros((fr_n, nb))
        bd2 = np.zeros(nb)
        bn2 = np.zeros(nb)
        bkd = np.zeros((nb, kd_n))
        extra = False
        for w in range(nb):
            a = _role(theta, w0 + w, c_alpha, v_alpha)
            a2[w] = a * a
            ia2[w] = 1.0 / a2[w]
            norm[w] = K[5] / a2[w]
            for f in range(fr_n):
                ce = c_eta + f if eta_n > 1 else c_eta
                ck = c_k + f if k_n > 1 else c_k
                if kind == 3:  # the kernels' convention (brdf.models.primitives.fresnel_term)
                    eta = _role(theta, w0 + w, ce, v_eta)
                    k = _role(theta, w0 + w, ck, v_k)
                    bp1[f, w] = eta * eta - k * k
                    bp2[f, w] = 4.0 * eta * eta * k * k
                elif kind == 2:
                    eta = _role(theta, w0 + w, ce, v_eta)
                    bp1[f, w] = eta
                    bp2[f, w] = 1.0 / (eta * eta)
                elif kind == 1:
                    bp1[f, w] = _role(theta, w0 + w, c_f0, v_f0)
            if c_disc >= 0:
                x = theta[w0 + w, c_disc]
                bd2[w] = x * x
            if c_noise >= 0:
                x = theta[w0 + w, c_noise]
                bn2[w] = x * x
            if bd2[w] != 0.0 or bn2[w] != 0.0:
                extra = True
            if not lin_kd:
                for j in range(kd_n):
                    if kd_mode == 1 or kd_mode == 2:
                        bkd[w, j] = theta[w0 + w, kd_col + j]
                    elif kd_mode == 3:
                        bkd[w, j] = kd_fixed[j]
        s_a = np.zeros(nb)
        s_b = np.zeros((fr_n, nb))
        g = np.empty(nb)
        c = np.zeros(nb)
        slv = np.zeros(nb)
        tot = np.zeros(nb)
        A = np.zeros((nb, m, m))
        r = np.zeros((nb, m))
        for i in range(n):
            for w in range(nb):
                s_a[w] = 0.0
                for f in range(fr_n):
                    s_b[f, w] = 0.0
            if has_s:
                for p in range(seg[i], seg[i + 1]):
                    wt = pw[p]
                    if wt != 0.0:
                        fx = fixed_f[p] if use_fixed else -1.0
                        _spec_point(geo[p], wt, a2, ia2, norm, bp1, bp2, fx, dist, corr, kind,
                                    lin_f0, K, g, s_a, s_b)
            dd = dbase[i] * K[5]
            for j in range(n_l):
                if not mask[i, j]:
                    continue
                yv = y[i, j]
                kj = j if kd_n > 1 else 0
                cd = j if per_band else 0
                fj = j if fr_n > 1 else 0
                for w in range(nb):
                    o = s_b[fj, w]
                    if has_d and not lin_kd:
                        o += bkd[w, kj] * dd
                    e = yv - o
                    if extra:
                        v = sig2[i, j] + bd2[w] * fref2[i, j] + bn2[w]
                        iv = 1.0 / v
                        lv = math.log(v)
                    else:
                        iv = iv0[i, j]
                        lv = lv0[i, j]
                    if student:
                        tot[w] += c_t - 0.5 * lv - half_nu1 * math.log1p(e * e * iv / nu)
                        continue
                    slv[w] += lv
                    c[w] += iv * e * e
                    if lin_kd and has_d:
                        A[w, cd, cd] += iv * dd * dd
                        r[w, cd] += iv * dd * e
                        if lin_f0:
                            A[w, cd, c_s] += iv * dd * s_a[w]
                            A[w, c_s, cd] += iv * dd * s_a[w]
                    if lin_f0:
                        A[w, c_s, c_s] += iv * s_a[w] * s_a[w]
                        r[w, c_s] += iv * s_a[w] * e
        for w in range(nb):
            if student:
                out[w0 + w] = tot[w]
                continue
            lv_w = slv[w] if extra else slv0
            row = min(w0 + w, mean_out.shape[0] - 1)
            out[w0 + w] = _finish(A[w], r[w], c[w], lv_w, m, p0, mu0, lo, hi, want,
                                  mean_out[row], linv_out[row])
