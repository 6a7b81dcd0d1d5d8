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
    kink_cos = _kink_cosines(model, None if wavelength is None else wavelengths(wavelength))
    results = []
    for v in wi:  # loop over incident directions only; each is one vectorised eval
        if not above_horizon(v[2]):
            results.append(np.zeros(() if n_l is None else (n_l,)))
            continue
        ph, wph = _azimuth_nodes(np.arctan2(v[1], v[0]), v[2], n_phi, model._anisotropy(),
                                 _kink_azimuths(v, kink_cos))
        cp, sp = np.cos(ph), np.sin(ph)
        b = v[0] * cp + v[1] * sp
        tc = 0.5 * np.arctan2(v[2], -b)                       # (n_phi,)
        # panels graded towards the horizon cut θc, where wo grazes the horizon and
        # the shadowing term turns on a scale ~ cosθi (a boundary layer at grazing
        # incidence): edges θc - 2^-k (k = 1 .. ~log2(1/cos θi) + 6)
        cut = np.sort(np.concatenate([np.minimum(edges[:, None], tc),
                                      np.clip(tc - _cut_offsets(v[2])[:, None], 0.0, tc)]),
                      axis=0)
        kinks = _kink_edges(v, cp, sp, tc, kink_cos)
        if kinks is not None:
            cut = np.sort(np.concatenate([cut, kinks]), axis=0)
        lo, hi = cut[:-1], cut[1:]                              # (panels, n_phi)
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


def _kink_azimuths(v, kink_cos) -> list:
    """Azimuths φh where a kink curve wi·h = cos θd* enters the domain (its θh
    solutions appear: R(φh) = cos θd*), where the θh-integral has a singular slope."""
    sin_i = np.hypot(v[0], v[1])
    out = []
    if sin_i <= 0:
        return out
    phi_i = np.arctan2(v[1], v[0])
    for cc in kink_cos:
        x = (cc * cc - v[2] * v[2])
        if x <= 0:
            continue
        x = np.sqrt(x) / sin_i
        if x <= 1:
            d = np.arccos(x)
            out += [np.mod(phi_i + s, 2 * np.pi) for s in (d, -d, np.pi - d, np.pi + d)]
    return out


def _azimuth_nodes(phi_i: float, cos_i: float, n: int, ratio: float = 1.0, kinks=()):
    """Gauss-Legendre azimuth nodes on [0, 2π): panels clustered at φi ± π/2 (where the
    horizon cut turns fast, scale cosθi), for anisotropic lobes at the lobe axes
    0, π/2, π, 3π/2 (scale: the narrow/wide width ratio), and at ``kinks`` (scale 1e-3:
    where total internal reflection enters the domain)."""
    edges = [0.0, 2 * np.pi]
    groups = [([np.mod(phi_i + 0.5 * np.pi, 2 * np.pi), np.mod(phi_i - 0.5 * np.pi, 2 * np.pi)],
               max(cos_i, 1e-6) / 4)]
    if ratio < 0.5:
        groups.append(([0.0, 0.5 * np.pi, np.pi, 1.5 * np.pi, 2 * np.pi], max(ratio, 1e-6) / 4))
    if len(kinks):
        groups.append((list(kinks), 1e-3))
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


def _kink_cosines(model, wl) -> np.ndarray:
    """cos θd of the integrand's kinks: total internal reflection of a dielectric
    Fresnel term with eta < 1 sets in at sin θd = eta (F has an infinite slope there)."""
    out = []
    for m in getattr(model, "_components", None) or [model]:
        if m.options.get("fresnel") != "dielectric":
            continue
        try:
            eta = np.atleast_1d(m._resolved(wl, np.dtype(np.float64))["eta"])
        except Exception:  # noqa: BLE001 - a spectral eta without wavelengths: no kink edges
            continue
        eta = np.unique(eta[eta < 1.0])
        out.append(np.sqrt(1.0 - eta * eta))
    return np.concatenate(out) if out else np.zeros(0)


def _kink_edges(v, cp, sp, tc, kink_cos):
    """θh (per azimuth node) where wi·h = cos θd of a kink: panel edges, clipped to
    [0, θc].  wi·h = A sinθh + B cosθh = R cos(θh - δ) with A = sinθi cos(φh - φi)."""
    if kink_cos.size == 0:
        return None
    a = v[0] * cp + v[1] * sp
    r = np.hypot(a, v[2])
    delta = np.arctan2(a, v[2])
    q = np.clip(kink_cos[:, None] / r, -1.0, 1.0)
    th = np.concatenate([delta - np.arccos(q), delta + np.arccos(q)])  # (2K, n_phi)
    return np.clip(th, 0.0, tc)


def _cut_offsets(cos_i: float) -> np.ndarray:
    """Offsets below the horizon cut θc: 1/2, 1/4, ... down to cos θi / 64."""
    k = int(np.ceil(np.log2(1.0 / max(cos_i, 1e-9)))) + 6
    return 0.5 ** np.arange(1, k + 1)


def _panel_edges(scale: float) -> np.ndarray:
    """Panel edges on [0, π/2] doubling in width from scale/8."""
    edges = [0.0]
    b = min(max(scale, 1e-6) / 8.0, np.pi / 8)
    while b < np.pi / 2:
        edges.append(b)
        b *= 2.0
    edges.append(np.pi / 2)
    return np.array(edges)
