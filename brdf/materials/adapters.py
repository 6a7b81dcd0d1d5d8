"""Store tables and fit results seen through the material contract.

:class:`TableMaterial` gives a :class:`brdf.store.Table` (spectral, grey or RGB channel
table, lazily opened or in memory) the contract's ``eval(wi, wo, wavelength, x, y)``
(wavelength: the (L,) grid the caller wants; the table's own ``eval`` takes one
wavelength per query) and its plan hook :meth:`~TableMaterial.narrowed`.
:class:`FittedMaterial` is the material a least-squares fit found: the fitted model
evaluated on the fit's bands (or RGB channels), then carried to any wavelengths by
:func:`brdf.materials.bands.at_wavelengths`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._checks import as_directions
from ..errors import BRDFValueError
from ..traits import Traits
from .bands import at_wavelengths

__all__ = ["TableMaterial", "FittedMaterial", "pairs"]


def pairs(wi, wo) -> tuple[np.ndarray, np.ndarray, tuple]:
    """Validated (N, 3) direction arrays and the leading shape they broadcast to."""
    wi = as_directions(wi, "wi")
    wo = as_directions(wo, "wo")
    try:
        lead = np.broadcast_shapes(wi.shape[:-1], wo.shape[:-1])
    except ValueError:
        raise BRDFValueError(
            f"wi and wo must broadcast; got shapes {wi.shape} and {wo.shape}") from None
    wi = np.broadcast_to(wi, lead + (3,)).reshape(-1, 3)
    wo = np.broadcast_to(wo, lead + (3,)).reshape(-1, 3)
    return wi, wo, lead


def _to_fr(quantity: str, f: np.ndarray, wo: np.ndarray) -> np.ndarray:
    """A stored quantity as f_r (sr^-1, no cosine); 0 where cos θo <= 0."""
    if quantity == "brdf_cos":  # f_r cos θo (Mitsuba's eval)
        cos_o = wo[:, 2]
        scale = np.where(cos_o > 0.0, 1.0 / np.where(cos_o > 0.0, cos_o, 1.0), 0.0)
        return f * (scale[:, None] if f.ndim == 2 else scale)
    if quantity == "reflectance_factor":
        return f / np.pi
    return f


class TableMaterial:
    """A store table as a material (see the module docstring).

    Parameters
    ----------
    table : brdf.store.Table
    name : str, optional
        How reports name it (default: its file name or ``"table"``).
    """

    def __init__(self, table, name: str | None = None) -> None:
        self.table = table
        self.name = name or "table"
        self._traits = table.traits

    @property
    def traits(self) -> Traits:
        return self._traits

    def __repr__(self) -> str:
        return f"TableMaterial({self.table!r})"

    def eval(self, wi, wo, wavelength=None, x=None, y=None) -> np.ndarray:
        """f_r (sr^-1): native bands when ``wavelength`` is None, else (..., L)."""
        wi, wo, lead = pairs(wi, wo)
        kw = {}
        if self._traits.spatially_varying:
            if x is None or y is None:
                raise BRDFValueError(
                    "x and y are required: this table varies over the surface (x, y axes)")
            kw = {"x": np.broadcast_to(x, lead).reshape(-1),
                  "y": np.broadcast_to(y, lead).reshape(-1)}
        f = _to_fr(self.table.quantity, np.asarray(self.table.eval(wi, wo, **kw), float), wo)
        if wavelength is not None:
            f = at_wavelengths(f, self._traits, wavelength, owner=self)
        return f.reshape(lead + f.shape[1:])

    def narrowed(self, wavelengths: np.ndarray, incident, iso_tol: float = 1e-9):
        """(material, notes): the table cut to what a scene queries (the render plan).

        ``table.sel`` to the kept wavelengths (spectral tables) and incident angles, so a
        lazily opened file reads only those chunks; a full (θi, φi, θo, φo) table whose
        isotropic reduction is exact to ``iso_tol`` is queried in its reduced form.
        """
        t = self.table
        axes = {a.name: a for a in t.axes}
        ranges, notes = {}, []
        if "wavelength" in axes and wavelengths.size:
            wl = np.asarray(axes["wavelength"].values, dtype=float)
            lo, hi = _bracket(wl, float(wavelengths.min()), float(wavelengths.max()))
            if lo > wl[0] or hi < wl[-1]:
                ranges["wavelength"] = (lo, hi)
        if "theta_i" in axes and incident is not None:
            th = np.asarray(axes["theta_i"].values, dtype=float)
            lo, hi = _bracket(th, *incident)
            if lo > th[0] or hi < th[-1]:
                ranges["theta_i"] = (lo, hi)
        out = t
        if ranges:
            out = t.sel(**ranges)
            after = {a.name: a for a in out.axes}
            for k, (lo, hi) in ranges.items():
                unit = "nm" if k == "wavelength" else "rad"
                notes.append({"what": "store slice", "axis": k,
                              "kept": f"{len(after[k].values)} of {len(axes[k].values)} "
                                      f"samples ({lo:.6g}-{hi:.6g} {unit})",
                              "why": "the scene queries only this range"})
        if "phi_i" in axes:
            reduced, rep = out.reduce("isotropic")
            if rep["max_rel_error"] <= iso_tol:
                notes.append({"what": "store dimension", "axis": "phi_i",
                              "kept": f"isotropic form {rep['shape_after']} of "
                                      f"{rep['shape_before']}",
                              "why": f"the table is isotropic (measured max rel. error "
                                     f"{rep['max_rel_error']:.3g} <= {iso_tol:g})"})
                out = reduced
        return (self if out is t else TableMaterial(out, self.name)), notes

    def to_dict(self) -> dict:
        d = {"type": "table", "name": self.name, "axes": [a.to_dict() for a in self.table.axes],
             "quantity": self.table.quantity}
        return d


def _bracket(values: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """The stored samples that bracket [lo, hi] (so interpolation inside is unchanged)."""
    i = int(np.clip(np.searchsorted(values, lo, side="right") - 1, 0, values.size - 1))
    j = int(np.clip(np.searchsorted(values, hi, side="left"), 0, values.size - 1))
    return float(values[i]), float(values[j])


class FittedMaterial:
    """The material of a least-squares fit: its model on the fit's bands or channels.

    Parameters
    ----------
    model : brdf.models.Model
        The fitted model; per-band parameters are arrays over ``bands``.
    wavelengths : array_like, optional
        The fit's bands (nm) for a spectral fit.
    channels : sequence of str, optional
        The RGB channels of an RGB fit (then ``colour_space`` names their space).
    colour_space : str, optional
    name : str, optional
    """

    def __init__(self, model, wavelengths=None, channels=(), colour_space=None,
                 name: str | None = None, source: Any = None) -> None:
        from .rgb import CHANNEL_WAVELENGTHS, DEFAULT_SPACE

        self.model = model
        self.name = name or getattr(model, "name", "fit")
        self.source = source
        channels = tuple(channels or ())
        if channels:
            if len(channels) != 3:
                raise BRDFValueError(f"an RGB fit has 3 channels; got {channels}")
            self._native = np.asarray(CHANNEL_WAVELENGTHS, dtype=float)
            self._traits = Traits(colour="rgb", channels=channels,
                                  colour_space=colour_space or DEFAULT_SPACE,
                                  isotropic=model.traits.isotropic, lobes=model.traits.lobes)
        elif wavelengths is not None:
            self._native = np.asarray(wavelengths, dtype=float).reshape(-1)
            self._traits = Traits(colour="spectral",
                                  wavelengths=tuple(float(v) for v in self._native),
                                  isotropic=model.traits.isotropic, lobes=model.traits.lobes)
        else:
            self._native = None
            self._traits = model.traits
            if self._traits.colour != "grey":
                raise BRDFValueError("a fit without bands must have a grey model")

    @property
    def traits(self) -> Traits:
        return self._traits

    def __repr__(self) -> str:
        return f"FittedMaterial({self.model!r}, {self._traits.colour})"

    def eval(self, wi, wo, wavelength=None, x=None, y=None) -> np.ndarray:
        """f_r (sr^-1): on the fit's bands/channels when ``wavelength`` is None."""
        wi, wo, lead = pairs(wi, wo)
        f = self.model.eval(wi, wo, self._native)
        if wavelength is not None:
            f = at_wavelengths(f, self._traits, wavelength, owner=self)
        return f.reshape(lead + f.shape[1:])

    def to_dict(self) -> dict:
        return {"type": "fit", "name": self.name, "model": self.model.to_dict(),
                **({"wavelengths": self._native.tolist()} if self._traits.is_spectral else {}),
                **({"channels": list(self._traits.channels),
                    "colour_space": self._traits.colour_space} if self._traits.is_rgb else {})}
