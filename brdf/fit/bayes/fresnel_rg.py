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

import numpy as np

__all__ = ["rg_to_eta_k", "eta_k_to_rg", "log_jacobian"]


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
