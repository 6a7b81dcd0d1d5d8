"""XYZ -> RGB (sRGB, linear Rec.709, Display P3, ACEScg) and the 8-bit rule.

Input XYZ is relative (white diffuser Y = 1, as :func:`spectra.to_xyz` returns; not
colour-science's Y = 100 of ``sd_to_XYZ``).  Chromatic adaptation maps the scene's
white (``white=``) to the space's white point; the default is Bradford, the
transform ICC profiles and most renderers use.  With ``white=None`` the XYZ are
taken as already relative to the space's white, so no adaptation happens.
Out-of-gamut colours keep their negative (or > 1) components in float output;
:func:`rgb_to_8bit` states how they become bytes.
"""

from __future__ import annotations

import re
from typing import Any

import colour
import numpy as np

from brdf.checks import as_float_array
from brdf.errors import BRDFKeyError, BRDFTypeError, BRDFValueError

from .spectrum import Spectrum

__all__ = ["xyz_to_rgb", "rgb_to_8bit", "RGB_SPACES", "ADAPTATIONS"]

#: our name -> (colour-science colourspace, encoded by default)
RGB_SPACES = {
    "sRGB": ("sRGB", True),
    "linear Rec.709": ("sRGB", False),  # sRGB's own matrix: EXR and PNG agree exactly
    "Display P3": ("Display P3", True),
    "linear Display P3": ("Display P3", False),
    "ACEScg": ("ACEScg", False),
}
_SPACE_ALIASES = {
    "srgb": "sRGB", "linearrec709": "linear Rec.709", "rec709": "linear Rec.709",
    "linearsrgb": "linear Rec.709", "bt709": "linear Rec.709", "itur bt709": "linear Rec.709",
    "displayp3": "Display P3", "p3": "Display P3", "lineardisplayp3": "linear Display P3",
    "acescg": "ACEScg",
}
#: our name -> colour-science chromatic adaptation transform (None: no adaptation)
ADAPTATIONS = {"none": None, "bradford": "Bradford", "cat02": "CAT02", "von kries": "Von Kries"}


def _space(space: str) -> tuple[Any, bool, str]:
    if not isinstance(space, str):
        raise BRDFTypeError(f"space must be a colour space name; got {type(space).__name__}")
    key = re.sub(r"[\s._\-]", "", space.lower())
    name = _SPACE_ALIASES.get(key)
    if name is None and space in RGB_SPACES:
        name = space
    if name is not None:
        cs_name, encoded = RGB_SPACES[name]
        return colour.RGB_COLOURSPACES[cs_name], encoded, name
    if space in colour.RGB_COLOURSPACES:  # any colour-science space, linear by default
        return colour.RGB_COLOURSPACES[space], False, space
    raise BRDFKeyError(
        f"space {space!r} is unknown; expected one of {list(RGB_SPACES)} or a "
        "colour.RGB_COLOURSPACES name"
    )


def _white_xy(white: Any, observer: str) -> np.ndarray | None:
    if white is None:
        return None
    if isinstance(white, (str, Spectrum)):
        from .weights import white_point

        return colour.XYZ_to_xy(white_point(white, observer))
    arr = as_float_array(white, "white")
    if arr.shape == (2,):
        return arr
    if arr.shape == (3,):
        if not arr[1] > 0:
            raise BRDFValueError(f"white XYZ must have Y > 0; got {arr.tolist()}")
        return colour.XYZ_to_xy(arr)
    raise BRDFValueError(
        f"white must be a light, an XYZ (3,) or an xy (2,) chromaticity; got shape {arr.shape}"
    )


def xyz_to_rgb(
    xyz: Any,
    space: str = "sRGB",
    adaptation: str | None = "Bradford",
    *,
    white: Any = None,
    encode: bool | None = None,
    observer: str = "CIE 1931 2",
) -> np.ndarray:
    """Convert relative XYZ (white Y = 1) to RGB.

    Parameters
    ----------
    xyz : array_like, shape (..., 3)
        Relative tristimulus values, white diffuser Y = 1.
    space : str
        ``"sRGB"`` (default; sRGB-encoded), ``"linear Rec.709"`` (same primaries,
        linear: for EXR), ``"Display P3"`` (sRGB transfer curve), ``"linear Display
        P3"``, ``"ACEScg"`` (linear, ACES white), or any colour-science space name
        (linear unless ``encode=True``).
    adaptation : {"Bradford", "CAT02", "von Kries", "none"}
        Chromatic adaptation from ``white`` to the space's white (case-insensitive;
        None means "none").  Default Bradford.
    white : str, Spectrum or array_like, optional
        The XYZ's reference white: the scene light (name or Spectrum: its white
        point under ``observer``), an XYZ (3,) or an xy (2,).  None: already the
        space's white (no adaptation).
    encode : bool, optional
        Apply the space's transfer function; default per space as listed.
    observer : str
        Observer for a light given as ``white``.

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        Float RGB; out-of-gamut components stay negative (or above 1).

    Raises
    ------
    BRDFValueError, BRDFKeyError
        Wrong shape or NaN, unknown space or adaptation.

    Examples
    --------
    >>> xyz_to_rgb([0.95047, 1.0, 1.08883]).round(3).tolist()
    [1.0, 1.0, 1.0]
    """
    arr = as_float_array(xyz, "xyz")
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise BRDFValueError(f"xyz must have shape (..., 3); got shape {arr.shape}")
    cs, encoded, _ = _space(space)
    key = "none" if adaptation is None else str(adaptation).strip().lower()
    if key not in ADAPTATIONS:
        raise BRDFKeyError(
            f"adaptation {adaptation!r} is unknown; expected one of "
            "['Bradford', 'CAT02', 'von Kries', 'none']"
        )
    xy = _white_xy(white, observer)
    if xy is None:
        xy = cs.whitepoint
    cat = ADAPTATIONS[key]
    return np.asarray(
        colour.XYZ_to_RGB(
            arr, cs, illuminant=xy, chromatic_adaptation_transform=cat,
            apply_cctf_encoding=encoded if encode is None else bool(encode),
        ),
        dtype=np.float64,
    )


def rgb_to_8bit(rgb: Any, rule: str = "clip") -> np.ndarray:
    """Encoded float RGB -> uint8 by the stated rule.

    Rule ``"clip"`` (the only one): each component is clipped to [0, 1] on its
    own, then ``round(255 x)`` (half to even).  Out-of-gamut colours thus lose
    their negative parts and highlights above 1 saturate; hue may shift for
    colours far outside the gamut.  Apply to *encoded* values (``space="sRGB"``
    or ``"Display P3"``), not linear ones.

    Parameters
    ----------
    rgb : array_like, shape (..., 3)
    rule : {"clip"}

    Returns
    -------
    numpy.ndarray of uint8, same shape

    Raises
    ------
    BRDFValueError
        NaN/Inf input or unknown rule.

    Examples
    --------
    >>> rgb_to_8bit([[-0.2, 0.5, 1.3]]).tolist()
    [[0, 128, 255]]
    """
    if rule != "clip":
        raise BRDFValueError(f"rule must be 'clip'; got {rule!r}")
    arr = as_float_array(rgb, "rgb")
    return np.round(np.clip(arr, 0.0, 1.0) * 255.0).astype(np.uint8)
