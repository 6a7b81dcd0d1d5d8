"""Cook-Torrance microfacet reflection: GGX and Beckmann with Smith shadowing.

f_r = F(wi·h) D(h) G(wi, wo) / (4 cosθi cosθo),  h = (wi + wo)/|wi + wo|.

- ``alpha`` is the Walter et al. (2007) roughness (Mitsuba 3's ``alpha``; GGX
  slope-space width, Beckmann RMS slope); ``anisotropic=True`` (or giving
  ``alpha_x``/``alpha_y``) uses separate widths along the tangent +x and the
  bitangent +y.
- ``shadowing="correlated"`` (default): height-correlated Smith
  G2 = 1/(1 + Λ(wi) + Λ(wo)); ``"separable"``: G1(wi) G1(wo) (Mitsuba 3).
  Beckmann uses the exact Λ with erf (Mitsuba 3 uses a rational fit, <0.35%).
- ``fresnel``: ``"conductor"`` (eta, k; default, aluminium near 550 nm),
  ``"dielectric"`` (eta = n_t/n_i, total internal reflection when eta < 1),
  ``"schlick"`` (f0) or ``"none"`` (F = 1).  Giving ``f0`` without ``fresnel``
  selects Schlick.  eta, k and f0 may be spectral.

Evaluation runs in the compiled kernels of :mod:`brdf.models.kernels`.
"""

from __future__ import annotations

import numpy as np

from . import sampling
from ._inputs import check_directions
from .base import Model
from .kernels import (
    BECKMANN,
    FRESNEL_KINDS,
    GGX,
    constants,
    fresnel_grad,
    mf_geometry_grad,
    padded_width,
    paired,
    spectral,
)
from .params import Param
from .registry import register

__all__ = ["GGX", "Beckmann", "Microfacet"]

_ALPHA = dict(default=0.1, bounds=(1e-4, 1.0), log=True)
_FRESNEL_PARAMS = {
    "conductor": (
        Param("eta", 0.958, (1e-3, 50.0), "", spectral=True,
              doc="real part of the conductor's complex refractive index"),
        Param("k", 6.69, (0.0, 50.0), "", spectral=True,
              doc="imaginary part (extinction coefficient) of the refractive index"),
    ),
    "dielectric": (
        Param("eta", 1.5, (1e-3, 50.0), "", spectral=True,
              doc="relative refractive index n_t / n_i (< 1: total internal reflection)"),
    ),
    "schlick": (
        Param("f0", 0.04, (0.0, 1.0), "", spectral=True,
              doc="Fresnel reflectance at normal incidence"),
    ),
    "none": (),
}


class Microfacet(Model):
    """Shared implementation of :class:`GGX` and :class:`Beckmann`."""

    _DIST = GGX
    _ZERO_BELOW = True
    _KERNEL_CHECKS_UNIT = True  # mf_spectral counts the non-unit directions
    OPTIONS = {
        "fresnel": ("conductor", ("conductor", "dielectric", "schlick", "none")),
        "shadowing": ("correlated", ("correlated", "separable")),
        "anisotropic": (False, (False, True)),
    }

    def _infer_options(self, options, kwargs, explicit):
        if "anisotropic" not in explicit and ("alpha_x" in kwargs or "alpha_y" in kwargs):
            options["anisotropic"] = True
        if "fresnel" not in explicit and "f0" in kwargs:
            options["fresnel"] = "schlick"
        return options

    def _declare(self, fresnel, shadowing, anisotropic):
        if anisotropic:
            rough = (
                Param("alpha_x", unit="", doc="roughness along the tangent (+x)", **_ALPHA),
                Param("alpha_y", unit="", doc="roughness along the bitangent (+y)", **_ALPHA),
            )
        else:
            rough = (Param("alpha", unit="", doc="roughness (Walter 2007 alpha)", **_ALPHA),)
        return rough + _FRESNEL_PARAMS[fresnel]

    def _anisotropy(self):
        ax, ay = self._alphas()
        return min(ax, ay) / max(ax, ay)

    def _lobe_scale(self):
        v = self._values
        return min(v["alpha_x"], v["alpha_y"]) if self._options["anisotropic"] else v["alpha"]

    def _alphas(self):
        v = self._values
        if self._options["anisotropic"]:
            return v["alpha_x"], v["alpha_y"]
        return v["alpha"], v["alpha"]

    def _fresnel_arrays(self, p, n):
        """(kind, p1, p2) in the kernel's convention, arrays of length n (or longer)."""
        kind = FRESNEL_KINDS[self._options["fresnel"]]
        if kind == 3:
            eta, k = np.asarray(p["eta"], float), np.asarray(p["k"], float)
            p1, p2 = eta * eta - k * k, 4.0 * eta * eta * k * k
        elif kind == 2:
            eta = np.asarray(p["eta"], float)
            p1, p2 = eta, 1.0 / (eta * eta)
        elif kind == 1:
            p1, p2 = np.asarray(p["f0"], float), np.zeros(())
        else:
            p1, p2 = np.zeros(()), np.zeros(())
        size = max(np.size(p1), np.size(p2), n)
        return kind, np.broadcast_to(p1, (size,)), np.broadcast_to(p2, (size,))

    def _evaluate(self, wi, wo, p, mode, out=None):
        dt = wi.dtype
        K = constants(dt)
        ax, ay = (dt.type(a) for a in self._alphas())
        corr = self._options["shadowing"] == "correlated"
        n = wi.shape[0]
        if mode == "paired":
            kind, p1, p2 = self._fresnel_arrays(p, n)
            out = np.empty(n, dtype=dt) if out is None else out
            paired(n)(wi, wo, ax, ay, self._DIST, corr, kind,
                      np.ascontiguousarray(p1, dt), np.ascontiguousarray(p2, dt), K, out)
            return out
        kind, p1, p2 = self._fresnel_arrays(p, 1)
        n_wl = p1.shape[0]
        n_pad = padded_width(n_wl, dt)
        q1 = np.empty(n_pad, dt)
        q2 = np.empty(n_pad, dt)
        q1[:n_wl], q1[n_wl:] = p1, p1[-1]
        q2[:n_wl], q2[n_wl:] = p2, p2[-1]
        if out is not None and out.size == n * n_wl:
            flat = out.reshape(-1)  # (N,) or (N, L) C-contiguous: a view
        else:
            flat = np.empty(n * n_wl, dtype=dt)
        if spectral(n * n_wl)(wi, wo, ax, ay, self._DIST, corr, kind, q1, q2, K, flat, n_wl):
            check_directions(wi, wo, dt)  # raises; or accepts what its numpy test accepts
        res = flat.reshape(n, n_wl)
        if out is not None and out.size == n * n_wl:
            return out
        return res[:, 0] if mode == "grey" else res

    def _sampling_lobes(self, v):
        """Visible-normal sampling of the distribution (see :mod:`brdf.models.sampling`);
        estimate: the Fresnel reflectance at normal incidence F(1), band mean."""
        ax, ay = self._alphas()
        dist = sampling.BECKMANN if self._DIST == BECKMANN else sampling.GGX
        fresnel = self._options["fresnel"]
        if fresnel == "conductor":
            eta, k = np.asarray(v["eta"], float), np.asarray(v["k"], float)
            f0 = ((eta - 1.0) ** 2 + k * k) / ((eta + 1.0) ** 2 + k * k)
        elif fresnel == "dielectric":
            eta = np.asarray(v["eta"], float)
            f0 = ((eta - 1.0) / (eta + 1.0)) ** 2
        elif fresnel == "schlick":
            f0 = np.asarray(v["f0"], float)
        else:
            f0 = np.ones(())

        def sample(wi, u):
            return sampling.vndf_sample(wi, u, ax, ay, dist)

        def pdf(wi, wo):
            return sampling.vndf_pdf(wi, wo, ax, ay, dist)

        return [(float(np.mean(f0)), sample, pdf)]

    def _derivatives(self, wi, wo, p, mode):
        """(f, {name: df/dname}) in float64 (see :mod:`brdf.models.derivatives`)."""
        K = constants(np.float64)
        ax, ay = (float(a) for a in self._alphas())
        corr = self._options["shadowing"] == "correlated"
        n = wi.shape[0]
        g, c, dgx, dgy = (np.empty(n) for _ in range(4))
        mf_geometry_grad(wi, wo, ax, ay, self._DIST, corr, K, g, c, dgx, dgy)
        kind, p1, p2 = self._fresnel_arrays(p, 1)
        f_r, d1, d2 = (np.empty((n, p1.shape[0])) for _ in range(3))
        fresnel_grad(kind, c, np.ascontiguousarray(p1, float), np.ascontiguousarray(p2, float),
                     K, f_r, d1, d2)
        g = g[:, None]
        out = {}
        if self._options["anisotropic"]:
            out["alpha_x"] = dgx[:, None] * f_r
            out["alpha_y"] = dgy[:, None] * f_r
        else:
            out["alpha"] = (dgx + dgy)[:, None] * f_r
        fresnel = self._options["fresnel"]
        if fresnel == "conductor":
            eta, k = np.asarray(p["eta"], float), np.asarray(p["k"], float)
            out["eta"] = g * (d1 * (2.0 * eta) + d2 * (8.0 * eta * k * k))
            out["k"] = g * (d1 * (-2.0 * k) + d2 * (8.0 * eta * eta * k))
        elif fresnel == "dielectric":
            eta = np.asarray(p["eta"], float)
            out["eta"] = g * (d1 - d2 * (2.0 / (eta * eta * eta)))
        elif fresnel == "schlick":
            out["f0"] = g * d1
        f = g * f_r
        if mode == "grey":
            return f[:, 0], {k: v[:, 0] for k, v in out.items()}
        return f, out


@register
class GGX(Microfacet):
    """GGX / Trowbridge-Reitz microfacet BRDF (Walter et al. 2007).

    Examples
    --------
    >>> import numpy as np
    >>> from brdf.models import create
    >>> m = create("ggx", alpha=0.2, eta=[0.2, 1.1], k=[3.9, 2.6])
    >>> m.eval([0, 0, 1.0], [0, 0, 1.0], wavelength=[450.0, 650.0]).shape
    (2,)
    """

    name = "ggx"
    _DIST = GGX


@register
class Beckmann(Microfacet):
    """Beckmann microfacet BRDF (Cook & Torrance 1982; Walter et al. 2007)."""

    name = "beckmann"
    _DIST = BECKMANN
