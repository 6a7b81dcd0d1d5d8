"""The plan: before shading, work out what the scene needs and leave the rest out.

:func:`make_plan` looks at the scene (its lights, their spectra and
intensities, the visible points) and decides

1. **lights** to leave out: zero intensity or zero visible energy; no visible
   point that faces both the light and the camera (exact: such a light adds
   0); a light whose white-diffuser irradiance I g max(0, cos θi) is at most
   ``light_tol`` of the other kept lights' (and ambient's) at *every* visible
   point (so a weak light that alone reaches some point is kept);
2. **bands** to leave out: wavelengths where every remaining light x CMF
   contributes (almost) nothing (``spectra.significant_bands``: for every
   light and channel the left-out share stays <= ``band_tol`` of the white's);
   the lights' weights are then rebuilt on the kept grid;
3. **lobes** to leave out: lobes of a sum that are identically zero
   (a scale parameter such as ``kd``/``ks``/``albedo`` that is 0 at every
   wavelength) -- see :mod:`brdf.render.reduce`;
4. **store slices**: a tabulated material is asked only for the wavelengths
   (and incident angles) the plan keeps, through ``table.sel`` so a lazy HDF5
   table reads only those chunks; an isotropic table is queried in its
   reduced (θi, θo, φd) form.

Everything left out is listed in ``Plan.left_out`` (one dict each, with the
reason); the render report adds the time saved and the measured dE00 against
the full render.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._checks import check_in_range
from ..materials import as_material
from .intersect import Hits, to_local
from .reduce import reduce_material
from .scene import Scene
from .shading import lit_mask

__all__ = ["Plan", "PlannedLight", "make_plan", "light_weights"]


@dataclass
class PlannedLight:
    """A light kept by the plan, with its weights on the kept bands."""

    light: Any
    index: int
    intensity: float
    weights: np.ndarray  # (L, 3) on plan.wavelengths
    spectrum: np.ndarray  # (L,) normalised spectrum at the bands (spectral output only)
    bound: float = 1.0  # largest Y it gives a white diffuser in this scene
    mask: np.ndarray | None = None  # (M,) visible points it lights (shading reuses it)
    wi: np.ndarray | None = None  # (M, 3) world direction towards the light
    g: np.ndarray | None = None  # (M,) irradiance factor (1 or 1/d^2)


@dataclass
class Plan:
    """What the shading computes; see :func:`make_plan`."""

    wavelengths: np.ndarray
    all_wavelengths: np.ndarray
    lights: list
    materials: list
    ambient_xyz: np.ndarray | None
    ambient_spectrum: np.ndarray | None
    white_xyz: np.ndarray  # XYZ of a white diffuser facing every light (and ambient)
    observer: str
    left_out: list = field(default_factory=list)
    lit: np.ndarray | None = None  # (M,) visible points some light (or the ambient) lights

def _normalised_spectrum(spd, wavelengths: np.ndarray, observer: str) -> np.ndarray:
    """E(λ_k) scaled so that ∫ E ȳ dλ (1 nm) = 1: the band-sampled light of the cube."""
    import spectra

    obs = spectra.observer(observer)
    norm = float(np.sum(spd.interp(obs.wavelengths) * obs.values[:, 1]))
    if norm <= 0.0:
        return np.zeros(wavelengths.size)
    return spd.interp(wavelengths) / norm


def _white(spd, observer: str) -> np.ndarray:
    """XYZ (Y = 1) of a white diffuser facing the light; 0 for a zero-energy light."""
    import spectra

    xyz = spectra.light_tristimulus(spd, observer)
    return xyz / xyz[1] if xyz[1] > 0 else np.zeros(3)


def light_weights(spd, wavelengths: np.ndarray, observer: str) -> np.ndarray:
    """spectra's (L, 3) weights of a light (white diffuser facing it at Y = 1)."""
    import spectra

    return np.asarray(spectra.xyz_weights(spd, wavelengths, observer=observer), dtype=float)


def make_plan(scene: Scene, hits: Hits, wavelengths: np.ndarray, *, observer: str = "CIE 1931 2",
              light_tol: float = 1e-3, band_tol: float = 1e-5, shadows: bool = True,
              prune: bool = True) -> Plan:
    """Decide the bands, lights, lobes and store slices the render needs.

    Parameters
    ----------
    scene, hits : the scene and its visible points (from :func:`intersect`).
    wavelengths : ndarray (L,)
        The full band grid (nm).
    observer : str
    light_tol : float
        Leave out a light that adds at most this fraction of the other lights'
        irradiance at every visible point (a diffuse-surface bound; the dE00
        against the full render is measured, not assumed).  0 leaves out only
        lights that add exactly 0.
    band_tol : float
        Leave out the weakest bands while, for every light and channel, their
        share of the white's tristimulus stays at or below this (< 1).  0
        leaves out only exact zeros.
    shadows : bool
        Whether the render casts shadows (a light fully occluded is left out).
    prune : bool
        False gives the full plan: every light, band and lobe (the reference
        of the dE00 comparison).

    Returns
    -------
    Plan
    """
    check_in_range(light_tol, "light_tol", 0.0, 1.0)
    check_in_range(band_tol, "band_tol", 0.0, 1.0, hi_open=True)
    wl = np.asarray(wavelengths, dtype=float)
    left_out: list[dict] = []
    lights, lit = _candidate_lights(scene, hits, wl, observer, shadows, prune, left_out)
    if prune and lights:
        lights = _drop_weak_lights(lights, hits, scene.ambient, light_tol, left_out)
    use_amb = _ambient_in_use(scene.ambient, prune, left_out)
    if use_amb:
        lit[:] = True
    keep = (_significant_bands(lights, scene.ambient if use_amb else None, wl, band_tol,
                               observer, left_out)
            if prune else np.ones(wl.size, dtype=bool))
    kept = wl[keep]
    _weights_on(lights, kept, observer)
    amb_xyz, amb_spec = (_ambient_terms(scene.ambient, kept, observer)
                         if use_amb and kept.size else (None, None))
    materials = _materials(scene, hits, lights, kept, prune, left_out)
    return Plan(wavelengths=kept, all_wavelengths=wl, lights=lights, materials=materials,
                ambient_xyz=amb_xyz, ambient_spectrum=amb_spec,
                white_xyz=_scene_white(scene, use_amb, observer), observer=observer,
                left_out=left_out, lit=lit)


def _candidate_lights(scene: Scene, hits: Hits, wl: np.ndarray, observer: str, shadows: bool,
                      prune: bool, left_out: list) -> tuple[list, np.ndarray]:
    """The lights worth shading (all of them unless ``prune``) and the points lit (M,).

    With ``prune``, a light of zero intensity, zero visible energy or lighting no visible
    point facing the camera is left out (noted in ``left_out``).  The lit points are
    those any light of non-zero intensity and visible energy reaches, either way.
    """
    wo_z = to_local(hits, hits.wo)[:, 2] if len(hits) else np.zeros(0)
    lit = np.zeros(len(hits), dtype=bool)
    candidates = []
    for j, light in enumerate(scene.lights):
        w = light_weights(light.spectrum, wl, observer)
        visible = light.intensity != 0.0 and bool(np.any(w))
        if prune and light.intensity == 0.0:
            left_out.append({"what": "light", "name": light.name, "index": j,
                             "why": "zero intensity"})
            continue
        if prune and not visible:
            left_out.append({"what": "light", "name": light.name, "index": j,
                             "why": "zero visible energy (light x CMF is 0)"})
            continue
        mask, wi, g = lit_mask(scene, hits, light, wo_z, shadows)
        reaches = bool(np.any(mask))
        if visible:
            lit |= mask
        if prune and not reaches:
            left_out.append({"what": "light", "name": light.name, "index": j,
                             "why": "lights no visible point facing the camera"})
            continue
        bound = light.intensity * (float(np.max(g[mask])) if reaches else 1.0)
        candidates.append(PlannedLight(light, j, light.intensity, w, np.zeros(0), bound,
                                       mask, wi, g))
    return candidates, lit


def _ambient_in_use(amb, prune: bool, left_out: list) -> bool:
    """Whether the ambient term is shaded (non-zero intensity); a zero one is noted."""
    use = amb is not None and amb.intensity > 0.0
    if amb is not None and not use and prune:
        left_out.append({"what": "ambient", "name": amb.name, "why": "zero intensity"})
    return use


def _significant_bands(lights: list, amb, wl: np.ndarray, band_tol: float, observer: str,
                       left_out: list) -> np.ndarray:
    """(L,) bool: the bands some kept light (or the ambient) x CMF needs; the rest noted."""
    import spectra

    spds = [c.light.spectrum for c in lights] + ([amb.spectrum] if amb is not None else [])
    keep = (spectra.significant_bands(spds, wl, tol=band_tol, observer=observer)
            if spds else np.zeros(wl.size, dtype=bool))
    if not keep.all():
        gone = wl[~keep]
        left_out.append({"what": "bands", "count": int(gone.size),
                         "wavelengths": gone.tolist(),
                         "why": f"every light x CMF carries <= band_tol ({band_tol:g}) of "
                                f"its white's tristimulus there (spectra.significant_bands)"})
    return keep


def _weights_on(lights: list, kept: np.ndarray, observer: str) -> None:
    """Rebuild each kept light's weights and band spectrum on the kept grid (in place).

    The reflectance there is interpolated (and held at the end values) over the left-out
    bands instead of being set to 0.
    """
    for c in lights:
        c.weights = (light_weights(c.light.spectrum, kept, observer) if kept.size
                     else np.zeros((0, 3)))
        c.spectrum = _normalised_spectrum(c.light.spectrum, kept, observer)


def _ambient_terms(amb, kept: np.ndarray, observer: str) -> tuple[np.ndarray, np.ndarray]:
    """The ambient term's constant XYZ (3,) and band spectrum (L,) on the kept grid."""
    ka = amb.ka if isinstance(amb.ka, (int, float)) else amb.ka.interp(kept)
    ka_ia = np.broadcast_to(amb.intensity * np.asarray(ka, dtype=float), kept.shape)
    return (ka_ia @ light_weights(amb.spectrum, kept, observer),
            ka_ia * _normalised_spectrum(amb.spectrum, kept, observer))


def _scene_white(scene: Scene, use_amb: bool, observer: str) -> np.ndarray:
    """XYZ of a white diffuser facing every light (and the ambient term)."""
    white = sum((_white(li.spectrum, observer) * li.intensity for li in scene.lights),
                np.zeros(3))
    if use_amb:
        white = white + _white(scene.ambient.spectrum, observer) * scene.ambient.intensity
    return white


def _materials(scene: Scene, hits: Hits, lights: list, kept: np.ndarray, prune: bool,
               left_out: list) -> list:
    """The scene's materials as the shading evaluates them (reduced when ``prune``)."""
    materials = []
    for k, mat in enumerate(scene.materials()):
        mat = as_material(mat, f"scene material {k}")
        if prune:
            sel = hits.material == k
            incident = _incident_range(hits, lights, sel) if hasattr(mat, "narrowed") else None
            mat, notes = reduce_material(mat, kept, incident)
            for note in notes:
                note.setdefault("material", k)
                left_out.append(note)
        materials.append(mat)
    return materials


def _irradiance_y(c: PlannedLight, hits: Hits) -> np.ndarray:
    """Y a white diffuser gets from light ``c`` at every visible point: I g max(0, cos θi)."""
    cos = np.einsum("ij,ij->i", c.wi, hits.normal)
    return np.where(c.mask, c.intensity * c.g * np.maximum(cos, 0.0), 0.0)


def _drop_weak_lights(candidates: list, hits: Hits, ambient, light_tol: float,
                      left_out: list) -> list:
    """Leave out lights that add <= light_tol of what the kept lights give, at every point.

    Greedy, weakest first: light c goes when, at every visible point, the
    white-diffuser Y of c plus that of the lights already left out stays <=
    ``light_tol`` x the Y of the remaining lights (and ambient).  A light that is
    the only one reaching some point is therefore always kept.
    """
    ys = [_irradiance_y(c, hits) for c in candidates]
    amb = 0.0
    if ambient is not None and ambient.intensity > 0.0:
        ka = ambient.ka if isinstance(ambient.ka, (int, float)) else float(
            np.min(ambient.ka.values))
        amb = ambient.intensity * max(float(ka), 0.0)
    kept = list(range(len(candidates)))
    dropped_y = np.zeros(len(hits))
    for k in sorted(kept, key=lambda k: float(ys[k].max())):
        rest = sum((ys[m] for m in kept if m != k), np.zeros(len(hits))) + amb
        if np.all(dropped_y + ys[k] <= light_tol * rest):
            kept.remove(k)
            dropped_y += ys[k]
            c = candidates[k]
            ratio = float(np.max(ys[k] / np.where(rest > 0, rest, np.inf)))
            left_out.append({"what": "light", "name": c.light.name, "index": c.index,
                             "why": f"adds at most {ratio:.3g} of the other lights' "
                                    f"irradiance at every visible point (light_tol "
                                    f"{light_tol:g})"})
    return [candidates[k] for k in kept]


def _incident_range(hits, lights, sel) -> tuple[float, float] | None:
    """The range of θi (radians) the material sees over the kept lights; None if unlit."""
    lo, hi = np.inf, -np.inf
    for c in lights:
        idx = np.flatnonzero(c.mask & sel)
        if idx.size == 0:
            continue
        n = hits.normal[idx]
        cos = np.einsum("ij,ij->i", c.wi[idx], n)
        sin = np.linalg.norm(np.cross(c.wi[idx], n), axis=1)
        theta = np.arctan2(sin, cos)
        lo, hi = min(lo, float(theta.min())), max(hi, float(theta.max()))
    return None if lo > hi else (lo, hi)
