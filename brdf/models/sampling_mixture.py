"""One-sample mixtures of lobes: how a model (or a sum of models) samples and its pdf.

A model lists its lobes with an albedo *estimate* each (``Model._sampling_lobes``); a sum
lists the lobes of all its components.  Lobe k is chosen with probability

    P_k = max(e_k, 1e-3 max_j e_j) / Σ_j max(e_j, 1e-3 max_j e_j)

(equal probabilities when every estimate is 0), where e_k is the mean over the bands of
the lobe's amplitude: the diffuse albedo (``albedo``, ``kd``), the specular albedo
``ks`` of a Phong-family lobe, and the Fresnel reflectance at normal incidence F(1) of a
microfacet lobe (1 for ``fresnel="none"``).  The floor keeps every lobe sampled, so the
mixture pdf is positive wherever any lobe's value is (the estimator stays unbiased
however rough the estimates are).  The pdf is the mixture Σ_k P_k p_k(wo), and the
weight f_r cosθo / pdf uses the whole model's f_r (the one-sample mixture estimator).
"""

from __future__ import annotations

import numpy as np

from ..errors import BRDFTypeError, BRDFValueError
from ._inputs import wavelengths
from .params import resolve

__all__ = ["mixture", "mixture_pdf", "sample_mixture", "values_for_weights"]

_FLOOR = 1e-3


def values_for_weights(model, wavelength) -> dict:
    """Parameter values as floats or (L,) arrays: resolved at ``wavelength`` when given,
    per-wavelength arrays as stored otherwise (sampled spectra then need wavelength)."""
    wl = None if wavelength is None else wavelengths(wavelength)
    out = {}
    for par in model.params:
        v = model.values[par.name]
        if isinstance(v, float) or (wl is None and isinstance(v, np.ndarray)):
            out[par.name] = v
        else:
            try:
                out[par.name] = resolve(par, v, wl, model._label(par.name))
            except BRDFValueError as exc:
                raise BRDFValueError(
                    f"{exc}, sample and pdf (the lobe probabilities are estimated from it)"
                ) from exc
    return out


def mixture(model, wavelength) -> list:
    """[(probability, sample, pdf), ...] of ``model``'s lobes; raises if it cannot sample."""
    if not model.can_sample:
        raise BRDFTypeError(
            f"{type(model).__name__} ({model.name!r}) has no importance sampling: "
            "sample() and pdf() exist for materials whose can_sample is True (Lambert, "
            "Oren-Nayar, GGX, Beckmann, Phong, Blinn-Phong and sums of them)"
        )
    lobes = model._sampling_lobes(values_for_weights(model, wavelength))
    est = np.array([max(float(e), 0.0) for e, _, _ in lobes])
    top = est.max() if est.size else 0.0
    est = np.maximum(est, _FLOOR * top) if top > 0 else np.ones(len(lobes))
    prob = est / est.sum()
    return [(float(p), s, q) for p, (_, s, q) in zip(prob, lobes, strict=True)]


def mixture_pdf(lobes, wi, wo) -> np.ndarray:
    """Σ_k P_k p_k(wi, wo), 0 where wi or wo is at or below the horizon (sr^-1)."""
    total = np.zeros(wi.shape[0])
    for p, _, pdf in lobes:
        total += p * pdf(wi, wo)
    return np.where((wi[:, 2] > 0) & (wo[:, 2] > 0), total, 0.0)


def sample_mixture(lobes, wi, u) -> tuple[np.ndarray, np.ndarray]:
    """(wo, mixture pdf): the lobe chosen by u[:, 0], which is then rescaled to [0, 1)."""
    probs = np.array([p for p, _, _ in lobes])
    cdf = np.cumsum(probs)
    cdf[-1] = 1.0
    k = np.minimum(np.searchsorted(cdf, u[:, 0], side="right"), len(lobes) - 1)
    k[wi[:, 2] <= 0] = -1  # wi at or below the horizon: no lobe is sampled
    wo = np.empty_like(wi)
    wo[k < 0] = (0.0, 0.0, -1.0)
    lo = np.concatenate([[0.0], cdf[:-1]])
    for j, (p, sample, _) in enumerate(lobes):
        sel = np.flatnonzero(k == j)
        if sel.size == 0:
            continue
        uj = u[sel].copy()
        uj[:, 0] = np.clip((uj[:, 0] - lo[j]) / p, 0.0, np.nextafter(1.0, 0.0))
        wo[sel] = sample(wi[sel], uj)
    bad = ~np.all(np.isfinite(wo), axis=-1)
    wo[bad] = (0.0, 0.0, -1.0)  # an invalid sample, never expected; weight 0
    return wo, mixture_pdf(lobes, wi, wo)
