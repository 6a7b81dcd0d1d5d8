"""Scene description: cameras, objects, lights, ambient term.

A :class:`Scene` is plain data; nothing here shades or intersects.  Units:
positions and sizes in scene units (metres by convention), angles in degrees
only where a camera's field of view is given (documented), directions are
world-space vectors (normalised on construction).

Light units (``../shared/CONVENTIONS.md``, relative photometry)
-------------------------------------------------------------
A light's ``intensity`` of 1 is the irradiance at which a perfect white
diffuser facing the light shows ``Y = 1``.  Its ``spectrum`` only fixes the
*shape* of the spectral power distribution; the renderer normalises it with
``spectra.xyz_weights`` so that the white diffuser's ``Y`` equals the
intensity.  A point light's intensity is the same quantity at distance 1; it
falls off as ``1 / d**2``.  The ambient term adds ``k_a(λ) I_a(λ)``, with
``I_a`` normalised the same way (``k_a = 1`` under intensity 1 gives ``Y = 1``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._checks import as_float_array, check_in_range, describe
from ..errors import BRDFTypeError, BRDFValueError
from .camera import OrthographicCamera, PerspectiveCamera, _point, unit_vector

__all__ = [
    "OrthographicCamera",
    "PerspectiveCamera",
    "Sphere",
    "Plane",
    "SwatchGrid",
    "DirectionalLight",
    "PointLight",
    "Ambient",
    "Scene",
    "as_spectrum",
    "unit_vector",
]


def as_spectrum(value: Any, name: str):
    """A :class:`spectra.Spectrum` from a Spectrum, a light name / CSV path or a number.

    A number ``c`` is a flat spectrum of value ``c`` over 360-830 nm (used for
    grey ``k_a`` and equal-energy lights).
    """
    import spectra

    if hasattr(value, "wavelengths") and hasattr(value, "values"):
        return value
    if isinstance(value, str):
        return spectra.light(value)
    if isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool):
        wl = np.arange(360.0, 831.0, 1.0)
        return spectra.Spectrum(wl, np.full(wl.shape, float(value)), name=f"flat {value:g}")
    raise BRDFTypeError(
        f"{name} must be a spectra.Spectrum, a light name or a number; got {describe(value)}"
    )


@dataclass
class Sphere:
    """A sphere; texture coordinates x = φ / 2π, y = θ / π (normalised [0, 1])."""

    material: Any
    center: Any = (0.0, 0.0, 0.0)
    radius: float = 1.0
    flip_normals: bool = False

    def __post_init__(self):
        self.center = _point(self.center, "sphere.center")
        check_in_range(self.radius, "sphere.radius", 0.0, lo_open=True)


@dataclass
class Plane:
    """A plane through ``point`` with ``normal``; optional rectangular extent.

    ``tangent`` fixes the texture/shading x axis (projected onto the plane);
    texture coordinates are the offsets along tangent and bitangent divided by
    ``texture_scale`` (scene units per texture unit).  ``size`` = (sx, sy) limits
    the plane to a rectangle centred at ``point``; ``None`` is unbounded.
    """

    material: Any
    point: Any = (0.0, 0.0, 0.0)
    normal: Any = (0.0, 0.0, 1.0)
    tangent: Any = None
    size: Any = None
    texture_scale: float = 1.0
    flip_normals: bool = False

    def __post_init__(self):
        self.point = _point(self.point, "plane.point")
        self.normal = unit_vector(self.normal, "plane.normal")
        if self.tangent is None:
            from ..geometry import stable_tangent

            self.tangent = stable_tangent(self.normal[None])[0]
        else:
            t = unit_vector(self.tangent, "plane.tangent")
            t = t - (t @ self.normal) * self.normal
            if np.linalg.norm(t) < 1e-9:
                raise BRDFValueError(
                    f"plane.tangent must not be parallel to the normal; got {describe(t)}")
            self.tangent = t / np.linalg.norm(t)
        self.bitangent = np.cross(self.normal, self.tangent)
        if self.size is not None:
            self.size = as_float_array(self.size, "plane.size")
            if self.size.shape != (2,) or np.any(self.size <= 0):
                raise BRDFValueError(
                    f"plane.size must be two positive numbers; got {describe(self.size)}")
        check_in_range(self.texture_scale, "plane.texture_scale", 0.0, lo_open=True)


@dataclass
class SwatchGrid:
    """A planar grid of square swatches, one material each, filled row by row.

    ``materials`` is a flat list (rows x cols, row-major from the top-left);
    each swatch is ``swatch`` units wide with ``gap`` units between them; the
    grid lies in the plane through ``center`` with ``normal`` and ``up``.
    Texture coordinates inside a swatch are normalised [0, 1].
    """

    materials: list
    cols: int
    center: Any = (0.0, 0.0, 0.0)
    normal: Any = (0.0, 0.0, 1.0)
    up: Any = (0.0, 1.0, 0.0)
    swatch: float = 1.0
    gap: float = 0.1
    flip_normals: bool = False

    def __post_init__(self):
        if not isinstance(self.materials, (list, tuple)) or len(self.materials) == 0:
            raise BRDFValueError(
                f"swatches.materials must be a non-empty list; got {describe(self.materials)}"
            )
        if int(self.cols) < 1:
            raise BRDFValueError(f"swatches.cols must be >= 1; got {self.cols!r}")
        self.cols = int(self.cols)
        self.rows = -(-len(self.materials) // self.cols)
        self.center = _point(self.center, "swatches.center")
        self.normal = unit_vector(self.normal, "swatches.normal")
        up = unit_vector(self.up, "swatches.up")
        right = np.cross(up, self.normal)
        if np.linalg.norm(right) < 1e-9:
            raise BRDFValueError("swatches.up must not be parallel to swatches.normal")
        self.tangent = right / np.linalg.norm(right)
        self.bitangent = np.cross(self.normal, self.tangent)
        check_in_range(self.swatch, "swatches.swatch", 0.0, lo_open=True)
        check_in_range(self.gap, "swatches.gap", 0.0)


@dataclass
class DirectionalLight:
    """A light at infinity; ``direction`` points from the scene towards the light."""

    spectrum: Any = "D65"
    intensity: float = 1.0
    direction: Any = (0.0, 0.0, 1.0)
    name: str | None = None

    def __post_init__(self):
        self.spectrum = as_spectrum(self.spectrum, "light.spectrum")
        check_in_range(self.intensity, "light.intensity", 0.0)
        self.intensity = float(self.intensity)
        self.direction = unit_vector(self.direction, "light.direction")
        if self.name is None:
            self.name = getattr(self.spectrum, "name", None) or "light"

    def describe(self) -> dict:
        return {"type": "directional", "spectrum": self.name, "intensity": self.intensity,
                "direction": self.direction.tolist()}


@dataclass
class PointLight:
    """An isotropic point light; irradiance ``intensity / d**2`` facing it."""

    spectrum: Any = "D65"
    intensity: float = 1.0
    position: Any = (0.0, 0.0, 3.0)
    name: str | None = None

    def __post_init__(self):
        self.spectrum = as_spectrum(self.spectrum, "light.spectrum")
        check_in_range(self.intensity, "light.intensity", 0.0)
        self.intensity = float(self.intensity)
        self.position = _point(self.position, "light.position")
        if self.name is None:
            self.name = getattr(self.spectrum, "name", None) or "light"

    def describe(self) -> dict:
        return {"type": "point", "spectrum": self.name, "intensity": self.intensity,
                "position": self.position.tolist()}


@dataclass
class Ambient:
    """The ambient term ``k_a(λ) I_a(λ)``; ``ka`` a number or a reflectance Spectrum."""

    spectrum: Any = "D65"
    intensity: float = 1.0
    ka: Any = 1.0
    name: str | None = None

    def __post_init__(self):
        self.spectrum = as_spectrum(self.spectrum, "ambient.spectrum")
        check_in_range(self.intensity, "ambient.intensity", 0.0)
        self.intensity = float(self.intensity)
        if isinstance(self.ka, (int, float)):
            check_in_range(self.ka, "ambient.ka", 0.0)
        else:
            self.ka = as_spectrum(self.ka, "ambient.ka")
        if self.name is None:
            self.name = getattr(self.spectrum, "name", None) or "ambient"

    def describe(self) -> dict:
        ka = self.ka if isinstance(self.ka, (int, float)) else getattr(self.ka, "name", "spectrum")
        return {"type": "ambient", "spectrum": self.name, "intensity": self.intensity, "ka": ka}


@dataclass
class Scene:
    """Camera, objects, lights (any number, by superposition) and an optional ambient term."""

    objects: list
    lights: list = field(default_factory=list)
    camera: Any = None
    ambient: Ambient | None = None
    width: int = 256
    height: int = 256

    def __post_init__(self):
        if self.camera is None:
            self.camera = OrthographicCamera()
        if not isinstance(self.objects, (list, tuple)):
            self.objects = [self.objects]
        if not isinstance(self.lights, (list, tuple)):
            self.lights = [self.lights]
        self.objects = list(self.objects)
        self.lights = list(self.lights)
        for i, light in enumerate(self.lights):
            if not isinstance(light, (DirectionalLight, PointLight)):
                raise BRDFTypeError(
                    f"scene.lights[{i}] must be a DirectionalLight or PointLight; "
                    f"got {describe(light)}"
                )
        for i, obj in enumerate(self.objects):
            if not isinstance(obj, (Sphere, Plane, SwatchGrid)):
                raise BRDFTypeError(
                    f"scene.objects[{i}] must be a Sphere, Plane or SwatchGrid; got {describe(obj)}"
                )
        self._check_point_lights()
        for name in ("width", "height"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise BRDFValueError(f"scene.{name} must be a positive integer; got {v!r}")

    def _check_point_lights(self) -> None:
        """Refuse a point light inside a sphere seen from outside: the sphere's outer
        surface faces away from it everywhere, so the light adds nothing to it (a light
        exactly on the surface, the limit, is allowed: it lights nothing either, and the
        renderer's guards keep its image finite)."""
        for i, light in enumerate(self.lights):
            if not isinstance(light, PointLight):
                continue
            for j, obj in enumerate(self.objects):
                if not isinstance(obj, Sphere) or obj.flip_normals:
                    continue
                d = float(np.linalg.norm(np.asarray(light.position) - np.asarray(obj.center)))
                if d < obj.radius:
                    raise BRDFValueError(
                        f"scene.lights[{i}].position {tuple(np.round(light.position, 6))} lies "
                        f"inside scene.objects[{j}] (a sphere of radius {obj.radius:.6g}, "
                        f"distance {d:.6g} from its centre), so it lights none of its outer "
                        "surface; expected a position outside the sphere (or flip_normals="
                        "True to render the inside)")

    def materials(self) -> list:
        """Every distinct material, in object order (swatches expanded)."""
        out = []
        for obj in self.objects:
            mats = obj.materials if isinstance(obj, SwatchGrid) else [obj.material]
            for m in mats:
                if not any(m is o for o in out):
                    out.append(m)
        return out

    def describe(self) -> dict:
        return {
            "camera": type(self.camera).__name__,
            "size": [self.width, self.height],
            "objects": [type(o).__name__ for o in self.objects],
            "lights": [light.describe() for light in self.lights],
            "ambient": None if self.ambient is None else self.ambient.describe(),
        }
