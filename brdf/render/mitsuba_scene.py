"""Mitsuba 3 scenes around a material: the direct-light check and a spectral Cornell box.

Global illumination is not this toolkit's job: Mitsuba 3 path-traces it.  This module
hands a material over and checks the hand-off:

- :func:`material_bsdf`: the Mitsuba BSDF of a material spec (any
  :func:`brdf.materials.load` spec the exporter :mod:`brdf.io.mitsuba_export` maps: analytic
  models and fit results; an RGL ``.bsdf`` goes to Mitsuba's own ``measured`` plugin, which
  reads RGB files only in RGB variants);
- :func:`validation_scene` and :func:`compare_direct`: a unit sphere alone under one
  directional light, seen by the orthographic camera of :func:`brdf.render.default_scene`,
  rendered by Mitsuba with ``max_depth=2`` (direct light only) and by
  :func:`brdf.render.render`; the per-pixel relative difference of XYZ over the sphere's
  interior pixels, its mean and standard error, and Mitsuba's own Monte Carlo noise
  (two renders with different seeds);
- the Cornell box itself is :mod:`brdf.render.mitsuba_cornell`.

Units.  Lights follow the toolkit's relative photometry (``docs/render.md``): a
directional light of intensity 1 gives Y = 1 on a white diffuser facing it.  Mitsuba's
films turn radiance L(λ) into Y = ∫ L ȳ dλ / ∫ ȳ dλ, so the irradiance handed over is
E(λ) = intensity · π ∫ȳ / ∫S ȳ · S(λ) (S the light's shape, both integrals at 1 nm on
the observer's grid, as ``spectra`` integrates); an area light of "intensity" I has
radiance I ∫ȳ / ∫S ȳ · S(λ) (Y = I).  Spectra are handed over as Mitsuba's irregular
(piecewise linear) spectra and are zero outside their samples; :func:`zero_padded` gives
the toolkit's renderer the same light.  In RGB variants a light is its white's linear sRGB
colour (no adaptation), a reflectance spectrum Mitsuba's own RGB of it.

Mitsuba is optional: without it, :func:`require_mitsuba` raises
:class:`MitsubaMissingError` naming the extra (``pip install 'brdf-toolkit[mitsuba]'``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..errors import BRDFError, BRDFValueError

__all__ = ["MitsubaMissingError", "require_mitsuba", "zero_padded", "spectrum_dict",
           "material_bsdf", "validation_scene", "render_xyz", "compare_direct",
           "DEFAULT_VALIDATION_MATERIAL", "emission", "film"]

#: an analytic material Mitsuba has exactly (Lambert + separable GGX conductor: blendbsdf)
DEFAULT_VALIDATION_MATERIAL = (
    "lambert:albedo=0.4+ggx:alpha=0.25,fresnel=conductor,eta=1.5,k=2,shadowing=separable")


class MitsubaMissingError(BRDFError, ImportError):
    """Mitsuba 3 (the optional ``mitsuba`` package) is not installed."""


def require_mitsuba(variant: str):
    """``mitsuba`` with ``variant`` set, or :class:`MitsubaMissingError` saying how to get it."""
    try:
        import mitsuba as mi
    except ImportError:
        raise MitsubaMissingError(
            "Mitsuba 3 is not installed (it is optional): pip install 'brdf-toolkit[mitsuba]' "
            "(or pip install mitsuba; its scalar_spectral and scalar_rgb variants need nothing "
            "else)") from None
    if variant not in mi.variants():
        raise BRDFValueError(
            f"variant must be a Mitsuba 3 variant of this build ({', '.join(mi.variants())}); "
            f"got {variant!r}")
    mi.set_variant(variant)
    return mi


def zero_padded(spd, name: str | None = None):
    """``spd`` as a linearly interpolated Spectrum that is 0 just (1 nm) outside its samples.

    Mitsuba's irregular spectra are 0 outside their samples; the toolkit holds a light's
    end values.  Handing both renderers this spectrum makes them see the same light.
    """
    import spectra

    wl, v = np.asarray(spd.wavelengths, float), np.asarray(spd.values, float)
    pad_wl = np.concatenate([[wl[0] - 1.0], wl, [wl[-1] + 1.0]])
    pad_v = np.concatenate([[0.0], v, [0.0]])
    return spectra.Spectrum(pad_wl, pad_v, name=name or spd.name, interpolation="linear")


def spectrum_dict(spd, scale: float = 1.0) -> dict:
    """A Mitsuba irregular spectrum (``{"type": "spectrum", "value": [(nm, v), ...]}``)."""
    return {"type": "spectrum",
            "value": [(float(w), float(v) * scale)
                      for w, v in zip(spd.wavelengths, spd.values, strict=True)]}


def _y_scale(spd) -> float:
    """∫ȳ / ∫S ȳ (1 nm, the observer's grid): the factor that gives S a luminance of 1."""
    import spectra

    obs = spectra.observer("CIE 1931 2")
    y_bar = float(np.trapezoid(obs.values[:, 1], obs.wavelengths))
    y_light = float(spectra.light_tristimulus(spd)[1])
    if not y_light > 0:
        raise BRDFValueError(f"light {spd.name!r} has no visible energy")
    return y_bar / y_light


def _white_rgb(spd) -> list[float]:
    """Linear sRGB of a white diffuser under ``spd`` (Y = 1, no adaptation)."""
    import spectra

    xyz = spectra.white_point(spd)
    rgb = spectra.xyz_to_rgb(xyz, space="linear Rec.709", adaptation=None, encode=False)
    return [float(c) for c in np.asarray(rgb)]


def emission(spd, factor: float, rgb: bool) -> dict:
    if rgb:
        return {"type": "rgb", "value": [factor * c for c in _white_rgb(spd)]}
    return spectrum_dict(spd, factor * _y_scale(spd))


def material_bsdf(spec: Any, variant: str = "scalar_spectral") -> tuple[dict, bool, list]:
    """(Mitsuba BSDF dict, needs an RGB variant, notes) for a material spec.

    The material (:func:`brdf.materials.load`) is exported for ``variant`` by
    :func:`brdf.io.mitsuba_export.to_mitsuba_dict` (approximate mappings allowed; they and
    the exporter's hand-overs, such as per-channel eta/k as spectra in a spectral variant
    and sampled spectra held at their ends, are listed in ``notes``); an RGL file becomes
    Mitsuba's ``measured`` plugin, which reads RGB files in RGB variants only.
    """
    import warnings

    from ..errors import BRDFTypeError, BRDFWarning
    from ..io.mitsuba_export import to_mitsuba_dict
    from ..materials import load

    material = load(spec, what="material")
    try:
        with warnings.catch_warnings():  # the approximations are returned, not warned
            warnings.simplefilter("ignore", BRDFWarning)
            out = to_mitsuba_dict(material, strict=False, keep_notes=True, variant=variant)
    except BRDFTypeError as exc:
        raise BRDFValueError(f"material {str(spec)!r}: no Mitsuba 3 equivalent ({exc})") from None
    notes = list(out.pop("_approximations", [])) + list(out.pop("_conversions", []))
    needs_rgb = out.get("type") == "measured" and material.traits.is_rgb
    if out.get("type") == "measured":
        notes.append("measured file -> Mitsuba's measured plugin"
                     + (" (RGB data: an RGB variant)" if needs_rgb else ""))
    return out, needs_rgb, notes


def film(width: int, height: int, pixel_format: str) -> dict:
    return {"type": "hdrfilm", "width": int(width), "height": int(height),
            "pixel_format": pixel_format, "component_format": "float32",
            "rfilter": {"type": "box"}}


def validation_scene(bsdf: dict, light, *, variant: str = "scalar_spectral", width: int = 64,
                     height: int = 64, spp: int = 64, max_depth: int = 2,
                     pixel_format: str = "xyz") -> dict:
    """A unit sphere of ``bsdf`` under one directional ``light`` (brdf.render's), alone.

    The camera is :func:`brdf.render.default_scene`'s: orthographic from (0, 0, 5) towards
    the origin, up +y, a view 2 units high (the sphere touches the top and bottom).
    """
    from . import DirectionalLight

    if not isinstance(light, DirectionalLight):
        raise BRDFValueError(
            f"light must be a brdf.render.DirectionalLight; got {type(light).__name__}")

    if int(width) != int(height):
        raise BRDFValueError(f"the validation image must be square; got {width}x{height}")
    mi = require_mitsuba(variant)
    rgb = "rgb" in variant
    cam = mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0])
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": int(max_depth)},
        "sensor": {"type": "orthographic", "to_world": cam,
                   "film": film(width, height, pixel_format),
                   "sampler": {"type": "independent", "sample_count": int(spp)}},
        "sphere": {"type": "sphere", "center": [0, 0, 0], "radius": 1.0, "bsdf": bsdf},
        "light": {"type": "directional",
                  "direction": [float(-c) for c in light.direction],
                  "irradiance": emission(light.spectrum, np.pi * light.intensity, rgb)},
    }


def render_xyz(scene_dict: dict, variant: str, seed: int = 0) -> tuple[np.ndarray, float]:
    """(image (H, W, C) float64, seconds) of a Mitsuba scene dict in ``variant``."""
    mi = require_mitsuba(variant)
    scene = mi.load_dict(scene_dict)
    t0 = time.perf_counter()
    img = np.array(mi.render(scene, seed=int(seed)), dtype=float)
    return img, time.perf_counter() - t0


def _interior(mask: np.ndarray) -> np.ndarray:
    """Pixels whose 3 x 3 neighbourhood is all on the object (no silhouette pixels)."""
    m = np.pad(mask, 1)
    out = np.ones_like(mask)
    h, w = mask.shape
    for dy in (0, 1, 2):
        for dx in (0, 1, 2):
            out &= m[dy:dy + h, dx:dx + w]
    return out


def _ours_xyz(material, light, width: int, height: int, supersample: int):
    """brdf.render's XYZ, rendered at ``supersample`` x the size and box-filtered down
    (Mitsuba's box filter averages each pixel's footprint), and the sphere's pixels."""
    from . import default_scene, render
    from .intersect import intersect

    k = int(supersample)
    scene = default_scene(material, [light], width=width * k, height=height * k)
    t0 = time.perf_counter()
    _, rep = render(scene, space="XYZ", wavelengths=np.arange(360.0, 831.0, 5.0))
    seconds = time.perf_counter() - t0
    xyz = rep.xyz.reshape(height, k, width, k, 3).mean(axis=(1, 3))
    hits = intersect(scene, *scene.camera.rays(width * k, height * k))
    full = np.zeros(width * k * height * k, bool)
    full[hits.pixel] = True
    covered = full.reshape(height, k, width, k).all(axis=(1, 3))
    return xyz, covered, seconds


class _Exchanged:
    """A material looked up with wi and wo exchanged: f(wi, wo) = m.eval(wo, wi).

    Mitsuba's renderer calls ``BSDF.eval`` with ``si.wi`` the direction towards the
    camera (reciprocity), so its ``measured`` plugin looks an RGL table up with the
    *viewing* direction as the table's incident one; the toolkit's renderer looks it up
    with the light's.  For a reciprocal material both agree.
    """

    def __init__(self, material) -> None:
        self.material = material
        self.traits = material.traits

    def eval(self, wi, wo, wavelength=None, x=None, y=None):
        return self.material.eval(wo, wi, wavelength=wavelength, x=x, y=y)


def compare_direct(spec: Any, light, *, width: int = 64, height: int = 64, spp: int = 64,
                   variant: str | None = None, seeds=(1, 2), supersample: int = 4,
                   floor: float = 0.02, view_as_incident: bool = False) -> dict:
    """Mitsuba direct light (``max_depth=2``) vs :func:`brdf.render.render` on a sphere.

    Parameters
    ----------
    spec : material spec
        Anything :func:`material_bsdf` hands over.
    light : brdf.render.DirectionalLight
    width, height, spp : int
        Mitsuba's image size and samples per pixel (each of the two seeded renders).
    variant : str, optional
        Default ``scalar_spectral`` (``scalar_rgb`` for RGB measured files).
    seeds : two ints
        The two Mitsuba renders; their difference measures Mitsuba's Monte Carlo noise.
    supersample : int
        The toolkit renders k x k pixel centres per pixel (Mitsuba's box filter integrates
        over the pixel).
    floor : float
        Pixels darker than ``floor`` x the brightest (the terminator) are left out of the
        relative differences.
    view_as_incident : bool
        Evaluate the toolkit's material with wi and wo exchanged, as Mitsuba's renderer
        looks a measured table up (:class:`_Exchanged`); the difference this makes is the
        table's non-reciprocity.

    Returns
    -------
    dict
        ``pixels`` compared; per channel X, Y, Z: ``mean_rel_diff`` of Mitsuba (both seeds
        averaged) against ours, its ``stderr`` over pixels, ``rms_rel_diff``, Mitsuba's
        per-pixel relative noise ``mc_noise_rms`` (of the average of the two renders),
        ``z`` = mean / stderr; and the images and timings.
    """
    from ..materials import load

    bsdf, needs_rgb, notes = material_bsdf(spec, variant or "scalar_spectral")
    variant = variant or ("scalar_rgb" if needs_rgb else "scalar_spectral")
    rgb = "rgb" in variant
    if needs_rgb and not rgb:
        raise BRDFValueError(f"{spec}: an RGB measured file needs an RGB variant; got {variant!r}")
    if len(seeds) != 2:
        raise BRDFValueError(f"seeds must be two integers; got {seeds!r}")
    scene = validation_scene(bsdf, light, variant=variant, width=width, height=height, spp=spp)
    renders = [render_xyz(scene, variant, s) for s in seeds]
    a, b = renders[0][0], renders[1][0]
    mi_xyz = 0.5 * (a + b)
    material = load(spec)
    if view_as_incident:
        material = _Exchanged(material)
    ours, covered, t_ours = _ours_xyz(material, light, width, height, supersample)
    y = ours[..., 1]
    keep = _interior(covered) & (y > floor * y.max())
    n = int(keep.sum())
    if n < 10:
        raise BRDFValueError(f"only {n} lit interior pixels to compare; enlarge the image")
    stats = {}
    for c, name in enumerate("XYZ"):
        ref = ours[..., c][keep]
        rel = mi_xyz[..., c][keep] / ref - 1.0
        noise = 0.5 * (a[..., c][keep] - b[..., c][keep]) / ref  # sd of the mean of two
        se = float(rel.std(ddof=1) / np.sqrt(n))
        stats[name] = {"mean_rel_diff": float(rel.mean()), "stderr": se,
                       "rms_rel_diff": float(np.sqrt(np.mean(rel ** 2))),
                       "mc_noise_rms": float(np.sqrt(np.mean(noise ** 2))),
                       "z": float(rel.mean() / se) if se > 0 else float("inf")}
    return {"variant": variant, "spp": int(spp), "view_as_incident": bool(view_as_incident),
            "size": [int(width), int(height)],
            "pixels": n, "stats": stats, "notes": notes,
            "seconds": {"mitsuba": [r[1] for r in renders], "ours": t_ours},
            "mitsuba_xyz": mi_xyz, "ours_xyz": ours, "mask": keep}
