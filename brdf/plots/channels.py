"""What a lobe plot draws per line: RGB channels, spectral bands or one grey value.

The *basis* of a plot follows the first (measured) material unless bands are asked for:

- an RGB material: its linear sRGB channels R, G, B (each drawn in its colour);
- a spectral material: f_r at chosen wavelengths (``bands``, nm; default 450, 550, 650);
- a grey material: one line, f_r itself.

Every other material is carried into that basis by the contract alone
(``material.eval`` and ``material.traits``): with bands, ``eval(wi, wo, wavelength=bands)``
(RGB upsampled, Mallett-Yuksel 2019); in RGB, an RGB material's own channels (converted to
linear sRGB when it declares another space), a grey one's value on all three, a spectral
one's colour under D65 (XYZ of f_r(λ) with the D65 weights, relative white Y = 1, then
linear sRGB): the inverse of the upsampling, so an RGB material upsampled and brought back
gives its own channels (to ~2e-4); in grey, the luminance Y under D65.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BRDFValueError
from ..materials import traits_of

__all__ = ["Basis", "basis_for", "channel_values", "DEFAULT_BANDS"]

DEFAULT_BANDS = (450.0, 550.0, 650.0)
#: the grid (nm) on which a spectral material is brought to RGB / Y under D65
_D65_GRID = np.arange(380.0, 781.0, 5.0)
_RGB_COLOURS = {"R": "#d62728", "G": "#2ca02c", "B": "#1f77b4"}


@dataclass(frozen=True)
class Basis:
    """The lines of a lobe plot: ``kind`` ("rgb", "bands", "grey"), labels and colours."""

    kind: str
    labels: tuple[str, ...]
    colours: tuple[str, ...]
    bands: tuple[float, ...] = ()

    @property
    def description(self) -> str:
        if self.kind == "rgb":
            return "linear sRGB channels"
        if self.kind == "bands":
            return "bands " + ", ".join(f"{b:g}" for b in self.bands) + " nm"
        return "grey"


def _wavelength_colour(nm: float) -> str:
    """A readable display colour for a wavelength (its chromaticity, darkened)."""
    import colour

    xyz = colour.wavelength_to_XYZ(float(np.clip(nm, 380.0, 780.0)))
    rgb = np.clip(colour.XYZ_to_sRGB(xyz / max(float(xyz[1]), 1e-6)), 0.0, None)
    rgb = 0.85 * rgb / max(float(rgb.max()), 1e-9)
    return "#{:02x}{:02x}{:02x}".format(*(int(round(255 * c)) for c in rgb))


def basis_for(material, bands=None) -> Basis:
    """The plot basis for ``material`` (see the module docstring).

    Parameters
    ----------
    material : material
        The reference (measured) material.
    bands : sequence of float, optional
        Wavelengths (nm): plot bands whatever the material.
    """
    t = traits_of(material)
    if bands is not None or t.is_spectral:
        wl = np.atleast_1d(np.asarray(DEFAULT_BANDS if bands is None else bands, dtype=float))
        if wl.ndim != 1 or wl.size < 1 or not np.all(np.isfinite(wl)) or np.any(wl <= 0):
            raise BRDFValueError(f"bands must be positive wavelengths in nm; got {wl.tolist()}")
        return Basis("bands", tuple(f"{w:g} nm" for w in wl),
                     tuple(_wavelength_colour(w) for w in wl), tuple(float(w) for w in wl))
    if t.is_rgb:
        return Basis("rgb", ("R", "G", "B"), tuple(_RGB_COLOURS[c] for c in "RGB"))
    return Basis("grey", ("f_r",), ("#222222",))


def _d65_xyz(material, wi, wo) -> np.ndarray:
    """(N, 3) XYZ (relative, white Y = 1) of f_r(λ) under D65."""
    import spectra

    w = spectra.xyz_weights("D65", _D65_GRID)
    return material.eval(wi, wo, wavelength=_D65_GRID) @ w


def _xyz_to_srgb(xyz: np.ndarray) -> np.ndarray:
    import spectra

    return np.asarray(spectra.xyz_to_rgb(xyz, space="linear Rec.709", adaptation=None,
                                         encode=False))


def channel_values(material, wi, wo, basis: Basis) -> np.ndarray:
    """(N, C) f_r (sr^-1) of ``material`` at the pairs ``(wi, wo)`` in ``basis``."""
    t = traits_of(material)
    if basis.kind == "bands":
        return np.asarray(material.eval(wi, wo, wavelength=np.asarray(basis.bands)), float)
    if t.colour == "grey":
        f = np.asarray(material.eval(wi, wo), float).reshape(-1, 1)
        return np.repeat(f, len(basis.labels), axis=1)
    if basis.kind == "rgb":
        if t.is_rgb:
            from ..materials.rgb import to_srgb_matrix

            return np.asarray(material.eval(wi, wo), float) @ to_srgb_matrix(t.colour_space).T
        return _xyz_to_srgb(_d65_xyz(material, wi, wo))
    if t.is_rgb:  # grey basis: luminance of the channels
        import colour

        from ..materials.rgb import to_srgb_matrix

        rgb = np.asarray(material.eval(wi, wo), float) @ to_srgb_matrix(t.colour_space).T
        m = np.asarray(colour.RGB_COLOURSPACES["sRGB"].matrix_RGB_to_XYZ, float)
        return (rgb @ m[1])[:, None]
    return _d65_xyz(material, wi, wo)[:, 1:2]
