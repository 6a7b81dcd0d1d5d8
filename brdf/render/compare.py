"""Two renders of one scene compared: the pixels compared and their CIEDE2000.

One definition, used by ``brdf render --reference`` and by ``brdf plot`` /
:func:`brdf.plots.compare_on_sphere`:

**the pixels compared are the object's pixels that the scene lights**: a camera ray hits
an object there, and at least one light of non-zero intensity and visible energy reaches
the point (wi and wo above the surface, not in shadow: :func:`brdf.render.shading.lit_mask`),
or the scene has an ambient term of non-zero intensity (which lights every object pixel).
The render records that set (``RenderReport.lit``); it depends on the geometry and the
lights only, never on the material, so both renders of a pair have the same one.

Unlit object pixels are black in both images (dE00 0) and the background is no material:
counting either would pull the median towards 0 by the unlit share of the frame (for a
light 45 degrees off the camera axis, about 15 % of the sphere).

The per-pixel CIEDE2000 is :func:`brdf.render.delta_e00`: colour-science's
``XYZ_to_Lab`` and ``delta_E(method="CIE 2000")`` relative to the scene's white (a white
diffuser facing every light, Y = 1).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..errors import BRDFValueError, BRDFWarning

__all__ = ["PIXELS", "ImageComparison", "compare_images", "compare_renders", "de_stats"]

#: how outputs name the pixel set the statistics are taken over
PIXELS = "object pixels lit by at least one light (or the ambient term)"


@dataclass
class ImageComparison:
    """Per-pixel dE00 (H, W) (NaN off the compared pixels), the pixels and the statistics."""

    de00: np.ndarray = field(repr=False)
    pixels: np.ndarray = field(repr=False)  # (H, W) bool: the pixels compared
    stats: dict = field(default_factory=dict)


def de_stats(de: np.ndarray) -> dict:
    """median / p95 / max (and the pixel count) of the finite values of a dE00 map.

    No pixel at all gives 0 for each statistic (nothing differs) with ``pixels`` 0.
    """
    v = np.asarray(de, float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"median": 0.0, "p95": 0.0, "max": 0.0, "pixels": 0}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
            "max": float(v.max()), "pixels": int(v.size)}


def compare_images(xyz_a, xyz_b, white_xyz, pixels) -> ImageComparison:
    """CIEDE2000 of two XYZ images (H, W, 3) over ``pixels`` (H, W) bool.

    Parameters
    ----------
    xyz_a, xyz_b : array_like (H, W, 3)
        Relative XYZ (a white diffuser facing a light of intensity 1 has Y = 1).
    white_xyz : array_like (3,)
        The scene's white (Y > 0); a white without X or Z (a red laser) is replaced by the
        equal-energy white of the same Y, with a :class:`~brdf.errors.BRDFWarning`.
    pixels : array_like (H, W) bool
        The pixels compared (:data:`PIXELS`: ``RenderReport.lit``).

    Returns
    -------
    ImageComparison
        ``stats``: ``median``, ``p95``, ``max``, ``pixels`` (the count compared) and
        ``pixel_set`` (:data:`PIXELS`).

    A white with Y <= 0 (no visible light) compares no pixel.

    Raises
    ------
    BRDFValueError
        Images of different or non-(H, W, 3) shapes, a mask of another size.
    """
    from .pipeline import _delta_e00_noted

    a, b = np.asarray(xyz_a, float), np.asarray(xyz_b, float)
    if a.ndim != 3 or a.shape[-1] != 3 or a.shape != b.shape:
        raise BRDFValueError(f"xyz_a and xyz_b must be two (H, W, 3) images of one size; got "
                             f"shapes {a.shape} and {b.shape}")
    mask = np.asarray(pixels, bool)
    if mask.shape != a.shape[:2]:
        raise BRDFValueError(f"pixels must be an (H, W) = {a.shape[:2]} mask; got shape "
                             f"{mask.shape}")
    de = np.full(mask.shape, np.nan)
    white = np.asarray(white_xyz, float)
    if white.shape != (3,):
        raise BRDFValueError(f"white_xyz must be an XYZ triple; got shape {white.shape}")
    if mask.any() and white[1] > 0:  # no visible light: nothing was lit to compare
        vals, why = _delta_e00_noted(a[mask], b[mask], white)
        if why is not None:
            warnings.warn(why, BRDFWarning, stacklevel=2)
        de[mask] = vals
    return ImageComparison(de, mask, {**de_stats(de), "pixel_set": PIXELS})


def compare_renders(a, b) -> ImageComparison:
    """:func:`compare_images` of two :class:`~brdf.render.RenderReport` of one scene.

    The pixels compared are the ones either render lit (``a.lit | b.lit``: the same set
    for two materials in one scene), relative to ``a``'s white.
    """
    if a.xyz.shape != b.xyz.shape:
        raise BRDFValueError(f"the two renders must have one size; got {a.size} and {b.size}")
    return compare_images(a.xyz, b.xyz, a.white_xyz, a.lit | b.lit)
