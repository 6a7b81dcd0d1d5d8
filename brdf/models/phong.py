"""Phong (modified, energy-normalised) and Blinn-Phong lobes, exponents 1 to 1e6.

Phong (Lewis 1994):
    f_r = kd/π + ks (n+2)/(2π) max(0, r·wo)^n,  r = mirror of wi = (-x, -y, z).
At normal incidence the specular albedo is exactly ks; elsewhere it is lower.

Blinn-Phong with the exact normal-incidence normalisation (Sloan-Hoffman; Giesen):
    f_r = kd/π + ks (n+2)(n+4) / (8π (2^(-n/2) + n)) cos^n θh.
The common (n+8)/(8π) gains energy (albedo 1.075 at n = 10, normal incidence)
and (n+2)/(8π) loses it (0.72); this factor gives exactly ks at normal
incidence.  Powers are computed as exp(n log c), 0 for c <= 0.
As n -> ∞ both lobes tend to a mirror: the energy concentrates in a cone of
half-angle ~ 1/sqrt(n) about the mirror direction.

kd + ks <= 1 keeps the albedo <= 1 (not enforced: the bounds are per parameter).
"""

from __future__ import annotations

import numpy as np

from . import sampling
from ._common import EXPONENT, KD, KS, half_terms, powc
from .base import Model, columns
from .diffuse import cosine_lobe
from .registry import register

__all__ = ["Phong", "BlinnPhong", "blinn_phong_norm"]


def blinn_phong_norm(n):
    """(n+2)(n+4) / (8π (2^(-n/2) + n)), the exact normal-incidence normalisation."""
    return (n + 2.0) * (n + 4.0) / (8.0 * np.pi * (np.exp2(-0.5 * n) + n))


@register
class Phong(Model):
    """Modified Phong with the (n+2)/(2π) energy normalisation (see module doc)."""

    name = "phong"

    def _declare(self):
        return (KD, KS, EXPONENT)

    def _lobe_scale(self):
        return 0.5 / np.sqrt(self._values["exponent"])

    def _evaluate(self, wi, wo, p, mode, out=None):
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        n = p["exponent"]
        c = zi * zo - (xi * xo + yi * yo)  # r·wo, symmetric in wi <-> wo
        lobe = (n + 2.0) / (2.0 * np.pi) * powc(c, n)
        return p["kd"] / np.pi + p["ks"] * lobe

    def _sampling_lobes(self, v):
        """Cosine lobe (kd) and the power lobe (n+1)/(2π) (r·wo)^n about the mirror r (ks)."""
        n = float(v["exponent"])

        def sample(wi, u):
            return sampling.power_lobe_sample(_mirror(wi), u, n)

        def pdf(wi, wo):
            return sampling.power_lobe_pdf(_mirror(wi), wo, n)

        return [cosine_lobe(np.mean(v["kd"])), (np.mean(v["ks"]), sample, pdf)]

    def _derivatives(self, wi, wo, p, mode):
        """(f, {"kd", "ks", "exponent"}) in closed form (:mod:`brdf.models.derivatives`)."""
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        n = float(p["exponent"])
        c = zi * zo - (xi * xo + yi * yo)
        pw = powc(c, n)
        lobe = (n + 2.0) / (2.0 * np.pi) * pw
        dlobe = pw / (2.0 * np.pi) + lobe * _log_pos(c)
        return _amplitudes(p, lobe, dlobe, "exponent")


@register
class BlinnPhong(Model):
    """Blinn-Phong with the exact normal-incidence normalisation (see module doc)."""

    name = "blinn_phong"

    def _declare(self):
        return (KD, KS, EXPONENT)

    def _lobe_scale(self):
        return 1.0 / np.sqrt(self._values["exponent"])

    def _evaluate(self, wi, wo, p, mode, out=None):
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        n = p["exponent"]
        _, _, hz, h2 = half_terms(xi, yi, zi, xo, yo, zo)
        cos_h = hz / np.sqrt(np.maximum(h2, np.finfo(wi.dtype).tiny))
        lobe = blinn_phong_norm(n) * powc(cos_h, n)
        return p["kd"] / np.pi + p["ks"] * lobe

    def _sampling_lobes(self, v):
        """Cosine lobe (kd) and the half-vector lobe p(h) = (n+1)/(2π) cos^n θh (ks),
        reflected: p(wo) = p(h) / (4 wo·h)."""
        n = float(v["exponent"])
        z = np.array([0.0, 0.0, 1.0])

        def sample(wi, u):
            h = sampling.power_lobe_sample(np.broadcast_to(z, wi.shape), u, n)
            return sampling.reflect(wi, h)

        def pdf(wi, wo):
            h = sampling.half_vector(wi, wo)
            d = np.sum(wo * h, axis=-1)
            ph = sampling.power_lobe_pdf(np.broadcast_to(z, wi.shape), h, n)
            return np.where(d > 0, ph / (4.0 * np.where(d > 0, d, 1.0)), 0.0)

        return [cosine_lobe(np.mean(v["kd"])), (np.mean(v["ks"]), sample, pdf)]

    def _derivatives(self, wi, wo, p, mode):
        """(f, {"kd", "ks", "exponent"}) in closed form (:mod:`brdf.models.derivatives`)."""
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        n = float(p["exponent"])
        _, _, hz, h2 = half_terms(xi, yi, zi, xo, yo, zo)
        cos_h = hz / np.sqrt(np.maximum(h2, np.finfo(wi.dtype).tiny))
        e = np.exp2(-0.5 * n)
        norm = blinn_phong_norm(n)
        dlog_norm = 1.0 / (n + 2.0) + 1.0 / (n + 4.0) - (1.0 - 0.5 * np.log(2.0) * e) / (e + n)
        lobe = norm * powc(cos_h, n)
        dlobe = lobe * (dlog_norm + _log_pos(cos_h))
        return _amplitudes(p, lobe, dlobe, "exponent")


def _mirror(wi):
    """Mirror direction r = (-x, -y, z) of wi about the normal, (N, 3)."""
    return wi * np.array([-1.0, -1.0, 1.0])


def _log_pos(c):
    """ln c where c > 0, else 0 (where the lobe and its derivatives vanish)."""
    pos = c > 0
    return np.where(pos, np.log(np.where(pos, c, 1.0)), 0.0)


def _amplitudes(p, lobe, dlobe, name):
    """(f, derivatives) of f = kd/π + ks * lobe, with d lobe / d ``name`` given."""
    ks = p["ks"]
    f = p["kd"] / np.pi + ks * lobe
    return f, {"kd": np.full(f.shape, 1.0 / np.pi), "ks": np.broadcast_to(lobe, f.shape),
               name: ks * dlobe}
