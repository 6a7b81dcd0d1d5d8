"""Directional albedo by quadrature over the half vector (``Model.albedo``)."""

from __future__ import annotations

import numpy as np

from .._checks import as_directions
from ..geometry import above_horizon
from ._inputs import wavelengths

__all__ = ["directional_albedo"]


def directional_albedo(model, wi, wavelength=None, n_theta: int = 12, n_phi: int = 8):
    """a(wi) = ∫ f_r(wi, wo) cos θo dωo; see :meth:`brdf.models.Model.albedo`."""
    wi = as_directions(wi, "wi")
    lead = wi.shape[:-1]
    wi = wi.reshape(-1, 3)
    edges = _panel_edges(model._lobe_scale())
    x, w = np.polynomial.legendre.leggauss(n_theta)
    n_l = None if wavelength is None else wavelengths(wavelength).shape[0]
    results = []
    for v in wi:  # loop over incident directions only; each is one vectorised eval
        if not above_horizon(v[2]):
            results.append(np.zeros(() if n_l is None else (n_l,)))
            continue
        ph, wph = _azimuth_nodes(np.arctan2(v[1], v[0]), v[2], n_phi, model._anisotropy())
        cp, sp = np.cos(ph), np.sin(ph)
        b = v[0] * cp + v[1] * sp
        tc = 0.5 * np.arctan2(v[2], -b)                       # (n_phi,)
        lo = np.minimum(edges[:-1, None], tc)                  # (panels, n_phi)
        hi = np.minimum(edges[1:, None], tc)
        th = 0.5 * (hi - lo)[..., None] * x + 0.5 * (hi + lo)[..., None]
        wt = 0.5 * (hi - lo)[..., None] * w * wph[None, :, None]  # (panels, n_phi, n)
        keep = wt > 0
        th, wt = th[keep], wt[keep]
        cphi = np.broadcast_to(cp[None, :, None], keep.shape)[keep]
        sphi = np.broadcast_to(sp[None, :, None], keep.shape)[keep]
        st = np.sin(th)
        h = np.stack([st * cphi, st * sphi, np.cos(th)], axis=-1)
        d = h @ v
        wo = 2.0 * d[:, None] * h - v
        wo /= np.linalg.norm(wo, axis=1, keepdims=True)
        ok = (d > 0) & (wo[:, 2] > 0)
        weight = (wt * st * 4.0 * d * wo[:, 2])[ok]
        f = model.eval(v, wo[ok], wavelength)
        results.append(np.tensordot(weight, f, axes=(0, 0)))
    out = np.array(results)
    return out.reshape(lead + out.shape[1:])


def _azimuth_nodes(phi_i: float, cos_i: float, n: int, ratio: float = 1.0):
    """Gauss-Legendre azimuth nodes on [0, 2π): panels clustered at φi ± π/2 (where the
    horizon cut turns fast, scale cosθi) and, for anisotropic lobes, at the lobe axes
    0, π/2, π, 3π/2 (scale: the narrow/wide width ratio)."""
    edges = [0.0, 2 * np.pi]
    groups = [([np.mod(phi_i + 0.5 * np.pi, 2 * np.pi), np.mod(phi_i - 0.5 * np.pi, 2 * np.pi)],
               max(cos_i, 1e-6) / 4)]
    if ratio < 0.5:
        groups.append(([0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi, 2 * np.pi], max(ratio, 1e-6) / 4))
    for centres, d in groups:
        edges += centres
        while d < np.pi / 4:
            for c in centres:
                edges += [c - d, c + d]
            d *= 2
    edges = np.array(sorted({e for e in edges if 0.0 <= e <= 2 * np.pi}))
    x, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * np.diff(edges)
    return ((half[:, None] * x) + (0.5 * (edges[1:] + edges[:-1]))[:, None]).ravel(), (
        half[:, None] * w).ravel()


def _panel_edges(scale: float) -> np.ndarray:
    """Panel edges on [0, π/2] doubling in width from scale/8."""
    edges = [0.0]
    b = min(max(scale, 1e-6) / 8.0, np.pi / 8)
    while b < np.pi / 2:
        edges.append(b)
        b *= 2.0
    edges.append(np.pi / 2)
    return np.array(edges)
