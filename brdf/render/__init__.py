"""Spectral rendering under non-white lights, leaving out what the scene does not need.

Data flow: :mod:`~brdf.render.scene` (what is there) -> camera rays ->
:mod:`~brdf.render.intersect` (visible points and their shading frames) ->
:mod:`~brdf.render.plan` (the bands, lights, lobes and store slices needed) ->
:mod:`~brdf.render.shading` (spectral per pixel, light-weighted XYZ) ->
``spectra.xyz_to_rgb`` -> :mod:`~brdf.render.images` (EXR, PNG, spectral EXR).

Public entry point: :func:`render`.  Two renders of one scene are compared (CIEDE2000 over
the object's lit pixels, the one pixel set of ``brdf render --reference`` and ``brdf plot``)
by :mod:`~brdf.render.compare`.
"""

from __future__ import annotations

from .camera import OrthographicCamera, PerspectiveCamera
from .compare import ImageComparison, compare_images, compare_renders
from .images import (
    read_exr,
    read_spectral_exr,
    to_display,
    write_exr,
    write_png,
    write_spectral_exr,
)
from .materials import SpatialMaterial
from .pipeline import DEFAULT_WAVELENGTHS, RenderReport, default_scene, delta_e00, render
from .scene import Ambient, DirectionalLight, Plane, PointLight, Scene, Sphere, SwatchGrid

__all__ = [
    "render",
    "RenderReport",
    "DEFAULT_WAVELENGTHS",
    "default_scene",
    "delta_e00",
    "compare_renders",
    "compare_images",
    "ImageComparison",
    "Scene",
    "Sphere",
    "Plane",
    "SwatchGrid",
    "DirectionalLight",
    "PointLight",
    "Ambient",
    "OrthographicCamera",
    "PerspectiveCamera",
    "SpatialMaterial",
    "write_exr",
    "read_exr",
    "write_png",
    "to_display",
    "write_spectral_exr",
    "read_spectral_exr",
]
