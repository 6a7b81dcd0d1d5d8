"""A spectral Cornell box in Mitsuba 3 with a material on a sphere: global illumination.

Mitsuba's Cornell box geometry (``mitsuba.cornell_box()``: red wall at x = -1, the image's
left; green wall at x = +1; camera at (0, 0, 3.9), 39.3° field of view) with the boxes
taken out, the walls' measured reflectances and the ceiling light's measured relative
radiance (``../shared/data/spectra``, 400-700 nm, zero outside), and a sphere of the
material standing on the floor.  Path traced with ``max_depth`` bounces it shows the
interreflection; with ``max_depth=2`` the direct light only.  :func:`side_colours`
measures the colour bleeding: the mean linear RGB of the sphere's half that faces the red
wall and of the half that faces the green one (the sphere's pixels are found by
intersecting the same camera's rays with it, :mod:`brdf.render`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import BRDFValueError
from .mitsuba_scene import emission, film, require_mitsuba, spectrum_dict, zero_padded

__all__ = ["cornell_spectra", "cornell_box_scene", "sphere_pixels", "side_colours",
           "CORNELL_CAMERA", "DEFAULT_SPHERE"]

CORNELL_REFLECTANCE = "cornell_box_reflectance_400_700_4nm.csv"
CORNELL_LIGHT = "cornell_box_light_radiance.csv"
#: Mitsuba's Cornell box camera (position, look-at, up, vertical fov in degrees)
CORNELL_CAMERA = ((0.0, 0.0, 3.9), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), 39.3077)
#: the sphere: centre and radius (it stands on the floor y = -1)
DEFAULT_SPHERE = ((0.0, -0.6, 0.1), 0.4)


def cornell_spectra(folder: str | os.PathLike) -> dict:
    """The Cornell box's wall reflectances (``white``, ``red``, ``green``) and ``light``.

    Read from ``folder`` (``../shared/data/spectra``), each a zero-padded Spectrum.
    """
    import spectra

    folder = Path(folder)
    refl, light = folder / CORNELL_REFLECTANCE, folder / CORNELL_LIGHT
    for p in (refl, light):
        if not p.is_file():
            raise BRDFValueError(f"spectra folder {str(folder)!r} has no {p.name}")
    out = {c: zero_padded(spectra.Spectrum.from_csv(refl, column=c), f"cornell {c}")
           for c in ("white", "red", "green")}
    out["light"] = zero_padded(spectra.Spectrum.from_csv(light), "cornell light")
    return out


def cornell_box_scene(bsdf: dict, spectra_folder, *, variant: str = "scalar_spectral",
                      width: int = 128, height: int = 128, spp: int = 128, max_depth: int = 8,
                      light_intensity: float = 15.0, sphere=DEFAULT_SPHERE,
                      pixel_format: str = "rgb") -> dict:
    """Mitsuba's Cornell box with measured spectra and a sphere of ``bsdf`` on the floor.

    The red wall is at x = -1 (image left), the green one at x = +1 (image right); the
    camera is Mitsuba's (perspective, 39.3° from (0, 0, 3.9)).  ``light_intensity`` is the
    ceiling light's luminance in the relative units (Y of its radiance).
    """
    mi = require_mitsuba(variant)
    rgb = "rgb" in variant
    s = cornell_spectra(spectra_folder)
    scene = mi.cornell_box()
    for key in ("large-box", "small-box"):
        scene.pop(key, None)
    for key in ("white", "red", "green"):
        refl = spectrum_dict(s[key])
        scene[key] = {"type": "diffuse", "reflectance": refl}
    scene["light"]["emitter"] = {"type": "area",
                                 "radiance": emission(s["light"], light_intensity, rgb)}
    scene["integrator"] = {"type": "path", "max_depth": int(max_depth)}
    scene["sensor"]["film"] = film(width, height, pixel_format)
    scene["sensor"]["sampler"] = {"type": "independent", "sample_count": int(spp)}
    (cx, cy, cz), radius = sphere
    scene["object"] = {"type": "sphere", "center": [cx, cy, cz], "radius": float(radius),
                       "bsdf": bsdf}
    return scene


def sphere_pixels(width: int, height: int, sphere=DEFAULT_SPHERE):
    """(mask (H, W) bool, world x of the hit point (H, W), NaN off the sphere).

    The sphere's pixels in the Cornell box camera, found by :mod:`brdf.render`'s own
    camera and intersection code (pixel centres).
    """
    from . import PerspectiveCamera, Scene, Sphere
    from .intersect import intersect

    pos, at, up, fov = CORNELL_CAMERA
    cam = PerspectiveCamera(position=pos, look_at=at, up=up, fov=fov)
    (cx, cy, cz), radius = sphere
    scene = Scene(objects=[Sphere(None, center=(cx, cy, cz), radius=radius)], camera=cam,
                  width=int(width), height=int(height))
    hits = intersect(scene, *cam.rays(int(width), int(height)))
    mask = np.zeros(int(width) * int(height), bool)
    mask[hits.pixel] = True
    x = np.full(mask.shape, np.nan)
    x[hits.pixel] = hits.position[:, 0]
    return mask.reshape(int(height), int(width)), x.reshape(int(height), int(width))


def side_colours(image: np.ndarray, sphere=DEFAULT_SPHERE, margin: float = 0.1) -> dict:
    """Mean linear RGB of the sphere's red-wall (x < cx - margin r) and green-wall halves.

    Returns ``{"red_side": [r, g, b], "green_side": [...], "red_side_r_over_g": ...,
    "green_side_g_over_r": ..., "pixels": [n_red_side, n_green_side]}``.
    """
    img = np.asarray(image, float)
    if img.ndim != 3 or img.shape[2] < 3:
        raise BRDFValueError(f"image must be (H, W, 3) linear RGB; got shape {img.shape}")
    h, w = img.shape[:2]
    mask, x = sphere_pixels(w, h, sphere)
    (cx, _, _), radius = sphere
    red = mask & (x < cx - margin * radius)
    green = mask & (x > cx + margin * radius)
    if red.sum() == 0 or green.sum() == 0:
        raise BRDFValueError("the sphere covers no pixels on one side; enlarge the image")
    r_rgb, g_rgb = img[red][:, :3].mean(axis=0), img[green][:, :3].mean(axis=0)
    return {"red_side": r_rgb.tolist(), "green_side": g_rgb.tolist(),
            "red_side_r_over_g": float(r_rgb[0] / r_rgb[1]),
            "green_side_g_over_r": float(g_rgb[1] / g_rgb[0]),
            "pixels": [int(red.sum()), int(green.sum())]}
