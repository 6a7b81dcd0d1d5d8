"""Per-material part of the plan: drop zero lobes, query stores in reduced slices.

:func:`reduce_material` returns the material the shading evaluates and a list
of notes (dicts) saying what it left out.  Rules:

- a model whose every scale parameter (declared by the model:
  ``Param(..., scale=True)``, :mod:`brdf.models.params`; ``albedo``, ``kd``,
  ``ks``, Lafortune's ``ks_j``) is 0 at every kept wavelength is black: it is
  replaced by :class:`Black` (nothing evaluated).  A model that declares none
  (a microfacet lobe, Ashikhmin-Shirley) is never declared zero;
- a sum of lobes keeps only its non-zero lobes;
- a material with a ``narrowed(wavelengths, incident, iso_tol)`` hook narrows
  itself: a store table (:class:`brdf.materials.adapters.TableMaterial`) is cut
  with ``table.sel`` to the kept wavelengths and to the incident angles the
  scene's lights reach (a lazily opened HDF5 table then reads only those chunks),
  and an isotropic full table is queried in its reduced (θi, θo, φd) form.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["Black", "reduce_material", "is_zero_model"]

class Black:
    """A material that reflects nothing (its every lobe is zero)."""

    @property
    def traits(self):
        from ..materials import Traits

        return Traits(lobes=())

    def eval(self, wi, wo, wavelength=None, x=None, y=None):
        n = np.asarray(wi).reshape(-1, 3).shape[0]
        return np.zeros((n,) if wavelength is None else (n, np.size(wavelength)))

    def to_dict(self) -> dict:
        return {"type": "black"}


def is_zero_model(model: Any, wavelengths: np.ndarray) -> bool:
    """True when every scale parameter of ``model`` (``Param.scale``) is 0 at every
    wavelength.  A model that declares no scale parameter is never declared zero."""
    params = getattr(model, "params", None)
    values = getattr(model, "values", None)
    if params is None or not isinstance(values, dict):
        return False
    from ..models.params import resolve

    scales = [p for p in params if getattr(p, "scale", False)]
    if not scales:
        return False
    for p in scales:
        v = values[p.name]
        if callable(v) and not hasattr(v, "wavelengths"):
            return False
        arr = np.asarray(resolve(p, v, wavelengths, p.name), dtype=float)
        if np.any(arr != 0.0):
            return False
    return True


def _sum_of(lobes: list):
    total = lobes[0]
    for lobe in lobes[1:]:
        total = total + lobe
    return total


def reduce_material(material: Any, wavelengths: np.ndarray, incident,
                    iso_tol: float = 1e-9) -> tuple[Any, list]:
    """The material to evaluate for this scene and the notes on what was left out.

    Parameters
    ----------
    material : any material of :mod:`brdf.materials`
    wavelengths : ndarray (L,)
        The bands the plan keeps (nm).
    incident : (float, float) or None
        The range of θi (radians) the kept lights reach on this material; None
        when no light reaches it.
    iso_tol : float
        A full (θi, φi, θo, φo) table is queried in its isotropic form when the
        store measures the reduction's max relative error at or below this.
    """
    from ..materials import as_material
    from ..models.compound import Sum

    material = as_material(material)
    narrowed = getattr(material, "narrowed", None)
    if callable(narrowed):
        return narrowed(wavelengths, incident, iso_tol)
    lobes = material.components if isinstance(material, Sum) else None
    if lobes is None:
        if is_zero_model(material, wavelengths):
            return Black(), [{"what": "lobe", "lobe": _name(material),
                              "why": "every scale parameter is 0 at the kept wavelengths"}]
        return material, []
    zero = [is_zero_model(lobe, wavelengths) for lobe in lobes]
    notes = [{"what": "lobe", "lobe": _name(lobe), "position": i,
              "why": "every scale parameter is 0 at the kept wavelengths"}
             for i, (lobe, z) in enumerate(zip(lobes, zero, strict=True)) if z]
    kept = [lobe for lobe, z in zip(lobes, zero, strict=True) if not z]
    if not notes:
        return material, []
    if not kept:
        return Black(), notes
    return _sum_of(kept), notes


def _name(model) -> str:
    return getattr(model, "name", type(model).__name__)
