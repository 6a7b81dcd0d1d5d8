"""The spectrum type: wavelengths in nm and values, immutable, hashable by content."""

from __future__ import annotations

import hashlib
import os
from typing import Any

import colour
import numpy as np
from colour.algebra import (
    CubicSplineInterpolator,
    LinearInterpolator,
    SpragueInterpolator,
)

from brdf.checks import as_float_array, check_nanometres, check_strictly_increasing, describe
from brdf.errors import BRDFTypeError, BRDFValueError

from ._interp import interp1d, resolve_method

__all__ = ["Spectrum", "as_wavelengths"]


def as_wavelengths(value: Any, name: str = "wavelengths") -> np.ndarray:
    """Validate a wavelength grid: 1-D, finite, positive, strictly increasing (nm)."""
    wl = as_float_array(value, name)
    if wl.ndim != 1 or wl.size < 1:
        raise BRDFValueError(
            f"{name} must be a non-empty 1-D array of wavelengths in nm; got shape {wl.shape}"
        )
    check_strictly_increasing(wl, name)
    if wl[0] <= 0:
        raise BRDFValueError(f"{name} must be positive (nm); got {describe(wl[0])} at index 0")
    check_nanometres(wl, name)
    return wl


class Spectrum:
    """A sampled spectral quantity (reflectance, radiance, power) over wavelength.

    Parameters
    ----------
    wavelengths : array_like, shape (N,)
        Strictly increasing wavelengths in nm (N >= 2).
    values : array_like, shape (N,)
        Finite values at those wavelengths (units are the caller's; lights are
        relative spectral power unless scaled).
    name : str, optional
        A label carried into CSV headers and colour-science objects.
    interpolation : {"auto", "sprague", "cubic", "linear"}
        How :meth:`interp` fills between samples.  ``"auto"`` (default) is
        colour-science's choice for smooth spectral data: Sprague on uniform
        grids, cubic spline on non-uniform ones, linear for fewer than 4 samples.

    Raises
    ------
    BRDFValueError
        Wavelengths not strictly increasing, non-positive, NaN values, length mismatch.

    Examples
    --------
    >>> s = Spectrum([400, 500, 600, 700], [0.1, 0.2, 0.4, 0.8], name="ramp")
    >>> s.interp([450, 800]).round(4).tolist()
    [0.1438, 0.0]
    """

    __slots__ = ("_wl", "_values", "name", "interpolation", "_key")

    def __init__(
        self, wavelengths: Any, values: Any, name: str | None = None, *,
        interpolation: str = "auto",
    ) -> None:
        wl = as_wavelengths(wavelengths)
        vals = as_float_array(values, "values")
        if vals.shape != wl.shape:
            raise BRDFValueError(
                f"values must have the same shape as wavelengths {wl.shape}; got {vals.shape}"
            )
        if wl.size < 2:
            raise BRDFValueError(f"a Spectrum needs at least 2 samples; got {wl.size}")
        resolve_method(wl, interpolation)  # validates the name
        wl = wl.copy()
        vals = vals.copy()
        wl.setflags(write=False)
        vals.setflags(write=False)
        self._wl = wl
        self._values = vals
        self.name = None if name is None else str(name)
        self.interpolation = interpolation
        digest = hashlib.sha1(wl.tobytes())
        digest.update(vals.tobytes())
        digest.update(interpolation.encode())
        self._key = digest.hexdigest()

    # -- data -------------------------------------------------------------
    @property
    def wavelengths(self) -> np.ndarray:
        """Wavelengths in nm (read-only array)."""
        return self._wl

    @property
    def values(self) -> np.ndarray:
        """Values at :attr:`wavelengths` (read-only array)."""
        return self._values

    @property
    def key(self) -> str:
        """A content digest (wavelengths, values, interpolation): the cache identity."""
        return self._key

    def __len__(self) -> int:
        return int(self._wl.size)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Spectrum) and other._key == self._key

    def __hash__(self) -> int:
        return hash(self._key)

    def __repr__(self) -> str:
        return (
            f"Spectrum(name={self.name!r}, {self._wl.size} samples, "
            f"{self._wl[0]:g}-{self._wl[-1]:g} nm)"
        )

    # -- operations -------------------------------------------------------
    def interp(self, wavelengths: Any, *, extrapolate: str | float = "zero") -> np.ndarray:
        """Values at ``wavelengths`` (nm), by :attr:`interpolation`.

        Parameters
        ----------
        wavelengths : array_like
            Any shape; need not be sorted.
        extrapolate : {"zero", "constant"} or float
            Value outside the sampled range: 0 (default), the nearest edge
            value, or the given number.

        Returns
        -------
        numpy.ndarray
            Same shape as ``wavelengths``.
        """
        wl = as_float_array(wavelengths, "wavelengths")
        return interp1d(self._wl, self._values, wl, self.interpolation, extrapolate)

    def scaled(self, factor: float, name: str | None = None) -> Spectrum:
        """A copy with every value multiplied by ``factor``."""
        factor = float(factor)
        if not np.isfinite(factor):
            raise BRDFValueError(f"factor must be finite; got {factor!r}")
        return Spectrum(
            self._wl, self._values * factor, name or self.name, interpolation=self.interpolation
        )

    def with_name(self, name: str | None) -> Spectrum:
        """The same data and interpolation under another name."""
        return Spectrum(self._wl, self._values, name, interpolation=self.interpolation)

    def resampled(self, wavelengths: Any, *, extrapolate: str | float = "zero") -> Spectrum:
        """A new Spectrum sampled at ``wavelengths`` (1-D, increasing)."""
        wl = as_wavelengths(wavelengths)
        return Spectrum(wl, self.interp(wl, extrapolate=extrapolate), self.name,
                        interpolation=self.interpolation)

    # -- colour-science ---------------------------------------------------
    def to_sd(self) -> colour.SpectralDistribution:
        """A new (independent) :class:`colour.SpectralDistribution`."""
        sd = colour.SpectralDistribution(
            np.array(self._values), np.array(self._wl), name=self.name or "Spectrum"
        )
        method = resolve_method(self._wl, self.interpolation)
        sd.interpolator = {
            "linear": LinearInterpolator, "sprague": SpragueInterpolator,
            "cubic": CubicSplineInterpolator,
        }[method]
        return sd

    @classmethod
    def from_sd(cls, sd: Any, name: str | None = None) -> Spectrum:
        """A Spectrum holding a copy of a colour-science SpectralDistribution's data.

        The interpolation follows the distribution's: colour-science ships the
        spiky fluorescent and LED illuminants with a linear interpolator, the
        smooth ones with the Sprague / cubic-spline default ("auto").
        """
        if not isinstance(sd, colour.SpectralDistribution):
            raise BRDFTypeError(
                f"sd must be a colour.SpectralDistribution; got {type(sd).__name__}"
            )
        method = {LinearInterpolator: "linear", SpragueInterpolator: "sprague",
                  CubicSplineInterpolator: "cubic"}.get(sd.interpolator, "auto")
        if method in ("sprague", "cubic"):
            method = "auto"  # colour-science's own choice for these two
        return cls(np.array(sd.wavelengths), np.array(sd.values), name or sd.name,
                   interpolation=method)

    # -- files ------------------------------------------------------------
    @classmethod
    def from_csv(
        cls, path: str | os.PathLike, column: str | int | None = None, name: str | None = None,
        *, interpolation: str = "auto",
    ) -> Spectrum:
        """Read a spectrum from a text table (see :mod:`spectra.csvio`).

        ``column`` picks the value column (name or index >= 1) when there are several.
        """
        from .csvio import read_spectrum_table

        wl, vals, label = read_spectrum_table(path, column)
        return cls(wl, vals, name or label, interpolation=interpolation)

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write two columns ``wavelength_nm,<name>`` with a header, atomically."""
        from .csvio import write_spectrum_table

        write_spectrum_table(path, self._wl, self._values, self.name or "value")
