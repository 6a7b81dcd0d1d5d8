"""In-plane lobe plots: f_r in the plane of incidence, cartesian (log) and polar.

The plane of incidence is the x-z plane of the local frame: ``wi = (sin θi, 0, cos θi)``
(φi = 0) and ``wo = (-sin t, 0, cos t)`` for a *signed* outgoing angle t in (-90°, 90°):
t > 0 is the forward (specular) side, φd = π, with the mirror direction at t = θi;
t < 0 the back-scattering side, φd = 0, with the retro-reflection direction at t = -θi.
Values are f_r in sr^-1 (no cosine).  Values <= 0 (RGB data hold some out-of-gamut
negatives) cannot be drawn on a log axis and are left out; the figure says how many.

The y-axis (and the polar radius) spans the *measured* data: the first material that is
measured (not an analytic model nor a fit of one), or every material if none is.  A fit
with a sharper peak than the data (GGX alpha = 0.0006 peaks at 1e5 sr^-1 over data near
0.25) would otherwise set the axis and squash the data to the bottom decade; its curve is
clipped at the top of the axis instead, and the legend and title say so with its peak.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._checks import as_float_array
from ..errors import BRDFValueError
from .channels import Basis, basis_for, channel_values

__all__ = ["InPlane", "in_plane", "lobe_figure", "check_incidences", "THETA_O_MAX_DEG"]

#: outgoing angles stop short of the horizon (cos θo -> 0 divides measured f_r cos θo)
THETA_O_MAX_DEG = 89.0
_LINESTYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1)), (0, (1, 3)))


@dataclass
class InPlane:
    """In-plane samples: ``values[k]`` is (n_incidences, n_theta_o, C) for material k."""

    theta_i: np.ndarray  # (I,) rad
    theta_o: np.ndarray  # (T,) rad, signed (> 0: forward side)
    basis: Basis
    names: list
    values: list = field(repr=False)
    grey: list = field(default_factory=list)  # per material: one value on every channel
    measured: list = field(default_factory=list)  # per material: measured data (not a model)


def check_incidences(theta_i, what: str = "theta_i", degrees: bool = False) -> np.ndarray:
    """A 1-D array of incidence angles in [0, 90°), or one clear error."""
    t = np.atleast_1d(as_float_array(theta_i, what))
    top = 90.0 if degrees else np.pi / 2
    unit = "degrees" if degrees else "radians"
    if t.ndim != 1 or t.size < 1 or np.any(t < 0) or np.any(t >= top):
        raise BRDFValueError(
            f"{what} must be incidence angles in [0, {top:g}) {unit}; got {t.tolist()}")
    return t


def in_plane(materials, theta_i, *, names=None, bands=None, n_theta_o: int = 179) -> InPlane:
    """f_r of each material in the plane of incidence, at each incidence.

    Parameters
    ----------
    materials : sequence of materials
        The first one (the measured material) fixes the basis
        (:func:`brdf.plots.channels.basis_for`).
    theta_i : array_like (I,)
        Incidence angles, radians, in [0, π/2).
    names : sequence of str, optional
    bands : sequence of float, optional
        Wavelengths (nm) to plot instead of the measured material's channels.
    n_theta_o : int
        Outgoing samples over (-89°, 89°).

    Returns
    -------
    InPlane
    """
    th_i = check_incidences(theta_i)
    if int(n_theta_o) < 3:
        raise BRDFValueError(f"n_theta_o must be >= 3; got {n_theta_o!r}")
    materials = list(materials)
    if not materials:
        raise BRDFValueError("materials must name at least one material")
    names = list(names) if names is not None else [f"material {k}" for k in range(len(materials))]
    basis = basis_for(materials[0], bands)
    t = np.radians(np.linspace(-THETA_O_MAX_DEG, THETA_O_MAX_DEG, int(n_theta_o)))
    wo = np.stack([-np.sin(t), np.zeros_like(t), np.cos(t)], axis=-1)
    wi = np.stack([np.sin(th_i), np.zeros_like(th_i), np.cos(th_i)], axis=-1)
    wi_all = np.repeat(wi, t.size, axis=0)
    wo_all = np.tile(wo, (th_i.size, 1))
    values = [channel_values(m, wi_all, wo_all, basis).reshape(th_i.size, t.size, -1)
              for m in materials]
    from ..materials import traits_of

    grey = [traits_of(m).colour == "grey" for m in materials]
    return InPlane(th_i, t, basis, names, values, grey, [_is_measured(m) for m in materials])


def _is_measured(material) -> bool:
    """Measured data: neither an analytic model nor a fitted one (which carries ``model``)."""
    from ..models import Model

    return not (isinstance(material, Model) or isinstance(getattr(material, "model", None), Model))


def _axis_source(data: InPlane) -> int | None:
    """Index of the material whose values set the axis: the first measured one, else None."""
    return next((k for k, m in enumerate(data.measured) if m), None)


def _positive(v: np.ndarray) -> np.ndarray:
    return np.where(v > 0, v, np.nan)


def _decade_range(data: InPlane) -> tuple[float, float]:
    """Whole decades spanning the measured material's values (every material's if none is)."""
    src = _axis_source(data)
    chosen = data.values if src is None else [data.values[src]]
    v = np.concatenate([x.ravel() for x in chosen])
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return 1e-3, 1.0
    hi = 10 ** np.ceil(np.log10(v.max()))
    lo = max(10 ** np.floor(np.log10(v.min())), hi * 1e-4)  # at most 4 decades
    if lo >= hi:  # every value the same power of ten
        lo = hi / 10.0
    return float(lo), float(hi)


def lobe_figure(data: InPlane, title: str | None = None):
    """A matplotlib Figure: per incidence, a log-scale in-plane plot over a polar plot.

    The polar panels draw log10 f_r as the radius (decades above the lowest one shown),
    the surface normal up, the forward side to the right.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    n = data.theta_i.size
    fig = Figure(figsize=(4.3 * n + 0.6, 7.6), layout="constrained")
    lo, hi = _decade_range(data)
    deg_o = np.degrees(data.theta_o)
    hidden = sum(int(np.sum(~(v > 0))) for v in data.values)
    # per material: its peak where it rises above the axis (it is drawn clipped there)
    peaks = [float(np.nanmax(v)) if np.any(v > hi) else None for v in data.values]
    for j, ti in enumerate(data.theta_i):
        ax = fig.add_subplot(2, n, j + 1)
        pax = fig.add_subplot(2, n, n + j + 1, projection="polar")
        ti_deg = float(np.degrees(ti))
        for k, vals in enumerate(data.values):
            ls = _LINESTYLES[k % len(_LINESTYLES)]
            lw = 2.0 if k == 0 else 1.4
            one = k < len(data.grey) and data.grey[k]
            colours = ("0.3",) if one else data.basis.colours
            for c, colour in enumerate(colours):
                y = np.minimum(_positive(vals[j, :, c]), hi)
                ax.plot(deg_o, y, color=colour, ls=ls, lw=lw)
                r = np.log10(np.clip(y, lo, hi)) - np.log10(lo)
                pax.plot(data.theta_o, r, color=colour, ls=ls, lw=lw)
        ax.set_yscale("log")
        ax.set_ylim(lo, hi)
        ax.set_xlim(-90, 90)
        ax.set_xticks(np.arange(-90, 91, 30))
        ax.axvline(ti_deg, color="0.6", lw=0.8, ls=":")
        right = ti_deg < 60
        ax.text(ti_deg, hi, " mirror " if right else "mirror ", color="0.4", fontsize=8,
                va="top", ha="left" if right else "right")
        ax.set_xlabel("signed θo (deg): < 0 back side (φd = 0), > 0 forward (φd = π)",
                      fontsize=8)
        if j == 0:
            ax.set_ylabel("f_r (sr⁻¹, log scale)")
        ax.set_title(f"θi = {ti_deg:g}°")
        ax.grid(True, which="both", alpha=0.25)
        decades = int(round(np.log10(hi / lo)))
        pax.set_theta_zero_location("N")
        pax.set_theta_direction(-1)
        pax.set_thetamin(-90)
        pax.set_thetamax(90)
        pax.set_rlim(0, decades)
        pax.set_rticks(range(1, decades + 1))
        pax.set_yticklabels([f"1e{int(np.log10(lo)) + d}" for d in range(1, decades + 1)],
                            fontsize=7)
        pax.annotate("", xy=(0, 0), xytext=(-ti, decades),
                     arrowprops={"arrowstyle": "->", "color": "0.4", "lw": 1.0})
        pax.set_xlabel(f"polar, θi = {ti_deg:g}°: radius f_r (sr⁻¹, log), normal up",
                       fontsize=8, labelpad=-30)
    handles = [Line2D([], [], color="k", ls=_LINESTYLES[k % len(_LINESTYLES)],
                      lw=2.0 if k == 0 else 1.4,
                      label=name + (" (grey: one line)" if k < len(data.grey) and data.grey[k]
                                    and data.basis.kind != "grey" else "")
                      + (f" (clipped at {hi:.0e}; peak {peaks[k]:.2g} sr⁻¹)"
                         if peaks[k] is not None else ""))
               for k, name in enumerate(data.names)]
    handles += [Line2D([], [], color=c, lw=4, label=lab)
                for lab, c in zip(data.basis.labels, data.basis.colours, strict=True)
                if data.basis.kind != "grey"]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 6),
               fontsize=9, frameon=False)
    head = title or "In-plane f_r: " + " vs ".join(data.names)
    src = _axis_source(data)
    clipped = [n for n, p in zip(data.names, peaks, strict=True) if p is not None]
    note = f"{data.basis.description}" + (
        f"; {hidden} value(s) <= 0 not drawn (log axis)" if hidden else "") + (
        f"; axis from {data.names[src]}; clipped above {hi:.0e} sr⁻¹: " + ", ".join(clipped)
        if clipped and src is not None else "")
    fig.suptitle(f"{head}\n{note}", fontsize=11)
    return fig
