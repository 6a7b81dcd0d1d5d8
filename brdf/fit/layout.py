"""The free-parameter vector of a fit and how it maps onto a model.

A model declares its parameters (:class:`brdf.models.params.Param`: name,
default, bounds, unit, log, spectral).  A :class:`Layout` decides which of them
are free, which are fixed, and which spectral ones get one value per band:

- ``spectral="per_band"`` (default for spectral data): every free parameter
  declared ``spectral`` has one free value per wavelength of the data, the
  others are shared by all bands;
- ``spectral="shared"``: every parameter is one scalar for all bands;
- a list of names: those spectral parameters per band, the rest shared.

Per-band columns of the Jacobian only touch the residuals of their own band
(the models evaluate each wavelength independently), which the finite-difference
Jacobian exploits: one evaluation perturbs all bands of a parameter at once.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import describe
from ..errors import BRDFKeyError, BRDFTypeError, BRDFValueError
from .transforms import Transform, make_transform

__all__ = ["Entry", "Layout", "declarations", "current_values", "with_values"]


# ------------------------------------------------------------ model adapter
def declarations(model: Any) -> list:
    """The model's ordered parameter declarations (``model.params``)."""
    params = getattr(model, "params", None)
    if params is None:
        raise BRDFTypeError(
            f"model must declare its parameters (model.params); got {describe(model)}"
        )
    if isinstance(params, Mapping):
        params = list(params.values())
    return list(params)


def current_values(model: Any) -> dict[str, Any]:
    """The model's parameter values ``{name: value}`` (``model.values``)."""
    vals = getattr(model, "values", None)
    if callable(vals):
        vals = vals()
    if vals is None:
        d = model.to_dict()
        vals = {k: v for k, v in d.items() if k != "type"}
    return dict(vals)


def with_values(model: Any, values: Mapping[str, Any]) -> Any:
    """A copy of ``model`` with ``values`` replaced (``model.with_values``)."""
    return model.with_values(**values)


# ------------------------------------------------------------------- layout
@dataclass(frozen=True)
class Entry:
    """One free parameter: ``size`` consecutive entries of the free vector."""

    name: str
    decl: Any
    transform: Transform
    start: int
    size: int  # 1 (shared) or L (per band)

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)


def _resolve_value(decl, value, wavelengths, name: str):
    """A stored model value as a float or an (L,) array at the data's wavelengths."""
    if isinstance(value, (int, float, np.floating)) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return float(value)
    if wavelengths is None:
        raise BRDFValueError(
            f"model parameter {name!r} is spectral ({describe(value)}) but the data have no "
            "wavelengths (monochrome); give a scalar or fit spectral data"
        )
    if isinstance(value, (np.ndarray, list, tuple)):
        arr = np.asarray(value, dtype=float)
        if arr.shape != wavelengths.shape:
            raise BRDFValueError(
                f"model/dataset wavelength mismatch: parameter {name!r} has {arr.size} values "
                f"but the data have {wavelengths.size} wavelengths"
            )
        return arr
    try:
        from ..models.params import resolve

        return np.asarray(resolve(decl, value, wavelengths, name), dtype=float)
    except ImportError:  # pragma: no cover - models always ship params.py
        return np.asarray(value(wavelengths), dtype=float)


class Layout:
    """Free vector <-> model values for one model and one dataset.

    Parameters
    ----------
    model
        The starting model (its values are the defaults of the fit).
    wavelengths : ndarray (L,) or None
        The data's wavelengths.
    fixed : dict or iterable of str, optional
        Parameters held fixed: ``{name: value}``, or names held at the model's value.
    spectral : {"per_band", "shared"} or iterable of str
        See the module docstring.
    initial : dict, optional
        Starting values overriding the model's.

    Raises
    ------
    BRDFKeyError
        An unknown parameter name in ``fixed``, ``initial`` or ``spectral``.
    BRDFValueError
        A fixed or initial value outside its bounds; a spectral value whose length
        differs from the data's wavelengths; nothing left to fit.
    """

    def __init__(self, model, wavelengths, *, fixed=None, spectral="per_band", initial=None,
                 band_labels=None):
        self.model = model
        self.wavelengths = wavelengths
        #: how labels name the bands: RGB channel names, or None for "<wavelength>nm"
        self.band_labels = None if band_labels is None or not len(band_labels) else \
            tuple(band_labels)
        decls = declarations(model)
        self.decls = {d.name: d for d in decls}
        known = list(self.decls)
        values = current_values(model)
        if isinstance(fixed, Mapping):
            fixed_values = dict(fixed)
        else:
            fixed_values = {k: values.get(k, self.decls[k].default) if k in self.decls else None
                            for k in (fixed or ())}
        initial = dict(initial or {})
        for label, names in (("fixed", fixed_values), ("initial", initial)):
            for k in names:
                if k not in self.decls:
                    raise BRDFKeyError(
                        f"{label} names parameter {k!r}, which the model does not have; "
                        f"its parameters are {known}"
                    )
        L = None if wavelengths is None else int(wavelengths.size)
        if spectral in ("per_band", None):
            band_names = {d.name for d in decls if d.spectral} if L else set()
        elif spectral == "shared":
            band_names = set()
        elif isinstance(spectral, str):
            raise BRDFValueError(
                "spectral must be 'per_band', 'shared' or a list of parameter names; "
                f"got {spectral!r}"
            )
        else:
            band_names = set(spectral)
            for k in band_names:
                if k not in self.decls:
                    raise BRDFKeyError(f"spectral names parameter {k!r}; the model has {known}")
                if not self.decls[k].spectral:
                    raise BRDFValueError(f"spectral names {k!r}, which is not a spectral parameter")
            if band_names and not L:
                raise BRDFValueError("spectral per-band parameters need data with wavelengths")
        self.fixed: dict[str, Any] = {}
        for k, v in fixed_values.items():
            self.fixed[k] = self._checked(k, v, "fixed")
        entries, start = [], 0
        self.start_values: dict[str, Any] = {}
        for d in decls:
            if d.name in self.fixed:
                continue
            v = initial.get(d.name, values.get(d.name, d.default))
            v = self._checked(d.name, v, "initial" if d.name in initial else "model")
            size = L if d.name in band_names else 1
            if size == 1 and isinstance(v, np.ndarray):
                v = float(np.mean(v))
            if size and size > 1:
                v = np.broadcast_to(np.asarray(v, dtype=float), (size,)).copy()
            self.start_values[d.name] = v
            t = make_transform(d.bounds, bool(getattr(d, "log", False)), d.name)
            if t.lo == t.hi:  # degenerate interval: nothing to fit
                self.fixed[d.name] = t.lo
                continue
            entries.append(Entry(d.name, d, t, start, int(size)))
            start += int(size)
        if not entries:
            raise BRDFValueError(f"every parameter of the model is fixed ({known}); nothing to fit")
        self.entries: list[Entry] = entries
        self.n_free = start
        self.band_names = {e.name for e in entries if e.size > 1 or (L and e.name in band_names)}

    def _checked(self, name, value, label):
        d = self.decls[name]
        v = _resolve_value(d, value, self.wavelengths, name)
        arr = np.asarray(v, dtype=float)
        lo, hi = d.bounds
        lo = -np.inf if lo is None else lo
        hi = np.inf if hi is None else hi
        if not np.all(np.isfinite(arr)) or np.any(arr < lo) or np.any(arr > hi):
            raise BRDFValueError(
                f"{label} value of parameter {name!r} must lie in [{lo}, {hi}]; got {describe(arr)}"
            )
        return v

    # -------------------------------------------------------------- labels
    @property
    def labels(self) -> list[str]:
        """One label per free entry: ``name``, ``name[550nm]`` for per-band values,
        ``name[R]`` for per-channel values of RGB data."""
        out = []
        bands = self.band_labels or [f"{w:g}nm" for w in (self.wavelengths if
                                                          self.wavelengths is not None else [])]
        for e in self.entries:
            if e.name in self.band_names:
                out.extend(f"{e.name}[{b}]" for b in bands)
            else:
                out.append(e.name)
        return out

    @property
    def band_of_column(self) -> np.ndarray:
        """Band index of each free entry (-1 for a parameter shared by all bands)."""
        out = np.full(self.n_free, -1, dtype=np.int64)
        for e in self.entries:
            if e.name in self.band_names:
                out[e.slice] = np.arange(e.size)
        return out

    # ------------------------------------------------------------- mapping
    def natural(self, u: np.ndarray) -> np.ndarray:
        """Flat natural values of the free vector ``u``."""
        out = np.empty(self.n_free)
        for e in self.entries:
            out[e.slice] = e.transform.to_natural(u[e.slice])
        return out

    def derivative(self, u: np.ndarray) -> np.ndarray:
        """Flat ``dtheta/du`` of the free vector ``u`` (the chain-rule factors)."""
        out = np.empty(self.n_free)
        for e in self.entries:
            out[e.slice] = e.transform.derivative(u[e.slice])
        return out

    def to_free(self, values: Mapping[str, Any]) -> np.ndarray:
        """The free vector of ``{name: natural value}`` (missing names: start values)."""
        u = np.empty(self.n_free)
        for e in self.entries:
            v = values.get(e.name, self.start_values[e.name])
            v = np.broadcast_to(np.asarray(v, dtype=float), (e.size,)) if e.size > 1 else np.mean(v)
            u[e.slice] = e.transform.to_free(v, e.name)
        return u

    def values(self, u: np.ndarray) -> dict[str, Any]:
        """``{name: value}`` of every parameter (fixed and free) for the free vector ``u``."""
        theta = self.natural(u)
        out: dict[str, Any] = dict(self.fixed)
        for e in self.entries:
            per_band = e.name in self.band_names
            out[e.name] = theta[e.slice].copy() if per_band else float(theta[e.start])
        return out

    def model_at(self, u: np.ndarray):
        """The model with the values of the free vector ``u``."""
        return with_values(self.model, self.values(u))

    def free_names(self) -> list[str]:
        return [e.name for e in self.entries]

    def units(self) -> dict[str, str]:
        return {n: str(getattr(d, "unit", "")) for n, d in self.decls.items()}
