"""Text specifications of plans, wavelength lists and noise (for the CLI and scripts).

Angles in text specs are **degrees** (the API is radians).  Lists are written
``0,30,60`` or as inclusive ranges ``start:stop:step`` (``-80:80:5``).

=============  ======================================================  ==================
plan kind      parameters (defaults)                                   constructor
=============  ======================================================  ==================
``grid``       theta_i (0:60:15), theta_o (0:80:10), phi_o             :func:`plans.grid`
               (0:330:30), phi_i (0)
``inplane``    theta_i (0,30,60), theta_o (-80:80:5)                   :func:`plans.in_plane`
``fibonacci``  n_wi (8), n_wo (128), theta_max (80), measure            :func:`plans.fibonacci`
               (solid_angle)
``goniometer`` file: CSV of rho, theta_s, theta_d, phi_d (degrees)     :func:`plans.goniometer`
``pairs``      file: CSV of theta_i, phi_i, theta_o, phi_o (degrees)   :func:`plans.from_pairs`
=============  ======================================================  ==================

Every kind also takes ``exposure`` (s, or ``auto``) and ``x``/``y`` spot lists
(an SVBRDF campaign over their product, normalised sample coordinates).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._budget import require_memory
from .._checks import check_in_range
from .._paths import require_file
from ..errors import BRDFValueError
from . import plans
from .noise import NoiseModel

__all__ = ["parse_list", "parse_value", "parse_pairs", "plan_from_spec", "noise_from_spec",
           "wavelengths_from_spec", "PLAN_KINDS"]

PLAN_KINDS = ("grid", "inplane", "fibonacci", "goniometer", "pairs")
_DEFAULTS = {
    "grid": {"theta_i": "0:60:15", "theta_o": "0:80:10", "phi_o": "0:330:30", "phi_i": "0"},
    "inplane": {"theta_i": "0,30,60", "theta_o": "-80:80:5"},
    "fibonacci": {"n_wi": "8", "n_wo": "128", "theta_max": "80", "measure": "solid_angle"},
    "goniometer": {},
    "pairs": {},
}


def parse_list(text: str, name: str) -> np.ndarray:
    """``"0,30,60"`` or ``"start:stop:step"`` (inclusive) -> float array."""
    text = str(text).strip()
    shown = repr(text) if len(text) <= 60 else repr(text[:57] + "...")
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if (len(parts) != 3 or not all(np.isfinite(parts)) or parts[2] == 0
                    or (parts[1] - parts[0]) / parts[2] < 0):
                raise ValueError
            start, stop, step = parts
            count = np.floor((stop - start) / step + 1e-9) + 1
            require_memory(8.0 * count, name, f"{text} ({count:.4g} values)")
            return start + step * np.arange(int(count))
        out = np.array([float(p) for p in text.split(",") if p.strip()])
        if not np.all(np.isfinite(out)):
            raise ValueError
        return out
    except ValueError as exc:
        if isinstance(exc, BRDFValueError):
            raise
        raise BRDFValueError(
            f"{name} must be a list 'a,b,c' of finite numbers or a range 'start:stop:step' "
            f"(step towards stop); got {shown}"
        ) from None


def parse_value(text: str) -> Any:
    """``k=v`` values: float, comma list of floats, true/false, or the string itself."""
    t = text.strip()
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return float(t)
    except ValueError:
        pass
    if "," in t:
        try:
            return [float(p) for p in t.split(",")]
        except ValueError:
            pass
    return t


def parse_pairs(items: list[str] | None, what: str) -> dict[str, str]:
    """``["k=v", ...]`` -> ``{k: v}``; a clear error for a missing ``=``."""
    out: dict[str, str] = {}
    for item in items or []:
        if "=" not in item:
            raise BRDFValueError(f"{what} must be written key=value; got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _csv(path: str, columns: int, name: str) -> np.ndarray:
    p = Path(require_file(path, f"{name} file"))
    try:
        arr = np.loadtxt(p, delimiter=",", ndmin=2, comments="#")
    except (ValueError, UnicodeDecodeError):
        # numpy's message quotes the offending field: never echo the file's content
        raise BRDFValueError(f"{name} file {path!r} is not a numeric CSV of {columns} "
                             "columns (comma-separated numbers, '#' comments)") from None
    except OSError as exc:
        raise BRDFValueError(f"{name} file {path!r} cannot be read ({exc.strerror})") from None
    if arr.size and not np.all(np.isfinite(arr)):
        raise BRDFValueError(f"{name} file {path!r} holds NaN or infinite values")
    if arr.shape[1] != columns:
        raise BRDFValueError(f"{name} file {path!r} needs {columns} columns; got {arr.shape[1]}")
    return arr


def plan_from_spec(kind: str, params: Mapping[str, str] | None = None) -> plans.Plan:
    """A :class:`~brdf.measure.plans.Plan` from a kind and text parameters (degrees).

    Raises
    ------
    BRDFValueError
        Unknown kind or parameter, unparsable values, a bad plan.
    """
    kind = kind.lower().replace("-", "").replace("_", "")
    if kind not in PLAN_KINDS:
        raise BRDFValueError(f"plan must be one of {PLAN_KINDS}; got {kind!r}")
    given = dict(params or {})
    exposure = given.pop("exposure", "auto")
    xs, ys = given.pop("x", None), given.pop("y", None)
    allowed = set(_DEFAULTS[kind]) | ({"file"} if kind in ("goniometer", "pairs") else set())
    unknown = sorted(set(given) - allowed)
    if unknown:
        raise BRDFValueError(f"plan {kind!r} has no parameter {unknown[0]!r}; it takes "
                             f"{sorted(allowed | {'exposure', 'x', 'y'})}")
    p = {**_DEFAULTS[kind], **given}
    t = None if str(exposure).lower() == "auto" else float(parse_value(exposure))

    def rad(k: str) -> np.ndarray:
        deg = parse_list(p[k], k)
        if k.startswith("phi"):
            check_in_range(deg, f"{k} (degrees)", 0.0, 360.0, hi_open=True)
        elif kind == "inplane" and k == "theta_o":
            check_in_range(deg, f"{k} (degrees)", -90.0, 90.0, lo_open=True, hi_open=True)
        else:
            check_in_range(deg, f"{k} (degrees)", 0.0, 90.0, hi_open=True)
        return np.deg2rad(deg)

    if kind == "grid":
        plan = plans.grid(rad("theta_i"), rad("theta_o"), rad("phi_o"), rad("phi_i"),
                          exposure=t)
    elif kind == "inplane":
        plan = plans.in_plane(rad("theta_i"), rad("theta_o"), exposure=t)
    elif kind == "fibonacci":
        plan = plans.fibonacci(int(float(p["n_wi"])), int(float(p["n_wo"])),
                               theta_max=float(np.deg2rad(float(p["theta_max"]))),
                               measure=p["measure"], exposure=t)
    else:
        if "file" not in p:
            raise BRDFValueError(f"plan {kind!r} needs file=PATH (a CSV in degrees)")
        a = np.deg2rad(_csv(p["file"], 4, f"plan {kind}"))
        if kind == "goniometer":
            plan = plans.goniometer(a, exposure=t)
        else:
            from ..geometry import angles_to_directions

            wi, wo = angles_to_directions(*a.T)
            plan = plans.from_pairs(wi, wo, exposure=t)
    if xs is not None or ys is not None:
        plan = plan.at_positions(parse_list(xs or "0.5", "x"), parse_list(ys or "0.5", "y"))
    return plan


def wavelengths_from_spec(text: str | None, what: str = "wavelengths") -> np.ndarray | None:
    """``"400:700:10"`` / ``"450,550"`` -> array; ``"none"``/``"broadband"`` -> None.

    ``what`` names the argument in errors (``"--wavelengths"`` on the command line).
    """
    if text is None or str(text).lower() in ("none", "broadband", "grey", "gray"):
        return None
    return parse_list(text, what)


def noise_from_spec(text: str | None) -> NoiseModel:
    """``"default"``, ``"none"`` or overrides ``"read_noise=4,frames=8"`` of the default."""
    if text is None or text.lower() == "default":
        return NoiseModel()
    if text.lower() == "none":
        return NoiseModel.none()
    kw: dict[str, Any] = {}
    fields = NoiseModel.__dataclass_fields__
    for item in text.split(","):
        if "=" not in item:
            raise BRDFValueError(f"noise must be 'none', 'default' or key=value,...; got {text!r}")
        k, v = (s.strip() for s in item.split("=", 1))
        if k not in fields:
            raise BRDFValueError(f"noise has no setting {k!r}; settings: {sorted(fields)}")
        val = parse_value(v)
        default = fields[k].default
        if isinstance(default, bool):
            val = bool(val)
        elif isinstance(default, int) and isinstance(val, float) and val.is_integer():
            val = int(val)
        kw[k] = val
    return NoiseModel(**kw)
