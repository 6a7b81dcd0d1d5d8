"""The measured material and its fits rendered side by side on a sphere, with dE00 maps.

Each material is rendered by :func:`brdf.render.render` in the CLI's scene (a unit sphere
filling the frame, orthographic camera on +z, :func:`brdf.render.default_scene`) under the
same lights.  The per-pixel CIEDE2000 between the measured render and a fit's render is
colour-science's ``delta_E(method="CIE 2000")`` on Lab relative to the scene's white (a
white diffuser facing the lights, Y = 1), by :func:`brdf.render.compare_renders`, as
``brdf render --reference`` takes it: its median, 95th percentile and maximum are over the
sphere's pixels that a light (or the ambient term) reaches (:data:`brdf.render.compare.PIXELS`;
the unlit side and the background are left out).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import BRDFValueError
from ..render.compare import de_stats

__all__ = ["SphereComparison", "compare_on_sphere", "sphere_figure", "de_stats"]


@dataclass
class SphereComparison:
    """Renders (linear Rec.709 and XYZ, (H, W, 3)) and dE00 maps against the first."""

    names: list
    rgb: list = field(repr=False)
    xyz: list = field(repr=False)
    mask: np.ndarray = field(repr=False)  # (H, W) bool: the pixels compared (lit sphere)
    white_xyz: np.ndarray = field(repr=False)
    de00: list = field(repr=False)  # one (H, W) map per fit (NaN off the compared pixels)
    stats: list = field(default_factory=list)  # one dict per fit
    lights: list = field(default_factory=list)
    seconds: float = 0.0


def compare_on_sphere(materials, lights, *, names=None, width: int = 128, height: int = 128,
                      wavelengths=None, ambient=None) -> SphereComparison:
    """Render every material on the sphere; dE00 of each later one against the first.

    Parameters
    ----------
    materials : sequence of materials
        The measured material first, then the fits.
    lights : sequence of DirectionalLight / PointLight
    names : sequence of str, optional
    width, height : int
        Image size (pixels).
    wavelengths : array_like, optional
        Band grid of the renderer (default 380-780 nm at 10 nm).
    ambient : Ambient, optional

    Returns
    -------
    SphereComparison
    """
    import time

    from ..render import compare_renders, default_scene, render

    materials = list(materials)
    if not materials:
        raise BRDFValueError("materials must name at least one material")
    names = list(names) if names is not None else [f"material {k}" for k in range(len(materials))]
    t0 = time.perf_counter()
    reports, rgbs = [], []
    for m in materials:
        scene = default_scene(m, lights, ambient=ambient, width=width, height=height)
        img, rep = render(scene, wavelengths=wavelengths, space="linear Rec.709")
        rgbs.append(img)
        reports.append(rep)
    cmps = [compare_renders(reports[0], rep) for rep in reports[1:]]
    maps, stats = [c.de00 for c in cmps], [c.stats for c in cmps]
    mask, white = reports[0].lit, reports[0].white_xyz
    xyzs = [rep.xyz for rep in reports]
    return SphereComparison(names, rgbs, xyzs, mask, np.asarray(white), maps, stats,
                            [li.describe() for li in lights], time.perf_counter() - t0)


def sphere_figure(cmp: SphereComparison, *, exposure: float = 0.0, tonemap: str = "clip",
                  title: str | None = None):
    """A matplotlib Figure: one row per fit, measured | fit | dE00 map (colour bar)."""
    from matplotlib.figure import Figure

    from ..render import to_display

    rows = max(1, len(cmp.de00))
    cols = 3 if cmp.de00 else 1
    fig = Figure(figsize=(3.4 * cols + 0.8, 3.4 * rows + 0.9), layout="constrained")
    finite = [m[np.isfinite(m)] for m in cmp.de00]
    vmax = max([1.0] + [float(np.percentile(v, 99)) for v in finite if v.size])
    shown = [to_display(img, exposure=exposure, tonemap=tonemap) for img in cmp.rgb]
    for r in range(rows):
        ax = fig.add_subplot(rows, cols, r * cols + 1)
        ax.imshow(shown[0])
        ax.set_title(f"{cmp.names[0]}\n(measured)", fontsize=9)
        ax.set_axis_off()
        if not cmp.de00:
            break
        ax = fig.add_subplot(rows, cols, r * cols + 2)
        ax.imshow(shown[r + 1])
        ax.set_title(f"{cmp.names[r + 1]}\n(fit)", fontsize=9)
        ax.set_axis_off()
        ax = fig.add_subplot(rows, cols, r * cols + 3)
        im = ax.imshow(np.ma.masked_invalid(cmp.de00[r]), cmap="magma", vmin=0.0, vmax=vmax)
        s = cmp.stats[r]
        ax.set_title(f"ΔE00 over {s['pixels']} lit pixels: median {s['median']:.2f}, "
                     f"p95 {s['p95']:.2f}, max {s['max']:.2f}", fontsize=9)
        ax.set_axis_off()
        fig.colorbar(im, ax=ax, shrink=0.8, label="ΔE00 (CIEDE2000)")
    lights = ", ".join(f"{li['spectrum']} ({li['type']})" for li in cmp.lights)
    fig.suptitle(title or f"On a sphere under {lights}; sRGB display, exposure {exposure:g} "
                          f"stops, {tonemap}", fontsize=10)
    return fig
