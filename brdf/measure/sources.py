"""What a synthetic campaign measures: a model, a store table, an SVBRDF or a function.

:func:`as_source` wraps any of them into a :class:`Source` with one method,
``eval(wi, wo, wavelengths, positions) -> (M, K)`` (or (M,) broadband), and a
``to_dict()`` that goes into the provenance as the ground truth.

- a model (``brdf.models.create(...)``) or a model dict ``{"type": ..., ...}``;
- a store table (``brdf.store.Table``; evaluated per query wavelength);
- :class:`SpatiallyVarying`: a model type whose parameters are maps over
  (x, y) (bilinear interpolation); one model per distinct position;
- a callable ``f(wi, wo, wavelength, x, y) -> (M, K)`` (wavelength (K,) or None,
  x, y (M,) or None), with an optional ``description`` dict.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from .._checks import as_float_array
from ..errors import BRDFTypeError, BRDFValueError

__all__ = ["Source", "SpatiallyVarying", "as_source"]


class Source:
    """Uniform evaluation interface over the kinds of ground truth."""

    def __init__(self, fn: Callable, description: dict, spatial: bool = False) -> None:
        self._fn = fn
        self.description = description
        self.spatial = spatial

    def eval(self, wi: np.ndarray, wo: np.ndarray, wavelengths: np.ndarray | None,
             positions: np.ndarray | None) -> np.ndarray:
        out = np.asarray(self._fn(wi, wo, wavelengths, positions), float)
        want = (wi.shape[0],) if wavelengths is None else (wi.shape[0], wavelengths.size)
        if out.shape != want:
            raise BRDFValueError(
                f"the source returned shape {out.shape}; expected {want} "
                "(one value per direction pair and wavelength)"
            )
        if not np.all(np.isfinite(out)):
            raise BRDFValueError("the source returned NaN or Inf values")
        return out

    def to_dict(self) -> dict:
        return dict(self.description)


class SpatiallyVarying:
    """A model whose parameters vary over the sample: maps on a regular (x, y) grid.

    Parameters
    ----------
    model : str
        Model type (``brdf.models.create`` name).
    maps : dict
        Parameter name -> scalar (uniform) or array (ny, nx) over ``extent``.
    extent : (x0, x1, y0, y1)
        Where the map's corner samples sit (default the unit square).
    options : dict, optional
        Structural model options passed to ``create``.

    Examples
    --------
    >>> sv = SpatiallyVarying("lambert", {"albedo": [[0.2, 0.4], [0.6, 0.8]]})
    >>> sv.params_at(np.array([[0.5, 0.5]]))[0]["albedo"]
    0.5
    """

    def __init__(self, model: str, maps: Mapping[str, Any],
                 extent: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0),
                 options: Mapping[str, Any] | None = None) -> None:
        self.model = str(model)
        self.extent = tuple(float(v) for v in extent)
        if self.extent[1] <= self.extent[0] or self.extent[3] <= self.extent[2]:
            raise BRDFValueError(f"extent must be (x0, x1, y0, y1) with x1 > x0, y1 > y0; "
                                 f"got {self.extent}")
        self.maps = {}
        for k, v in maps.items():
            arr = as_float_array(v, f"maps[{k!r}]")
            if arr.ndim not in (0, 2) or (arr.ndim == 2 and min(arr.shape) < 1):
                raise BRDFValueError(f"maps[{k!r}] must be a scalar or a 2-D (ny, nx) array; "
                                     f"got shape {arr.shape}")
            self.maps[k] = arr
        self.options = dict(options or {})

    def params_at(self, xy: np.ndarray) -> list[dict]:
        """Parameter dicts at positions ``xy`` (M, 2), bilinear in each map."""
        x0, x1, y0, y1 = self.extent
        out = [dict(self.options) for _ in range(xy.shape[0])]
        for k, arr in self.maps.items():
            if arr.ndim == 0:
                vals = np.full(xy.shape[0], float(arr))
            else:
                ny, nx = arr.shape
                u = np.clip((xy[:, 0] - x0) / (x1 - x0), 0, 1) * max(nx - 1, 0)
                v = np.clip((xy[:, 1] - y0) / (y1 - y0), 0, 1) * max(ny - 1, 0)
                i0 = np.minimum(np.floor(u).astype(int), max(nx - 2, 0))
                j0 = np.minimum(np.floor(v).astype(int), max(ny - 2, 0))
                i1, j1 = np.minimum(i0 + 1, nx - 1), np.minimum(j0 + 1, ny - 1)
                fu, fv = u - i0, v - j0
                vals = ((1 - fu) * (1 - fv) * arr[j0, i0] + fu * (1 - fv) * arr[j0, i1]
                        + (1 - fu) * fv * arr[j1, i0] + fu * fv * arr[j1, i1])
            for m in range(xy.shape[0]):
                out[m][k] = float(vals[m])
        return out

    def to_dict(self) -> dict:
        return {"type": "spatially_varying", "model": self.model, "extent": list(self.extent),
                "options": self.options,
                "maps": {k: v.tolist() for k, v in self.maps.items()}}


def _model_source(model: Any) -> Source:
    def fn(wi, wo, wl, pos):
        return model.eval(wi, wo, wl)

    return Source(fn, model.to_dict())


def _material_source(material: Any) -> Source:
    """Any material of :mod:`brdf.materials` (a store table, an RGL / MERL file, a fit):
    its traits say whether it needs positions; RGB materials are upsampled to spectra."""
    spatial = material.traits.spatially_varying

    def fn(wi, wo, wl, pos):
        kw = {}
        if spatial:
            if pos is None:
                raise BRDFValueError("the material varies over the surface: the plan needs "
                                     "positions (plan.at_positions(x, y))")
            kw = {"x": pos[:, 0], "y": pos[:, 1]}
        return material.eval(wi, wo, wl, **kw)

    to_dict = getattr(material, "to_dict", None)
    desc = to_dict() if callable(to_dict) else {"type": type(material).__name__}
    desc.setdefault("traits", material.traits.to_dict())
    return Source(fn, desc, spatial)


def _sv_source(sv: SpatiallyVarying) -> Source:
    from .. import models

    def fn(wi, wo, wl, pos):
        if pos is None:
            raise BRDFValueError("a spatially varying source needs a plan with positions "
                                 "(plan.at_positions(x, y))")
        uniq, inv = np.unique(pos, axis=0, return_inverse=True)
        inv = inv.ravel()
        out = np.empty((wi.shape[0],) if wl is None else (wi.shape[0], wl.size))
        for m, params in enumerate(sv.params_at(uniq)):  # a loop over spots, not samples
            sel = inv == m
            out[sel] = models.create(sv.model, **params).eval(wi[sel], wo[sel], wl)
        return out

    return Source(fn, sv.to_dict(), spatial=True)


def as_source(obj: Any, description: Mapping[str, Any] | None = None) -> Source:
    """Wrap a model, model dict, any material (store table, RGL / MERL file, fit result),
    :class:`SpatiallyVarying` or callable.

    Raises
    ------
    BRDFTypeError
        Anything else.
    """
    if isinstance(obj, Source):
        return obj
    if isinstance(obj, SpatiallyVarying):
        return _sv_source(obj)
    if isinstance(obj, Mapping) and "type" in obj:
        from .. import models

        return _model_source(models.from_dict(dict(obj)))
    from ..materials import Traits, as_material

    if hasattr(obj, "eval") and hasattr(obj, "params") and hasattr(obj, "to_dict"):
        return _model_source(obj)  # an analytic model: its dict is the ground truth
    if isinstance(getattr(obj, "traits", None), Traits):  # any other material
        return _material_source(as_material(obj))
    if callable(obj):
        desc = dict(description or {"type": "callable",
                                    "name": getattr(obj, "__name__", repr(obj))})
        return Source(lambda wi, wo, wl, pos: obj(
            wi, wo, wl, None if pos is None else pos[:, 0],
            None if pos is None else pos[:, 1]), desc)
    raise BRDFTypeError(
        "source must be a brdf model, a model dict {'type': ...}, a brdf.store.Table, a "
        f"SpatiallyVarying or a callable f(wi, wo, wavelength, x, y); got {type(obj).__name__}"
    )
