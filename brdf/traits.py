"""What a material declares about itself: the flags callers read instead of guessing.

Every material of the toolkit (analytic models and their sums, store tables, RGB channel
tables, RGL and MERL files, fit results, per-texel maps) answers ``material.traits`` with a
:class:`Traits`.  The renderer, fitter, sampler, exporter and goniometer ask these flags;
none of them tests a material's type or the signature of its ``eval``.  Mitsuba 3's BSDF
flags (diffuse / glossy / delta lobes, spatially varying) play the same role there.

This is the material contract, in the bottom layer (``docs/architecture.md``): models,
store tables, readers and fits declare their traits without importing
:mod:`brdf.materials`, which re-exports these names.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from .errors import BRDFTypeError, BRDFValueError

__all__ = ["Traits", "LOBE_KINDS", "COLOURS", "traits_of", "CHANNELS", "DEFAULT_SPACE",
           "CHANNEL_WAVELENGTHS"]

#: lobe kinds a material may declare (``specular`` = a delta or near-delta lobe)
LOBE_KINDS = ("diffuse", "glossy", "specular")
#: what a material's values are: one value (``grey``), per wavelength, or per RGB channel
COLOURS = ("grey", "spectral", "rgb")
#: channel names of an RGB material, in the order of its last axis
CHANNELS = ("R", "G", "B")
#: the RGB space RGB files are taken in unless they say otherwise (linear values)
DEFAULT_SPACE = "sRGB"
#: centroids (nm) of the Mallett 2019 basis spectra (:mod:`brdf.materials.rgb`): the nominal
#: wavelength of each channel where an RGB fit evaluates a model per channel (only the count
#: matters to per-channel parameters; the values keep a spectral parameter's meaning roughly
#: right)
CHANNEL_WAVELENGTHS = (640.6, 575.6, 522.1)


@dataclass(frozen=True)
class Traits:
    """The declared flags of a material.

    Attributes
    ----------
    colour : {"grey", "spectral", "rgb"}
        ``grey``: one value for every wavelength; ``spectral``: values per wavelength (nm);
        ``rgb``: values per colour channel of ``colour_space`` (linear), which
        ``eval(..., wavelength=...)`` upsamples to spectra (see :mod:`brdf.materials.rgb`).
    channels : tuple of str
        Channel names of an RGB material (``("R", "G", "B")``); empty otherwise.
    colour_space : str or None
        The RGB colour space of the channels (a ``colour.RGB_COLOURSPACES`` name, linear
        values), None unless ``colour == "rgb"``.
    wavelengths : tuple of float
        Native bands (nm) of a spectral material that is sampled (a table, a per-band fit);
        empty for a material defined at every wavelength (an analytic model).
    spatially_varying : bool
        ``eval`` needs ``x, y`` (texture coordinates).
    isotropic : bool
        Invariant to rotating wi and wo together about the normal.
    lobes : tuple of str
        The lobe kinds present (subset of :data:`LOBE_KINDS`), for the render plan.
    quantity : str
        Always ``"brdf"`` for ``eval``'s output (f_r in sr^-1, no cosine).
    """

    colour: str = "grey"
    channels: tuple[str, ...] = ()
    colour_space: str | None = None
    wavelengths: tuple[float, ...] = ()
    spatially_varying: bool = False
    isotropic: bool = True
    lobes: tuple[str, ...] = ("glossy",)
    quantity: str = "brdf"
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if self.colour not in COLOURS:
            raise BRDFValueError(f"Traits colour must be one of {COLOURS}; got {self.colour!r}")
        bad = [k for k in self.lobes if k not in LOBE_KINDS]
        if bad:
            raise BRDFValueError(f"Traits lobes must be among {LOBE_KINDS}; got {bad}")
        if self.colour == "rgb" and (not self.channels or not self.colour_space):
            raise BRDFValueError("an RGB material must name its channels and colour space")

    @property
    def is_rgb(self) -> bool:
        return self.colour == "rgb"

    @property
    def is_spectral(self) -> bool:
        return self.colour == "spectral"

    @property
    def n_bands(self) -> int | None:
        """Number of values along the last axis of ``eval(wi, wo)`` (None for grey)."""
        if self.colour == "rgb":
            return len(self.channels)
        return len(self.wavelengths) or None

    def to_dict(self) -> dict:
        d = asdict(self)
        d.pop("extra")
        d.update(self.extra)
        return d


def traits_of(material) -> Traits:
    """``material.traits``, or one clear error for an object that is no material."""
    t = getattr(material, "traits", None)
    if not isinstance(t, Traits):
        raise BRDFTypeError(
            f"a material must declare its traits (brdf.materials.Traits); got "
            f"{type(material).__name__}, which does not: build materials with "
            "brdf.materials.load or brdf.materials.as_material"
        )
    return t
