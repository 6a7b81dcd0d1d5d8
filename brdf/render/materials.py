"""What the renderer can shade, behind one narrow interface.

A *material* is anything that satisfies the contract of :mod:`brdf.materials`
(``eval(wi, wo, wavelength, x, y)`` and ``traits``): models and sums, store tables,
RGL / MERL files (RGB upsampled to spectra), fit results, per-texel maps, and the
:class:`SpatialMaterial` here (a model whose parameters come from texture maps).

:func:`evaluate` returns f_r (no cosine) with shape (M, L) for M local-frame
direction pairs and L wavelengths; it reads the material's traits (spatially
varying: pass the texture coordinates) and never its type.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._checks import as_float_array, describe
from ..errors import BRDFValueError
from ..materials import Traits, band_matrix, traits_of

__all__ = ["SpatialMaterial", "band_matrix", "evaluate"]


def _as_ml(values, m: int, n_wl: int, name: str) -> np.ndarray:
    f = np.asarray(values, dtype=float)
    if f.shape == (m,):
        return np.broadcast_to(f[:, None], (m, n_wl))
    if f.shape == (m, n_wl):
        return f
    raise BRDFValueError(
        f"material {name} returned shape {f.shape}; expected ({m},) or ({m}, {n_wl})"
    )


def evaluate(material: Any, wi: np.ndarray, wo: np.ndarray, wavelengths: np.ndarray,
             uv: np.ndarray) -> np.ndarray:
    """f_r of ``material`` at local-frame pairs (M, 3) and ``wavelengths`` (L,): (M, L).

    ``uv`` (M, 2) are the texture coordinates ``x, y`` of each pair, passed to
    materials whose traits say they vary over the surface.
    """
    m, n_wl = wi.shape[0], wavelengths.size
    if m == 0:
        return np.zeros((0, n_wl))
    traits = traits_of(material)
    kw = {"x": uv[:, 0], "y": uv[:, 1]} if traits.spatially_varying else {}
    return _as_ml(material.eval(wi, wo, wavelengths, **kw), m, n_wl, type(material).__name__)


@dataclass
class SpatialMaterial:
    """A model whose parameters vary over the surface through texture maps.

    Parameters
    ----------
    model : str
        A :func:`brdf.models.create` name.
    maps : dict
        Parameter name -> map of shape (h, w) (scalar per texel) or (h, w, L)
        (spectral per texel, sampled at ``map_wavelengths``).  Texture
        coordinates ``x, y`` in [0, 1] pick the nearest texel (x along the
        columns, y up the rows; outside [0, 1] they wrap).
    params : dict
        Parameters shared by every texel.
    map_wavelengths : array_like, optional
        Wavelengths (nm) of the last axis of spectral maps.

    Notes
    -----
    Texels with identical parameters share one model, so a map of K distinct
    parameter sets costs K model evaluations (vectorised over their pixels).
    """

    model: str
    maps: dict
    params: dict = field(default_factory=dict)
    map_wavelengths: Any = None

    def __post_init__(self):
        if not isinstance(self.maps, dict) or not self.maps:
            raise BRDFValueError(
                f"maps must be a non-empty dict of texture maps; got {describe(self.maps)}")
        shapes = set()
        self._maps = {}
        for k, v in self.maps.items():
            a = as_float_array(v, f"maps[{k!r}]")
            if a.ndim not in (2, 3):
                raise BRDFValueError(
                    f"maps[{k!r}] must have shape (h, w) or (h, w, L); got {a.shape}")
            if a.ndim == 3 and self.map_wavelengths is None:
                raise BRDFValueError(f"maps[{k!r}] is spectral (h, w, L): give map_wavelengths")
            shapes.add(a.shape[:2])
            self._maps[k] = a
        if len(shapes) != 1:
            raise BRDFValueError(f"every map must share one (h, w); got {sorted(shapes)}")
        self.shape = shapes.pop()
        if self.map_wavelengths is not None:
            self.map_wavelengths = as_float_array(self.map_wavelengths, "map_wavelengths").ravel()
        flat = [a.reshape(self.shape[0] * self.shape[1], -1) for a in self._maps.values()]
        table = np.concatenate(flat, axis=1)
        self._unique, self._texel_group = np.unique(table, axis=0, return_inverse=True)
        self._texel_group = self._texel_group.ravel()
        self._models: dict[int, Any] = {}

    def _model(self, g: int):
        if g not in self._models:
            from .. import models

            row, col, params = self._unique[g], 0, dict(self.params)
            for k, a in self._maps.items():
                width = 1 if a.ndim == 2 else a.shape[2]
                vals = row[col:col + width]
                col += width
                params[k] = float(vals[0]) if a.ndim == 2 else {
                    "wavelengths": self.map_wavelengths.tolist(), "values": vals.tolist()}
            self._models[g] = models.create(self.model, **params)
        return self._models[g]

    def texel(self, uv: np.ndarray) -> np.ndarray:
        h, w = self.shape
        col = np.floor(np.mod(uv[:, 0], 1.0) * w).astype(np.int64).clip(0, w - 1)
        row = np.floor((1.0 - np.mod(uv[:, 1], 1.0)) * h).astype(np.int64).clip(0, h - 1)
        return row * w + col

    @property
    def traits(self) -> Traits:
        from .. import models

        t = models.create(self.model, **self.params).traits
        spectral = self.map_wavelengths is not None or t.colour == "spectral"
        return Traits(colour="spectral" if spectral else "grey", spatially_varying=True,
                      isotropic=t.isotropic, lobes=t.lobes)

    def eval(self, wi, wo, wavelength=None, x=None, y=None) -> np.ndarray:
        """The material contract: f_r at (wi, wo) and texture coordinates ``x, y``."""
        if wavelength is None or x is None or y is None:
            raise BRDFValueError(
                "a SpatialMaterial needs wavelength (L,) and the texture coordinates x, y")
        wl = np.atleast_1d(np.asarray(wavelength, dtype=float))
        uv = np.stack([np.ravel(x), np.ravel(y)], axis=1)
        return self.eval_at(np.reshape(wi, (-1, 3)), np.reshape(wo, (-1, 3)), wl, uv)

    def eval_at(self, wi, wo, wavelengths, uv) -> np.ndarray:
        group = self._texel_group[self.texel(uv)]
        out = np.empty((wi.shape[0], wavelengths.size))
        for g in np.unique(group):
            sel = group == g
            out[sel] = evaluate(self._model(int(g)), wi[sel], wo[sel], wavelengths, uv[sel])
        return out

    def to_dict(self) -> dict:
        return {"type": "spatial", "model": self.model, "params": dict(self.params),
                "maps": {k: list(v.shape) for k, v in self._maps.items()}}
