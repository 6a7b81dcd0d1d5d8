"""Conductor Fresnel in artist-friendly coordinates: reflectance r and edge tint g.

Gulbrandsen (2014), "Artist Friendly Metallic Fresnel", JCGT 3(4), 64-72
(https://jcgt.org/published/0003/04/03/): a conductor's complex index
``eta + i k`` is written with ``r``, the reflectance at normal incidence, and ``g``,
which moves ``eta`` between the two bounds that reproduce ``r``:

    n_min(r) = (1 - r) / (1 + r),    n_max(r) = (1 + √r) / (1 - √r)
    eta      = g · n_min + (1 - g) · n_max
    k        = √( (r (eta + 1)² - (eta - 1)²) / (1 - r) )

and back: ``r = ((eta - 1)² + k²) / ((eta + 1)² + k²)``,
``g = (n_max - eta) / (n_max - n_min)``.  Every ``eta > 0, k >= 0`` has one
``(r, g)`` with ``0 < r < 1`` and ``0 <= g <= g_max(r)`` (``g > 1`` reaches the
indices below ``n_min``, where ``k`` reaches 0 at ``eta = (1 - √r) / (1 + √r)``);
outside that set ``k²`` is negative and the point has no ``(eta, k)``.

The data of a reflectance measurement pin ``r`` down tightly and ``g`` loosely and
nearly independently, where ``eta`` and ``k`` are strongly correlated along a
curved ridge: the sampler mixes far better in ``(r, g)``.

Jacobian of ``(r, g) -> (eta, k)``: with ``k = K(eta, r)``,
``|det| = |∂eta/∂g| · |∂K/∂r| = (n_max - n_min) · 2 eta / (k (1 - r)²)``.
"""

from __future__ import annotations

import math

import numpy as np

from ..._jit import njit

__all__ = ["rg_to_eta_k", "eta_k_to_rg", "log_jacobian", "rg_to_eta_k_fast",
           "uniform_log_prior"]


def _bounds(r):
    sr = np.sqrt(r)
    return (1.0 - r) / (1.0 + r), (1.0 + sr) / (1.0 - sr)


def rg_to_eta_k(r, g):
    """``(eta, k)`` of ``(r, g)``; NaN where the point has no conductor index."""
    r, g = np.asarray(r, float), np.asarray(g, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        n_min, n_max = _bounds(r)
        eta = g * n_min + (1.0 - g) * n_max
        k2 = (r * (eta + 1.0) ** 2 - (eta - 1.0) ** 2) / (1.0 - r)
        ok = (r > 0.0) & (r < 1.0) & (k2 >= 0.0) & (eta > 0.0) & np.isfinite(eta)
        k = np.sqrt(np.where(ok, k2, np.nan))
    return np.where(ok, eta, np.nan), k


def eta_k_to_rg(eta, k):
    """``(r, g)`` of a conductor index ``eta + i k`` (``eta > 0, k >= 0``)."""
    eta, k = np.asarray(eta, float), np.asarray(k, float)
    r = ((eta - 1.0) ** 2 + k * k) / ((eta + 1.0) ** 2 + k * k)
    with np.errstate(invalid="ignore", divide="ignore"):
        n_min, n_max = _bounds(r)
        g = (n_max - eta) / (n_max - n_min)
    return r, g


def log_jacobian(r, eta, k):
    """``ln |∂(eta, k)/∂(r, g)|`` (module docstring); -inf where undefined."""
    r, eta, k = np.asarray(r, float), np.asarray(eta, float), np.asarray(k, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        n_min, n_max = _bounds(r)
        out = np.log(n_max - n_min) + np.log(2.0 * eta) - np.log(k) - 2.0 * np.log1p(-r)
    return np.where(np.isfinite(out), out, -np.inf)


@njit(inline="always", cache=True)
def rg_one(ri, gi):  # pragma: no cover - compiled
    """(eta, k) of one (r, g); NaN outside the map's domain."""
    if not (ri > 0.0 and ri < 1.0):
        return math.nan, math.nan
    sr = math.sqrt(ri)
    n_min = (1.0 - ri) / (1.0 + ri)
    n_max = (1.0 + sr) / (1.0 - sr)
    e = gi * n_min + (1.0 - gi) * n_max
    k2 = (ri * (e + 1.0) ** 2 - (e - 1.0) ** 2) / (1.0 - ri)
    if k2 >= 0.0 and e > 0.0 and math.isfinite(e):
        return e, math.sqrt(k2)
    return math.nan, math.nan


@njit(inline="always", cache=True)
def uniform_one(ri, e, kk, c, lo_e, hi_e, lo_k, hi_k):  # pragma: no cover - compiled
    """ln uniform(eta) uniform(k) + ln Jacobian at one point; ``c`` = -ln of the widths."""
    if not (e >= lo_e and e <= hi_e and kk >= lo_k and kk <= hi_k and kk > 0.0):
        return -math.inf
    sr = math.sqrt(ri)
    span = (1.0 + sr) / (1.0 - sr) - (1.0 - ri) / (1.0 + ri)
    return c + math.log(span) + math.log(2.0 * e) - math.log(kk) - 2.0 * math.log1p(-ri)


@njit(cache=True)
def _rg_to_eta_k_fast(r, g, eta, k):  # pragma: no cover - compiled
    for i in range(r.shape[0]):
        eta[i], k[i] = rg_one(r[i], g[i])


@njit(cache=True)
def _uniform_log_prior(r, eta, k, lo_e, hi_e, lo_k, hi_k, out):  # pragma: no cover
    c = -math.log(hi_e - lo_e) - math.log(hi_k - lo_k)
    for i in range(r.shape[0]):
        out[i] = uniform_one(r[i], eta[i], k[i], c, lo_e, hi_e, lo_k, hi_k)


def rg_to_eta_k_fast(r: np.ndarray, g: np.ndarray):
    """Compiled :func:`rg_to_eta_k` of 1-D float arrays (the sampler's hot path)."""
    r = np.ascontiguousarray(r, dtype=np.float64)
    g = np.ascontiguousarray(g, dtype=np.float64)
    eta, k = np.empty_like(r), np.empty_like(r)
    _rg_to_eta_k_fast(r, g, eta, k)
    return eta, k


def uniform_log_prior(r, eta, k, eta_bounds, k_bounds) -> np.ndarray:
    """ln of uniform priors on eta and k plus :func:`log_jacobian`, compiled (1-D)."""
    out = np.empty(np.shape(r))
    _uniform_log_prior(np.ascontiguousarray(r, dtype=np.float64),
                       np.ascontiguousarray(eta, dtype=np.float64),
                       np.ascontiguousarray(k, dtype=np.float64),
                       float(eta_bounds[0]), float(eta_bounds[1]), float(k_bounds[0]),
                       float(k_bounds[1]), out)
    return out
