"""The numerical primitives of the microfacet kernels, per direction pair (numba).

The model kernels (:mod:`brdf.models.kernels`), the least-squares kernels
(:mod:`brdf.fit._lm`, :mod:`brdf.fit._lm_init`) and the Bayesian batch kernels
(:mod:`brdf.fit.bayes.kernel`, :mod:`brdf.fit.bayes.batch`) all evaluate the microfacet
value with these functions, so a fit's residuals and a chain's likelihood are the
model's arithmetic, not a copy of it.  Each is compiled with ``inline="always"``: it is
inlined into the kernel that calls it (call it from ``@njit`` code).  Scalars in,
scalars out; every literal comes from ``K`` (:func:`brdf.models.kernels.constants` of
the working dtype: K[0..8] = 0, 1/2, 1, 2, 4, 1/π, 1/(2√π), the dtype's tiny, the
horizon cosine), so float32 stays float32.  Formulas: the docstring of
:mod:`brdf.models.kernels`; those of the derivatives stand above
:func:`brdf.models.kernels.mf_geometry_grad`.
"""

from __future__ import annotations

import math

from .._jit import njit

__all__ = ["beckmann_m", "unit_pair", "geometry_term", "fresnel_term", "geometry_term_grad",
           "fresnel_term_grad"]

#: the compile options of every kernel of brdf.models (cached on disk, IEEE semantics)
_OPTS = dict(error_model="numpy", fastmath=False, cache=True)


@njit(inline="always", **_OPTS)
def beckmann_m(wz, s2, K):
    """Beckmann's Smith term M(w) = cosθ (1 + Λ(w)) = cosθ (1 + erf a)/2 + s exp(-a²)/(2√π),
    a = cosθ / s, from ``wz`` = cosθ and ``s2`` = s² = αx² wx² + αy² wy² (unitless; s is
    floored at ``K[7]``, the dtype's tiny, so a normal direction gives M = cosθ)."""
    s = math.sqrt(s2)
    a = wz / max(s, K[7])
    return K[1] * wz * (K[2] + math.erf(a)) + s * math.exp(-a * a) * K[6]


@njit(inline="always", **_OPTS)
def unit_pair(wix, wiy, wiz, wox, woy, woz, K):
    """wi, wo renormalised (a 6-tuple of components): float32 inputs have |w| - 1 ~ 1e-7,
    which tilts H = wi + wo (and cosθd = |H|/2) by ~1e-7/|H|, 1e-4 of f at grazing
    near-mirror pairs.  1/|w| = (3 - |w|²)/2 + O(ε²) for |w|² = 1 + ε: exact to 1e-12 at
    the 2e-6 that the input checks allow, at the cost of two flops instead of a sqrt and a
    divide."""
    ni = K[1] * (K[2] + K[3] - (wix * wix + wiy * wiy + wiz * wiz))
    no = K[1] * (K[2] + K[3] - (wox * wox + woy * woy + woz * woz))
    return wix * ni, wiy * ni, wiz * ni, wox * no, woy * no, woz * no


@njit(inline="always", **_OPTS)
def geometry_term(wix, wiy, wiz, wox, woy, woz, ax2, ay2, iax2, iay2, norm, dist, corr, K):
    """(D G / (4 cosθi cosθo) in sr^-1, cosθd) of one direction pair above the horizon.

    ``ax2, ay2`` = αx², αy², ``iax2, iay2`` their inverses, ``norm`` = 1/(π αx αy),
    ``dist`` 0 (GGX) or 1 (Beckmann), ``corr`` height-correlated Smith (else separable);
    the directions are renormalised first (:func:`unit_pair`)."""
    wix, wiy, wiz, wox, woy, woz = unit_pair(wix, wiy, wiz, wox, woy, woz, K)
    hx = wix + wox
    hy = wiy + woy
    hz = wiz + woz
    h2 = hx * hx + hy * hy + hz * hz
    c = K[1] * math.sqrt(h2)
    si2 = ax2 * wix * wix + ay2 * wiy * wiy
    so2 = ax2 * wox * wox + ay2 * woy * woy
    if dist == 0:
        q = hx * hx * iax2 + hy * hy * iay2 + hz * hz
        r = h2 / max(q, K[7])
        d = norm * r * r
        ri = math.sqrt(wiz * wiz + si2)
        ro = math.sqrt(woz * woz + so2)
        if corr:
            den = K[3] * (woz * ri + wiz * ro)
        else:
            den = (wiz + ri) * (woz + ro)
    else:
        hz2 = max(hz * hz, K[7])
        t = (hx * hx * iax2 + hy * hy * iay2) / hz2
        r = h2 / hz2
        d = norm * math.exp(-t) * r * r
        mi = beckmann_m(wiz, si2, K)
        mo = beckmann_m(woz, so2, K)
        if corr:
            den = K[4] * ((woz * mi + wiz * mo) - wiz * woz)
        else:
            den = K[4] * mi * mo
    return d / den, c


@njit(inline="always", **_OPTS)
def fresnel_term(kind, c, p1, p2, K):
    """The Fresnel factor (unitless, in [0, 1]) at ``c`` = cosθd.

    ``kind`` is a value of :data:`brdf.models.kernels.FRESNEL_KINDS` (0 none: 1;
    1 Schlick: p1 = f0; 2 dielectric: p1 = eta, p2 = 1/eta², 1 past the critical angle;
    3 conductor: p1 = eta² - k², p2 = 4 eta² k²)."""
    c2 = c * c
    s2 = K[2] - c2
    if kind == 3:
        t1 = p1 - s2
        a2pb2 = math.sqrt(t1 * t1 + p2)
        a = math.sqrt(max(K[1] * (a2pb2 + t1), K[0]))
        term1 = a2pb2 + c2
        term2 = K[3] * c * a
        term3 = a2pb2 * c2 + s2 * s2
        term4 = term2 * s2
        return (term1 - term2) * term3 / ((term1 + term2) * (term3 + term4))
    if kind == 2:
        ct2 = K[2] - s2 * p2
        ct = math.sqrt(max(ct2, K[0]))
        rs = (c - p1 * ct) / (c + p1 * ct)
        rp = (p1 * c - ct) / (p1 * c + ct)
        f = K[1] * (rs * rs + rp * rp)
        return K[2] if ct2 <= K[0] else f
    if kind == 1:
        m = K[2] - c
        m2 = m * m
        return p1 + (K[2] - p1) * (m2 * m2 * m)
    return K[2]


@njit(inline="always", **_OPTS)
def geometry_term_grad(wix, wiy, wiz, wox, woy, woz, ax, ay, dist, corr, K):
    """(g, c, dg/dαx, dg/dαy) of one direction pair above the horizon: g and c as
    :func:`geometry_term` (the same arithmetic), with its analytic derivatives in the
    roughnesses ``ax, ay`` (not squared here)."""
    ax2 = ax * ax
    ay2 = ay * ay
    g, c = geometry_term(wix, wiy, wiz, wox, woy, woz, ax2, ay2, K[2] / ax2, K[2] / ay2,
                     K[5] / (ax * ay), dist, corr, K)
    hx = wix + wox
    hy = wiy + woy
    hz = wiz + woz
    hx2 = hx * hx
    hy2 = hy * hy
    if dist == 0:
        q = max(hx2 / ax2 + hy2 / ay2 + hz * hz, K[7])
        dlx = K[4] * hx2 / (ax2 * ax * q) - K[2] / ax  # d ln D / d ax
        dly = K[4] * hy2 / (ay2 * ay * q) - K[2] / ay
        ri = math.sqrt(wiz * wiz + ax2 * wix * wix + ay2 * wiy * wiy)
        ro = math.sqrt(woz * woz + ax2 * wox * wox + ay2 * woy * woy)
        dix = ax * wix * wix / ri
        diy = ay * wiy * wiy / ri
        dox = ax * wox * wox / ro
        doy = ay * woy * woy / ro
        if corr:
            den = K[3] * (woz * ri + wiz * ro)
            ddx = K[3] * (woz * dix + wiz * dox)
            ddy = K[3] * (woz * diy + wiz * doy)
        else:
            den = (wiz + ri) * (woz + ro)
            ddx = dix * (woz + ro) + (wiz + ri) * dox
            ddy = diy * (woz + ro) + (wiz + ri) * doy
    else:
        hz2 = max(hz * hz, K[7])
        dlx = K[3] * hx2 / (ax2 * ax * hz2) - K[2] / ax
        dly = K[3] * hy2 / (ay2 * ay * hz2) - K[2] / ay
        si2 = ax2 * wix * wix + ay2 * wiy * wiy
        so2 = ax2 * wox * wox + ay2 * woy * woy
        mi = beckmann_m(wiz, si2, K)
        mo = beckmann_m(woz, so2, K)
        si = max(math.sqrt(si2), K[7])
        so = max(math.sqrt(so2), K[7])
        ai = wiz / si
        ao = woz / so
        ei = math.exp(-ai * ai) * K[6] / si  # dM/ds / s
        eo = math.exp(-ao * ao) * K[6] / so
        dix = ei * ax * wix * wix
        diy = ei * ay * wiy * wiy
        dox = eo * ax * wox * wox
        doy = eo * ay * woy * woy
        if corr:
            den = K[4] * ((woz * mi + wiz * mo) - wiz * woz)
            ddx = K[4] * (woz * dix + wiz * dox)
            ddy = K[4] * (woz * diy + wiz * doy)
        else:
            den = K[4] * mi * mo
            ddx = K[4] * (dix * mo + mi * dox)
            ddy = K[4] * (diy * mo + mi * doy)
    return g, c, g * (dlx - ddx / den), g * (dly - ddy / den)


@njit(inline="always", **_OPTS)
def fresnel_term_grad(kind, c, p1, p2, K):
    """(F, dF/dp1, dF/dp2) in the convention of :func:`fresnel_term`."""
    f = fresnel_term(kind, c, p1, p2, K)
    c2 = c * c
    s2 = K[2] - c2
    if kind == 3:
        t1 = p1 - s2
        A = math.sqrt(t1 * t1 + p2)
        a = math.sqrt(max(K[1] * (A + t1), K[0]))
        t_1 = A + c2
        t_2 = K[3] * c * a
        t_3 = A * c2 + s2 * s2
        t_4 = t_2 * s2
        rs = (t_1 - t_2) / (t_1 + t_2)
        qq = t_3 / (t_3 + t_4)
        iA = K[2] / max(A, K[7])
        ia = K[1] * K[1] / a if a > K[7] else K[0]
        out1 = K[0]
        out2 = K[0]
        for j in range(2):
            dA = t1 * iA if j == 0 else K[1] * iA
            dt1 = K[2] if j == 0 else K[0]
            da = (dA + dt1) * ia
            d1 = dA
            d2 = K[3] * c * da
            d3 = dA * c2
            d4 = d2 * s2
            drs = (d1 * (K[2] - rs) - d2 * (K[2] + rs)) / (t_1 + t_2)
            dq = (d3 * t_4 - t_3 * d4) / ((t_3 + t_4) * (t_3 + t_4))
            if j == 0:
                out1 = drs * qq + rs * dq
            else:
                out2 = drs * qq + rs * dq
        return f, out1, out2
    if kind == 2:
        ct2 = K[2] - s2 * p2
        if ct2 <= K[0]:
            return f, K[0], K[0]
        ct = math.sqrt(ct2)
        x = p1 * ct
        y = p1 * c
        rs = (c - x) / (c + x)
        rp = (y - ct) / (y + ct)
        bs = (c + x) * (c + x)
        bp = (y + ct) * (y + ct)
        d1 = rs * (-K[3] * c * ct / bs) + rp * (K[3] * ct * c / bp)
        dct = -K[1] * s2 / max(ct, K[7])
        d2 = rs * (-K[3] * c * p1 * dct / bs) + rp * (-K[3] * y * dct / bp)
        return f, d1, d2
    if kind == 1:
        m = K[2] - c
        m2 = m * m
        return f, K[2] - m2 * m2 * m, K[0]
    return f, K[0], K[0]
