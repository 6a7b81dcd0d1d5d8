"""What a fit reads: scattered samples ``(wi, wo, values, sigma)`` in one shape.

:func:`as_fit_data` accepts

- a measurement dataset from :func:`brdf.measure.open` (or any object with the
  attributes ``wi``, ``wo``, ``values`` and optionally ``wavelengths``,
  ``sigma``, ``provenance``, ``path``: a *duck-typed* dataset);
- a plain ``dict`` with the same keys;
- a store table (:class:`brdf.store.Table`): its grid is sampled at every node
  (angles ``theta_i, phi_i, theta_o, phi_o`` or the isotropic
  ``theta_i, theta_o, phi_d``; a ``wavelength`` axis becomes the spectral axis);
- a material (anything with :class:`brdf.materials.Traits`: an RGL or MERL file, a
  model): sampled at ``n_samples`` random direction pairs
  (:func:`brdf.io.resample.random_samples`);
- a path (``str`` / ``os.PathLike``), recognised by :func:`brdf.formats.detect`:
  a measurement dataset, a store table, a goniometer scan, an RGL or MERL file.

RGB data (an RGB material, a table with a channel axis, a dict with ``channels``) are
fitted on every channel at once: the channel axis plays the band axis (per-channel
albedo, f0 or eta, k; a shared lobe shape), ``FitData.channels`` names the channels and
``FitData.wavelengths`` holds their nominal wavelengths
(:data:`brdf.materials.rgb.CHANNEL_WAVELENGTHS`).

Values are f_r in sr^-1 (no cosine), wavelength last, as everywhere in the toolkit.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import as_directions, as_float_array, describe
from .._paths import require_file
from ..errors import BRDFTypeError, BRDFValueError

__all__ = ["FitData", "as_fit_data", "NAN_POLICIES"]

NAN_POLICIES = ("raise", "omit")


def _to_brdf(values, sigma, quantity: str, wo: np.ndarray):
    """Convert ``brdf_cos`` (f_r cos θo) and ``reflectance_factor`` (π f_r) to f_r."""
    if quantity == "brdf":
        return values, sigma
    if quantity == "reflectance_factor":
        scale = np.full(values.shape[:1], 1.0 / np.pi)
    elif quantity == "brdf_cos":
        c = wo[:, 2]
        if np.any(c <= 0):
            raise BRDFValueError(
                "data quantity 'brdf_cos' (f_r cos θo) cannot be converted to f_r for "
                f"{int(np.sum(c <= 0))} sample(s) with wo at or below the horizon"
            )
        scale = 1.0 / c
    else:
        raise BRDFValueError(
            f"data quantity must be 'brdf', 'brdf_cos' or 'reflectance_factor'; got {quantity!r}"
        )
    if values.ndim == 2:
        scale = scale[:, None]
    return values * scale, None if sigma is None else sigma * scale


@dataclass
class FitData:
    """Validated samples of one fit.

    Attributes
    ----------
    wi, wo : ndarray (N, 3)
        Unit directions towards the light and the viewer.
    wavelengths : ndarray (L,) or None
        Band centres in nm; ``None`` for a monochrome dataset.
    values : ndarray (N,) or (N, L)
        Measured f_r in sr^-1.
    sigma : ndarray like ``values`` or None
        Standard uncertainties (k = 1) of ``values``.
    mask : ndarray of bool like ``values``
        Entries used by the fit (``False`` where ``nan_policy="omit"`` removed a NaN).
    path : Path or None
        The file the data came from (a result is stored beside it).
    provenance : dict
        Whatever the source recorded (ground truth of a synthetic campaign, ...).
    channels : tuple of str
        RGB data: the channel names of the last axis of ``values`` (else empty).
    colour_space : str or None
        RGB data: the linear RGB space of the values.
    """

    wi: np.ndarray
    wo: np.ndarray
    wavelengths: np.ndarray | None
    values: np.ndarray
    sigma: np.ndarray | None
    mask: np.ndarray
    path: Path | None = None
    provenance: dict = field(default_factory=dict)
    channels: tuple = ()
    colour_space: str | None = None

    @property
    def n_samples(self) -> int:
        """Number of direction pairs N."""
        return int(self.wi.shape[0])

    @property
    def n_values(self) -> int:
        """Number of values that enter the fit (masked entries excluded)."""
        return int(self.mask.sum())

    @property
    def n_bands(self) -> int | None:
        """L, or ``None`` for monochrome data."""
        return None if self.wavelengths is None else int(self.wavelengths.size)

    @property
    def cos_i(self) -> np.ndarray:
        """cos θi broadcast like ``values`` (clamped at 0 below the horizon)."""
        c = np.maximum(self.wi[:, 2], 0.0)
        return c[:, None] * np.ones_like(self.values) if self.values.ndim == 2 else c

    def subset(self, index: np.ndarray) -> FitData:
        """The samples ``index`` (rows) as a new :class:`FitData`."""
        return FitData(
            self.wi[index], self.wo[index], self.wavelengths, self.values[index],
            None if self.sigma is None else self.sigma[index], self.mask[index],
            self.path, self.provenance, self.channels, self.colour_space,
        )


def _get(source: Any, key: str, default: Any = None) -> Any:
    if isinstance(source, dict):
        return source.get(key, default)
    return getattr(source, key, default)


def _open_path(path: Path, n_samples: int) -> Any:
    """The data a file holds, the file recognised by its content (the format registry)."""
    from .. import formats

    require_file(path, "data file")  # a folder, a FIFO, a link loop: said for what it is
    kind = formats.detect(path)
    opens_to = formats.FORMATS[kind].opens_to
    if opens_to in ("fit", "maps", "chains"):
        raise BRDFValueError(
            f"data {path.name} is a {formats.FORMATS[kind].description}, not "
            "data: fit a measurement dataset, a store table or a measured material file")
    obj = formats.open_file(path, kind)
    return _material_samples(obj, n_samples) if opens_to == "material" else obj


def _material_samples(material: Any, n_samples: int) -> dict:
    from ..io.resample import random_samples

    return random_samples(material, n_samples, seed=0)


def _is_table(source: Any) -> bool:
    from ..store import Table

    return isinstance(source, Table)


def _table_samples(table: Any) -> dict:
    """Every node of a store table's grid as scattered samples.

    Works for the four angular axis sets of :mod:`brdf.store` (full, isotropic,
    half/difference, MERL-style isotropic half/difference) through the store's own
    ``coords_to_directions``; nodes whose wi or wo is at or below the horizon are
    dropped (the BRDF is 0 there by convention, a table's value is not data).
    """
    from ..store.axes import coords_to_directions

    axes = list(table.axes)
    names = [a.name for a in axes]
    if "x" in names or "y" in names:
        raise BRDFValueError(
            f"data table has axes {names}; a fit needs one texel: select it with "
            "table.sel(x=..., y=...) first"
        )
    values = np.asarray(table.values, dtype=float)
    channels = tuple(table.channels)
    spectral = "wavelength" in names or bool(channels)
    if spectral:  # the store keeps the band axis last
        wl = None if channels else np.asarray(axes[-1].values, dtype=float)
        ang = axes[:-1]
    else:
        wl, ang = None, axes
    grids = np.meshgrid(*[np.asarray(a.values, dtype=float) for a in ang], indexing="ij")
    coords = {a.name: g.ravel() for a, g in zip(ang, grids, strict=True)}
    n = grids[0].size
    wi, wo = coords_to_directions(table.axis_set, coords)
    wi = wi / np.linalg.norm(wi, axis=-1, keepdims=True)
    wo = wo / np.linalg.norm(wo, axis=-1, keepdims=True)
    vals = values.reshape(n, -1) if spectral else values.reshape(n)
    keep = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    return {"wi": wi[keep], "wo": wo[keep], "wavelengths": wl, "values": vals[keep],
            "sigma": None, "quantity": str(getattr(table, "quantity", "brdf") or "brdf"),
            "provenance": dict(getattr(table, "provenance", None) or {}),
            "channels": channels, "colour_space": table.colour_space}


def as_fit_data(data: Any, *, nan_policy: str = "raise", n_samples: int = 4000) -> FitData:
    """Validate ``data`` (dataset, dict, store table or path) into :class:`FitData`.

    Parameters
    ----------
    data : dataset, dict, Table, str or PathLike
        See the module docstring.
    nan_policy : {"raise", "omit"}
        ``"raise"`` (default): a NaN/Inf value or sigma is an error;
        ``"omit"``: such entries are left out of the fit (the mask records which).
    n_samples : int
        Random direction pairs drawn from a material (RGL, MERL, a model).

    Returns
    -------
    FitData

    Raises
    ------
    BRDFValueError
        Empty data, shapes that disagree, no sample with wi and wo above the horizon,
        NaN values under ``"raise"``, sigma <= 0.
    BRDFTypeError
        An object without the dataset attributes.

    Examples
    --------
    >>> import numpy as np
    >>> d = as_fit_data({"wi": [[0, 0, 1.0]], "wo": [[0, 0, 1.0]], "values": [0.3]})
    >>> d.n_samples, d.sigma is None
    (1, True)
    """
    if nan_policy not in NAN_POLICIES:
        raise BRDFValueError(f"nan_policy must be one of {NAN_POLICIES}; got {nan_policy!r}")
    if isinstance(data, FitData):
        return data
    src, path = _source(data, n_samples)
    values = as_float_array(src["values"], "data values", finite=False)
    if values.size == 0:
        raise BRDFValueError(f"data is empty: values has shape {values.shape}; a fit needs samples")
    wi = as_directions(src["wi"], "data wi").reshape(-1, 3)
    wo = as_directions(src["wo"], "data wo").reshape(-1, 3)
    n = wi.shape[0]
    if wo.shape[0] != n:
        raise BRDFValueError(f"data wi and wo must have the same length; got {n} and {wo.shape[0]}")
    if not np.any((wi[:, 2] > 0.0) & (wo[:, 2] > 0.0)):  # f_r = 0 there (CONVENTIONS)
        raise BRDFValueError(
            f"data wi, wo: none of the {n} sample(s) has both directions above the horizon "
            f"(z > 0; {int(np.sum(wi[:, 2] <= 0))} wi and {int(np.sum(wo[:, 2] <= 0))} wo at "
            "or below it): f_r is 0 there by convention, so these data determine no "
            "parameter; expected directions in the upper hemisphere (z = cos θ > 0)")
    wl, values, channels, colour_space = _bands(src, values, n)
    values, sigma, mask = _usable(values, src, wo, nan_policy)
    return FitData(wi, wo, wl, values, sigma, mask, path, src["provenance"], channels,
                   colour_space)


def _source(data: Any, n_samples: int) -> tuple[dict, Path | None]:
    """The raw arrays of ``data`` (path, material, table, dataset or dict) and its path."""
    path = None
    if isinstance(data, (str, os.PathLike)):
        path = Path(data)
        data = _open_path(path, n_samples)
    elif _is_material(data):
        data = _material_samples(data, n_samples)
    if _is_table(data):
        return _table_samples(data), path
    if _get(data, "wi") is None or _get(data, "wo") is None or _get(data, "values") is None:
        raise BRDFTypeError(
            "data must be a measurement dataset (attributes wi, wo, values[, sigma, "
            "wavelengths]), a dict with those keys, a store Table or a path; "
            f"got {describe(data)}"
        )
    src = {k: _get(data, k) for k in ("wi", "wo", "wavelengths", "values", "sigma", "flags")}
    src["channels"] = tuple(_get(data, "channels", None) or ())
    src["colour_space"] = _get(data, "colour_space", None)
    src["quantity"] = _get(data, "quantity", "brdf") or "brdf"
    src["provenance"] = dict(_get(data, "provenance", None) or {})
    p = _get(data, "path", None)
    if path is None and p is not None:
        path = Path(p)
    return src, path


def _bands(src: dict, values: np.ndarray, n: int) -> tuple:
    """``(wavelengths or None, values, channels, colour space or None)``, shapes checked."""
    wl = src["wavelengths"]
    channels = tuple(src.get("channels") or ())
    colour_space = None
    if channels:
        from ..materials.rgb import CHANNEL_WAVELENGTHS, DEFAULT_SPACE, check_space

        colour_space = check_space(src.get("colour_space") or DEFAULT_SPACE)
        if wl is not None:
            raise BRDFValueError("data give both wavelengths and RGB channels; give one")
        if len(channels) != 3 or values.ndim != 2 or values.shape[1] != 3:
            raise BRDFValueError(
                f"RGB data need values of shape (N, 3) for channels {channels}; got "
                f"{values.shape}")
        wl = np.asarray(CHANNEL_WAVELENGTHS, dtype=float)
    if wl is not None:
        wl = np.atleast_1d(as_float_array(wl, "data wavelengths"))
        if wl.ndim != 1 or np.any(wl <= 0):
            raise BRDFValueError(f"data wavelengths must be positive nm, 1-D; got {describe(wl)}")
        if values.ndim == 1 and wl.size == 1:
            values = values[:, None]
        if values.shape != (n, wl.size):
            raise BRDFValueError(
                f"data values must have shape (N, L) = ({n}, {wl.size}); got {values.shape}"
            )
    elif values.shape != (n,):
        if values.ndim == 2 and values.shape[0] == n:
            raise BRDFValueError(
                f"data values have shape {values.shape} but data wavelengths is None; give the "
                "band centres (nm) or fit one channel at a time"
            )
        raise BRDFValueError(f"data values must have shape (N,) = ({n},); got {values.shape}")
    return wl, values, channels, colour_space


def _usable(values: np.ndarray, src: dict, wo: np.ndarray, nan_policy: str) -> tuple:
    """``(values, sigma or None, mask)`` in BRDF units, unusable entries masked out.

    Unusable: NaN/Inf (an error under ``nan_policy="raise"``), saturated (flags) or
    ``sigma = inf`` (how brdf.measure marks ignored samples).
    """
    sigma = src["sigma"]
    ignored = np.zeros(values.shape, dtype=bool)
    if sigma is not None:
        sigma = np.broadcast_to(as_float_array(sigma, "data sigma", finite=False), values.shape)
        sigma = np.array(sigma, dtype=float)
        ignored |= np.isposinf(sigma)
        sigma[ignored] = 1.0
    flags = src.get("flags")
    if flags is not None:
        flags = np.asarray(flags)
        if flags.shape == values.shape:
            from ..measure.dataset import FLAG_SATURATED

            ignored |= (flags.astype(np.int64) & FLAG_SATURATED) != 0
    values, sigma = _to_brdf(values, sigma, src.get("quantity", "brdf"), wo)
    bad = ~np.isfinite(values)
    if sigma is not None:
        bad |= ~np.isfinite(sigma)
    if bad.any() and nan_policy == "raise":
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        raise BRDFValueError(
            f"data holds {int(bad.sum())} NaN/Inf value(s) or sigma, the first at index "
            f"{first}; pass nan_policy='omit' to leave them out of the fit"
        )
    mask = ~bad & ~ignored
    if not mask.any():
        raise BRDFValueError(
            "data has no usable values: every entry is NaN (nan_policy='omit'), saturated "
            "or has sigma = inf"
        )
    if sigma is not None:
        if np.any(sigma[mask] < 0):
            i = tuple(int(k) for k in np.argwhere(mask & (sigma < 0))[0])
            raise BRDFValueError(f"data sigma must be >= 0; got {sigma[i]!r} at index {i}")
        if np.all(sigma[mask] == 0):
            sigma = None  # noise-free data (brdf.measure stores sigma = 0): no weights known
    values = np.where(mask, values, 0.0)
    if sigma is not None:
        sigma = np.where(mask, sigma, 1.0)
    return values, sigma, mask


def _is_material(data: Any) -> bool:
    from ..materials import Traits

    return isinstance(getattr(data, "traits", None), Traits) and not _is_table(data) \
        and not hasattr(data, "wi")
