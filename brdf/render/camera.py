"""Cameras: orthographic and perspective ray generation.

Both cameras look from ``position`` towards ``look_at`` with ``up`` fixing the
roll.  ``rays(width, height)`` returns one ray per pixel centre, rows from top
to bottom (raster order), as two (height * width, 3) arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import as_float_array, check_in_range, describe
from .._hdf5 import require_memory
from ..errors import BRDFValueError

_BYTES_PER_PIXEL = 256  # rays, hit data and a few spectral bands: a lower bound

__all__ = ["OrthographicCamera", "PerspectiveCamera", "unit_vector"]


def unit_vector(value: Any, name: str) -> np.ndarray:
    """A finite, non-zero 3-vector, normalised; a clear error otherwise."""
    v = as_float_array(value, name)
    if v.shape != (3,):
        raise BRDFValueError(f"{name} must be a 3-vector (x, y, z); got {describe(value)}")
    n = float(np.sqrt(v @ v))
    if n < 1e-12:
        raise BRDFValueError(f"{name} must be a non-zero vector; got {describe(value)}")
    return v / n


def _point(value: Any, name: str) -> np.ndarray:
    v = as_float_array(value, name)
    if v.shape != (3,):
        raise BRDFValueError(f"{name} must be a 3-vector (x, y, z); got {describe(value)}")
    return v


def _look_frame(position, look_at, up):
    gaze = np.asarray(look_at, float) - np.asarray(position, float)
    forward = unit_vector(gaze, "look_at - position")
    up = unit_vector(up, "up")
    right = np.cross(forward, up)
    if np.linalg.norm(right) < 1e-9:
        raise BRDFValueError(
            f"up must not be parallel to the viewing direction; got up={describe(up)}, "
            f"direction={describe(forward)}"
        )
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    return forward, right, true_up


@dataclass
class OrthographicCamera:
    """Parallel projection; ``height`` is the view's extent in scene units (vertical).

    The horizontal extent follows from the image aspect ratio.
    """

    position: Any = (0.0, 0.0, 5.0)
    look_at: Any = (0.0, 0.0, 0.0)
    up: Any = (0.0, 1.0, 0.0)
    height: float = 2.0

    def __post_init__(self):
        self.position = _point(self.position, "camera.position")
        self.look_at = _point(self.look_at, "camera.look_at")
        check_in_range(self.height, "camera.height", 0.0, lo_open=True)
        self.forward, self.right, self.up = _look_frame(self.position, self.look_at, self.up)

    def rays(self, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """Ray origins and unit directions, each (height * width, 3), rows top to bottom."""
        u, v = _pixel_grid(width, height)
        half_h = 0.5 * self.height
        half_w = half_h * width / height
        origins = (
            self.position
            + (u * half_w)[:, None] * self.right
            + (v * half_h)[:, None] * self.up
        )
        dirs = np.broadcast_to(self.forward, origins.shape).copy()
        return origins, dirs


@dataclass
class PerspectiveCamera:
    """Pin-hole projection with a vertical field of view ``fov`` in degrees."""

    position: Any = (0.0, 0.0, 5.0)
    look_at: Any = (0.0, 0.0, 0.0)
    up: Any = (0.0, 1.0, 0.0)
    fov: float = 30.0

    def __post_init__(self):
        self.position = _point(self.position, "camera.position")
        self.look_at = _point(self.look_at, "camera.look_at")
        check_in_range(self.fov, "camera.fov (degrees)", 0.0, 180.0, lo_open=True, hi_open=True)
        self.forward, self.right, self.up = _look_frame(self.position, self.look_at, self.up)

    def rays(self, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
        """Ray origins and unit directions, each (height * width, 3), rows top to bottom."""
        u, v = _pixel_grid(width, height)
        t = np.tan(np.radians(0.5 * self.fov))
        d = (
            self.forward
            + (u * t * width / height)[:, None] * self.right
            + (v * t)[:, None] * self.up
        )
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return np.broadcast_to(self.position, d.shape).copy(), d


def _pixel_grid(width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre coordinates in [-1, 1] (u right, v up), raster order."""
    require_memory(_BYTES_PER_PIXEL * float(width) * float(height), "size", f"{width}x{height}")
    u = (np.arange(width) + 0.5) / width * 2.0 - 1.0
    v = 1.0 - (np.arange(height) + 0.5) / height * 2.0
    uu, vv = np.meshgrid(u, v)
    return uu.ravel(), vv.ravel()
