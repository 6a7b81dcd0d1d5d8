"""The tabulated BRDF: values over named axes, multilinear evaluation, selection."""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .. import __version__
from .. import geometry as geo
from .._checks import as_directions, as_float_array, describe
from ..errors import BRDFKeyError, BRDFTypeError, BRDFValueError
from .axes import BAND_AXES, Axis, axis_set_of, directions_to_coords
from .interp import axis_weights, gather, interpolate

__all__ = ["Table", "QUANTITIES", "SYMMETRIES", "check_axes"]

QUANTITIES = {"brdf": "1/sr", "brdf_cos": "1/sr", "reflectance_factor": "1"}
SYMMETRIES = ("isotropic", "bilateral", "reciprocal", "spatially_uniform", "grey")
_ISOTROPIC_SETS = ("isotropic", "half_diff_isotropic")


def default_provenance(provenance: dict | None) -> dict:
    """``provenance`` completed with creator, version and source."""
    if provenance is not None and not isinstance(provenance, dict):
        raise BRDFTypeError(f"provenance must be a dict or None; got {describe(provenance)}")
    out = {"creator": "brdf-toolkit", "version": __version__, "source": "unspecified"}
    out.update(provenance or {})
    return out


class Table:
    """A tabulated reflectance quantity over named axes (4D-7D or a 3D isotropic form).

    Parameters
    ----------
    axes : sequence of Axis
        The angular axes of one set (see :mod:`brdf.store.axes`) in any order,
        optionally ``x``, ``y``, and ``wavelength`` (which must be the last axis).
    values : array_like or h5py.Dataset
        Shape ``tuple(len(a) for a in axes)``; float32 or float64 (other numeric
        types become float64); finite.  Not copied when already a float array.
    quantity : {"brdf", "brdf_cos", "reflectance_factor"}
        What the values are; ``"brdf"`` is f_r in sr^-1 without the cosine.
    provenance : dict, optional
        JSON-serialisable; completed with ``creator``, ``version``, ``source``.
    symmetry : dict, optional
        Declared symmetries beyond those implied by the axes:
        ``{"bilateral": bool, "reciprocal": bool}``.  A bilateral table stores
        phi_d folded into [0, π] (its phi_d axis is made non-periodic) and
        :meth:`eval` folds query azimuths likewise.

    Raises
    ------
    BRDFTypeError, BRDFKeyError, BRDFValueError
        Wrong types, unknown names, an axis set that does not describe a BRDF,
        a values shape that does not match the axes, non-finite values.

    Examples
    --------
    >>> import numpy as np
    >>> from brdf.store import Axis, Table
    >>> axes = [Axis("theta_i", np.linspace(0, 1.5, 4)), Axis("theta_o", np.linspace(0, 1.5, 4)),
    ...         Axis("phi_d", np.linspace(0, 2 * np.pi, 8, endpoint=False))]
    >>> t = Table(axes, np.full((4, 4, 8), 1 / np.pi))
    >>> round(float(t.eval([0, 0, 1], [0, 0, 1])), 6)
    0.31831
    """

    def __init__(
        self,
        axes: Sequence[Axis],
        values: Any,
        quantity: str = "brdf",
        provenance: dict | None = None,
        symmetry: dict | None = None,
    ) -> None:
        if quantity not in QUANTITIES:
            raise BRDFValueError(f"quantity must be one of {tuple(QUANTITIES)}; got {quantity!r}")
        axes, self.axis_set, sym = check_axes(axes, symmetry)
        self._axes = tuple(axes)
        self._sym = sym
        self.quantity = quantity
        self.provenance = default_provenance(provenance)
        self._file = None
        expected = tuple(len(a) for a in axes)
        if _is_h5_dataset(values):
            self._values = values
        else:
            try:
                arr = np.asarray(values)
            except (TypeError, ValueError) as exc:
                raise BRDFTypeError(
                    f"values must be a numeric array; got {describe(values)}"
                ) from exc
            if arr.dtype not in (np.float32, np.float64):
                if arr.dtype.kind not in "iuf":
                    raise BRDFTypeError(f"values must be real numbers; got dtype {arr.dtype}")
                arr = arr.astype(np.float64)
            self._values = np.ascontiguousarray(arr)
        if tuple(self._values.shape) != expected:
            sizes = ", ".join(f"{a.name}: {len(a)}" for a in axes)
            raise BRDFValueError(
                f"values shape {tuple(self._values.shape)} does not match the axes "
                f"({sizes}); expected shape {expected}"
            )
        if not self.is_lazy:
            _check_values_finite(self._values)

    # ------------------------------------------------------------------ properties
    @property
    def axes(self) -> tuple[Axis, ...]:
        """The axes, in storage order."""
        return self._axes

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(a.name for a in self._axes)

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(a) for a in self._axes)

    @property
    def values(self):
        """The samples: an ndarray, or for a lazily opened table the h5py Dataset."""
        return self._values

    @property
    def is_lazy(self) -> bool:
        return _is_h5_dataset(self._values)

    @property
    def symmetry(self) -> dict[str, bool]:
        """All five symmetry flags (isotropic, spatially_uniform, grey follow the axes)."""
        names = self.names
        return {
            "isotropic": self.axis_set in _ISOTROPIC_SETS,
            "bilateral": self._sym["bilateral"],
            "reciprocal": self._sym["reciprocal"],
            "spatially_uniform": "x" not in names and "y" not in names,
            "grey": "wavelength" not in names and "channel" not in names,
        }

    @property
    def channels(self) -> tuple[str, ...]:
        """The channel names of an RGB table (its ``channel`` axis labels), else ()."""
        return self.axis("channel").labels if "channel" in self.names else ()

    def channel(self, name: str) -> Table:
        """The grey table of one channel of an RGB table (``table.channel("G")``)."""
        if name not in self.channels:
            raise BRDFKeyError(
                f"the table has no channel {name!r}; its channels are {self.channels}")
        k = self.channels.index(name)
        return Table(self._axes[:-1], np.asarray(self._values[..., k]), self.quantity,
                     dict(self.provenance, channel=name), dict(self._sym))

    @property
    def colour_space(self) -> str | None:
        """The RGB colour space of a channel table's values (linear), else None."""
        return self.axis("channel").units if "channel" in self.names else None

    @property
    def traits(self):
        """The material flags (:class:`brdf.materials.Traits`) of this table."""
        from ..traits import Traits

        names = self.names
        if "channel" in names:
            colour = dict(colour="rgb", channels=self.channels, colour_space=self.colour_space)
        elif "wavelength" in names:
            colour = dict(colour="spectral",
                          wavelengths=tuple(float(v) for v in self.wavelengths))
        else:
            colour = dict(colour="grey")
        return Traits(**colour, spatially_varying="x" in names or "y" in names,
                      isotropic=self.axis_set in _ISOTROPIC_SETS,
                      lobes=("diffuse", "glossy"))

    @property
    def wavelengths(self) -> np.ndarray | None:
        """The wavelength samples (nm), or None for a grey table."""
        return self.axis("wavelength").values if "wavelength" in self.names else None

    def axis(self, name: str) -> Axis:
        """The axis called ``name`` (BRDFKeyError if the table has none)."""
        for a in self._axes:
            if a.name == name:
                return a
        raise BRDFKeyError(f"the table has no axis {name!r}; its axes are {self.names}")

    def __repr__(self) -> str:
        dims = ", ".join(f"{a.name}={len(a)}" for a in self._axes)
        lazy = ", lazy" if self.is_lazy else ""
        return f"Table({self.quantity}, {self.axis_set}: {dims}{lazy})"

    def summary(self) -> dict:
        """A plain description: axes, shape, dtype, size, symmetry, provenance."""
        dtype = np.dtype(self._values.dtype)
        return {
            "quantity": self.quantity,
            "axis_set": self.axis_set,
            "axes": [a.to_dict() for a in self._axes],
            "shape": list(self.shape),
            "dtype": str(dtype),
            "nbytes": int(np.prod(self.shape, dtype=np.int64)) * dtype.itemsize,
            "symmetry": self.symmetry,
            "provenance": self.provenance,
            "lazy": self.is_lazy,
        }

    # ------------------------------------------------------------------ evaluation
    def eval(
        self,
        wi: Any,
        wo: Any,
        wavelength: Any = None,
        x: Any = None,
        y: Any = None,
        *,
        bounds: str = "clamp",
    ) -> np.ndarray:
        """Multilinear interpolation of the table at direction pairs.

        Parameters
        ----------
        wi, wo : array_like, shape (..., 3)
            Unit vectors towards the light and the viewer (local frame, z normal).
        wavelength : array_like, optional
            Wavelength (nm) of each query, shape (...) or scalar.  None returns
            every stored band.  Ignored by a grey table.
        x, y : array_like, optional
            Position of each query; required when the table has that axis,
            ignored otherwise (a spatially uniform table).
        bounds : {"clamp", "raise"}
            Outside the stored range of a non-periodic axis (θ beyond the last
            sample, λ beyond the stored band, x, y) ``"clamp"`` uses the end
            sample, ``"raise"`` raises.  Azimuths wrap and are never out of range.

        Returns
        -------
        ndarray, shape (...) or (..., L)
            (..., L) when the table has a wavelength axis of L bands and
            ``wavelength`` is None; float64.  0 where wi or wo is at or below the
            horizon (z <= ``geometry.HORIZON_COS``, as the models); just above it the
            interpolant tends to the limit a tabulated node at θ = π/2 holds
            (:mod:`brdf.store.horizon`).

        Raises
        ------
        BRDFValueError
            NaN/Inf or non-unit directions, NaN positions or wavelengths,
            a missing x/y, shapes that do not broadcast, out-of-range queries
            with ``bounds="raise"``.
        """
        wi = as_directions(wi, "wi")
        wo = as_directions(wo, "wo")
        try:
            lead = np.broadcast_shapes(wi.shape[:-1], wo.shape[:-1])
        except ValueError as exc:
            raise BRDFValueError(
                f"wi and wo must broadcast; got shapes {wi.shape} and {wo.shape}"
            ) from exc
        wi = np.broadcast_to(wi, lead + (3,)).reshape(-1, 3)
        wo = np.broadcast_to(wo, lead + (3,)).reshape(-1, 3)
        n = wi.shape[0]
        coords = directions_to_coords(self.axis_set, wi, wo, self._sym["bilateral"])
        if wavelength is not None and "channel" in self.names:
            raise BRDFValueError(
                f"wavelength must be None for an RGB table (channels {self.channels}); "
                f"got {describe(wavelength)}: brdf.materials.as_material(table) upsamples "
                "RGB to spectra")
        for name, value in (("wavelength", wavelength), ("x", x), ("y", y)):
            if value is None:
                if name in ("x", "y") and name in self.names:
                    raise BRDFValueError(
                        f"{name} is required: the table has an {name} axis "
                        f"(range {self.axis(name).values[[0, -1]]})"
                    )
                continue
            arr = as_float_array(value, name)
            try:
                arr = np.broadcast_to(arr, lead).reshape(-1)
            except ValueError as exc:
                raise BRDFValueError(
                    f"{name} must be a scalar or broadcast to the query shape {lead}; "
                    f"got shape {arr.shape}"
                ) from exc
            coords[name] = arr
        if n == 0:
            tail = (len(self._axes[-1]),) if self._channels(coords) else ()
            return np.zeros(lead + tail)
        out = self._eval_coords(coords, bounds)
        below = ~(geo.above_horizon(wi[:, 2]) & geo.above_horizon(wo[:, 2]))
        out[below] = 0.0
        if self._channels(coords):
            return out.reshape(lead + (out.shape[1],))
        return out.reshape(lead)

    def _channels(self, coords: dict) -> bool:
        last = self.names[-1]
        return last == "channel" or (last == "wavelength" and "wavelength" not in coords)

    def _eval_coords(self, coords: dict[str, np.ndarray], bounds: str = "clamp") -> np.ndarray:
        """Interpolate at axis coordinates (dict name -> (N,)); returns (N, channels)."""
        channels = self._channels(coords)
        interp_axes = self._axes[:-1] if channels else self._axes
        for a in interp_axes:
            if a.name not in coords:
                raise BRDFValueError(f"coordinate {a.name!r} is required by this table")
        nch = len(self._axes[-1]) if channels else 1
        if not self.is_lazy:
            return interpolate(
                self._values, interp_axes, [coords[a.name] for a in interp_axes], bounds
            )
        weights = [axis_weights(a, coords[a.name], bounds) for a in interp_axes]
        # Lazy: read only the hyperslab spanned by the queried cells.
        index = []
        shifted = []
        for i0, i1, w in weights:
            lo = int(min(i0.min(), i1.min()))
            hi = int(max(i0.max(), i1.max()))
            index.append(slice(lo, hi + 1))
            shifted.append((i0 - lo, i1 - lo, w))
        slab = self._values[tuple(index)]
        return gather(slab, shifted, nch)

    # ------------------------------------------------------------------ selection
    def sel(self, **ranges: Any) -> Table:
        """An in-memory sub-table; reads only the chunks it needs from a lazy table.

        Parameters
        ----------
        **ranges
            Per axis name either a value (the table is interpolated there and
            the axis keeps that single coordinate) or a ``(lo, hi)`` pair (the
            stored samples with lo <= v <= hi).  A partial range of a periodic
            axis gives a non-periodic axis.

        Returns
        -------
        Table

        Raises
        ------
        BRDFKeyError
            A name that is not an axis of the table.
        BRDFValueError
            A range holding no sample, lo > hi, a value outside the stored range.

        Examples
        --------
        >>> import numpy as np
        >>> from brdf.store import Axis, Table
        >>> t = Table([Axis("theta_i", [0, 1]), Axis("theta_o", [0, 1]),
        ...            Axis("phi_d", [0, 3])], np.arange(8.0).reshape(2, 2, 2))
        >>> t.sel(theta_i=0.5, phi_d=(0, 1)).values[:, :, 0].tolist()
        [[2.0, 4.0]]
        """
        from .select import select

        return select(self, **ranges)

    # ------------------------------------------------------------------ io
    def save(
        self, path, *, compression: str | None = "gzip", compression_opts: int | None = 4
    ) -> None:
        """Write the table to an HDF5 file atomically (schema in ``docs/store_format.md``).

        Parameters
        ----------
        path : str or os.PathLike
            Target file; written to a temporary file in the same folder, then
            renamed over it, so a failure leaves the old file (or none).
        compression : str or None
            HDF5 filter (``"gzip"``, ``"lzf"``) or None; shuffle is on with any.
        compression_opts : int, optional
            gzip level (default 4).

        Raises
        ------
        BRDFTypeError
            ``path`` is not a path, or provenance is not JSON-serialisable.
        """
        from .hdf5 import save_table

        save_table(self, path, compression=compression, compression_opts=compression_opts)

    def load(self) -> Table:
        """An in-memory copy (reads the whole dataset of a lazy table once)."""
        if not self.is_lazy:
            return self
        return Table(
            self._axes,
            self._values[()],
            self.quantity,
            copy.deepcopy(self.provenance),
            dict(self._sym),
        )

    def close(self) -> None:
        """Close the file behind a lazily opened table (no-op otherwise)."""
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> Table:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ reductions
    def reduce(self, kind: str) -> tuple[Table, dict]:
        """Apply one symmetry reduction and measure its error.

        Parameters
        ----------
        kind : {"isotropic", "bilateral", "reciprocal", "spatially_uniform", "grey"}

        Returns
        -------
        (Table, dict)
            The reduced (in-memory) table and a report with ``kinds``,
            ``max_rel_error = max|r - f| / max|f|`` and
            ``rms_rel_error = sqrt(sum (r - f)^2 / sum f^2)`` over every stored
            sample f of this table (r: the reduced table evaluated there).
            See :func:`brdf.store.reduce.reduce_table`.
        """
        from .reduce import reduce_table

        return reduce_table(self, kind)

    def auto_reduce(self, tol: float) -> tuple[Table, dict]:
        """Apply every reduction that keeps the max relative error <= ``tol``.

        Returns ``(reduced_table, report)``; the report lists the kinds applied,
        those skipped (with why, and their errors), and the errors of the result
        against this table.  See :func:`brdf.store.reduce.auto_reduce`.
        """
        from .reduce import auto_reduce

        return auto_reduce(self, tol)


def check_axes(axes: Sequence[Axis] | Mapping[str, Any], symmetry: dict | None = None):
    """Validate a table's axes and declared symmetry; returns (axes, axis_set, symmetry).

    ``axes`` is a sequence of :class:`Axis` or a mapping ``{name: coordinates}`` in axis
    order (each item becomes ``Axis(name, coordinates)`` with its default units).
    """
    if isinstance(axes, Mapping) and axes:
        axes = [a if isinstance(a, Axis) else Axis(name, a) for name, a in axes.items()]
    if isinstance(axes, Axis) or not isinstance(axes, Sequence) or not axes:
        raise BRDFTypeError(f"axes must be a non-empty sequence of Axis; got {describe(axes)}")
    for a in axes:
        if not isinstance(a, Axis):
            raise BRDFTypeError(f"axes must hold Axis objects; got {describe(a)}")
    names = tuple(a.name for a in axes)
    axis_set = axis_set_of(names)
    bands = [n for n in names if n in BAND_AXES]
    if len(bands) > 1:
        raise BRDFValueError(f"a table has at most one wavelength or channel axis; got {names}")
    if bands and names[-1] != bands[0]:
        raise BRDFValueError(f"the {bands[0]} axis must be the last axis; got axes {names}")
    sym = {"bilateral": False, "reciprocal": False}
    if symmetry is not None:
        if not isinstance(symmetry, dict):
            raise BRDFTypeError(f"symmetry must be a dict; got {describe(symmetry)}")
        for key, flag in symmetry.items():
            if key not in sym:
                if key in SYMMETRIES:  # implied by the axes; accept a consistent value
                    continue
                raise BRDFKeyError(f"unknown symmetry {key!r}; expected one of {tuple(sym)}")
            sym[key] = bool(flag)
    axes = list(axes)
    if sym["bilateral"]:
        if axis_set not in _ISOTROPIC_SETS:
            raise BRDFValueError(
                f"symmetry bilateral needs an isotropic axis set; got {axis_set!r}"
            )
        k = names.index("phi_d")
        if axes[k].values[-1] > np.pi + 1e-12:
            raise BRDFValueError(
                "a bilateral table stores phi_d folded into [0, π]; "
                f"got phi_d up to {float(axes[k].values[-1])!r}"
            )
        axes[k] = axes[k].replace(periodic=False)
    return tuple(axes), axis_set, sym


def _is_h5_dataset(values: Any) -> bool:
    return type(values).__module__.startswith("h5py") and hasattr(values, "id")


def _check_values_finite(values: np.ndarray) -> None:
    flat = values.reshape(-1)
    step = 1 << 22  # bounded temporaries on large tables
    for start in range(0, flat.size, step):
        block = flat[start : start + step]
        bad = ~np.isfinite(block)
        if bad.any():
            first = start + int(np.argmax(bad))
            where = tuple(int(i) for i in np.unravel_index(first, values.shape))
            raise BRDFValueError(
                f"values must be finite; found NaN/Inf at index {where} ({float(flat[first])!r})"
            )
