"""Analytic first derivatives of a model's value in its parameters (for least squares).

:func:`value_and_derivatives` returns ``f`` (as :meth:`Model.eval` in float64) and
``{name: df/dname}`` for every parameter, each shaped like ``f``.  For a spectral
parameter given per band, ``df[n, l]`` is the derivative in the band-``l`` value
(the models evaluate each wavelength independently, so the per-band Jacobian is
block diagonal in the bands); for a scalar it is the derivative in that scalar.

A lobe provides ``_derivatives(wi, wo, p, mode)`` next to its ``_evaluate``:
Lambert, Oren-Nayar (both variants), Phong, Blinn-Phong, Ward (isotropic or not)
in closed form (numpy), GGX and Beckmann with every Fresnel kind and both Smith
forms in compiled kernels (:func:`brdf.models.kernels.mf_geometry_grad`,
:func:`brdf.models.kernels.fresnel_grad`).  Sums combine their components.
Models without it (user models, Lafortune, Ashikhmin-Shirley) return ``None``
and the fitter uses finite differences.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._inputs import prepare, wavelengths

__all__ = ["supports", "value_and_derivatives"]


def _parts(model: Any) -> list[tuple[str, Any]]:
    comps = getattr(model, "components", None)
    if getattr(model, "name", "") == "sum" and comps is not None:
        return [(f"{lab}.", c) for lab, c in zip(model.labels, comps, strict=True)]
    return [("", model)]


def supports(model: Any) -> bool:
    """Whether every lobe of ``model`` has analytic derivatives."""
    return all(callable(getattr(c, "_derivatives", None)) and hasattr(c, "_resolved")
               for _, c in _parts(model))


def value_and_derivatives(model: Any, wi, wo, wavelength=None):
    """``(f, {name: df/dname})`` of ``model`` at the direction pairs, or ``None``.

    Parameters
    ----------
    model : Model
        A lobe or a sum of lobes (names as in ``model.params``).
    wi, wo : array_like (N, 3)
        Unit directions (as :meth:`Model.eval`).
    wavelength : array_like (L,), optional
        nm; the result is (N, L) with it, (N,) without.

    Returns
    -------
    (ndarray, dict) or None
        ``None`` when a lobe has no analytic derivatives.  Every array is 0 where
        wi or wo is at or below the horizon.

    Examples
    --------
    >>> from brdf.models import create
    >>> f, d = value_and_derivatives(create("lambert", albedo=0.5), [[0, 0, 1.0]], [[0, 0, 1.0]])
    >>> round(float(d["albedo"][0]) * 3.141592653589793, 12)
    1.0
    """
    if not supports(model):
        return None
    wi, wo, _, dt = prepare(wi, wo, np.float64)
    if wavelength is None:
        mode, wl = "grey", None
    else:
        mode, wl = "spectral", wavelengths(wavelength)
    shape = (wi.shape[0],) if wl is None else (wi.shape[0], wl.shape[0])
    above = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    if wl is not None:
        above = above[:, None]
    total = np.zeros(shape)
    out: dict[str, np.ndarray] = {}
    for prefix, c in _parts(model):
        p = c._resolved(wl, dt)
        f, d = c._derivatives(wi, wo, p, mode)
        total += np.where(above, np.broadcast_to(f, shape), 0.0)
        for name, v in d.items():
            out[prefix + name] = np.where(above, np.broadcast_to(v, shape), 0.0)
    return total, out
