"""The ABC microfacet model of Löw, Kronander, Ynnerman and Unger (2012).

    f_r = kd/π + F(θd; eta) D(θh) G(wi, wo) / (π cos θi cos θo),
    D(θh) = a / (1 + b (1 - cos θh))^c,
    G = min(1, 2 cos θh cos θi / (wi·h), 2 cos θh cos θo / (wo·h))   (V-groove),
    F = unpolarised dielectric Fresnel of relative index ``eta`` at wi·h = cos θd.

This is the microfacet form of the ABC model (Löw et al. 2012, section 5,
doi:10.1145/2077341.2077350) with the normalisation the published MERL parameter sets
use (``brdf.materials.published``): 1/π (not 1/4) in front of F D G / (cos θi cos θo), and
``a`` the NDF's amplitude, fitted, not a normalisation constant (so ∫ D cos θh dω is
not 1).  ``kd`` and ``a`` are per band or channel; ``b``, ``c`` and ``eta`` are one
value for every band, as published.

Numerics: 1 - cos θh is written (Hx² + Hy²) / (|H| (|H| + Hz)) with H = wi + wo
unnormalised (no cancellation near the mirror direction); the power is
exp(-c log1p(b (1 - cos θh))); G / (cos θi cos θo) = min(1 / (cos θi cos θo),
2 Hz / ((1 + wi·wo) max(cos θi, cos θo))) is finite down to cos θ = 1e-300; 0 at or
below the horizon.
"""

from __future__ import annotations

import numpy as np

from . import fresnel
from .base import Model, columns
from .params import Param
from .registry import register

__all__ = ["ABC"]


@register
class ABC(Model):
    """ABC microfacet model (Löw et al. 2012) plus a Lambert term."""

    name = "abc"
    LOBES = ("diffuse", "glossy")
    _ZERO_BELOW = False

    def _declare(self):
        return (
            Param("kd", 0.0, (0.0, 1.0), "", spectral=True, scale=True,
                  doc="diffuse albedo (f_r = kd/π)"),
            Param("a", 1.0, (0.0, None), "", spectral=True, scale=True, log=True,
                  doc="amplitude A of the NDF D = A / (1 + B (1 - cos θh))^C"),
            Param("b", 100.0, (0.0, 1e12), "", log=True,
                  doc="sharpness B of the NDF (large: narrow lobe)"),
            Param("c", 1.0, (0.0, 100.0), "", log=True,
                  doc="fall-off exponent C of the NDF (small: long tail)"),
            Param("eta", 1.5, (1.0, 1e3), "", spectral=True,
                  doc="relative index of refraction of the dielectric Fresnel term"),
        )

    def _lobe_scale(self):
        # D falls to half its peak where b (1 - cos θh) = 2^(1/c) - 1, i.e. θh² ≈ 2 (2^(1/c) - 1)/b
        v = self._values
        t = 2.0 * np.expm1(np.log(2.0) / max(v["c"], 1e-3)) / max(v["b"], 1e-12)
        return float(np.clip(np.sqrt(t), 1e-4, 1.0))

    def _evaluate(self, wi, wo, p, mode, out=None):
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        hx, hy, hz = xi + xo, yi + yo, zi + zo
        hxy2 = hx * hx + hy * hy
        hn = np.sqrt(hxy2 + hz * hz)
        tiny = np.finfo(wi.dtype).tiny
        one_minus_cos_h = hxy2 / np.maximum(hn * (hn + np.maximum(hz, 0.0)), tiny)
        with np.errstate(over="ignore"):
            d = p["a"] * np.exp(-p["c"] * np.log1p(p["b"] * one_minus_cos_h))
        dot1 = 1.0 + (xi * xo + yi * yo + zi * zo)  # 1 + wi·wo = |H|²/2 = 2 (wi·h)²
        cos_d = np.sqrt(np.clip(0.5 * dot1, 0.0, 1.0))
        f = fresnel.dielectric(cos_d, p["eta"])
        zi_, zo_ = np.maximum(zi, tiny), np.maximum(zo, tiny)
        g_over = np.minimum(1.0 / np.maximum(zi_ * zo_, tiny),
                            2.0 * np.maximum(hz, 0.0)
                            / np.maximum(dot1 * np.maximum(zi_, zo_), tiny))
        return p["kd"] / np.pi + f * d * g_over / np.pi
