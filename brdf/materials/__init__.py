"""Materials: one contract from measurement to colour.

Every material of the toolkit (analytic models and sums, store tables, RGB channel
tables, RGL and MERL files, fit results, per-texel maps) satisfies one contract:

- ``eval(wi, wo, wavelength=None, x=None, y=None)`` -> f_r in sr^-1 (no cosine), with
  the wavelength (or RGB channel) axis last: with ``wavelength`` (an (L,) grid in nm) the
  result is (N, L) whatever the material (RGB materials are upsampled to spectra,
  :mod:`brdf.materials.rgb`); without it, the material's native values: (N,) grey, (N, S)
  on its stored bands, (N, 3) RGB;
- ``traits`` (:class:`Traits`): grey / spectral / RGB (with channels and colour space),
  spatially varying, isotropic, lobe kinds, native bands.  Callers read these flags; none
  tests a material's type.

:func:`load` names any material from one argument (the grammar of every command);
:func:`as_material` wraps material-like objects (a store table, a fit result).
"""

from ..traits import COLOURS, LOBE_KINDS, Traits, traits_of
from .bands import at_wavelengths, band_matrix
from .load import as_material, load
from .published import published
from .spec import model_dict, model_of, parse_model

__all__ = ["load", "as_material", "parse_model", "model_dict", "model_of", "Traits", "traits_of",
           "LOBE_KINDS", "COLOURS", "at_wavelengths", "band_matrix", "published"]
