"""Ray-object intersection and the local shading frame of each hit.

Every function is vectorised over rays.  The result, :class:`Hits`, holds the
visible pixels only (compact arrays), with the world-space position, the
shading frame (normal +z, tangent +x, bitangent +y, ``../shared/CONVENTIONS.md``),
texture coordinates ``x, y`` and the index of the material in
``Scene.materials()``.  Normals are *not* turned towards the camera: a surface
seen from its back has ``wo.z < 0`` and shades black, as a BRDF must.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import stable_tangent
from .scene import Plane, Scene, Sphere, SwatchGrid

__all__ = ["Hits", "intersect", "occluded", "to_local"]

_EPS = 1e-9


@dataclass
class Hits:
    """Visible surface points: compact arrays over the M hit pixels."""

    pixel: np.ndarray  # (M,) flat pixel index
    position: np.ndarray  # (M, 3)
    normal: np.ndarray  # (M, 3)
    tangent: np.ndarray  # (M, 3)
    bitangent: np.ndarray  # (M, 3)
    wo: np.ndarray  # (M, 3) world direction towards the camera
    uv: np.ndarray  # (M, 2) texture coordinates x, y
    material: np.ndarray  # (M,) index into Scene.materials()
    n_pixels: int

    def __len__(self) -> int:
        return int(self.pixel.size)


def to_local(h: Hits, w: np.ndarray, index: np.ndarray | slice = slice(None)) -> np.ndarray:
    """World directions ``w`` (M, 3) expressed in the hits' shading frames.

    The frames are orthonormal to rounding, so unit vectors stay unit to ~1e-16.
    """
    t, b, n = h.tangent[index], h.bitangent[index], h.normal[index]
    out = np.empty(w.shape)
    wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
    for k, axis in enumerate((t, b, n)):  # three axes, each vectorised over the hits
        out[:, k] = wx * axis[:, 0] + wy * axis[:, 1] + wz * axis[:, 2]
    return out


def _sphere(obj: Sphere, o, d):
    oc = o - obj.center
    b = np.einsum("ij,ij->i", d, oc)
    c = np.einsum("ij,ij->i", oc, oc) - obj.radius**2
    disc = b * b - c
    ok = disc >= 0.0
    s = np.sqrt(np.where(ok, disc, 0.0))
    t0, t1 = -b - s, -b + s
    t = np.where(t0 > _EPS, t0, t1)
    return np.where(ok & (t > _EPS), t, np.inf)


def _sphere_frame(obj: Sphere, p):
    n = (p - obj.center) / obj.radius
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    theta = np.arctan2(np.hypot(n[:, 0], n[:, 1]), n[:, 2])
    phi = np.mod(np.arctan2(n[:, 1], n[:, 0]), 2.0 * np.pi)
    uv = np.stack([phi / (2.0 * np.pi), theta / np.pi], axis=-1)
    if obj.flip_normals:
        n = -n
    t = stable_tangent(n)
    return n, t, np.cross(n, t), uv


def _plane_t(point, normal, o, d):
    denom = d @ normal
    safe = np.where(np.abs(denom) < 1e-300, 1.0, denom)
    t = ((point - o) @ normal) / safe
    return np.where((np.abs(denom) >= 1e-300) & (t > _EPS), t, np.inf)


def _plane(obj: Plane, o, d):
    t = _plane_t(obj.point, obj.normal, o, d)
    if obj.size is not None:
        p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d - obj.point
        inside = (np.abs(p @ obj.tangent) <= 0.5 * obj.size[0]) & (
            np.abs(p @ obj.bitangent) <= 0.5 * obj.size[1]
        )
        t = np.where(inside, t, np.inf)
    return t


def _plane_frame(obj: Plane, p):
    q = p - obj.point
    s, r = q @ obj.tangent, q @ obj.bitangent
    if obj.size is not None:
        uv = np.stack([s / obj.size[0] + 0.5, r / obj.size[1] + 0.5], axis=-1)
    else:
        uv = np.stack([s, r], axis=-1) / obj.texture_scale
    sign = -1.0 if obj.flip_normals else 1.0
    m = p.shape[0]
    n = np.broadcast_to(sign * obj.normal, (m, 3))
    t = np.broadcast_to(obj.tangent, (m, 3))
    return n, t, np.broadcast_to(sign * obj.bitangent, (m, 3)), uv


def _grid_cells(obj: SwatchGrid, p):
    q = p - obj.center
    s, r = q @ obj.tangent, q @ obj.bitangent
    pitch = obj.swatch + obj.gap
    total_w = obj.cols * obj.swatch + (obj.cols - 1) * obj.gap
    total_h = obj.rows * obj.swatch + (obj.rows - 1) * obj.gap
    a = s + 0.5 * total_w
    c = 0.5 * total_h - r
    col = np.floor(a / pitch)
    row = np.floor(c / pitch)
    fx = (a - col * pitch) / obj.swatch
    fy = (c - row * pitch) / obj.swatch
    index = row * obj.cols + col
    inside = (
        (col >= 0) & (col < obj.cols) & (row >= 0) & (fx <= 1.0) & (fy <= 1.0)
        & (index < len(obj.materials))
    )
    return inside, np.where(inside, index, 0).astype(np.int64), np.stack([fx, 1.0 - fy], axis=-1)


def _grid(obj: SwatchGrid, o, d):
    t = _plane_t(obj.center, obj.normal, o, d)
    p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    inside, _, _ = _grid_cells(obj, p)
    return np.where(inside, t, np.inf)


def _distance(obj, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """Ray parameter of the nearest hit of each ray with one object (inf: no hit)."""
    if isinstance(obj, Sphere):
        return _sphere(obj, origins, dirs)
    if isinstance(obj, Plane):
        return _plane(obj, origins, dirs)
    return _grid(obj, origins, dirs)


def intersect(scene: Scene, origins: np.ndarray, dirs: np.ndarray) -> Hits:
    """Nearest hit of every ray with the scene's objects.

    Parameters
    ----------
    scene : Scene
    origins, dirs : ndarray (N, 3)
        Ray origins and unit directions (world space).

    Returns
    -------
    Hits
        The visible points, their shading frames and material indices.
    """
    n_rays = origins.shape[0]
    best = np.full(n_rays, np.inf)
    which = np.full(n_rays, -1, dtype=np.int64)
    for k, obj in enumerate(scene.objects):
        t = _distance(obj, origins, dirs)
        closer = t < best
        best = np.where(closer, t, best)
        which = np.where(closer, k, which)
    pixel = np.flatnonzero(which >= 0)
    m = pixel.size
    pos = origins[pixel] + best[pixel, None] * dirs[pixel]
    normal = np.empty((m, 3))
    tangent = np.empty((m, 3))
    bitangent = np.empty((m, 3))
    uv = np.empty((m, 2))
    material = np.empty(m, dtype=np.int64)
    mats = scene.materials()

    def mat_index(mat):
        return next(i for i, x in enumerate(mats) if x is mat)

    for k, obj in enumerate(scene.objects):
        sel = which[pixel] == k
        if not np.any(sel):
            continue
        p = pos[sel]
        if isinstance(obj, Sphere):
            n, t, b, c = _sphere_frame(obj, p)
            material[sel] = mat_index(obj.material)
        elif isinstance(obj, Plane):
            n, t, b, c = _plane_frame(obj, p)
            material[sel] = mat_index(obj.material)
        else:
            _, cell, c = _grid_cells(obj, p)
            lookup = np.array([mat_index(mt) for mt in obj.materials], dtype=np.int64)
            material[sel] = lookup[cell]
            sign = -1.0 if obj.flip_normals else 1.0
            n = np.broadcast_to(sign * obj.normal, p.shape)
            t = np.broadcast_to(obj.tangent, p.shape)
            b = np.broadcast_to(sign * obj.bitangent, p.shape)
        normal[sel], tangent[sel], bitangent[sel], uv[sel] = n, t, b, c
    return Hits(pixel=pixel, position=pos, normal=normal, tangent=tangent, bitangent=bitangent,
                wo=-dirs[pixel], uv=uv, material=material, n_pixels=n_rays)


def occluded(scene: Scene, origins: np.ndarray, dirs: np.ndarray, max_t: np.ndarray) -> np.ndarray:
    """Whether each ray meets any object before distance ``max_t`` (shadow rays)."""
    blocked = np.zeros(origins.shape[0], dtype=bool)
    for obj in scene.objects:
        t = _distance(obj, origins, dirs)
        blocked |= t < max_t
    return blocked
