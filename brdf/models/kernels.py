"""Compiled (numba) kernels of the microfacet model.

The per-direction part (D, G and the 1/(4 cosθi cosθo) factor) is computed once
per direction pair, for a block of directions at a time in a branch-free loop
that LLVM vectorises across the directions (the horizon test is a select); only
the Fresnel factor is evaluated per wavelength: for few bands (L <= ROWS_MAX_L:
grey, RGB, Mitsuba's 4 lanes) band by band across the directions of the block,
for longer rows across the bands of one row.  All literals come from the ``K``
constants of the working dtype, so float32 kernels stay float32.

Formulas (H = wi + wo unnormalised, |H|² = h2, cosθd = wi·h = |H|/2):

- GGX  D = (h2 / (Hx²/αx² + Hy²/αy² + Hz²))² / (π αx αy)
- Beckmann D = exp(-(Hx²/αx² + Hy²/αy²)/Hz²) (h2/Hz²)² / (π αx αy)
- With M(w) = cosθ (1 + Λ(w)) (M = (cosθ + sqrt(cos²θ + s²))/2 for GGX,
  cosθ (1 + erf a)/2 + s exp(-a²)/(2√π) for Beckmann; s² = αx² wx² + αy² wy²,
  a = cosθ / s):  G2/(4 cosθi cosθo) = 1/(4 (cosθo Mi + cosθi Mo - cosθi cosθo))
  (height-correlated Smith) or 1/(4 Mi Mo) (separable G1(wi) G1(wo)).

No division by a cosine remains, so grazing directions (cosθ = 1e-8) are exact
and the result is symmetric in wi <-> wo bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from .._checks import UNIT_TOL32, UNIT_TOL64
from .._jit import njit
from ..geometry import HORIZON_COS
from .primitives import _OPTS
from .primitives import fresnel_term as _fresnel
from .primitives import fresnel_term_grad as _fresnel_grad
from .primitives import geometry_term as _geometry
from .primitives import geometry_term_grad as _geometry_grad

__all__ = ["constants", "mf_spectral", "mf_spectral_serial", "mf_paired", "mf_paired_serial",
           "spectral", "paired", "padded_width", "GGX", "BECKMANN", "FRESNEL_KINDS"]

GGX, BECKMANN = 0, 1
FRESNEL_KINDS = {"none": 0, "schlick": 1, "dielectric": 2, "conductor": 3}


def constants(dtype) -> np.ndarray:
    """The literal constants of the kernels in ``dtype``."""
    return np.array(
        [0.0, 0.5, 1.0, 2.0, 4.0, 1.0 / np.pi, 0.5 / np.sqrt(np.pi), np.finfo(dtype).tiny,
         HORIZON_COS],
        dtype=dtype,
    )


#: rows per block of mf_spectral (the unit of its scratch buffers and of its threads)
BLOCK = 256
#: blocks per parallel task of mf_spectral (each task allocates its scratch once)
TASK_BLOCKS = 16
#: rows of at most this many bands are computed band by band over the rows of a block
#: (SIMD across directions); longer rows band-vectorised, one row at a time
ROWS_MAX_L = 8


def padded_width(n_wl: int, dtype) -> int:
    """Row width the spectral kernel computes: the next multiple of the SIMD width
    (4 float64 / 8 float32 lanes of a ymm register), so that the wavelength loop has
    no scalar remainder; short rows (L <= half the width) are not padded."""
    step = 4 if np.dtype(dtype) == np.float64 else 8
    if 2 * n_wl <= step:
        return n_wl
    return -(-n_wl // step) * step


def _geometry_rows_kernel(dist: int, corr: bool):
    """The compiled loop g[n], c[n] = _geometry of rows n < m of the flat (3m,) direction
    views u, v, for one distribution and shadowing (constants of the closure, so the loop
    body is straight-line code).  Below the horizon (geometry.HORIZON_COS) g = 0 and
    c = 1, by a select, not a branch: LLVM vectorises the loop across the rows (GGX;
    Beckmann's erf and exp are libm calls, which stay scalar).

    Returns the number of rows whose wi or wo fails the unit-length test of
    :func:`brdf._checks._all_unit` (|w|² within UNIT_TOL of 1, finite): the same |w|²
    that _geometry renormalises with, so the check costs no extra pass.
    """

    @njit(**_OPTS)
    def geometry_rows(u, v, m, ax2, ay2, iax2, iay2, norm, K, g, c):
        tol = UNIT_TOL64 if u.itemsize == 8 else UNIT_TOL32
        good = 0
        for n in range(m):
            wix = u[3 * n]
            wiy = u[3 * n + 1]
            wiz = u[3 * n + 2]
            wox = v[3 * n]
            woy = v[3 * n + 1]
            woz = v[3 * n + 2]
            di = wix * wix + wiy * wiy + wiz * wiz
            do = wox * wox + woy * woy + woz * woz
            good += (abs(di - 1.0) <= tol) & (abs(do - 1.0) <= tol)  # False for NaN, Inf
            above = (wiz > K[8]) & (woz > K[8])
            gn, cn = _geometry(wix, wiy, wiz, wox, woy, woz, ax2, ay2, iax2, iay2, norm, dist,
                               corr, K)
            g[n] = gn if above else K[0]
            c[n] = cn if above else K[2]
        return m - good

    return geometry_rows


def _fresnel_rows_kernel(kind: int):
    """The compiled loop dst[n] = g[n] F(c[n]) over n < m at one band, for one Fresnel
    kind (a closure constant): vectorised across the rows."""

    @njit(**_OPTS)
    def fresnel_rows(g, c, m, p1, p2, K, dst):
        for n in range(m):
            dst[n] = g[n] * _fresnel(kind, c[n], p1, p2, K)

    return fresnel_rows


_ggx_correlated_rows = _geometry_rows_kernel(GGX, True)
_ggx_separable_rows = _geometry_rows_kernel(GGX, False)
_beckmann_correlated_rows = _geometry_rows_kernel(BECKMANN, True)
_beckmann_separable_rows = _geometry_rows_kernel(BECKMANN, False)
_conductor_rows = _fresnel_rows_kernel(FRESNEL_KINDS["conductor"])
_dielectric_rows = _fresnel_rows_kernel(FRESNEL_KINDS["dielectric"])
_schlick_rows = _fresnel_rows_kernel(FRESNEL_KINDS["schlick"])
_unit_rows = _fresnel_rows_kernel(FRESNEL_KINDS["none"])


@njit(inline="always", **_OPTS)
def _spectral_block(start, stop, wi, wo, ax2, ay2, iax2, iay2, norm, dist, corr, kind, p1, p2,
                    K, flat, n_wl, g, c, tmp):
    """Rows [start, stop) (at most BLOCK) of :func:`mf_spectral`; g, c, tmp are scratch.

    Pass 1 takes the geometry of every row of the block (the branches on the
    distribution and the shadowing are hoisted out of the loops by hand, so each loop
    is straight-line code).  Pass 2 multiplies in the Fresnel factor: for L <=
    ROWS_MAX_L band by band across the rows into ``tmp`` and then interleaved into
    ``flat`` (fixed-stride copies for L <= 4); for longer rows one row at a time across
    the bands, as wide as the padded parameter arrays.  Every value is the same
    expression of _geometry and _fresnel in the same order, without fastmath.
    """
    # the constants as a tuple (registers): loads from the K array inside the loops
    # could alias the stores and keep LLVM from vectorising them
    K = (K[0], K[1], K[2], K[3], K[4], K[5], K[6], K[7], K[8])
    m = stop - start
    # the block as views indexed from 0: LLVM then knows the indices are not negative
    # (no wrap-around selects) and sees stride-3 loads
    u = wi.reshape(-1)[3 * start:3 * stop]
    v = wo.reshape(-1)[3 * start:3 * stop]
    if dist == GGX:
        if corr:
            bad = _ggx_correlated_rows(u, v, m, ax2, ay2, iax2, iay2, norm, K, g, c)
        else:
            bad = _ggx_separable_rows(u, v, m, ax2, ay2, iax2, iay2, norm, K, g, c)
    elif corr:
        bad = _beckmann_correlated_rows(u, v, m, ax2, ay2, iax2, iay2, norm, K, g, c)
    else:
        bad = _beckmann_separable_rows(u, v, m, ax2, ay2, iax2, iay2, norm, K, g, c)
    if n_wl <= ROWS_MAX_L:
        out = flat[start * n_wl:stop * n_wl]
        for j in range(n_wl):
            dst = out if n_wl == 1 else tmp[j * BLOCK:j * BLOCK + m]
            if kind == 3:
                _conductor_rows(g, c, m, p1[j], p2[j], K, dst)
            elif kind == 2:
                _dielectric_rows(g, c, m, p1[j], p2[j], K, dst)
            elif kind == 1:
                _schlick_rows(g, c, m, p1[j], p2[j], K, dst)
            else:
                _unit_rows(g, c, m, p1[j], p2[j], K, dst)
        if n_wl == 2:
            for n in range(m):
                out[2 * n] = tmp[n]
                out[2 * n + 1] = tmp[BLOCK + n]
        elif n_wl == 3:
            for n in range(m):
                out[3 * n] = tmp[n]
                out[3 * n + 1] = tmp[BLOCK + n]
                out[3 * n + 2] = tmp[2 * BLOCK + n]
        elif n_wl == 4:
            for n in range(m):
                out[4 * n] = tmp[n]
                out[4 * n + 1] = tmp[BLOCK + n]
                out[4 * n + 2] = tmp[2 * BLOCK + n]
                out[4 * n + 3] = tmp[3 * BLOCK + n]
        elif n_wl > 4:
            for n in range(m):
                for j in range(n_wl):
                    out[n * n_wl + j] = tmp[j * BLOCK + n]
        return bad
    n_pad = p1.shape[0]
    for i in range(m):
        n = start + i
        base = n * n_wl
        width = n_pad if base + n_pad <= stop * n_wl else n_wl
        gn = g[i]
        cn = c[i]
        if kind == 3:
            c2 = cn * cn
            s2 = K[2] - c2
            s4 = s2 * s2
            tc = K[3] * cn
            for j in range(width):
                t1 = p1[j] - s2
                a2pb2 = math.sqrt(t1 * t1 + p2[j])
                a = math.sqrt(max(K[1] * (a2pb2 + t1), K[0]))
                term1 = a2pb2 + c2
                term2 = tc * a
                term3 = a2pb2 * c2 + s4
                term4 = term2 * s2
                flat[base + j] = gn * ((term1 - term2) * term3
                                       / ((term1 + term2) * (term3 + term4)))
        else:
            for j in range(width):
                flat[base + j] = gn * _fresnel(kind, cn, p1[j], p2[j], K)
    return bad


@njit(inline="always", **_OPTS)
def _spectral_rows(first, last, wi, wo, ax, ay, dist, corr, kind, p1, p2, K, flat, n_wl):
    """Rows [first, last) of :func:`mf_spectral`, block by block, with one set of scratch."""
    ax2 = ax * ax
    ay2 = ay * ay
    iax2 = K[2] / ax2
    iay2 = K[2] / ay2
    norm = K[5] / (ax * ay)
    g = np.empty(BLOCK, flat.dtype)
    c = np.empty(BLOCK, flat.dtype)
    tmp = np.empty(BLOCK * n_wl if 1 < n_wl <= ROWS_MAX_L else 1, flat.dtype)
    bad = 0
    for start in range(first, last, BLOCK):
        bad += _spectral_block(start, min(start + BLOCK, last), wi, wo, ax2, ay2, iax2, iay2,
                               norm, dist, corr, kind, p1, p2, K, flat, n_wl, g, c, tmp)
    return bad


@njit(parallel=True, **_OPTS)
def mf_spectral(wi, wo, ax, ay, dist, corr, kind, p1, p2, K, flat, n_wl):
    """flat[n*L + l] = f_r(wi[n], wo[n]) at wavelength l, L = n_wl (multi-threaded).

    p1, p2 have the padded length Lp >= L (:func:`padded_width`); ``flat`` holds N*L
    values.  For L > ROWS_MAX_L a row is computed Lp wide (its tail spills into the
    next row, which the same thread writes afterwards) when the padded row ends inside
    its block of :data:`BLOCK` rows, else exactly L wide: blocks never overlap and
    nothing is written past N*L.  A thread takes TASK_BLOCKS blocks at a time.

    Returns the number of rows whose wi or wo is not a unit vector (the test of
    :func:`brdf._checks._all_unit`); their values are not meaningful.
    """
    n_dir = wi.shape[0]
    rows = TASK_BLOCKS * BLOCK
    bad = 0
    for t in prange((n_dir + rows - 1) // rows):
        bad += _spectral_rows(t * rows, min((t + 1) * rows, n_dir), wi, wo, ax, ay, dist,
                              corr, kind, p1, p2, K, flat, n_wl)
    return bad


@njit(**_OPTS)
def mf_spectral_serial(wi, wo, ax, ay, dist, corr, kind, p1, p2, K, flat, n_wl):
    """Single-threaded :func:`mf_spectral` (small calls: no thread start-up cost)."""
    return _spectral_rows(0, wi.shape[0], wi, wo, ax, ay, dist, corr, kind, p1, p2, K, flat,
                          n_wl)


@njit(inline="always", **_OPTS)
def _paired_row(n, wi, wo, ax2, ay2, iax2, iay2, norm, dist, corr, kind, p1, p2, K, out):
    wiz = wi[n, 2]
    woz = wo[n, 2]
    if wiz <= K[8] or woz <= K[8]:  # the horizon rule (geometry.HORIZON_COS)
        out[n] = K[0]
        return
    g, c = _geometry(wi[n, 0], wi[n, 1], wiz, wo[n, 0], wo[n, 1], woz,
                     ax2, ay2, iax2, iay2, norm, dist, corr, K)
    out[n] = g * _fresnel(kind, c, p1[n], p2[n], K)


@njit(parallel=True, **_OPTS)
def mf_paired(wi, wo, ax, ay, dist, corr, kind, p1, p2, K, out):
    """out[n] = f_r(wi[n], wo[n]) with per-sample Fresnel parameters p1[n], p2[n]."""
    ax2 = ax * ax
    ay2 = ay * ay
    norm = K[5] / (ax * ay)
    for n in prange(wi.shape[0]):
        _paired_row(n, wi, wo, ax2, ay2, K[2] / ax2, K[2] / ay2, norm, dist, corr, kind,
                    p1, p2, K, out)


@njit(**_OPTS)
def mf_paired_serial(wi, wo, ax, ay, dist, corr, kind, p1, p2, K, out):
    """Single-threaded :func:`mf_paired`."""
    ax2 = ax * ax
    ay2 = ay * ay
    norm = K[5] / (ax * ay)
    for n in range(wi.shape[0]):
        _paired_row(n, wi, wo, ax2, ay2, K[2] / ax2, K[2] / ay2, norm, dist, corr, kind,
                    p1, p2, K, out)


#: calls with fewer (direction, wavelength) values than this run single-threaded
PARALLEL_MIN = 1 << 18


def spectral(n_values: int):
    """The spectral kernel to use for ``n_values`` outputs (serial below PARALLEL_MIN)."""
    return mf_spectral if n_values >= PARALLEL_MIN else mf_spectral_serial


def paired(n_values: int):
    """The pointwise kernel to use for ``n_values`` outputs."""
    return mf_paired if n_values >= PARALLEL_MIN else mf_paired_serial


# ----------------------------------------------------------------- derivatives
# Analytic first derivatives of the microfacet value, float64, for least squares
# (brdf.models.derivatives).  The value itself comes from _geometry / _fresnel above,
# so a fit's residuals are the model's bit for bit; the derivatives add the partials
# of D (in alpha_x, alpha_y), of the Smith denominator and of the Fresnel factor (in
# the kernels' p1, p2).
#
# GGX:      dD/dax = D (4 Hx^2 / (ax^3 q) - 1/ax),     q = Hx²/ax² + Hy²/ay² + Hz²
# Beckmann: dD/dax = D (2 Hx^2 / (ax^3 Hz^2) - 1/ax)
# Smith:    d sqrt(cos² + s²)/dax = ax wx² / sqrt(cos² + s²) (GGX),
#           dM/dax = exp(-a²)/(2 sqrt(pi)) ax wx² / s    (Beckmann: dM/ds = exp(-a²)/(2√π))


@njit(nogil=True, **_OPTS)
def mf_geometry_grad(wi, wo, ax, ay, dist, corr, K, g, c, dgx, dgy):
    """Per direction pair: g = D G / (4 cosθi cosθo), c = cosθd and dg/dax, dg/day.

    Below the horizon every output is 0 (c = 1).
    """
    for n in range(wi.shape[0]):
        wiz = wi[n, 2]
        woz = wo[n, 2]
        if wiz <= K[0] or woz <= K[0]:
            g[n] = K[0]
            c[n] = K[2]
            dgx[n] = K[0]
            dgy[n] = K[0]
            continue
        g[n], c[n], dgx[n], dgy[n] = _geometry_grad(wi[n, 0], wi[n, 1], wiz, wo[n, 0],
                                                    wo[n, 1], woz, ax, ay, dist, corr, K)


@njit(nogil=True, **_OPTS)
def fresnel_grad(kind, c, p1, p2, K, f, d1, d2):
    """f[n, l], d1[n, l], d2[n, l] = F, dF/dp1, dF/dp2 at cosθd c[n], band l."""
    for n in range(c.shape[0]):
        for j in range(p1.shape[0]):
            f[n, j], d1[n, j], d2[n, j] = _fresnel_grad(kind, c[n], p1[j], p2[j], K)
