"""Measurement plans: which (wi, wo[, x, y]) a goniometer visits, and for how long.

Every constructor returns a :class:`Plan`; angles are radians (the CLI takes
degrees and converts).  Plans that are full products of angle axes carry a
``grid`` so that the resulting dataset converts to a store table.

- :func:`in_plane`: incidence angles x signed viewing angles in the plane of
  incidence (θo > 0 on the specular side, φo = π; θo < 0 on the retro side).
- :func:`grid`: the full product theta_i x phi_i x theta_o x phi_o.
- :func:`fibonacci`: Fibonacci-lattice directions, uniform in solid angle (or in
  projected solid angle), incident x outgoing.
- :func:`goniometer`: arm positions of a 4-axis goniometer (sample rotation ρ,
  source zenith θs, detector zenith θd, detector azimuth φd), see
  :func:`arms_to_directions`.
- :func:`from_pairs`: a given list of (wi, wo).

:class:`GoniometerLimits` states what an instrument can reach (arm ranges and
the minimum source/detector separation that keeps the detector arm out of the
beam, i.e. the blocked retro-reflection); :meth:`Plan.within` applies it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .._budget import require_memory
from .._checks import as_directions, as_float_array, check_in_range, describe
from ..errors import BRDFValueError
from ..geometry import TWO_PI, spherical_to_direction, wrap_angle
from .goniometer import GoniometerLimits, arms_to_directions, directions_to_arms, separation

__all__ = [
    "Plan", "GoniometerLimits", "in_plane", "grid", "fibonacci", "goniometer", "from_pairs",
    "arms_to_directions", "directions_to_arms", "separation",
]

HALF_PI = 0.5 * np.pi
#: bytes a plan holds a geometry while it is built (directions, grid index, angle
#: columns and their temporaries): the memory budget is checked with it before
BYTES_PER_GEOMETRY = 256


def _require_geometries(sizes: Mapping[str, int]) -> None:
    """Refuse a product plan whose geometries would not fit the memory budget."""
    n = float(np.prod([float(v) for v in sizes.values()]))
    require_memory(BYTES_PER_GEOMETRY * n, " x ".join(sizes),
                   " x ".join(str(int(v)) for v in sizes.values()) + f" = {n:.4g} geometries")


def _angles(value: Any, name: str, lo: float, hi: float, hi_open: bool = True) -> np.ndarray:
    arr = np.atleast_1d(as_float_array(value, name)).ravel()
    if arr.size == 0:
        raise BRDFValueError(f"{name} is empty; a plan needs at least one angle")
    check_in_range(arr, name, lo, hi, hi_open=hi_open)
    return arr


def _exposure(value: Any, n: int) -> np.ndarray | None:
    if value is None:
        return None
    arr = as_float_array(value, "exposure")
    if np.any(arr <= 0):
        raise BRDFValueError(
            f"exposure must be > 0 s (or None for automatic exposure); got {describe(arr)}"
        )
    try:
        return np.broadcast_to(arr, (n,)).astype(float)
    except ValueError:
        raise BRDFValueError(
            f"exposure must be a scalar or have shape ({n},); got shape {arr.shape}"
        ) from None


class Plan:
    """The geometries of a campaign.

    Parameters
    ----------
    wi, wo : array_like, shape (N, 3)
        Nominal unit directions, both in the upper hemisphere (θ < π/2).
    positions : array_like, shape (N, 2), optional
        Spots x, y on the sample (spatially varying materials).
    exposure : float or array_like (N,), optional
        Exposure time in s (> 0); None lets the noise model choose (auto exposure).
    kind : str
        Constructor name, recorded in provenance.
    params : dict
        The constructor's arguments (JSON-serialisable), recorded in provenance.
    grid : dict, optional
        ``{"axes": {name: values}, "index": (N, k)}`` for full product plans.

    Raises
    ------
    BRDFValueError
        Empty plan, a direction at or below the horizon, a non-positive exposure.
    """

    def __init__(self, wi: Any, wo: Any, *, positions: Any = None, exposure: Any = None,
                 kind: str = "pairs", params: Mapping[str, Any] | None = None,
                 grid: Mapping[str, Any] | None = None) -> None:
        wi = as_directions(np.atleast_2d(wi), "wi")
        wo = as_directions(np.atleast_2d(wo), "wo")
        if wi.shape != wo.shape or wi.ndim != 2:
            raise BRDFValueError(f"wi and wo must have shape (N, 3); got {wi.shape}, {wo.shape}")
        if wi.shape[0] == 0:
            raise BRDFValueError("the plan is empty (0 geometries); give at least one (wi, wo)")
        for name, w in (("wi", wi), ("wo", wo)):
            if np.any(w[:, 2] <= 0):
                i = int(np.argmax(w[:, 2] <= 0))
                raise BRDFValueError(
                    f"{name}[{i}] = {describe(w[i])} is at or below the horizon; every "
                    "direction of a plan needs theta < pi/2 (z > 0)"
                )
        self.wi, self.wo = wi, wo
        n = wi.shape[0]
        self.positions = None
        if positions is not None:
            self.positions = as_float_array(positions, "positions")
            if self.positions.shape != (n, 2):
                raise BRDFValueError(
                    f"positions must have shape ({n}, 2); got {self.positions.shape}"
                )
        self.exposure = _exposure(exposure, n)
        self.kind = kind
        self.params = dict(params or {})
        self.grid = None if grid is None else {
            "axes": {k: np.asarray(v, float) for k, v in grid["axes"].items()},
            "index": np.asarray(grid["index"], np.int64),
        }

    def __len__(self) -> int:
        return int(self.wi.shape[0])

    def __repr__(self) -> str:
        return f"<Plan {self.kind}: {len(self)} geometries{', grid' if self.grid else ''}>"

    def to_dict(self) -> dict:
        """JSON-serialisable description (kind, params, size, exposure) for provenance."""
        exp = None if self.exposure is None else (
            float(self.exposure[0]) if np.all(self.exposure == self.exposure[0]) else "varies")
        return {"kind": self.kind, "params": self.params, "n_samples": len(self),
                "exposure_s": exp if exp is not None else "auto",
                "spatial": self.positions is not None}

    def _subset(self, keep: np.ndarray, kind_suffix: str) -> Plan:
        return Plan(self.wi[keep], self.wo[keep],
                    positions=None if self.positions is None else self.positions[keep],
                    exposure=None if self.exposure is None else self.exposure[keep],
                    kind=self.kind + kind_suffix, params=self.params)

    def within(self, limits: GoniometerLimits, *, on_violation: str = "raise") -> Plan:
        """This plan restricted to what ``limits`` can reach.

        Parameters
        ----------
        limits : GoniometerLimits
        on_violation : {"raise", "drop"}
            Raise on the first unreachable geometry, or drop those geometries
            (the result is no longer a grid).

        Raises
        ------
        BRDFValueError
            An unreachable geometry with ``on_violation="raise"``, or nothing left.
        """
        if on_violation not in ("raise", "drop"):
            raise BRDFValueError(f"on_violation must be 'raise' or 'drop'; got {on_violation!r}")
        ok, reason = limits.reachable(self.wi, self.wo)
        if ok.all():
            return self
        if on_violation == "raise":
            i = int(np.argmin(ok))
            raise BRDFValueError(
                f"plan geometry {i} (wi={describe(self.wi[i])}, wo={describe(self.wo[i])}) is "
                f"unreachable: {reason[i]}; use on_violation='drop' to skip such geometries"
            )
        if not ok.any():
            raise BRDFValueError("no geometry of the plan is reachable within the limits")
        return self._subset(ok, "+limited")

    def at_positions(self, x: Any, y: Any) -> Plan:
        """Every geometry at every spot of the product ``x`` x ``y`` (SVBRDF campaigns)."""
        x = np.atleast_1d(as_float_array(x, "x")).ravel()
        y = np.atleast_1d(as_float_array(y, "y")).ravel()
        if x.size == 0 or y.size == 0:
            raise BRDFValueError("at_positions needs at least one x and one y")
        n = len(self)
        _require_geometries({"x": x.size, "y": y.size, "geometries": n})
        ix, iy, k = np.meshgrid(np.arange(x.size), np.arange(y.size), np.arange(n), indexing="ij")
        k = k.ravel()
        pos = np.stack([x[ix.ravel()], y[iy.ravel()]], axis=1)
        grid = None
        if self.grid is not None:
            idx = np.concatenate([self.grid["index"][k], ix.reshape(-1, 1), iy.reshape(-1, 1)],
                                 axis=1)
            grid = {"axes": {**self.grid["axes"], "x": x, "y": y}, "index": idx}
        params = dict(self.params, x=x.tolist(), y=y.tolist())
        return Plan(self.wi[k], self.wo[k], positions=pos,
                    exposure=None if self.exposure is None else self.exposure[k],
                    kind=self.kind, params=params, grid=grid)


def _product(kind: str, params: dict, axes: dict[str, np.ndarray], exposure: Any) -> Plan:
    names = list(axes)
    _require_geometries({k: len(v) for k, v in axes.items()})
    idx = np.stack([g.ravel() for g in np.meshgrid(
        *[np.arange(len(axes[k])) for k in names], indexing="ij")], axis=1)
    val = {k: axes[k][idx[:, j]] for j, k in enumerate(names)}
    wi = spherical_to_direction(val["theta_i"], val["phi_i"])
    wo = spherical_to_direction(val["theta_o"], val["phi_o"])
    return Plan(wi, wo, exposure=exposure, kind=kind, params=params,
                grid={"axes": axes, "index": idx})


def grid(theta_i: Any, theta_o: Any, phi_o: Any, phi_i: Any = 0.0, *,
         exposure: Any = None) -> Plan:
    """The full product grid theta_i x phi_i x theta_o x phi_o (radians).

    θ in [0, π/2), φ in [0, 2π).  The default single φi = 0 is the usual
    isotropic campaign.  The dataset converts to a store table.

    Examples
    --------
    >>> p = grid(np.deg2rad([0, 30]), np.deg2rad([10, 20, 40]), np.deg2rad([0, 90, 180]))
    >>> len(p), sorted(p.grid["axes"])
    (18, ['phi_i', 'phi_o', 'theta_i', 'theta_o'])
    """
    axes = {
        "theta_i": _angles(theta_i, "theta_i", 0.0, HALF_PI),
        "phi_i": _angles(phi_i, "phi_i", 0.0, TWO_PI),
        "theta_o": _angles(theta_o, "theta_o", 0.0, HALF_PI),
        "phi_o": _angles(phi_o, "phi_o", 0.0, TWO_PI),
    }
    params = {k: v.tolist() for k, v in axes.items()}
    return _product("grid", params, axes, exposure)


def in_plane(theta_i: Any, theta_o: Any, *, exposure: Any = None) -> Plan:
    """In-plane scans: each θi (φi = 0) with each signed θo in (-π/2, π/2).

    θo >= 0 lies on the specular side (φo = π), θo < 0 on the source side
    (φo = 0).  The dataset converts to a table when the set of |θo| is the same
    on both sides (or only one side is scanned).
    """
    ti = _angles(theta_i, "theta_i", 0.0, HALF_PI)
    to = _angles(theta_o, "theta_o", -HALF_PI, HALF_PI)
    if to.min() <= -HALF_PI:
        raise BRDFValueError(f"theta_o must lie in (-pi/2, pi/2); got {to.min()!r}")
    _require_geometries({"theta_i": ti.size, "theta_o": to.size})
    ii, oo = np.meshgrid(np.arange(ti.size), np.arange(to.size), indexing="ij")
    t_i, t_o = ti[ii.ravel()], to[oo.ravel()]
    phi_o = np.where(t_o >= 0, np.pi, 0.0)
    wi = spherical_to_direction(t_i, 0.0)
    wo = spherical_to_direction(np.abs(t_o), phi_o)
    params = {"theta_i": ti.tolist(), "theta_o": to.tolist()}
    # a table needs the full product theta_i x |theta_o| x {sides}, each cell once; at
    # θo = 0 both sides are the same direction, so one sample there serves both cells
    side_o = np.where(to >= 0, np.pi, 0.0)
    mags, sides = np.unique(np.abs(to)), np.unique(side_o)
    cells = np.unique(np.stack([np.abs(to), side_o], axis=1), axis=0).shape[0]
    full = mags.size * sides.size
    pole = 1 if (mags[0] == 0.0 and sides.size == 2) else 0
    g = None
    if cells == to.size and to.size in (full, full - pole):
        idx = np.stack([ii.ravel(), np.zeros(t_i.size, np.int64),
                        np.searchsorted(mags, np.abs(t_o)), np.searchsorted(sides, phi_o)], 1)
        g = {"axes": {"theta_i": ti, "phi_i": np.zeros(1), "theta_o": mags, "phi_o": sides},
             "index": idx}
    return Plan(wi, wo, exposure=exposure, kind="in_plane", params=params, grid=g)


def _fibonacci_dirs(n: int, theta_max: float, measure: str) -> np.ndarray:
    k = np.arange(n) + 0.5
    u = k / n
    if measure == "solid_angle":
        z = 1.0 - u * (1.0 - np.cos(theta_max))
    else:  # projected solid angle: sin^2(theta) uniform
        z = np.sqrt(1.0 - u * np.sin(theta_max) ** 2)
    phi = wrap_angle(TWO_PI * k * (2.0 / (1.0 + np.sqrt(5.0))))
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def fibonacci(n_wi: int, n_wo: int, *, theta_max: float = np.deg2rad(80.0),
              measure: str = "solid_angle", exposure: Any = None) -> Plan:
    """Fibonacci-lattice directions: ``n_wi`` incident x ``n_wo`` outgoing.

    Parameters
    ----------
    n_wi, n_wo : int
        Points of each lattice (>= 1).
    theta_max : float
        Largest polar angle, in (0, π/2] radians (points sit at mid-cells: z > 0).
    measure : {"solid_angle", "projected"}
        Uniform in solid angle, or in projected solid angle (cos-weighted).
    """
    for name, v in (("n_wi", n_wi), ("n_wo", n_wo)):
        if not isinstance(v, (int, np.integer)) or v < 1:
            raise BRDFValueError(f"{name} must be an integer >= 1; got {v!r}")
    check_in_range(theta_max, "theta_max", 0.0, HALF_PI, lo_open=True)
    if measure not in ("solid_angle", "projected"):
        raise BRDFValueError(f"measure must be 'solid_angle' or 'projected'; got {measure!r}")
    _require_geometries({"n_wi": n_wi, "n_wo": n_wo})
    di, do = _fibonacci_dirs(int(n_wi), theta_max, measure), _fibonacci_dirs(int(n_wo),
                                                                              theta_max, measure)
    ii, oo = np.meshgrid(np.arange(n_wi), np.arange(n_wo), indexing="ij")
    params = {"n_wi": int(n_wi), "n_wo": int(n_wo), "theta_max": float(theta_max),
              "measure": measure}
    return Plan(di[ii.ravel()], do[oo.ravel()], exposure=exposure, kind="fibonacci",
                params=params)


def goniometer(arms: Any, *, limits: GoniometerLimits | None = None,
               exposure: Any = None) -> Plan:
    """A plan from 4-axis arm positions ``(rho, theta_s, theta_d, phi_d)`` (M, 4), radians.

    Every position is checked against ``limits`` (default
    :class:`GoniometerLimits`); an unreachable one raises.
    """
    arms = np.atleast_2d(as_float_array(arms, "arms"))
    if arms.ndim != 2 or arms.shape[1] != 4:
        raise BRDFValueError(
            f"arms must have shape (M, 4) = (rho, theta_s, theta_d, phi_d); got {arms.shape}"
        )
    if arms.shape[0] == 0:
        raise BRDFValueError("the plan is empty (0 arm positions)")
    limits = limits or GoniometerLimits()
    check_in_range(arms[:, 1], "theta_s", 0.0, HALF_PI, hi_open=True)
    check_in_range(arms[:, 2], "theta_d", 0.0, HALF_PI, hi_open=True)
    wi, wo = arms_to_directions(*arms.T)
    params = {"arms": arms.tolist(), "limits": limits.to_dict()}
    plan = Plan(wi, wo, exposure=exposure, kind="goniometer", params=params)
    return plan.within(limits, on_violation="raise")


def from_pairs(wi: Any, wo: Any, *, positions: Any = None, exposure: Any = None) -> Plan:
    """A plan from explicit direction pairs (N, 3) (and optional positions (N, 2))."""
    wi = np.atleast_2d(as_float_array(wi, "wi"))
    return Plan(wi, wo, positions=positions, exposure=exposure, kind="pairs",
                params={"n": int(wi.shape[0])})
