"""Looking at materials: in-plane and polar lobe plots, and renders side by side with dE00.

What a user checks first after a fit: :func:`in_plane` / :func:`lobe_figure` draw f_r of
the measured material against one or more fits in the plane of incidence (per RGB channel
or band, log scale) at chosen incidences; :func:`compare_on_sphere` / :func:`sphere_figure`
render them on a sphere under the same lights with the per-pixel CIEDE2000 map.
:func:`plot` does both and writes the PNGs (atomically, ``brdf._atomic.save_figure``).
Every material goes through the material contract (``brdf.materials.load``).
"""

from __future__ import annotations

import os
from pathlib import Path

from .channels import DEFAULT_BANDS, Basis, basis_for, channel_values
from .lobes import InPlane, check_incidences, in_plane, lobe_figure
from .spheres import SphereComparison, compare_on_sphere, de_stats, sphere_figure

__all__ = ["plot", "in_plane", "lobe_figure", "compare_on_sphere", "sphere_figure", "de_stats",
           "basis_for", "channel_values", "Basis", "InPlane", "SphereComparison",
           "DEFAULT_BANDS", "check_incidences", "short_name"]


def plot(materials, lobes_path: str | os.PathLike, *, theta_i=(0.0, 0.5236, 1.0472),
         names=None, bands=None, lights=None, spheres_path: str | os.PathLike | None = None,
         size: tuple[int, int] = (128, 128), wavelengths=None, exposure: float = 0.0,
         tonemap: str = "clip", dpi: int = 110) -> dict:
    """Write the lobe figure and (with ``spheres_path``) the sphere figure; a summary.

    Parameters
    ----------
    materials : sequence
        Materials or specs (:func:`brdf.materials.load`): the measured one first.
    lobes_path : path
        PNG of the in-plane and polar lobe plots.
    theta_i : sequence of float
        Incidences, radians (default 0, 30, 60 degrees).
    names : sequence of str, optional
    bands : sequence of float, optional
        Wavelengths (nm) to draw instead of the measured material's channels.
    lights : sequence of lights, optional
        For the sphere figure (default: D65 from the camera side).
    spheres_path : path, optional
        PNG of the renders and dE00 maps; None skips them.
    size : (width, height)
    wavelengths, exposure, tonemap
        Passed to the renderer and the display transform.

    Returns
    -------
    dict
        ``paths`` written, ``dE00`` (one dict of median / p95 / max per fit), ``basis``.
    """
    from .._atomic import save_figure
    from ..materials import load

    mats = [load(m) for m in materials]
    if names is None:
        names = [short_name(m) for m in materials]
    data = in_plane(mats, theta_i, names=names, bands=bands)
    paths = [str(save_figure(lobe_figure(data), lobes_path, dpi=dpi))]
    out = {"paths": paths, "basis": data.basis.description, "dE00": None}
    if spheres_path is not None:
        if lights is None:
            from ..render import DirectionalLight

            lights = [DirectionalLight("D65", 1.0, (0.0, 0.0, 1.0))]
        cmp = compare_on_sphere(mats, lights, names=names, width=size[0], height=size[1],
                                wavelengths=wavelengths)
        fig = sphere_figure(cmp, exposure=exposure, tonemap=tonemap)
        paths.append(str(save_figure(fig, spheres_path, dpi=dpi)))
        out["dE00"] = {n: s for n, s in zip(names[1:], cmp.stats, strict=True)}
        out["render_seconds"] = cmp.seconds
    return out


def short_name(spec, limit: int = 40) -> str:
    """How a legend names a material spec: a file's name, or the spec text, shortened."""
    if isinstance(spec, (str, os.PathLike)):
        text = str(spec)
        path = text.partition("#")[0]
        name = Path(path).name + text[len(path):] if os.path.isfile(path) else text
    else:
        name = getattr(spec, "name", None) or type(spec).__name__
    return name if len(name) <= limit else name[: limit - 1] + "…"
