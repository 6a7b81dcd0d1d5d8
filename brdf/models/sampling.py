"""Importance sampling of the analytic lobes: warps from [0, 1)² to directions and their pdfs.

Every function is vectorised over (N, 3) directions in the local frame (normal +z) and
(N, 2) uniform numbers; pdfs are per unit solid angle (sr^-1) of the outgoing direction.

- :func:`cosine_sample` / :func:`cosine_pdf`: cosine-weighted hemisphere, p = cosθ/π.
- :func:`vndf_sample` / :func:`vndf_pdf`: the visible normals of a GGX or Beckmann
  surface (anisotropic alphas), reflected about the sampled normal h:
  p(wo) = D_wi(h) / (4 |wi·h|) = G1(wi) D(h) / (4 cosθi) with
  D_wi(h) = G1(wi) max(0, wi·h) D(h) / cosθi (Heitz 2018).  GGX: Heitz 2018's
  hemisphere construction in the stretched frame (JCGT 7(4)).  Beckmann: the
  stretched-frame slope sampling of Heitz & d'Eon 2014 with Jakob's inversion of
  the visible-slope CDF in the erf domain (what Mitsuba 3 does), solved here with a
  bracketed Newton iteration to full double precision.  Λ is the exact one of each
  distribution (erf for Beckmann), the same as the models' shadowing.
- :func:`power_lobe_sample` / :func:`power_lobe_pdf`: p ∝ max(0, a·w)^n about an
  axis a, normalised over the sphere, (n+1)/(2π) (a·w)^n: the Phong lobe about the
  mirror direction and (on the half vector) the Blinn-Phong lobe.

:func:`vndf_pdf` and :func:`power_lobe_pdf` do not clip at the horizon: over the
whole sphere they integrate to 1.  A sample that lands below the horizon is an
invalid sample (the models return weight 0 for it); the models' ``pdf`` is 0 there,
so over the upper hemisphere it integrates to the fraction of valid samples.
"""

from __future__ import annotations

import numpy as np
from scipy.special import erf, erfinv

__all__ = [
    "cosine_sample",
    "cosine_pdf",
    "vndf_sample",
    "vndf_pdf",
    "ndf",
    "smith_g1",
    "power_lobe_sample",
    "power_lobe_pdf",
    "reflect",
    "GGX",
    "BECKMANN",
]

GGX = "ggx"
BECKMANN = "beckmann"
_TINY = np.finfo(np.float64).tiny
_INV_SQRT_PI = 1.0 / np.sqrt(np.pi)


def _normalise(x, y, z):
    n = np.sqrt(x * x + y * y + z * z)
    n = np.maximum(n, _TINY)
    return np.stack([x / n, y / n, z / n], axis=-1)


def _disk(u):
    """Uniform points on the unit disk (polar map), (r cos φ, r sin φ)."""
    r = np.sqrt(u[:, 0])
    phi = 2.0 * np.pi * u[:, 1]
    return r * np.cos(phi), r * np.sin(phi)


def reflect(wi, h):
    """Mirror of ``wi`` about the unit normal ``h``: 2 (wi·h) h - wi, (N, 3)."""
    d = np.sum(wi * h, axis=-1, keepdims=True)
    return 2.0 * d * h - wi


def cosine_sample(u):
    """Cosine-weighted directions on the upper hemisphere from u (N, 2) in [0, 1)²."""
    x, y = _disk(u)
    z = np.sqrt(np.maximum(0.0, 1.0 - u[:, 0]))
    return np.stack([x, y, z], axis=-1)


def cosine_pdf(wo):
    """cosθo / π for wo above the horizon, else 0 (sr^-1)."""
    return np.maximum(wo[:, 2], 0.0) / np.pi


# ------------------------------------------------------------------ microfacets
def _slope_terms(w, ax, ay):
    """(tan²θ, α(φ)²) of directions w for the anisotropic alphas (guarded at the pole)."""
    xy2 = w[:, 0] ** 2 + w[:, 1] ** 2
    z2 = np.maximum(w[:, 2] ** 2, _TINY)
    a2 = np.where(
        xy2 > 0, (ax * ax * w[:, 0] ** 2 + ay * ay * w[:, 1] ** 2) / np.maximum(xy2, _TINY), ax * ay
    )
    return xy2 / z2, a2


def ndf(h, ax, ay, dist):
    """The distribution of normals D(h) (sr^-1, projected-area normalised), 0 for hz <= 0."""
    hx, hy, hz = h[:, 0], h[:, 1], h[:, 2]
    pos = hz > 0
    if dist == GGX:
        s = (hx / ax) ** 2 + (hy / ay) ** 2 + hz * hz
        d = 1.0 / (np.pi * ax * ay * np.maximum(s, _TINY) ** 2)
    else:
        z2 = np.maximum(hz * hz, _TINY)
        e = ((hx / ax) ** 2 + (hy / ay) ** 2) / z2
        d = np.exp(-e) / (np.pi * ax * ay * z2 * z2)
    return np.where(pos, d, 0.0)


def _lambda(w, ax, ay, dist):
    """Smith Λ(w) of the distribution (exact; 0 at the normal)."""
    t2, a2 = _slope_terms(w, ax, ay)
    if dist == GGX:
        return 0.5 * (np.sqrt(1.0 + a2 * t2) - 1.0)
    at = np.sqrt(a2 * t2)
    a = 1.0 / np.maximum(at, 1e-100)  # 1 / (α tanθ); a² stays finite
    lam = 0.5 * (erf(a) - 1.0) + np.exp(-a * a) / (2.0 * a * np.sqrt(np.pi))
    return np.where(at > 0, np.maximum(lam, 0.0), 0.0)


def smith_g1(w, ax, ay, dist):
    """Smith masking G1(w) = 1 / (1 + Λ(w)) for w above the horizon, else 0."""
    return np.where(w[:, 2] > 0, 1.0 / (1.0 + _lambda(w, ax, ay, dist)), 0.0)


def vndf_pdf(wi, wo, ax, ay, dist):
    """Solid-angle pdf of wo = reflect(wi, h), h drawn from the visible normals of wi.

    G1(wi) D(h) / (4 cosθi) with h = (wi + wo)/|wi + wo|, where wi·h > 0 and
    cosθi > 0; else 0.  Not clipped at the horizon of wo (integrates to 1 over the
    sphere).
    """
    h = wi + wo
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), _TINY)
    zi = wi[:, 2]
    ok = (zi > 0) & (np.sum(wi * h, axis=-1) > 0)
    p = smith_g1(wi, ax, ay, dist) * ndf(h, ax, ay, dist) / (4.0 * np.maximum(zi, _TINY))
    return np.where(ok, p, 0.0)


def _ggx_visible_normal(wi, u, ax, ay):
    """Heitz 2018: sample the visible hemisphere in the stretched frame, unstretch."""
    v = _normalise(ax * wi[:, 0], ay * wi[:, 1], wi[:, 2])
    vx, vy, vz = v[:, 0], v[:, 1], v[:, 2]
    lens = np.hypot(vx, vy)
    pole = lens <= 0
    safe = np.where(pole, 1.0, lens)
    t1x, t1y = np.where(pole, 1.0, -vy / safe), np.where(pole, 0.0, vx / safe)
    # T2 = V x T1 (T1 has no z component)
    t2x, t2y, t2z = -vz * t1y, vz * t1x, vx * t1y - vy * t1x
    p1, p2 = _disk(u)
    s = 0.5 * (1.0 + vz)
    p2 = (1.0 - s) * np.sqrt(np.maximum(0.0, 1.0 - p1 * p1)) + s * p2
    pz = np.sqrt(np.maximum(0.0, 1.0 - p1 * p1 - p2 * p2))
    nx = p1 * t1x + p2 * t2x + pz * vx
    ny = p1 * t1y + p2 * t2y + pz * vy
    nz = p2 * t2z + pz * vz
    return _normalise(ax * nx, ay * ny, np.maximum(nz, 0.0))


def _beckmann_visible_slopes(cos_t, u):
    """Visible slopes (x, y) of the standard (α = 1) Beckmann surface seen at cosθ.

    x inverts the CDF of the visible x-slope written in the erf domain
    (Jakob's parameterisation, as Mitsuba 3): solve
    1 + e + tanθ/√π exp(-erfinv(e)²) = u0 (1 + erf(cotθ) + tanθ/√π exp(-cot²θ)) for
    e in (-1, erf(cotθ)), slope = erfinv(e); y = erfinv(2 u1 - 1).
    """
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    tan_t = sin_t / np.maximum(cos_t, 1e-100)  # products with it stay finite
    cot_t = cos_t / np.maximum(sin_t, 1e-100)  # cot² stays finite
    top = erf(cot_t)
    u0 = np.clip(u[:, 0], 1e-15, 1.0 - 1e-15)
    u1 = np.clip(u[:, 1], 1e-15, 1.0 - 1e-15)
    target = u0 * (1.0 + top + _INV_SQRT_PI * tan_t * np.exp(-cot_t * cot_t))
    # initial guess (Jakob's fitted inverse); then bracketed Newton in e on the
    # samples not yet converged (a bisection step where Newton leaves the bracket)
    # e stays inside the open interval (-1, erf(cotθ)): erfinv is finite there
    e_lo = np.nextafter(-1.0, 0.0)
    e_hi = np.maximum(np.nextafter(top, -1.0), e_lo)
    x = np.clip(top - (top + 1.0) * erf(np.sqrt(-np.log(u0))), e_lo, e_hi)
    lo = np.full_like(cos_t, e_lo)
    hi = e_hi.copy()
    act = np.arange(x.size)
    for _ in range(60):
        xa, ta, la, ha = x[act], tan_t[act], lo[act], hi[act]
        s = erfinv(xa)
        val = 1.0 + xa + _INV_SQRT_PI * ta * np.exp(-s * s) - target[act]
        la = np.where(val < 0, xa, la)
        ha = np.where(val >= 0, xa, ha)
        der = 1.0 - s * ta
        pos = der > 0
        nxt = xa - np.where(pos, val / np.where(pos, der, 1.0), np.inf)
        nxt = np.where((nxt > la) & (nxt < ha), nxt, 0.5 * (la + ha))
        nxt = np.clip(nxt, e_lo, e_hi[act])
        # converged: the CDF residual at rounding level, or the bracket closed (a small
        # Newton step alone is no test: near e = -1 the derivative is huge)
        done = (np.abs(val) <= 1e-14 * (1.0 + target[act])) | (
            ha - la <= 1e-15 * (1.0 + np.abs(xa))
        )
        x[act], lo[act], hi[act] = np.where(done, xa, nxt), la, ha
        act = act[~done]
        if act.size == 0:
            break
    return erfinv(x), erfinv(2.0 * u1 - 1.0)


def _beckmann_visible_normal(wi, u, ax, ay):
    """Heitz & d'Eon 2014: stretch wi, sample α = 1 visible slopes, rotate, unstretch."""
    v = _normalise(ax * wi[:, 0], ay * wi[:, 1], wi[:, 2])
    r = np.hypot(v[:, 0], v[:, 1])
    pole = r <= 0
    safe = np.where(pole, 1.0, r)
    cos_p, sin_p = np.where(pole, 1.0, v[:, 0] / safe), np.where(pole, 0.0, v[:, 1] / safe)
    sx, sy = _beckmann_visible_slopes(v[:, 2], u)
    mx = (cos_p * sx - sin_p * sy) * ax
    my = (sin_p * sx + cos_p * sy) * ay
    return _normalise(-mx, -my, np.ones_like(mx))


def vndf_sample(wi, u, ax, ay, dist):
    """wo = reflect(wi, h), h a visible normal of wi (GGX or Beckmann), (N, 3).

    wo may lie below the horizon (an invalid sample: the caller gives it weight 0).
    """
    if dist == GGX:
        h = _ggx_visible_normal(wi, u, ax, ay)
    else:
        h = _beckmann_visible_normal(wi, u, ax, ay)
    return reflect(wi, h)


# -------------------------------------------------------------- power lobes
def _frame(a):
    """Tangent and bitangent (N, 3) of unit axes a (Duff et al. 2017, branchless)."""
    sign = np.where(a[:, 2] >= 0, 1.0, -1.0)
    b = -1.0 / (sign + a[:, 2])
    c = a[:, 0] * a[:, 1] * b
    t = np.stack([1.0 + sign * a[:, 0] ** 2 * b, sign * c, -sign * a[:, 0]], axis=-1)
    s = np.stack([c, sign + a[:, 1] ** 2 * b, -a[:, 1]], axis=-1)
    return t, s


def power_lobe_sample(axis, u, n):
    """Directions with density (n+1)/(2π) (axis·w)^n about ``axis`` (N, 3); n >= 0.

    cos α = u0^(1/(n+1)) computed as exp(ln u0 / (n+1)), sin α from expm1 (exact for
    exponents up to 1e6).
    """
    lg = np.log(np.maximum(u[:, 0], _TINY)) / (n + 1.0)
    cos_a = np.exp(lg)
    sin_a = np.sqrt(np.maximum(0.0, -np.expm1(2.0 * lg)))
    phi = 2.0 * np.pi * u[:, 1]
    t, s = _frame(axis)
    w = (
        (sin_a * np.cos(phi))[:, None] * t
        + (sin_a * np.sin(phi))[:, None] * s
        + cos_a[:, None] * axis
    )
    return w / np.linalg.norm(w, axis=-1, keepdims=True)


def power_lobe_pdf(axis, w, n):
    """(n+1)/(2π) max(0, axis·w)^n (sr^-1), not clipped at the horizon."""
    c = np.sum(axis * w, axis=-1)
    pos = c > 0
    return np.where(pos, (n + 1.0) / (2.0 * np.pi) * np.exp(n * np.log(np.where(pos, c, 1.0))), 0.0)


def half_vector(wi, wo):
    """(wi + wo)/|wi + wo| (N, 3), guarded where wo = -wi."""
    h = wi + wo
    return h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), _TINY)
