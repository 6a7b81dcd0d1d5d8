"""The verdict in colour of a fit: dE00 between renders of the fit and of the measured material.

Beside the rmse and the relative error of a fit (numbers over direction pairs), the verdict
says how the fit *looks* against the material it was fitted to: both are rendered on the
CLI's sphere (:func:`brdf.render.default_scene`, ``size`` x ``size`` pixels, one directional
light from ``direction``) under D65 and under a second light (default ``FL11``, a narrow-band
fluorescent lamp that separates spectra D65 cannot), and compared by
:func:`brdf.render.compare_renders` over the object's lit pixels
(:data:`brdf.render.compare.PIXELS`): CIEDE2000 median, p95 and max per light.

The verdict exists only where the data are a material that can be rendered at every
direction pair (an RGL ``.bsdf``, a MERL ``.binary``, a store table, a fit result, a material
object); scattered measurements (a dataset) give ``{"available": False, "reason": ...}``.

At 64 x 64 (2 900 lit pixels) one verdict costs about 0.1-0.2 s a light once the renderer is
compiled (the measured material is rendered once per :class:`Reference`, then each fit).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import BRDFValueError
from ..fit.result import verdict_text

__all__ = ["DEFAULT_LIGHT", "DEFAULT_SIZE", "DIRECTION", "THRESHOLD", "Reference",
           "reference_of", "verdict", "verdict_text"]

#: the second light of a verdict (D65 is always the first)
DEFAULT_LIGHT = "FL11"
#: pixels along each side of the verdict's renders
DEFAULT_SIZE = 64
#: where the verdict's light comes from (scene frame; camera on +z)
DIRECTION = (1.0, 1.0, 2.0)
#: dE00 median above which a converged fit is said not to look like its data
THRESHOLD = 2.0


@dataclass
class Reference:
    """The measured material rendered once under each verdict light (reused for every fit)."""

    material: Any
    lights: dict  # name -> DirectionalLight
    renders: dict = field(default_factory=dict)  # name -> RenderReport
    size: int = DEFAULT_SIZE
    direction: tuple = DIRECTION
    seconds: float = 0.0


def _light(name: str, direction):
    import spectra

    from ..render import DirectionalLight

    try:
        spd = spectra.light(name)
    except Exception as exc:  # noqa: BLE001 - spectra's own error names the light
        raise BRDFValueError(f"--verdict-light: {name!r} is not a light spectra knows "
                             f"({exc}); expected e.g. FL11, LED-B3, A, D50") from None
    return DirectionalLight(spd, 1.0, direction, name=name)


def _render(material, light, size: int):
    from ..render import default_scene, render

    _, rep = render(default_scene(material, [light], width=size, height=size))
    return rep


def reference_of(data: Any, *, light: str = DEFAULT_LIGHT, size: int = DEFAULT_SIZE,
                 direction=DIRECTION) -> Reference | str:
    """The renders a verdict compares against, or the reason there can be none (str).

    Parameters
    ----------
    data : path, material or dataset
        What the fit was fitted to.
    light : str
        The second light (any name of ``spectra.light``); D65 is always rendered.
    size : int
        Pixels along each side (>= 8).
    direction : (3,) array_like
        Direction towards the light (scene frame, camera on +z).

    Returns
    -------
    Reference or str
        A :class:`Reference`, or why the data cannot be rendered (a dataset).
    """
    from .. import io
    from ..materials import Traits, load

    if int(size) < 8:
        raise BRDFValueError(f"verdict size must be >= 8 pixels; got {size!r}")
    t0 = time.perf_counter()
    if isinstance(data, (str, os.PathLike)):
        path = Path(str(data).split("#", 1)[0])
        kind = io.detect_format(path) if path.exists() else None
        if kind not in ("rgl", "merl", "store", "fit"):
            return (f"the data ({path.name}) are scattered measurements, not a material "
                    "that can be rendered at every direction pair: no render to compare with")
        material = load(data, what="DATA")
    elif isinstance(getattr(data, "traits", None), Traits) and not hasattr(data, "wi"):
        material = data
    else:
        return ("the data are scattered measurements, not a material that can be rendered "
                "at every direction pair: no render to compare with")
    names = ["D65"] + ([light] if light != "D65" else [])
    lights = {n: _light(n, direction) for n in names}
    ref = Reference(material, lights, size=int(size), direction=tuple(direction))
    ref.renders = {n: _render(material, li, ref.size) for n, li in lights.items()}
    ref.seconds = time.perf_counter() - t0
    return ref


def verdict(fit: Any, reference: Reference | str, *, threshold: float = THRESHOLD) -> dict:
    """dE00 (median, p95, max) per light between renders of ``fit`` and of the reference.

    Parameters
    ----------
    fit : FitResult, TabulatedFit or any material
    reference : Reference or str
        From :func:`reference_of` (a str: the verdict is not available, for that reason).
    threshold : float
        dE00 median under D65 above which the fit ``looks_like_data`` is False.

    Returns
    -------
    dict
        ``available``; then ``lights`` ({name: {median, p95, max, pixels}}), ``size``,
        ``direction``, ``pixel_set``, ``threshold``, ``looks_like_data``, ``seconds``;
        or ``reason``.
    """
    from ..render import compare_renders
    from ..render.compare import PIXELS

    if isinstance(reference, str):
        return {"available": False, "reason": reference}
    t0 = time.perf_counter()
    out = {}
    for name, light in reference.lights.items():
        rep = _render(fit, light, reference.size)
        s = compare_renders(reference.renders[name], rep).stats
        out[name] = {k: s[k] for k in ("median", "p95", "max", "pixels")}
    med = out["D65"]["median"]
    return {"available": True, "lights": out, "size": [reference.size, reference.size],
            "direction": list(reference.direction), "pixel_set": PIXELS,
            "threshold": float(threshold), "looks_like_data": bool(med <= threshold),
            "seconds": time.perf_counter() - t0}
