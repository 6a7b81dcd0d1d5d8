"""Named table axes and the angular axis sets a table may use.

An :class:`Axis` is a named, strictly increasing coordinate vector with units
and a periodic flag.  The names come from ``../shared/CONVENTIONS.md``:

- angles (radians): ``theta_i, phi_i, theta_o, phi_o`` (full),
  ``theta_h, phi_h, theta_d, phi_d`` (Rusinkiewicz half/difference);
- positions: ``x, y`` (texture space; units say metres or normalised);
- ``wavelength`` (nm), always the last axis of a table.

The azimuths ``phi_i, phi_o, phi_h, phi_d`` are periodic (period 2π): their
coordinates must lie in [0, 2π) and interpolation wraps from the last sample
to the first + 2π.

Angular axis sets (the angular part of a table, any order, plus optional
``x``, ``y`` and a last ``wavelength`` axis):

=====================  ===================================  ==================
set                    axes                                 eval converts with
=====================  ===================================  ==================
``full``               theta_i, phi_i, theta_o, phi_o       directions_to_angles
``isotropic``          theta_i, theta_o, phi_d              directions_to_isotropic
``half_diff``          theta_h, phi_h, theta_d, phi_d       directions_to_half_diff
``half_diff_isotropic``  theta_h, theta_d, phi_d (MERL)     directions_to_half_diff
=====================  ===================================  ==================
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import geometry as geo
from .._checks import as_float_array, check_nanometres, check_strictly_increasing, describe
from ..errors import BRDFKeyError, BRDFTypeError, BRDFValueError

__all__ = [
    "Axis",
    "AXIS_NAMES",
    "ANGLE_AXES",
    "PERIODIC_AXES",
    "AXIS_SETS",
    "axis_set_of",
    "directions_to_coords",
    "coords_to_directions",
]

ANGLE_AXES = (
    "theta_i",
    "phi_i",
    "theta_o",
    "phi_o",
    "theta_h",
    "phi_h",
    "theta_d",
    "phi_d",
)
PERIODIC_AXES = ("phi_i", "phi_o", "phi_h", "phi_d")
AXIS_NAMES = ANGLE_AXES + ("x", "y", "wavelength", "channel")
#: the axes that hold bands of values (never interpolated across by a query): always last
BAND_AXES = ("wavelength", "channel")
AXIS_SETS = {
    "full": ("theta_i", "phi_i", "theta_o", "phi_o"),
    "isotropic": ("theta_i", "theta_o", "phi_d"),
    "half_diff": ("theta_h", "phi_h", "theta_d", "phi_d"),
    "half_diff_isotropic": ("theta_h", "theta_d", "phi_d"),
}
_ANGLE_UNITS = ("rad", "radian", "radians")
_DEFAULT_UNITS = {"wavelength": "nm", "x": "normalized", "y": "normalized", "channel": "sRGB"}
_TWO_PI = geo.TWO_PI


class Axis:
    """One named table axis: strictly increasing coordinates, units, periodic flag.

    Parameters
    ----------
    name : str
        One of :data:`AXIS_NAMES`.
    values : array_like, shape (n,)
        Strictly increasing, finite coordinates; n >= 1 (a single sample makes
        the table constant along the axis).  Angles in radians: polar angles
        in [0, π/2], azimuths in [0, 2π); wavelengths in nm (> 0).
    units : str, optional
        Defaults: ``"rad"`` for angles, ``"nm"`` for wavelength,
        ``"normalized"`` for x and y.  Angles must be in radians and
        wavelengths in nm (convert before building the axis).
    periodic : bool, optional
        Defaults to True for the azimuths phi_i, phi_o, phi_h, phi_d.  Only an
        azimuth may be periodic; a folded (bilateral) phi_d is not.
    labels : sequence of str, optional
        Names of the samples of a ``channel`` axis (required there, e.g.
        ``("R", "G", "B")``); its values are then the indices 0..n-1 and its
        ``units`` name the RGB colour space of the (linear) values, default
        ``"sRGB"``.  RGB data are one table with a channel axis, not three tables.

    Raises
    ------
    BRDFKeyError
        Unknown axis name.
    BRDFValueError
        Non-finite, non-increasing or duplicate coordinates, out-of-range
        angles, wrong units.

    Examples
    --------
    >>> import numpy as np
    >>> a = Axis("phi_d", np.linspace(0, 2 * np.pi, 8, endpoint=False))
    >>> a.periodic, a.units, len(a)
    (True, 'rad', 8)
    """

    __slots__ = ("name", "values", "units", "periodic", "labels")

    def __init__(
        self, name: str, values: Any = None, units: str | None = None,
        periodic: bool | None = None, labels: Any = None,
    ) -> None:
        if not isinstance(name, str):
            raise BRDFTypeError(f"axis name must be a str; got {describe(name)}")
        if name not in AXIS_NAMES:
            raise BRDFKeyError(
                f"unknown axis name {name!r}; expected one of {', '.join(AXIS_NAMES)}"
            )
        label = f"Axis {name!r} values"
        labels = _channel_labels(name, labels)
        if name == "channel" and values is None:
            values = np.arange(len(labels))
        if values is None:
            raise BRDFValueError(f"{label} are required (an array of coordinates)")
        arr = np.array(as_float_array(values, label), dtype=np.float64, copy=True)
        arr = np.atleast_1d(arr)
        if arr.size == 0:
            raise BRDFValueError(f"{label} must hold at least one coordinate; got an empty array")
        check_strictly_increasing(arr, label)
        if units is None:
            units = "rad" if name in ANGLE_AXES else _DEFAULT_UNITS[name]
        if not isinstance(units, str):
            raise BRDFTypeError(f"Axis {name!r} units must be a str; got {describe(units)}")
        if name in ANGLE_AXES and units not in _ANGLE_UNITS:
            raise BRDFValueError(
                f"Axis {name!r} units must be radians ('rad'); got {units!r} "
                "(convert degrees with numpy.radians first)"
            )
        if name == "wavelength" and units != "nm":
            raise BRDFValueError(f"Axis 'wavelength' units must be 'nm'; got {units!r}")
        if periodic is None:
            periodic = name in PERIODIC_AXES
        periodic = bool(periodic)
        if periodic and name not in PERIODIC_AXES:
            raise BRDFValueError(
                f"Axis {name!r} cannot be periodic; only {', '.join(PERIODIC_AXES)} are"
            )
        if name in PERIODIC_AXES:
            if arr[0] < 0 or arr[-1] >= _TWO_PI:
                raise BRDFValueError(
                    f"{label} (azimuths) must lie in [0, 2π) (for a periodic grid use "
                    f"numpy.linspace(0, 2*pi, n, endpoint=False)); "
                    f"got range [{float(arr[0])!r}, {float(arr[-1])!r}]"
                )
        elif name.startswith("theta"):
            if arr[0] < 0 or arr[-1] > np.pi / 2 + 1e-12:
                raise BRDFValueError(
                    f"{label} (polar angles) must lie in [0, π/2]; "
                    f"got range [{float(arr[0])!r}, {float(arr[-1])!r}]"
                )
        elif name == "wavelength":
            check_nanometres(arr, label)
        elif name == "channel" and (arr.size != len(labels)
                                    or not np.array_equal(arr, np.arange(arr.size))):
            raise BRDFValueError(
                f"{label} must be the indices 0..{len(labels) - 1} of its labels {labels}; "
                f"got {arr.tolist()[:8]}")
        arr.flags.writeable = False
        self.labels = labels
        self.name = name
        self.values = arr
        self.units = units
        self.periodic = periodic

    def __len__(self) -> int:
        return int(self.values.size)

    def __repr__(self) -> str:
        v = self.values
        flag = ", periodic" if self.periodic else ""
        return f"Axis({self.name!r}, n={v.size}, [{v[0]:.6g}, {v[-1]:.6g}] {self.units}{flag})"

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Axis)
            and self.name == other.name
            and self.units == other.units
            and self.periodic == other.periodic
            and self.values.shape == other.values.shape
            and bool(np.all(self.values == other.values))
            and self.labels == other.labels
        )

    __hash__ = None  # mutable-looking container; compare by value

    def replace(self, values: Any = None, periodic: bool | None = None) -> Axis:
        """A copy with new coordinates and/or periodic flag (same name and units)."""
        return Axis(
            self.name,
            self.values if values is None else values,
            self.units,
            self.periodic if periodic is None else periodic,
            self.labels or None,
        )

    def to_dict(self) -> dict:
        """Plain description (for ``brdf info`` and JSON)."""
        return {
            "name": self.name,
            "size": len(self),
            "min": float(self.values[0]),
            "max": float(self.values[-1]),
            "units": self.units,
            "periodic": self.periodic,
            **({"labels": list(self.labels)} if self.labels else {}),
        }


def _channel_labels(name: str, labels: Any) -> tuple[str, ...]:
    if name != "channel":
        if labels is not None:
            raise BRDFValueError(f"Axis {name!r}: only a channel axis has labels; got {labels!r}")
        return ()
    if labels is None or isinstance(labels, str):
        raise BRDFValueError(
            f"Axis 'channel' needs labels, the channel names (e.g. ('R', 'G', 'B')); "
            f"got {labels!r}")
    out = tuple(labels)
    if not out or not all(isinstance(x, str) and x for x in out) or len(set(out)) != len(out):
        raise BRDFValueError(
            f"Axis 'channel' labels must be distinct non-empty strings; got {labels!r}")
    return out


def axis_set_of(names: tuple[str, ...]) -> str:
    """The angular axis set (a key of :data:`AXIS_SETS`) that ``names`` uses.

    Raises
    ------
    BRDFValueError
        When the angular names are not exactly one of the four sets, or a name
        repeats.
    """
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise BRDFValueError(f"axes must have distinct names; repeated: {', '.join(dup)}")
    angular = {n for n in names if n in ANGLE_AXES}
    for key, members in AXIS_SETS.items():
        if angular == set(members):
            return key
    sets = "; ".join(f"{k}: ({', '.join(v)})" for k, v in AXIS_SETS.items())
    raise BRDFValueError(
        f"axes {tuple(names)} do not describe a BRDF: the angular axes "
        f"{tuple(sorted(angular))} must be exactly one of the sets {sets} "
        "(plus optional x, y and a last wavelength or channel axis)"
    )


def directions_to_coords(
    axis_set: str, wi: np.ndarray, wo: np.ndarray, bilateral: bool = False
) -> dict[str, np.ndarray]:
    """Angular coordinates of direction pairs in ``axis_set`` (via :mod:`brdf.geometry`).

    With ``bilateral`` the difference azimuth is folded into [0, π].  Otherwise
    the isotropic ``phi_d = phi_o - phi_i`` is left unwrapped, in (-π, π]:
    interpolation wraps periodic axes itself, and skipping one more
    ``wrap_angle`` pass saves ~10 % of an evaluation.
    """
    if axis_set == "full":
        ti, pi_, to, po = geo.directions_to_angles(wi, wo)
        out = {"theta_i": ti, "phi_i": pi_, "theta_o": to, "phi_o": po}
    elif axis_set == "isotropic":
        out = {"theta_i": geo.polar_angle(wi), "theta_o": geo.polar_angle(wo),
               "phi_d": geo.difference_azimuth(wi, wo)}
    else:
        th, ph, td, pd = geo.directions_to_half_diff(wi, wo)
        out = {"theta_h": th, "theta_d": td, "phi_d": pd}
        if axis_set == "half_diff":
            out["phi_h"] = ph
    if bilateral:
        out["phi_d"] = geo.fold_angle(out["phi_d"])
    return out


def coords_to_directions(axis_set: str, c: dict[str, np.ndarray]):
    """Representative ``(wi, wo)`` of angular coordinates (inverse of the above).

    Isotropic sets use φi = 0 (resp. φh = 0).
    """
    if axis_set == "full":
        return geo.angles_to_directions(c["theta_i"], c["phi_i"], c["theta_o"], c["phi_o"])
    if axis_set == "isotropic":
        return geo.isotropic_to_directions(c["theta_i"], c["theta_o"], c["phi_d"])
    phi_h = c["phi_h"] if axis_set == "half_diff" else 0.0
    return geo.half_diff_to_directions(c["theta_h"], phi_h, c["theta_d"], c["phi_d"])
