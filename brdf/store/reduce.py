"""Symmetry reductions of a table, each with the measured error of the reduction.

Kinds (in the order :func:`auto_reduce` tries them):

``spatially_uniform``
    drop x and y: the mean over the stored positions.
``grey``
    drop wavelength: the mean over the stored bands (unweighted).
``isotropic``
    full (θi, φi, θo, φo) -> (θi, θo, φd = φo - φi), averaging over φi;
    half/difference (θh, φh, θd, φd) -> (θh, θd, φd), averaging over φh.  The
    average uses periodic trapezoid weights of the stored azimuths (equal weights
    on a uniform grid); off-grid azimuths are interpolated along φo.
``bilateral``
    fold φd into [0, π]: the average of f(φd) and f(2π - φd), stored on the
    samples of φd that lie in [0, π] (isotropic sets only).
``reciprocal``
    replace f(wi, wo) by the average of f(wi, wo) and f(wo, wi) on the same grid
    (the swapped point is interpolated when it is not a stored sample).

Error of a reduction (the ``report``): with f the original's stored samples
(every grid point and band) and r the reduced table evaluated at the same
points,

- ``max_rel_error = max |r - f| / max |f|``
- ``rms_rel_error = sqrt(sum (r - f)^2 / sum f^2)``

(both 0 when f and r are identically 0; inf when f is 0 and r is not).  They
are normalised by the table's magnitude rather than divided point by point, so
samples where f = 0 do not make them blow up.
"""

from __future__ import annotations

import copy

import numpy as np

from .. import geometry as geo
from .._checks import as_float_array
from ..errors import BRDFValueError
from .axes import Axis
from .interp import axis_weights, gather
from .table import Table
from .tabulate import grid_coords

__all__ = ["REDUCTIONS", "reduce_table", "auto_reduce", "relative_errors", "DEFINITION"]

REDUCTIONS = ("spatially_uniform", "grey", "isotropic", "bilateral", "reciprocal")
DEFINITION = (
    "max_rel_error = max|r - f| / max|f|, rms_rel_error = sqrt(sum (r - f)^2 / "
    "sum f^2), over every stored sample f of the original and the reduced table r "
    "evaluated there"
)
_BLOCK = 1 << 16


def _point_axes(table: Table) -> tuple[Axis, ...]:
    """The axes other than a trailing wavelength or channel axis (its bands are channels)."""
    return table.axes[:-1] if table.names[-1] in ("wavelength", "channel") else table.axes


def _map_coords(c: dict, src: Table, dst: Table) -> dict:
    """Coordinates of ``src`` grid points in the axis set of ``dst``."""
    out = dict(c)
    if src.axis_set == "full" and dst.axis_set == "isotropic":
        out = {k: v for k, v in c.items() if k not in ("phi_i", "phi_o")}
        out["phi_d"] = geo.wrap_angle(c["phi_o"] - c["phi_i"])
    elif src.axis_set == "half_diff" and dst.axis_set == "half_diff_isotropic":
        out.pop("phi_h")
    elif src.axis_set != dst.axis_set:
        raise BRDFValueError(f"cannot map axis set {src.axis_set!r} to {dst.axis_set!r}")
    if dst.symmetry["bilateral"] and not src.symmetry["bilateral"]:
        out["phi_d"] = geo.fold_angle(out["phi_d"])
    return out


def _blocks(table: Table):
    """(coords, values (Nb, L)) of the stored samples, in blocks of grid points."""
    axes = _point_axes(table)
    npts = int(np.prod([len(a) for a in axes], dtype=np.int64))
    vals = np.asarray(table.values).reshape(npts, -1)
    for start in range(0, npts, _BLOCK):
        stop = min(npts, start + _BLOCK)
        yield start, stop, grid_coords(axes, np.arange(start, stop)), vals[start:stop]


def relative_errors(original: Table, reduced: Table) -> tuple[float, float]:
    """(max, RMS) relative error of ``reduced`` against ``original``'s stored samples.

    See the module docstring for the definition.
    """
    original = original.load()
    maxd = maxf = sumd2 = sumf2 = 0.0
    for _, _, c, f in _blocks(original):
        r = reduced._eval_coords(_map_coords(c, original, reduced))
        d = r - f
        maxd = max(maxd, float(np.max(np.abs(d))))
        maxf = max(maxf, float(np.max(np.abs(f))))
        sumd2 += float(np.sum(d * d))
        sumf2 += float(np.sum(np.asarray(f, dtype=np.float64) ** 2))
    if maxf == 0.0:
        return (0.0, 0.0) if maxd == 0.0 else (float("inf"), float("inf"))
    return maxd / maxf, float(np.sqrt(sumd2 / sumf2))


def _periodic_weights(axis: Axis) -> np.ndarray:
    """Trapezoid weights (sum 1) of periodic samples on [0, 2π)."""
    v = axis.values
    if v.size == 1:
        return np.ones(1)
    ext = np.concatenate(([v[-1] - geo.TWO_PI], v, [v[0] + geo.TWO_PI]))
    return 0.5 * (ext[2:] - ext[:-2]) / geo.TWO_PI


def _axis_interp(values: np.ndarray, k: int, axis: Axis, at: np.ndarray) -> np.ndarray:
    """``values`` interpolated along axis ``k`` at coordinates ``at`` (the one gather)."""
    moved = np.ascontiguousarray(np.moveaxis(values, k, 0))
    rest = moved.shape[1:]
    out = gather(moved, [axis_weights(axis, at)], int(np.prod(rest, dtype=np.int64)))
    return np.moveaxis(out.reshape((at.size,) + rest), 0, k)


def _new(table: Table, axes, values, sym=None) -> Table:
    values = np.ascontiguousarray(values, dtype=table.values.dtype)
    return Table(
        list(axes),
        values,
        table.quantity,
        copy.deepcopy(table.provenance),
        sym if sym is not None else table._sym,
    )


def _spatially_uniform(t: Table) -> Table:
    ks = tuple(k for k, n in enumerate(t.names) if n in ("x", "y"))
    if not ks:
        raise BRDFValueError("reduce('spatially_uniform') needs an x or y axis; the table has none")
    axes = [a for k, a in enumerate(t.axes) if k not in ks]
    return _new(t, axes, np.mean(np.asarray(t.values, dtype=np.float64), axis=ks))


def _grey(t: Table) -> Table:
    if t.names[-1] not in ("wavelength", "channel"):
        raise BRDFValueError(
            "reduce('grey') needs a wavelength or channel axis; the table is already grey")
    return _new(t, t.axes[:-1], np.mean(np.asarray(t.values, dtype=np.float64), axis=-1))


def _isotropic(t: Table) -> Table:
    a = np.asarray(t.values, dtype=np.float64)
    names = t.names
    for name in ("phi_i", "phi_o", "phi_h"):
        if name in names and not t.axis(name).periodic:
            raise BRDFValueError(
                f"reduce('isotropic') averages over whole azimuth circles; axis {name!r} "
                "is not periodic (a partial selection?)"
            )
    if t.axis_set == "half_diff":
        k = names.index("phi_h")
        w = _periodic_weights(t.axes[k])
        return _new(t, [x for j, x in enumerate(t.axes) if j != k], np.tensordot(a, w, ([k], [0])))
    if t.axis_set != "full":
        raise BRDFValueError(f"reduce('isotropic'): the table is already isotropic ({t.axis_set})")
    order = [names.index(n) for n in ("theta_i", "phi_i", "theta_o", "phi_o")]
    rest = [k for k in range(len(names)) if k not in order]
    a = np.transpose(a, order + rest)
    phi_i, phi_o = t.axis("phi_i"), t.axis("phi_o")
    phi_d = Axis("phi_d", phi_o.values, phi_o.units)
    acc = None
    for k, wk in enumerate(_periodic_weights(phi_i)):
        at = geo.wrap_angle(phi_i.values[k] + phi_d.values)
        part = wk * _axis_interp(a[:, k], 2, phi_o, at)  # (θi, θo, φd, rest...)
        acc = part if acc is None else acc + part
    axes = [t.axis("theta_i"), t.axis("theta_o"), phi_d] + [t.axes[k] for k in rest]
    return _new(t, axes, acc)


def _bilateral(t: Table) -> Table:
    if t.symmetry["bilateral"]:
        raise BRDFValueError("reduce('bilateral'): the table is already bilateral")
    if not t.symmetry["isotropic"]:
        raise BRDFValueError(
            "reduce('bilateral') needs an isotropic table (apply 'isotropic' "
            f"first); its axis set is {t.axis_set!r}"
        )
    k = t.names.index("phi_d")
    ax = t.axes[k]
    if not ax.periodic:
        raise BRDFValueError(
            "reduce('bilateral') folds a whole phi_d circle; the phi_d axis is not periodic "
            "(a partial selection?)"
        )
    keep = ax.values <= np.pi + 1e-12
    if not keep.any():
        raise BRDFValueError("reduce('bilateral'): phi_d has no sample in [0, π]")
    a = np.asarray(t.values, dtype=np.float64)
    mirror = _axis_interp(a, k, ax, geo.wrap_angle(geo.TWO_PI - ax.values[keep]))
    folded = 0.5 * (np.compress(keep, a, axis=k) + mirror)
    axes = list(t.axes)
    axes[k] = ax.replace(values=ax.values[keep], periodic=False)
    return _new(t, axes, folded, dict(t._sym, bilateral=True))


def _swap(c: dict, t: Table) -> dict:
    out = dict(c)
    bil = t.symmetry["bilateral"]
    if t.axis_set == "full":
        out.update(theta_i=c["theta_o"], phi_i=c["phi_o"], theta_o=c["theta_i"], phi_o=c["phi_i"])
    elif t.axis_set == "isotropic":
        out.update(theta_i=c["theta_o"], theta_o=c["theta_i"])
        out["phi_d"] = c["phi_d"] if bil else geo.wrap_angle(-c["phi_d"])
    else:
        pd = geo.wrap_angle(c["phi_d"] + np.pi)
        out["phi_d"] = geo.fold_angle(pd) if bil else pd
    return out


def _reciprocal(t: Table) -> Table:
    if t.symmetry["reciprocal"]:
        raise BRDFValueError("reduce('reciprocal'): the table is already reciprocal")
    t = t.load()
    out = np.empty(t.shape, dtype=np.float64)
    npts = int(np.prod([len(a) for a in _point_axes(t)], dtype=np.int64))
    flat = out.reshape(npts, -1)
    for start, stop, c, f in _blocks(t):
        flat[start:stop] = 0.5 * (f + t._eval_coords(_swap(c, t)))
    return _new(t, t.axes, out, dict(t._sym, reciprocal=True))


_APPLY = {
    "spatially_uniform": _spatially_uniform,
    "grey": _grey,
    "isotropic": _isotropic,
    "bilateral": _bilateral,
    "reciprocal": _reciprocal,
}


def _applicable(t: Table, kind: str) -> str | None:
    """None if ``kind`` applies to ``t``, else the reason it does not."""
    s = t.symmetry
    if kind == "spatially_uniform" and s["spatially_uniform"]:
        return "no x or y axis"
    if kind == "grey" and s["grey"]:
        return "no wavelength or channel axis"
    if kind == "isotropic" and s["isotropic"]:
        return "already isotropic"
    if kind == "isotropic" and any(
        a.name in ("phi_i", "phi_o", "phi_h") and not a.periodic for a in t.axes
    ):
        return "an azimuth axis is not periodic"
    if (
        kind == "bilateral"
        and s["isotropic"]
        and not t.axis("phi_d").periodic
        and not s["bilateral"]
    ):
        return "phi_d is not periodic"
    if kind == "bilateral":
        if s["bilateral"]:
            return "already bilateral"
        if not s["isotropic"]:
            return "needs an isotropic table"
    if kind == "reciprocal" and s["reciprocal"]:
        return "already reciprocal"
    return None


def _record(t: Table, steps: list) -> None:
    t.provenance["reductions"] = list(t.provenance.get("reductions", [])) + steps


def reduce_table(table: Table, kind: str):
    """Apply one symmetry reduction.

    Parameters
    ----------
    table : Table
    kind : {"isotropic", "bilateral", "reciprocal", "spatially_uniform", "grey"}

    Returns
    -------
    reduced : Table
        In memory; it still answers full ``eval(wi, wo, wavelength, x, y)`` queries.
    report : dict
        ``kinds`` ([kind]), ``max_rel_error``, ``rms_rel_error`` (see the module
        docstring), ``shape_before``, ``shape_after``, ``definition``.

    Raises
    ------
    BRDFValueError
        Unknown kind, or a reduction that does not apply (e.g. grey on a grey table).

    Examples
    --------
    >>> import numpy as np
    >>> from brdf.store import Axis, Table
    >>> axes = [Axis("theta_i", [0, 1]), Axis("theta_o", [0, 1]),
    ...         Axis("phi_d", np.linspace(0, 2 * np.pi, 4, endpoint=False)),
    ...         Axis("wavelength", [400, 700])]
    >>> red, rep = Table(axes, np.ones((2, 2, 4, 2))).reduce("grey")
    >>> red.shape, rep["max_rel_error"]
    ((2, 2, 4), 0.0)
    """
    if kind not in _APPLY:
        raise BRDFValueError(f"kind must be one of {REDUCTIONS}; got {kind!r}")
    source = table.load()
    reduced = _APPLY[kind](source)
    mx, rms = relative_errors(source, reduced)
    step = {"kind": kind, "max_rel_error": mx, "rms_rel_error": rms, "shape": list(reduced.shape)}
    _record(reduced, [step])
    report = {
        "kinds": [kind],
        "steps": [step],
        "max_rel_error": mx,
        "rms_rel_error": rms,
        "shape_before": list(table.shape),
        "shape_after": list(reduced.shape),
        "definition": DEFINITION,
    }
    return reduced, report


def auto_reduce(table: Table, tol: float):
    """Apply, in the order of :data:`REDUCTIONS`, every reduction that keeps the error <= tol.

    A reduction is kept when the ``max_rel_error`` of the accumulated result
    against the ORIGINAL table's stored samples is <= ``tol``; the errors
    therefore never add up past ``tol``.

    Parameters
    ----------
    table : Table
    tol : float
        Maximum relative error (>= 0), as defined in the module docstring.

    Returns
    -------
    reduced : Table
    report : dict
        ``kinds`` (applied, in order), ``steps`` (each applied kind with the
        cumulative errors after it), ``skipped`` (kind, reason and, when it was
        tried, its errors), ``max_rel_error`` / ``rms_rel_error`` of the result,
        ``tol``, ``shape_before``, ``shape_after``, ``definition``.
    """
    tol = float(as_float_array(tol, "tol"))
    if tol < 0:
        raise BRDFValueError(f"tol must be >= 0; got {tol!r}")
    source = table.load()
    current = source
    steps, skipped = [], []
    mx = rms = 0.0
    for kind in REDUCTIONS:
        reason = _applicable(current, kind)
        if reason is not None:
            skipped.append({"kind": kind, "reason": reason})
            continue
        candidate = _APPLY[kind](current)
        cmx, crms = relative_errors(source, candidate)
        if cmx <= tol:
            current, mx, rms = candidate, cmx, crms
            steps.append(
                {
                    "kind": kind,
                    "max_rel_error": cmx,
                    "rms_rel_error": crms,
                    "shape": list(candidate.shape),
                }
            )
        else:
            skipped.append(
                {
                    "kind": kind,
                    "reason": f"max_rel_error {cmx:.3g} > tol {tol:g}",
                    "max_rel_error": cmx,
                    "rms_rel_error": crms,
                }
            )
    if current is source:
        current = _new(source, source.axes, np.asarray(source.values))
    _record(current, steps)
    report = {
        "kinds": [s["kind"] for s in steps],
        "steps": steps,
        "skipped": skipped,
        "max_rel_error": mx,
        "rms_rel_error": rms,
        "tol": tol,
        "shape_before": list(table.shape),
        "shape_after": list(current.shape),
        "definition": DEFINITION,
    }
    return current, report
