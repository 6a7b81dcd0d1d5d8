"""Diffuse lobes: Lambert and Oren-Nayar (1994, the qualitative model)."""

from __future__ import annotations

import numpy as np

from . import sampling
from .base import Model, columns
from .params import Param
from .registry import register

__all__ = ["Lambert", "OrenNayar"]

ALBEDO = Param("albedo", 0.5, (0.0, 1.0), "", spectral=True, scale=True,
               doc="diffuse (bi-hemispherical) reflectance")


def cosine_lobe(estimate):
    """A cosine-weighted lobe (estimate, sample, pdf) for ``Model._sampling_lobes``."""
    return (estimate, lambda wi, u: sampling.cosine_sample(u),
            lambda wi, wo: sampling.cosine_pdf(wo))


@register
class Lambert(Model):
    """Lambertian reflector f_r = albedo / π (its directional albedo is ``albedo``)."""

    name = "lambert"
    LOBES = ("diffuse",)

    def _declare(self):
        return (ALBEDO,)

    def _evaluate(self, wi, wo, p, mode, out=None):
        a = p["albedo"]
        if mode == "spectral":
            return np.broadcast_to(np.asarray(a) / np.pi, (wi.shape[0], np.size(a)))
        return np.broadcast_to(np.asarray(a) / np.pi, (wi.shape[0],))

    def _sampling_lobes(self, v):
        """Cosine-weighted hemisphere sampling (exact for Lambert: weight = albedo)."""
        return [cosine_lobe(np.mean(v["albedo"]))]

    def _derivatives(self, wi, wo, p, mode):
        """(f, {"albedo": df/dalbedo}) (see :mod:`brdf.models.derivatives`)."""
        f = self._evaluate(wi, wo, p, mode)
        return f, {"albedo": np.full(f.shape, 1.0 / np.pi)}


@register
class OrenNayar(Model):
    """Oren-Nayar rough diffuse reflector.

    ``variant="qualitative"`` (default; Oren & Nayar 1994, eq. 30, as in PBRT):
    f_r = albedo/π (A + B max(0, cos(φi - φo)) sin α tan β), α = max(θi, θo),
    β = min(θi, θo), A = 1 - σ²/(2(σ²+0.33)), B = 0.45 σ²/(σ²+0.09), ``sigma`` the
    slope-angle standard deviation in radians.  Not exactly energy conserving (the
    published formula, kept as PBRT and Mitsuba have it, not clamped): at grazing
    incidence its directional albedo exceeds the ``albedo`` parameter, by at most
    ~1.5 % (1.0151 at σ = 0.2, θi = 89.9°, scipy cubature in
    tests/regression/test_energy.py; 1.1 % at θi = 85°).  Use
    ``variant="fujii"`` where albedo <= 1 matters.

    ``variant="fujii"`` (Fujii 2012, energy-conserving form):
    f_r = albedo (A + B s/t), s = wi·wo - cosθi cosθo, t = max(cosθi, cosθo) where
    s > 0 else 1, A = 1/(π + (π/2 - 2/3) σ), B = σ A; ``sigma`` is then a
    dimensionless roughness in [0, 1] (unit "").

    Both are evaluated without trigonometric functions:
    cos(φi-φo) sinθi sinθo = wi·wo - cosθi cosθo and
    sin α tan β = sinθi sinθo / max(cosθi, cosθo).
    """

    name = "oren_nayar"
    LOBES = ("diffuse",)
    OPTIONS = {"variant": ("qualitative", ("qualitative", "fujii"))}

    def _declare(self, variant):
        if variant == "fujii":
            sigma = Param("sigma", 0.3, (0.0, 1.0), "", doc="roughness (Fujii's sigma)")
        else:
            sigma = Param("sigma", 0.3, (0.0, np.pi / 2), "rad",
                          doc="standard deviation of the facet slope angle")
        return (ALBEDO, sigma)

    def _evaluate(self, wi, wo, p, mode, out=None):
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        sigma = p["sigma"]
        cross = xi * xo + yi * yo  # cos(Δφ) sinθi sinθo, symmetric in i <-> o
        zmax = np.maximum(np.maximum(zi, zo), np.finfo(wi.dtype).tiny)
        if self._options["variant"] == "fujii":
            a = 1.0 / (np.pi + (0.5 * np.pi - 2.0 / 3.0) * sigma)
            term = np.where(cross > 0, cross / zmax, cross)
            return p["albedo"] * (a + sigma * a * term)
        s2 = sigma * sigma
        a = 1.0 - 0.5 * s2 / (s2 + 0.33)
        b = 0.45 * s2 / (s2 + 0.09)
        return p["albedo"] / np.pi * (a + b * np.maximum(cross, 0.0) / zmax)

    def _sampling_lobes(self, v):
        """Cosine-weighted hemisphere sampling (the weight varies with the roughness)."""
        return [cosine_lobe(np.mean(v["albedo"]))]

    def _derivatives(self, wi, wo, p, mode):
        """(f, {"albedo", "sigma"}) in closed form (see :mod:`brdf.models.derivatives`)."""
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        sigma = float(p["sigma"])
        albedo = p["albedo"]
        cross = xi * xo + yi * yo
        zmax = np.maximum(np.maximum(zi, zo), np.finfo(wi.dtype).tiny)
        if self._options["variant"] == "fujii":
            c1 = 0.5 * np.pi - 2.0 / 3.0
            a = 1.0 / (np.pi + c1 * sigma)
            da = -c1 * a * a
            term = np.where(cross > 0, cross / zmax, cross)
            shape = albedo * (a + sigma * a * term)
            dshape = albedo * (da + (a + sigma * da) * term)
            base = a + sigma * a * term
        else:
            s2 = sigma * sigma
            a = 1.0 - 0.5 * s2 / (s2 + 0.33)
            b = 0.45 * s2 / (s2 + 0.09)
            da = -0.33 * sigma / (s2 + 0.33) ** 2
            db = 0.081 * sigma / (s2 + 0.09) ** 2
            x = np.maximum(cross, 0.0) / zmax
            base = (a + b * x) / np.pi
            shape = albedo * base
            dshape = albedo * (da + db * x) / np.pi
        f = self._evaluate(wi, wo, p, mode)
        return f, {"albedo": np.broadcast_to(base, np.shape(shape)), "sigma": dshape}
