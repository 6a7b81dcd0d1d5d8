"""The measurement dataset: scattered BRDF samples with their uncertainties.

A :class:`Dataset` holds what a gonioreflectometer campaign produces, one row
per sample ``n``:

===============  ============  ================================================
attribute        shape         meaning
===============  ============  ================================================
``wi``           (N, 3)        nominal incident direction (towards the light)
``wo``           (N, 3)        nominal outgoing direction (towards the detector)
``wavelengths``  (L,) or None  band centres in nm (None: one broadband value)
``values``       (N,), (N, L)  measured f_r in sr^-1 (no cosine)
``sigma``        as values     standard uncertainty (k = 1) of ``values``
``positions``    (N, 2), None  x, y on the sample (SVBRDF), units in provenance
``flags``        as values     bit mask, :data:`FLAG_SATURATED` ...
``exposure``     (N,), None    exposure time of each sample in s
===============  ============  ================================================

``provenance`` is a plain dict: ``source`` (the model dict: the ground truth of
a synthetic campaign), ``instrument``, ``plan``, ``noise``, ``seed``,
``toolkit_version`` and ``created`` (ISO 8601, UTC).  A plan that is a full
product grid also stores ``grid`` (named axes and each sample's cell), which
:meth:`Dataset.to_table` turns into a :class:`brdf.store.Table`.

The HDF5 layout (``schema_version`` 1) is documented in
``datasets/generated/README.md`` and in :func:`Dataset.save`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._checks import as_directions, as_float_array, check_in_range, describe
from ..errors import BRDFTypeError, BRDFValueError

__all__ = ["Dataset", "open", "FORMAT", "SCHEMA_VERSION", "FLAG_SATURATED", "FLAG_BELOW_HORIZON"]

FORMAT = "brdf-toolkit/measurement"  # earlier versions wrote "brdf-measurement"
SCHEMA_VERSION = 1
FLAG_SATURATED = 1  #: the raw reading hit the detector's full scale
FLAG_BELOW_HORIZON = 2  #: part of the aperture fell below the sample's horizon
_QUANTITIES = ("brdf", "brdf_cos", "reflectance_factor")
_UNITS = {"brdf": "sr^-1", "brdf_cos": "sr^-1", "reflectance_factor": "1"}
_ANGLE_AXES = ("theta_i", "phi_i", "theta_o", "phi_o", "x", "y")


class Dataset:
    """Scattered BRDF samples with standard uncertainties and provenance.

    Parameters
    ----------
    wi, wo : array_like, shape (N, 3)
        Nominal unit directions in the local frame (+z normal).
    values : array_like, shape (N,) or (N, L)
        Measured quantity (``quantity``), sr^-1 for ``"brdf"``.  Wavelength is the
        last axis.
    sigma : array_like, optional
        Standard uncertainty (k = 1), same shape as ``values``; zeros when omitted
        (exact, noise-free data).  ``inf`` marks a sample to ignore (saturated).
    wavelengths : array_like, shape (L,), optional
        Band centres in nm, strictly increasing.  Required iff ``values`` is 2-D.
    positions : array_like, shape (N, 2), optional
        Sample positions x, y (spatially varying materials).
    flags : array_like of uint8, optional
        Bit mask per value (:data:`FLAG_SATURATED`, :data:`FLAG_BELOW_HORIZON`).
    exposure : array_like, shape (N,), optional
        Exposure time of each sample in s.
    quantity : {"brdf", "brdf_cos", "reflectance_factor"}
        What ``values`` holds (default f_r without the cosine).
    provenance : dict, optional
        JSON-serialisable record (source, instrument, plan, noise, seed, version).
    grid : dict, optional
        ``{"axes": {name: values}, "index": (N, k) int}`` when the samples fill a
        full product grid of the named axes (``theta_i, phi_i, theta_o, phi_o``
        and optionally ``x, y``).

    Raises
    ------
    BRDFValueError, BRDFTypeError
        Shapes that disagree, non-unit directions, NaN values, negative sigma.

    Examples
    --------
    >>> import numpy as np
    >>> wi = np.array([[0.0, 0.0, 1.0]]); wo = np.array([[0.6, 0.0, 0.8]])
    >>> ds = Dataset(wi, wo, [[0.3, 0.31]], sigma=[[0.01, 0.01]], wavelengths=[500, 600])
    >>> ds.values.shape, ds.n_samples
    ((1, 2), 1)
    """

    def __init__(
        self,
        wi: Any,
        wo: Any,
        values: Any,
        sigma: Any = None,
        *,
        wavelengths: Any = None,
        positions: Any = None,
        flags: Any = None,
        exposure: Any = None,
        quantity: str = "brdf",
        provenance: Mapping[str, Any] | None = None,
        grid: Mapping[str, Any] | None = None,
    ) -> None:
        self.wi = as_directions(wi, "wi")
        self.wo = as_directions(wo, "wo")
        if self.wi.ndim != 2 or self.wi.shape != self.wo.shape:
            raise BRDFValueError(
                f"wi and wo must both have shape (N, 3); got {self.wi.shape} and {self.wo.shape}"
            )
        n = self.wi.shape[0]
        if n == 0:
            raise BRDFValueError("a Dataset needs at least one sample; got wi of shape (0, 3)")
        self.values = as_float_array(values, "values")
        if self.values.shape[:1] != (n,) or self.values.ndim not in (1, 2):
            raise BRDFValueError(
                f"values must have shape (N,) or (N, L) with N = {n} (the number of wi); "
                f"got shape {self.values.shape}"
            )
        if wavelengths is None:
            if self.values.ndim != 1:
                raise BRDFValueError(
                    f"values of shape {self.values.shape} need wavelengths (L,) for their "
                    "last axis; got wavelengths=None"
                )
            self.wavelengths = None
        else:
            wl = as_float_array(wavelengths, "wavelengths").ravel()
            if self.values.ndim != 2 or self.values.shape[1] != wl.size:
                raise BRDFValueError(
                    f"values must have shape (N, L) = ({n}, {wl.size}) to match wavelengths; "
                    f"got {self.values.shape}"
                )
            check_in_range(wl, "wavelengths", 0.0, None, lo_open=True)
            if wl.size > 1 and np.any(np.diff(wl) <= 0):
                raise BRDFValueError(
                    f"wavelengths must be strictly increasing; got {describe(wl)}"
                )
            self.wavelengths = wl
        if sigma is None:
            self.sigma = np.zeros_like(self.values)
        else:
            self.sigma = as_float_array(sigma, "sigma", finite=False)
            if self.sigma.shape != self.values.shape:
                raise BRDFValueError(
                    f"sigma must have the shape of values {self.values.shape}; "
                    f"got {self.sigma.shape}"
                )
            bad = np.isnan(self.sigma) | (self.sigma < 0)
            if np.any(bad):
                first = tuple(int(i) for i in np.argwhere(bad)[0])
                raise BRDFValueError(
                    f"sigma must be >= 0 (or +inf for ignored samples); {int(bad.sum())} "
                    f"value(s) are negative or NaN, the first {float(self.sigma[first])!r} at "
                    f"index {first}")
        self.positions = None
        if positions is not None:
            self.positions = as_float_array(positions, "positions")
            if self.positions.shape != (n, 2):
                raise BRDFValueError(
                    f"positions must have shape (N, 2) = ({n}, 2); got {self.positions.shape}"
                )
        self.flags = (
            np.zeros(self.values.shape, dtype=np.uint8)
            if flags is None
            else np.asarray(flags, dtype=np.uint8)
        )
        if self.flags.shape != self.values.shape:
            raise BRDFValueError(
                f"flags must have the shape of values {self.values.shape}; got {self.flags.shape}"
            )
        self.exposure = None
        if exposure is not None:
            self.exposure = np.broadcast_to(as_float_array(exposure, "exposure"), (n,)).copy()
        if quantity not in _QUANTITIES:
            raise BRDFValueError(f"quantity must be one of {_QUANTITIES}; got {quantity!r}")
        self.quantity = quantity
        self.provenance = dict(provenance or {})
        try:
            json.dumps(self.provenance)
        except TypeError as exc:
            raise BRDFTypeError(f"provenance must be JSON-serialisable: {exc}") from exc
        self.grid = None if grid is None else _check_grid(grid, n)

    # ----------------------------------------------------------------- views
    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return int(self.wi.shape[0])

    def __len__(self) -> int:
        return self.n_samples

    def __repr__(self) -> str:
        wl = "broadband" if self.wavelengths is None else f"{self.wavelengths.size} bands"
        src = self.provenance.get("source", {})
        kind = src.get("type", "?") if isinstance(src, dict) else "?"
        return f"<Dataset {self.n_samples} samples, {wl}, quantity={self.quantity}, source={kind}>"

    @property
    def units(self) -> str:
        """Units of ``values`` and ``sigma``."""
        return _UNITS[self.quantity]

    def angles(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(theta_i, phi_i, theta_o, phi_o)`` of the nominal directions, radians."""
        from ..geometry import directions_to_angles

        return directions_to_angles(self.wi, self.wo)

    def select(self, index: Any) -> Dataset:
        """A new dataset with the samples ``index`` (boolean mask or integer indices).

        The grid description is dropped (a subset is no longer a full grid).
        """
        idx = np.asarray(index)
        if idx.dtype == bool and idx.shape != (self.n_samples,):
            raise BRDFValueError(
                f"a boolean index must have shape ({self.n_samples},); got {idx.shape}"
            )

        def pick(a):
            return None if a is None else a[idx]

        return Dataset(
            self.wi[idx], self.wo[idx], self.values[idx], self.sigma[idx],
            wavelengths=self.wavelengths, positions=pick(self.positions),
            flags=self.flags[idx], exposure=pick(self.exposure), quantity=self.quantity,
            provenance=self.provenance,
        )

    # ------------------------------------------------------------ conversion
    def to_table(self, *, sigma: bool = False):
        """The samples as a :class:`brdf.store.Table` over the plan's grid axes.

        Only possible when the samples fill a full product grid (plans built by
        :func:`brdf.measure.plans.grid` and :func:`brdf.measure.plans.in_plane`).

        Parameters
        ----------
        sigma : bool
            Tabulate the uncertainties instead of the values.

        Returns
        -------
        brdf.store.Table
            Axes in canonical order (``theta_i, phi_i, theta_o, phi_o, x, y``, then
            ``wavelength`` when the data are spectral); quantity and provenance
            copied from the dataset.

        Raises
        ------
        BRDFValueError
            When the dataset carries no grid, or a cell is missing or doubled.
        """
        if self.grid is None:
            plan = self.provenance.get("plan", {})
            why = (f"{plan['n_dropped']} planned geometries were unreachable and dropped"
                   if isinstance(plan, dict) and plan.get("n_dropped") else
                   "a scattered plan or a subset")
            raise BRDFValueError(
                "to_table needs a dataset whose plan is a full grid (plans.grid or "
                f"plans.in_plane); this dataset has no grid ({why})"
            )
        from .. import store

        names = list(self.grid["axes"])
        shape = tuple(len(self.grid["axes"][k]) for k in names)
        index = self.grid["index"]
        flat = np.ravel_multi_index(tuple(index.T), shape)
        counts = np.bincount(flat, minlength=int(np.prod(shape)))
        source_of = _pole_fill(self.grid["axes"], shape, counts)
        if np.any(counts[source_of < 0] != 1) or np.any(counts > 1):
            raise BRDFValueError(
                f"the grid {dict(zip(names, shape, strict=True))} is not filled exactly once: "
                f"{int(np.sum(counts == 0))} empty and {int(np.sum(counts > 1))} repeated cells"
            )
        src = self.sigma if sigma else self.values
        tail = () if self.wavelengths is None else (self.wavelengths.size,)
        out = np.empty((int(np.prod(shape)),) + tail)
        out[flat] = src
        filled = source_of >= 0
        out[filled] = out[source_of[filled]]  # θ = 0: every azimuth is the same direction
        axes = [
            store.Axis(k, np.asarray(self.grid["axes"][k], float),
                       units="rad" if k.startswith(("theta", "phi")) else None)
            for k in names
        ]
        if self.wavelengths is not None:
            axes.append(store.Axis("wavelength", self.wavelengths, units="nm"))
        prov = dict(self.provenance, converted_from="brdf.measure.Dataset",
                    tabulated="sigma" if sigma else "values")
        return store.Table(axes, out.reshape(shape + tail), quantity=self.quantity,
                           provenance=prov)

    # --------------------------------------------------------------- writing
    def save(self, path: str | os.PathLike) -> Path:
        """Write the dataset to HDF5, atomically.

        Layout (``schema_version`` 1): root attributes ``format`` =
        ``"brdf-measurement"``, ``schema_version``, ``quantity``, ``units``,
        ``n_samples``, ``toolkit_version``, ``created`` and ``provenance`` (JSON; a
        string dataset ``provenance`` instead when it exceeds 60 kB);
        datasets ``wi``, ``wo`` (N, 3), ``values``, ``sigma``, ``flags``
        (N[, L]), optional ``wavelengths`` (L,), ``positions`` (N, 2),
        ``exposure`` (N,); optional group ``grid`` with one dataset per axis and
        ``index`` (N, k).  Every dataset carries ``units`` and ``dims``
        attributes.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        from .hdf5 import write

        return write(self, path)


def _pole_fill(axes: Mapping[str, np.ndarray], shape: tuple, counts: np.ndarray) -> np.ndarray:
    """For each empty cell at θ = 0, the flat index of a filled cell that differs only in
    the matching azimuth (the same direction); -1 elsewhere."""
    names = list(axes)
    source = np.full(counts.size, -1, np.int64)
    for theta, phi in (("theta_i", "phi_i"), ("theta_o", "phi_o")):
        if theta not in axes or phi not in axes or len(axes[phi]) < 2:
            continue
        it, ip = names.index(theta), names.index(phi)
        for cell in np.flatnonzero((counts == 0) & (source < 0)):
            idx = list(np.unravel_index(cell, shape))
            if axes[theta][idx[it]] != 0.0:
                continue
            for k in range(shape[ip]):
                idx[ip] = k
                other = int(np.ravel_multi_index(tuple(idx), shape))
                if counts[other] == 1:
                    source[cell] = other
                    break
    return source


def _check_grid(grid: Mapping[str, Any], n: int) -> dict:
    axes = grid.get("axes")
    index = grid.get("index")
    if not isinstance(axes, Mapping) or index is None:
        raise BRDFValueError("grid must be {'axes': {name: values}, 'index': (N, k) ints}")
    for k in axes:
        if k not in _ANGLE_AXES:
            raise BRDFValueError(f"grid axis {k!r} is not one of {_ANGLE_AXES}")
    index = np.asarray(index, dtype=np.int64)
    if index.shape != (n, len(axes)):
        raise BRDFValueError(f"grid index must have shape ({n}, {len(axes)}); got {index.shape}")
    sizes = np.array([len(v) for v in axes.values()])
    if np.any(index < 0) or np.any(index >= sizes):
        raise BRDFValueError("grid index holds a cell outside the axes")
    return {"axes": {k: np.asarray(v, float) for k, v in axes.items()}, "index": index}


def open(path: str | os.PathLike) -> Dataset:
    """Read a measurement dataset written by :meth:`Dataset.save`.

    Parameters
    ----------
    path : str or os.PathLike
        An HDF5 file with ``format = "brdf-measurement"``.

    Returns
    -------
    Dataset

    Raises
    ------
    BRDFFileNotFoundError
        The file does not exist.
    BRDFFormatError
        Not HDF5, not a measurement dataset, or a newer ``schema_version``.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "d.h5"
    >>> _ = Dataset([[0, 0, 1.0]], [[0, 0, 1.0]], [0.3]).save(p)
    >>> float(open(p).values[0])
    0.3
    """
    from .hdf5 import read

    return read(path)
