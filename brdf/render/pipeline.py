"""The render entry point: rays -> hits -> plan -> spectral shading -> XYZ -> RGB."""

from __future__ import annotations

import dataclasses
import time
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._checks import as_float_array, check_in_range
from ..errors import BRDFValueError, BRDFWarning
from .intersect import intersect
from .plan import Plan, make_plan
from .scene import Scene, Sphere

__all__ = ["DEFAULT_WAVELENGTHS", "RenderReport", "render", "delta_e00", "default_scene"]

#: 380-780 nm at 10 nm (41 bands): the default band grid of the smooth reflectance
DEFAULT_WAVELENGTHS = np.arange(380.0, 781.0, 10.0)


@dataclass
class RenderReport:
    """What a render did: sizes, the plan's decisions, timings and errors.

    ``xyz`` (H, W, 3) is the image before the RGB conversion; ``spectral`` the
    band-sampled radiance cube (H, W, L) on ``wavelengths_used`` when asked for; ``lit``
    (H, W) bool the object pixels some light (or the ambient term) lights, the pixels
    two renders are compared on (:mod:`brdf.render.compare`).
    """

    size: tuple[int, int]
    wavelengths: np.ndarray
    wavelengths_used: np.ndarray
    lights_used: list
    left_out: list
    seconds: float
    observer: str
    space: str
    white_balance: Any
    white_xyz: np.ndarray
    xyz: np.ndarray = field(repr=False)
    spectral: np.ndarray | None = field(default=None, repr=False)
    lights_all: list = field(default_factory=list)
    seconds_full: float | None = None
    dE00_vs_full: dict | None = None
    timings: dict = field(default_factory=dict)
    lit: np.ndarray | None = field(default=None, repr=False)

    @property
    def time_saved(self) -> float | None:
        """Seconds the plan saved against the full render (when both were timed)."""
        return None if self.seconds_full is None else self.seconds_full - self.seconds

    def metadata(self) -> dict:
        """The attributes an EXR records (strings and numbers)."""
        return {"observer": self.observer, "space": self.space,
                "white_balance": str(self.white_balance),
                "lights": self.lights_all, "lights_used": self.lights_used,
                "wavelengths_used": self.wavelengths_used.tolist(),
                "left_out": self.left_out}

    def to_dict(self) -> dict:
        out = {
            "size": list(self.size),
            "wavelengths": int(self.wavelengths.size),
            "wavelengths_used": int(self.wavelengths_used.size),
            "wavelength_range_used": ([float(self.wavelengths_used[0]),
                                       float(self.wavelengths_used[-1])]
                                      if self.wavelengths_used.size else None),
            "lights_used": self.lights_used,
            "left_out": self.left_out,
            "seconds": self.seconds,
            "observer": self.observer,
            "space": self.space,
            "white_balance": self.white_balance,
            "timings": self.timings,
        }
        if self.seconds_full is not None:
            out["seconds_full"] = self.seconds_full
            out["time_saved"] = self.time_saved
        if self.dE00_vs_full is not None:
            out["dE00_vs_full"] = self.dE00_vs_full
        return out


def default_scene(material, lights, *, ambient=None, width: int = 256, height: int = 256) -> Scene:
    """The CLI's scene: a unit sphere at the origin filling the frame, camera on +z.

    The orthographic camera's view is 2 units high, so the sphere touches the
    top and bottom edges of the image.
    """
    from .camera import OrthographicCamera

    return Scene(objects=[Sphere(material)], lights=list(lights), ambient=ambient,
                 camera=OrthographicCamera(position=(0, 0, 5), height=2.0),
                 width=width, height=height)


def delta_e00(xyz_a: np.ndarray, xyz_b: np.ndarray, white_xyz: np.ndarray) -> np.ndarray:
    """CIEDE2000 between two XYZ images relative to ``white_xyz`` (any Y > 0).

    Both images and the white are divided by the white's Y, then
    ``spectra``'s CIEDE2000 (colour-science's ``XYZ_to_Lab`` and
    ``delta_E(method="CIE 2000")``) is applied.  A white with a vanishing X or Z
    (a red laser: CIELAB undefined) is replaced by the equal-energy white of the
    same Y, with a :class:`~brdf.errors.BRDFWarning` (``spectra.grids.lab_white``).
    """
    de, why = _delta_e00_noted(xyz_a, xyz_b, white_xyz)
    if why is not None:
        warnings.warn(why, BRDFWarning, stacklevel=2)
    return de


def _delta_e00_noted(xyz_a, xyz_b, white_xyz):
    """(dE00, reason the white was replaced or None); see :func:`delta_e00`."""
    from spectra.grids import delta_e00 as _de00
    from spectra.grids import lab_white

    white = np.asarray(white_xyz, dtype=float)
    if not white[1] > 0:
        raise BRDFValueError(f"white_xyz must have Y > 0; got {white.tolist()}")
    lab, why = lab_white(white / white[1])
    return _de00(np.asarray(xyz_a) / white[1], np.asarray(xyz_b) / white[1], lab), why


def _to_rgb(xyz: np.ndarray, space: str, white_balance, adaptation, plan: Plan) -> np.ndarray:
    """XYZ -> linear RGB through spectra (never encoded: the image stays linear)."""
    if space.upper() == "XYZ":
        return xyz.copy()
    import spectra

    if white_balance is None or (isinstance(white_balance, str) and white_balance == "none"):
        white = None
    elif isinstance(white_balance, str) and white_balance == "scene":
        if not plan.white_xyz[1] > 0:
            raise BRDFValueError("white_balance='scene' needs a light with visible energy")
        white = plan.white_xyz / plan.white_xyz[1]
    else:
        white = white_balance
    return np.asarray(spectra.xyz_to_rgb(xyz, space=space, adaptation=adaptation, white=white,
                                         encode=False, observer=plan.observer))


def _shade_once(scene: Scene, hits, wl, *, prune: bool, observer, light_tol, band_tol,
                shadows, spectral, precision, progress):
    from .shading import shade

    t0 = time.perf_counter()
    plan = make_plan(scene, hits, wl, observer=observer, light_tol=light_tol,
                     band_tol=band_tol, shadows=shadows, prune=prune)
    t1 = time.perf_counter()
    xyz, cube = shade(scene, hits, plan, shadows=shadows, spectral=spectral,
                      precision=precision, progress=progress)
    t2 = time.perf_counter()
    return plan, xyz, cube, {"plan": t1 - t0, "shade": t2 - t1}


def render(scene: Scene, *, wavelengths=None, observer: str = "CIE 1931 2",
           space: str = "linear Rec.709", white_balance=None, adaptation: str = "Bradford",
           plan: bool = True, light_tol: float = 1e-3,
           band_tol: float = 1e-5, compare_full: bool = False, shadows: bool = True,
           spectral: bool = False, precision: str = "float64",
           progress: bool = False) -> tuple[np.ndarray, RenderReport]:
    """Render ``scene`` spectrally and return linear RGB and a report.

    Parameters
    ----------
    scene : Scene
    wavelengths : array_like (L,), optional
        Band grid (nm) on which the reflectance is sampled; default
        :data:`DEFAULT_WAVELENGTHS` (380-780 nm, 10 nm).  The lights enter
        through 1 nm integration weights whatever the grid.
    observer : str
        ``"CIE 1931 2"`` (default) or ``"CIE 1964 10"``.
    space : str
        Output space of ``spectra.xyz_to_rgb``, always linear (never encoded):
        default ``"linear Rec.709"`` (sRGB primaries, D65 white); ``"ACEScg"``,
        ``"linear Display P3"``...; ``"XYZ"`` returns XYZ.
    white_balance : None, "scene", a light name/Spectrum or an XYZ white
        None (default): no chromatic adaptation, the lights' colour shows (an
        A-lit white looks orange).  ``"scene"``: adapt from the white of the
        scene's lights (and ambient), a white diffuser facing all of them, to
        the space's white; a light or XYZ: adapt from that white.
    adaptation : str
        The transform of the white balance (spectra: "Bradford" default,
        "CAT02", "von Kries").
    plan : bool
        Leave out what the scene does not need (default); False renders
        everything.
    light_tol, band_tol : float
        Tolerances of the plan (:func:`brdf.render.plan.make_plan`).
    compare_full : bool
        Also render without the plan (when the plan left something out) and
        report the time saved and the CIEDE2000 against it.  Both paths are
        warmed up on an 8 x 8 image first so one-off JIT compilation is not
        counted.
    shadows : bool
        Shadow rays to every light.
    spectral : bool
        Keep the band-sampled spectral radiance cube in ``report.spectral``.
    precision : {"float64", "float32"}
        Precision of the material evaluation (default float64).  float32 is
        about 2.5x faster for the compiled models; a test bounds its error
        (dE00 < 1e-3 against float64).
    progress : bool
        A tqdm bar over the lights.

    Returns
    -------
    image : ndarray (H, W, 3)
        Linear RGB (or XYZ); relative units, a white diffuser facing a light
        of intensity 1 has Y = 1.  Background pixels are 0.
    report : RenderReport

    Raises
    ------
    BRDFValueError
        Bad wavelengths or tolerances; errors of the materials and spectra.

    Examples
    --------
    >>> from brdf import models
    >>> from brdf.render import DirectionalLight, default_scene, render
    >>> scene = default_scene(models.create("lambert", albedo=1.0),
    ...                       [DirectionalLight("D65", 1.0, (0, 0, 1))], width=9, height=9)
    >>> img, rep = render(scene, space="XYZ")
    >>> round(float(img[4, 4, 1]), 6)
    1.0
    """
    if not isinstance(scene, Scene):
        raise BRDFValueError(f"scene must be a brdf.render.Scene; got {type(scene).__name__}")
    scene._check_point_lights()  # again: lights or objects may have changed since Scene()
    wl = DEFAULT_WAVELENGTHS if wavelengths is None else as_float_array(wavelengths, "wavelengths")
    wl = np.atleast_1d(wl).astype(float)
    if wl.ndim != 1 or wl.size < 1 or np.any(np.diff(wl) <= 0) or wl[0] <= 0:
        raise BRDFValueError(f"wavelengths must be positive and strictly increasing (nm); got {wl}")
    check_in_range(light_tol, "light_tol", 0.0, 1.0)
    check_in_range(band_tol, "band_tol", 0.0, 1.0, hi_open=True)
    if not isinstance(space, str):
        raise BRDFValueError(f"space must be a colour space name; got {space!r}")
    h, w = scene.height, scene.width
    if compare_full and plan:
        # one-off JIT compilation (numba kernels of the models) must not count as time
        # saved or lost: warm both paths up on an 8 x 8 image first (untimed)
        small = dataclasses.replace(scene, width=min(w, 8), height=min(h, 8))
        for prune in (True, False):
            render(small, wavelengths=wl, observer=observer, space=space,
                   white_balance=white_balance, adaptation=adaptation, plan=prune,
                   light_tol=light_tol, band_tol=band_tol, shadows=shadows,
                   precision=precision)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(scene.lights), desc="render", unit="light", leave=False, delay=0.5)
    t0 = time.perf_counter()
    origins, dirs = scene.camera.rays(w, h)
    hits = intersect(scene, origins, dirs)
    t_hit = time.perf_counter() - t0
    if precision not in ("float64", "float32"):
        raise BRDFValueError(f"precision must be 'float64' or 'float32'; got {precision!r}")
    opts = dict(observer=observer, light_tol=light_tol, band_tol=band_tol, shadows=shadows,
                spectral=spectral, precision=precision)
    pl, xyz_hits, cube, times = _shade_once(scene, hits, wl, prune=plan, progress=bar, **opts)
    xyz = np.zeros((h * w, 3))
    xyz[hits.pixel] = xyz_hits
    lit = np.zeros(h * w, dtype=bool)
    lit[hits.pixel] = pl.lit
    rgb = _to_rgb(xyz, space, white_balance, adaptation, pl)
    seconds = time.perf_counter() - t0
    if bar is not None:
        bar.close()
    report = RenderReport(
        size=(w, h), wavelengths=wl, wavelengths_used=pl.wavelengths,
        lights_used=[pl_.light.describe() for pl_ in pl.lights], left_out=pl.left_out,
        seconds=seconds, observer=observer, space=space, white_balance=white_balance,
        white_xyz=pl.white_xyz, xyz=xyz.reshape(h, w, 3),
        lights_all=[li.describe() for li in scene.lights],
        timings={"intersect": t_hit, **times}, lit=lit.reshape(h, w))
    if spectral:
        full = np.zeros((h * w, pl.wavelengths.size))
        full[hits.pixel] = cube
        report.spectral = full.reshape(h, w, -1)
    if compare_full and plan and pl.left_out:
        t1 = time.perf_counter()
        hits_f = intersect(scene, *scene.camera.rays(w, h))
        _, xyz_f, _, _ = _shade_once(scene, hits_f, wl, prune=False, progress=None, **opts)
        xyz_full = np.zeros((h * w, 3))
        xyz_full[hits_f.pixel] = xyz_f
        _to_rgb(xyz_full, space, white_balance, adaptation, pl)  # same conversion cost
        report.seconds_full = time.perf_counter() - t1
        if pl.white_xyz[1] > 0:
            de, why = _delta_e00_noted(xyz_full[hits.pixel], xyz_hits, pl.white_xyz)
            if why is not None:
                warnings.warn(f"compare_full: {why}", BRDFWarning, stacklevel=2)
            report.dE00_vs_full = {
                "white": "scene" if why is None else "equal-energy",
                "max": float(de.max()) if de.size else 0.0,
                "mean": float(de.mean()) if de.size else 0.0,
                "p99": float(np.percentile(de, 99)) if de.size else 0.0,
                "pixels": int(de.size),
            }
    return rgb.reshape(h, w, 3), report

