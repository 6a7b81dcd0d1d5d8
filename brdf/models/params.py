"""Parameter declarations: each model parameter is declared exactly once.

A :class:`Param` records the name, default, bounds, unit, whether the parameter
is naturally fitted in log space (roughness, exponents), whether it may be
spectral (an array over wavelength) and whether it scales a term of the model
linearly (``scale``: albedos, ``kd``, ``ks``; the renderer reads it to leave out
lobes that are identically zero).  Models validate the values they are given
against these declarations; the fitting code reads them to build its change of
variables.

Spectral values
---------------
A parameter declared ``spectral=True`` accepts

- a scalar (the same value at every wavelength, "grey");
- a 1-D array of length ``L``: one value per wavelength of the ``wavelength``
  argument of ``eval`` (a length mismatch is an error, never a broadcast);
- a sampled spectrum: any object with ``.wavelengths`` (nm, increasing) and
  ``.values`` attributes (e.g. ``spectra.Spectrum``), or the dict
  ``{"wavelengths": [...], "values": [...]}``; it is linearly interpolated at the
  evaluation wavelengths, which must lie inside its range;
- a callable ``f(wavelength_nm: ndarray) -> ndarray`` (not serialisable).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import (
    as_float_array,
    check_in_range,
    check_nanometres,
    check_strictly_increasing,
    describe,
)
from ..errors import BRDFTypeError, BRDFValueError

__all__ = ["Param", "SampledSpectrum", "resolve"]


@dataclass(frozen=True)
class SampledSpectrum:
    """A parameter spectrum given as samples, linearly interpolated (no extrapolation)."""

    wavelengths: np.ndarray
    values: np.ndarray

    def at(self, wavelength: np.ndarray, name: str) -> np.ndarray:
        lo, hi = self.wavelengths[0], self.wavelengths[-1]
        if wavelength.size and (wavelength.min() < lo or wavelength.max() > hi):
            raise BRDFValueError(
                f"parameter {name!r} is a spectrum sampled on [{lo:g}, {hi:g}] nm; "
                f"wavelength {describe(wavelength)} reaches outside it (no extrapolation)"
            )
        return np.interp(wavelength, self.wavelengths, self.values)

    def to_dict(self) -> dict:
        return {"wavelengths": self.wavelengths.tolist(), "values": self.values.tolist()}


@dataclass(frozen=True)
class Param:
    """Declaration of one model parameter.

    Parameters
    ----------
    name : str
        Parameter name as used in ``create(name, **params)``.
    default : float
        Value used when the parameter is not given.
    bounds : (float or None, float or None)
        Closed interval of valid values (None = unbounded on that side).
    unit : str
        Physical unit ("" for dimensionless, "sr^-1", ...).
    log : bool
        True when the parameter is naturally fitted in log space.
    spectral : bool
        True when the parameter may be an array over wavelength.
    doc : str
        One-line description.
    scale : bool
        True when the parameter multiplies a term of the model linearly (an albedo,
        ``kd``, ``ks``): f_r = Σ_k p_k g_k(wi, wo) over the model's ``scale`` parameters
        p_k.  A model declares it only when *every* term carries one, so that all of them
        0 (at every wavelength) means f_r = 0 identically: the renderer's plan then leaves
        the lobe out (:mod:`brdf.render.reduce`).  A Schlick ``f0`` or Ashikhmin-Shirley's
        ``rs`` is not one (f0 = 0 still reflects at grazing angles).
    """

    name: str
    default: float
    bounds: tuple[float | None, float | None] = (None, None)
    unit: str = ""
    log: bool = False
    spectral: bool = False
    doc: str = ""
    scale: bool = False

    @property
    def lower(self) -> float:
        """Lower bound as a float (-inf when unbounded)."""
        return -np.inf if self.bounds[0] is None else float(self.bounds[0])

    @property
    def upper(self) -> float:
        """Upper bound as a float (+inf when unbounded)."""
        return np.inf if self.bounds[1] is None else float(self.bounds[1])

    def validate(self, value: Any, label: str | None = None):
        """Check ``value`` against this declaration; return the stored form.

        Returns a Python float (scalar), a read-only 1-D float64 array (per
        wavelength), a :class:`SampledSpectrum` or a callable.

        Raises
        ------
        BRDFTypeError
            Non-numeric value, or an array/spectrum for a non-spectral parameter.
        BRDFValueError
            NaN/Inf, wrong shape or a value outside ``bounds``.
        """
        label = label or self.name
        lo, hi = self.bounds
        if isinstance(value, SampledSpectrum):
            check_in_range(value.values, f"parameter {label!r} (spectrum values)", lo, hi)
            return value
        if isinstance(value, dict) or (
            hasattr(value, "wavelengths") and hasattr(value, "values") and not callable(value)
        ):
            if not self.spectral:
                raise BRDFTypeError(f"parameter {label!r} is not spectral; got a spectrum")
            get = value.get if isinstance(value, dict) else lambda k: getattr(value, k, None)
            wl, vals = get("wavelengths"), get("values")
            if wl is None or vals is None:
                raise BRDFValueError(
                    f"parameter {label!r}: a spectrum needs 'wavelengths' and 'values'; "
                    f"got {describe(value)}"
                )
            wl = as_float_array(wl, f"parameter {label!r} wavelengths")
            vals = as_float_array(vals, f"parameter {label!r} values")
            if wl.ndim != 1 or vals.shape != wl.shape or wl.size < 1:
                raise BRDFValueError(
                    f"parameter {label!r}: spectrum wavelengths and values must be 1-D of the "
                    f"same length; got shapes {wl.shape} and {vals.shape}"
                )
            check_strictly_increasing(wl, f"parameter {label!r} wavelengths")
            check_nanometres(wl, f"parameter {label!r} wavelengths")
            check_in_range(vals, f"parameter {label!r} (spectrum values)", lo, hi)
            wl.setflags(write=False)
            vals.setflags(write=False)
            return SampledSpectrum(wl, vals)
        if callable(value):
            if not self.spectral:
                raise BRDFTypeError(f"parameter {label!r} is not spectral; got a callable")
            return value
        if isinstance(value, bool) or value is None:
            raise BRDFTypeError(f"parameter {label!r} must be a number; got {value!r}")
        arr = as_float_array(value, f"parameter {label!r}")
        if arr.ndim == 0:
            check_in_range(arr, f"parameter {label!r}", lo, hi)
            return float(arr)
        if not self.spectral:
            raise BRDFTypeError(
                f"parameter {label!r} is not spectral and must be a scalar; "
                f"got an array of shape {arr.shape}"
            )
        if arr.ndim != 1 or arr.size == 0:
            raise BRDFValueError(
                f"spectral parameter {label!r} must be a scalar or a 1-D array over "
                f"wavelength; got shape {arr.shape}"
            )
        check_in_range(arr, f"parameter {label!r}", lo, hi)
        arr = arr.copy()
        arr.setflags(write=False)
        return arr


def resolve(param: Param, value, wavelength: np.ndarray | None, label: str):
    """Turn a stored value into a float or a (L,) float64 array for ``wavelength``.

    Raises
    ------
    BRDFValueError
        An array whose length differs from ``wavelength``'s, or any spectral form
        while ``wavelength`` is None.
    """
    if isinstance(value, float):
        return value
    if wavelength is None:
        raise BRDFValueError(
            f"parameter {label!r} is spectral ({_kind(value)}); pass wavelength= "
            "(nm, shape (L,)) to eval"
        )
    if isinstance(value, np.ndarray):
        if value.shape[0] != wavelength.shape[0]:
            raise BRDFValueError(
                f"spectral parameter {label!r} has {value.shape[0]} values but wavelength has "
                f"{wavelength.shape[0]}; a list is matched to the bands by position, so give "
                "one value per wavelength, or a spectrum that carries its wavelengths: "
                "{'wavelengths': [...nm], 'values': [...]}"
            )
        return value
    if isinstance(value, SampledSpectrum):
        out = value.at(wavelength, label)
    else:
        try:
            out = np.asarray(value(wavelength), dtype=np.float64)
        except Exception as exc:  # a user callable may raise anything
            raise BRDFValueError(
                f"parameter {label!r}: calling it on wavelength failed: {exc}"
            ) from exc
        if out.shape not in ((), wavelength.shape):
            raise BRDFValueError(
                f"parameter {label!r}: the callable returned shape {out.shape} for "
                f"{wavelength.shape[0]} wavelengths; expected ({wavelength.shape[0]},)"
            )
        out = np.broadcast_to(out, wavelength.shape).astype(np.float64)
    check_in_range(out, f"parameter {label!r} at the given wavelengths", *param.bounds)
    return out


def _kind(value) -> str:
    if isinstance(value, np.ndarray):
        return f"an array of length {value.shape[0]}"
    if isinstance(value, SampledSpectrum):
        return "a sampled spectrum"
    return "a callable"
