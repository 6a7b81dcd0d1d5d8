"""How far an exported Mitsuba 3 BSDF is from the material it came from, measured.

:func:`export_error` evaluates the exported dict with Mitsuba 3 itself (``scalar_rgb``:
``BSDF.eval`` divided by cos θo) and the material with the toolkit at the same random
pairs, and reports the relative difference.  Exact mappings come out at float32 rounding
(~1e-6); approximate ones (``roughplastic`` for a Lambert + dielectric coat, the separable
Smith term for a height-correlated fit) show their real size.  Mitsuba is optional: without
it the result says so instead of a number.
"""

from __future__ import annotations

import numpy as np

__all__ = ["export_error"]


def _pairs(rng, n: int, theta_max: float) -> np.ndarray:
    u = rng.random((n, 2))
    cos = 1.0 - u[:, 0] * (1.0 - np.cos(theta_max))
    sin = np.sqrt(np.maximum(0.0, 1.0 - cos * cos))
    phi = 2 * np.pi * u[:, 1]
    return np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], axis=1)


def export_error(material, bsdf: dict, *, n: int = 300, seed: int = 0,
                 theta_max: float = np.radians(80.0)) -> dict:
    """Relative difference of Mitsuba's evaluation of ``bsdf`` against ``material``.

    Returns
    -------
    dict
        ``measured`` (bool); when True ``median_rel``, ``p95_rel``, ``max_rel`` (over the
        values above 1e-3 of the largest), ``n`` and ``variant``; else ``why``.
    """
    traits = material.traits
    if traits.is_spectral:
        return {"measured": False, "why": "spectral material: compared in RGB variants only "
                "(Mitsuba converts its spectra to RGB there)"}
    try:
        import mitsuba as mi
    except ImportError:
        return {"measured": False, "why": "Mitsuba 3 is not installed (pip install mitsuba)"}
    mi.set_variant("scalar_rgb")
    node = mi.load_dict(bsdf)
    rng = np.random.default_rng(seed)
    wi, wo = _pairs(rng, n, theta_max), _pairs(rng, n, theta_max)
    ours = np.asarray(material.eval(wi, wo), dtype=float)
    ours = np.broadcast_to(ours.reshape(n, -1), (n, 3))
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    theirs = np.empty((n, 3))
    for k in range(n):
        si.wi = mi.Vector3f(*wi[k])
        theirs[k] = np.array(node.eval(ctx, si, mi.Vector3f(*wo[k])), dtype=float) / wo[k, 2]
    scale = np.abs(ours)
    big = scale > 1e-3 * scale.max()
    rel = np.abs(theirs - ours)[big] / scale[big]
    return {"measured": True, "variant": "scalar_rgb", "n": int(n),
            "median_rel": float(np.median(rel)), "p95_rel": float(np.quantile(rel, 0.95)),
            "max_rel": float(rel.max())}
