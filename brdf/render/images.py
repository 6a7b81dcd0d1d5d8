"""Image output through OpenImageIO: linear EXR, display PNG, spectral EXR.

- :func:`write_exr`: float32 linear Rec.709 (or the render's space), tagged
  ``oiio:ColorSpace = "lin_rec709_scene"`` (OIIO reads ``scene_linear`` as
  ACEScg, so the explicit name is used), with the render's metadata
  (observer, lights, white balance, exposure) as ``brdf:*`` string attributes.
- :func:`write_png`: exposure (stops), tone mapping, the out-of-gamut rule,
  sRGB encoding, 8 bits.
- :func:`write_spectral_exr` / :func:`read_spectral_exr`: one channel per
  wavelength, named as in Fichet, Pacanowski & Wilkie 2021 ("An OpenEXR Layout
  for Spectral Images", JCGT 10(3)): ``S0.<nm>nm`` with a comma as decimal
  separator.  EXR hands channels back sorted by name (``S0.1000,0nm`` before
  ``S0.400,0nm``), so the reader parses the wavelengths and reorders.

8-bit out-of-gamut rule
-----------------------
Display values must lie in [0, 1]; a spectral render does not (a narrow-band
light gives negative linear Rec.709 components, a highlight gives components
above 1).  :func:`map_to_gamut` (``gamut="hue"``, the default) brings every
pixel inside while keeping its hue:

1. a pixel with a negative component has its chroma reduced at constant
   lightness and hue in Oklab (Ottosson 2020, "A perceptual color space for
   image processing"), i.e. it moves along the constant-hue line towards the
   grey of the same Oklab lightness, just far enough (bisection, 40 steps)
   that its smallest component reaches 0 -- the "preserve lightness, project
   towards grey" clip of Ottosson 2021 ("sRGB gamut clipping") and the
   chroma reduction of CSS Color 4 section 13; a pixel with Oklab L <= 0 is
   black;
2. a pixel whose largest component exceeds 1 is divided by that component
   (Oklab hue is invariant under scaling, so hue is kept exactly).

Pixels already in [0, 1] are left untouched.  ``gamut="clip"`` keeps the old
rule (each component clipped to [0, 1] on its own, which turns a blue LED
magenta).  Then the sRGB curve and ``round(255 x)`` (spectra's
``rgb_to_8bit``).  Float outputs (EXR) keep linear values, negative ones
included: the mapping is for 8-bit display only.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

from .._atomic import atomic_path
from .._checks import as_float_array
from ..errors import BRDFFileNotFoundError, BRDFFormatError, BRDFValueError

__all__ = [
    "write_exr",
    "read_exr",
    "write_png",
    "to_display",
    "map_to_gamut",
    "GAMUTS",
    "write_spectral_exr",
    "read_spectral_exr",
    "spectral_channel_name",
    "TONEMAPS",
]

TONEMAPS = ("clip", "reinhard")
GAMUTS = ("hue", "clip")
# Linear sRGB (Rec.709, D65) <-> Oklab, Ottosson 2020 (the published matrices).
_RGB_TO_LMS = np.array([
    [0.4122214708, 0.5363325363, 0.0514459929],
    [0.2119034982, 0.6806995451, 0.1073969566],
    [0.0883024619, 0.2817188376, 0.6299787005],
])
_LMS_TO_LAB = np.array([
    [0.2104542553, 0.7936177850, -0.0040720468],
    [1.9779984951, -2.4285922050, 0.4505937099],
    [0.0259040371, 0.7827717662, -0.8086757660],
])
_LMS_TO_RGB = np.linalg.inv(_RGB_TO_LMS)
_LAB_TO_LMS = np.linalg.inv(_LMS_TO_LAB)
_BISECTION_STEPS = 40
_REC709_Y = np.array([0.2126, 0.7152, 0.0722])
_CHANNEL = re.compile(r"^S0\.(\d+(?:,\d*)?)nm$")


def _oiio():
    import OpenImageIO as oiio

    return oiio


def _check_image(image, name="image", channels=3) -> np.ndarray:
    img = as_float_array(image, name, finite=False)
    if img.ndim != 3 or (channels is not None and img.shape[2] != channels):
        want = f"(H, W, {channels})" if channels else "(H, W, C)"
        raise BRDFValueError(f"{name} must have shape {want}; got {img.shape}")
    if not np.all(np.isfinite(img)):
        raise BRDFValueError(f"{name} holds NaN or Inf values ({int((~np.isfinite(img)).sum())})")
    return img


def _write(path, pixels: np.ndarray, channel_names, fmt: str, attributes: dict, suffix: str):
    if Path(path).suffix.lower() != suffix:
        kind = "OpenEXR" if suffix == ".exr" else "PNG"
        raise BRDFValueError(f"path {str(path)!r} must end in {suffix}: this writes {kind} "
                             "bytes, which a reader would take for the wrong format")
    oiio = _oiio()
    h, w, c = pixels.shape
    spec = oiio.ImageSpec(w, h, c, fmt)
    spec.channelnames = tuple(channel_names)
    for key, value in attributes.items():
        spec.attribute(key, value if isinstance(value, (str, int, float)) else json.dumps(value))
    with atomic_path(path, suffix=suffix) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec):
            raise BRDFFormatError(f"cannot write image {path}: {oiio.geterror()}")
        ok = out.write_image(pixels)
        out.close()
        if not ok:
            raise BRDFFormatError(f"cannot write image {path}: {out.geterror()}")
        _umask_mode(tmp)
    return Path(path)


def _umask_mode(path: Path) -> None:
    """Give the temporary file (mkstemp: 0600) the mode a plain ``open`` would."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)


def write_exr(path, image, metadata: dict | None = None, *, exposure: float = 0.0) -> Path:
    """Write a float32 linear EXR tagged ``lin_rec709_scene``.

    Parameters
    ----------
    path : path-like
    image : ndarray (H, W, 3)
        Linear RGB (negative values are kept).
    metadata : dict, optional
        Stored as ``brdf:<key>`` attributes (JSON for non-scalars).
    exposure : float
        Stops; the pixels are multiplied by ``2**exposure`` and the value recorded.

    Returns
    -------
    Path
    """
    img = _check_image(image) * 2.0**exposure
    attrs = {"oiio:ColorSpace": "lin_rec709_scene", "compression": "zip",
             "brdf:exposure": float(exposure)}
    for k, v in (metadata or {}).items():
        attrs[f"brdf:{k}"] = v
    return _write(path, img.astype(np.float32), ("R", "G", "B"), "float", attrs, ".exr")


def read_exr(path) -> tuple[np.ndarray, dict]:
    """Read an EXR written by :func:`write_exr`: (pixels (H, W, C) float32, attributes).

    Raises
    ------
    BRDFFileNotFoundError
        No such file.
    BRDFFormatError
        Not a readable image, truncated or corrupt pixel data, an image larger than
        the memory budget, or NaN / infinite pixels (the toolkit never writes them).
    """
    from .._hdf5 import require_memory

    oiio = _oiio()
    if not Path(path).is_file():
        raise BRDFFileNotFoundError(f"path: no such image file {str(path)!r}")
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        _clear_error(oiio)  # its text may quote the file
        raise BRDFFormatError(f"path: {str(path)!r} is not a readable image (expected an "
                              "OpenEXR file written by write_exr)")
    try:
        spec = inp.spec()
        try:
            require_memory(4.0 * spec.width * spec.height * max(1, spec.nchannels),
                           "image size", f"{spec.width}x{spec.height}x{spec.nchannels}")
        except BRDFValueError as exc:
            raise BRDFFormatError(f"path: {str(path)!r}: {exc}") from None
        pixels = inp.read_image("float")
        _clear_error(inp)
        try:
            attrs = {a.name: a.value for a in spec.extra_attribs}
            attrs["channelnames"] = list(spec.channelnames)
        except UnicodeDecodeError:
            raise BRDFFormatError(f"path: {str(path)!r} has a corrupt header (text that is not "
                                  "UTF-8)") from None
    finally:
        inp.close()
    if pixels is None or not isinstance(pixels, np.ndarray) or pixels.dtype == object:
        raise BRDFFormatError(f"path: {str(path)!r} has truncated or corrupt pixel data")
    bad = int(np.count_nonzero(~np.isfinite(pixels)))
    if bad:
        raise BRDFFormatError(f"path: {str(path)!r} holds {bad} NaN or infinite pixel values; "
                              "expected finite values")
    return np.asarray(pixels), attrs


def _clear_error(obj) -> None:
    """Drop OpenImageIO's pending error message (it may not even be valid UTF-8)."""
    try:
        obj.geterror()
    except UnicodeDecodeError:
        pass


def _rgb_to_oklab(rgb: np.ndarray) -> np.ndarray:
    # cbrt is odd-symmetric, so negative LMS (far outside the gamut) stay finite.
    return np.cbrt(rgb @ _RGB_TO_LMS.T) @ _LMS_TO_LAB.T


def _oklab_to_rgb(lab: np.ndarray) -> np.ndarray:
    return ((lab @ _LAB_TO_LMS.T) ** 3) @ _LMS_TO_RGB.T


def map_to_gamut(image, *, gamut: str = "hue") -> np.ndarray:
    """Bring linear Rec.709 RGB into [0, 1] for display, keeping hue.

    See the module docstring ("8-bit out-of-gamut rule") for the method:
    chroma reduction at constant Oklab lightness and hue until no component
    is negative, then division by the largest component where it exceeds 1.

    Parameters
    ----------
    image : array_like, shape (..., 3)
        Linear Rec.709 (sRGB primaries) values, any range, finite.
    gamut : {"hue", "clip"}
        "hue" (default) as above; "clip" clips each component to [0, 1].

    Returns
    -------
    numpy.ndarray, float64, same shape, every component in [0, 1]
        Pixels already inside [0, 1] are returned unchanged.

    Raises
    ------
    BRDFValueError
        Unknown ``gamut``, wrong shape or non-finite values.
    """
    if gamut not in GAMUTS:
        raise BRDFValueError(f"gamut must be one of {GAMUTS}; got {gamut!r}")
    rgb = as_float_array(image, "image")
    if rgb.ndim < 1 or rgb.shape[-1] != 3:
        raise BRDFValueError(f"image must have shape (..., 3); got {rgb.shape}")
    if not np.all(np.isfinite(rgb)):
        raise BRDFValueError("image must be finite; got NaN or Inf values")
    if gamut == "clip":
        return np.clip(rgb, 0.0, 1.0)
    out = np.array(rgb, dtype=np.float64, copy=True)
    neg = np.any(out < 0.0, axis=-1)
    if np.any(neg):
        lab = _rgb_to_oklab(out[neg])
        lightness = lab[:, :1]
        dark = lightness[:, 0] <= 0.0
        # Bisection on the chroma factor s in [0, 1]: s = 0 (the grey of the same
        # lightness) is inside, s = 1 (the pixel) is not; keep the inside bound.
        lo = np.zeros(len(lab))
        hi = np.ones(len(lab))
        for _ in range(_BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            trial = np.concatenate([lightness, lab[:, 1:] * mid[:, None]], axis=1)
            inside = np.all(_oklab_to_rgb(trial) >= 0.0, axis=-1)
            lo = np.where(inside, mid, lo)
            hi = np.where(inside, hi, mid)
        mapped = _oklab_to_rgb(np.concatenate([lightness, lab[:, 1:] * lo[:, None]], axis=1))
        # The grey itself may carry ~1e-16 rounding below 0.
        mapped = np.maximum(mapped, 0.0)
        mapped[dark] = 0.0
        out[neg] = mapped
    peak = out.max(axis=-1)
    bright = peak > 1.0
    if np.any(bright):
        out[bright] = out[bright] / peak[bright][:, None]
    return out


def to_display(image, *, exposure: float = 0.0, tonemap: str = "clip",
               gamut: str = "hue") -> np.ndarray:
    """Linear RGB -> sRGB-encoded 8-bit (H, W, 3) uint8.

    Exposure in stops; ``tonemap`` "clip" (none) or "reinhard" (on luminance,
    x / (1 + x), hue kept); the hue-keeping gamut mapping
    (:func:`map_to_gamut`, ``gamut="hue"``; ``"clip"`` clips per component);
    the sRGB curve (IEC 61966-2-1, colour-science); ``round(255 x)``.
    The image is taken as linear Rec.709 (sRGB primaries).
    """
    import colour

    import spectra

    if tonemap not in TONEMAPS:
        raise BRDFValueError(f"tonemap must be one of {TONEMAPS}; got {tonemap!r}")
    img = _check_image(image) * 2.0**exposure
    if tonemap == "reinhard":
        y = img @ _REC709_Y
        scale = np.where(y > 0, 1.0 / (1.0 + np.maximum(y, 0.0)), 1.0)
        img = img * scale[..., None]
    img = map_to_gamut(img, gamut=gamut)
    enc = colour.cctf_encoding(img, function="sRGB")
    return spectra.rgb_to_8bit(enc, rule="clip")


def write_png(path, image, *, exposure: float = 0.0, tonemap: str = "clip",
              gamut: str = "hue", metadata: dict | None = None) -> Path:
    """Write an sRGB 8-bit PNG of linear RGB ``image`` (see :func:`to_display`)."""
    pixels = to_display(image, exposure=exposure, tonemap=tonemap, gamut=gamut)
    attrs = {"oiio:ColorSpace": "sRGB", "brdf:exposure": float(exposure), "brdf:tonemap": tonemap,
             "brdf:gamut": gamut}
    for k, v in (metadata or {}).items():
        attrs[f"brdf:{k}"] = v
    return _write(path, pixels, ("R", "G", "B"), "uint8", attrs, ".png")


def spectral_channel_name(wavelength: float) -> str:
    """Channel name of a wavelength in nm: 550 -> ``S0.550,000000nm`` (Fichet et al. 2021)."""
    return "S0." + f"{float(wavelength):.6f}".replace(".", ",") + "nm"


def write_spectral_exr(path, cube, wavelengths, metadata: dict | None = None) -> Path:
    """Write a spectral radiance cube (H, W, L) as one float32 channel per wavelength (nm)."""
    wl = as_float_array(wavelengths, "wavelengths").ravel()
    img = _check_image(cube, "cube", channels=None)
    if img.shape[2] != wl.size:
        raise BRDFValueError(
            f"cube has {img.shape[2]} channels but wavelengths has {wl.size} values"
        )
    names = [spectral_channel_name(w) for w in wl]
    if len(set(names)) != len(names):
        raise BRDFValueError("wavelengths must be distinct to 1e-6 nm")
    attrs = {"spectralLayoutVersion": "1.0", "emissiveUnits": "relative (white diffuser Y = 1)",
             "compression": "zip"}
    for k, v in (metadata or {}).items():
        attrs[f"brdf:{k}"] = v
    return _write(path, img.astype(np.float32), names, "float", attrs, ".exr")


def read_spectral_exr(path) -> tuple[np.ndarray, np.ndarray, dict]:
    """Read a spectral EXR: (wavelengths (L,) nm increasing, cube (H, W, L), attributes).

    The wavelengths are parsed from the channel names; channels that are not
    spectral (``R``, ``G``, ...) are ignored.
    """
    pixels, attrs = read_exr(path)
    names = attrs["channelnames"]
    found = []
    for i, name in enumerate(names):
        m = _CHANNEL.match(name)
        if m:
            found.append((float(m.group(1).replace(",", ".")), i))
    if not found:
        raise BRDFFormatError(f"path: {str(path)!r} has no spectral channels (S0.<nm>nm); "
                              f"channels are {names}")
    found.sort()
    wl = np.array([w for w, _ in found])
    cube = pixels[..., [i for _, i in found]]
    return wl, cube, attrs
