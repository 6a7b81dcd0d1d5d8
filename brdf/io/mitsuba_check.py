"""How far an exported Mitsuba 3 BSDF is from the material it came from, measured.

:func:`export_error` evaluates the exported dict with Mitsuba 3 itself (``BSDF.eval``
divided by cos θo) and the material with the toolkit at the same random pairs, and reports
the relative difference.  In ``scalar_rgb`` the channels (or a grey value) are compared;
in ``scalar_spectral`` Mitsuba is evaluated at set wavelengths (``si.wavelengths``, four at
a time): an RGB material's channel wavelengths (:data:`brdf.materials.rgb.CHANNEL_WAVELENGTHS`,
where it evaluates its model per channel), a spectral one's bands.  Exact mappings come out
at float32 rounding (~1e-6); approximate ones (the separable Smith term for a
height-correlated fit) show their real size, and so does a hand-over made for the other
kind of variant (per-channel eta/k as ``rgb`` read by a spectral variant).  Mitsuba is
optional: without it the result says so instead of a number.
"""

from __future__ import annotations

import numpy as np

from ..errors import BRDFValueError

__all__ = ["export_error"]

#: the bands a spectral material without bands of its own is compared on (nm)
_DEFAULT_BANDS = np.arange(400.0, 701.0, 50.0)


def _pairs(rng, n: int, theta_max: float) -> np.ndarray:
    u = rng.random((n, 2))
    cos = 1.0 - u[:, 0] * (1.0 - np.cos(theta_max))
    sin = np.sqrt(np.maximum(0.0, 1.0 - cos * cos))
    phi = 2 * np.pi * u[:, 1]
    return np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], axis=1)


def _wavelengths(traits) -> np.ndarray:
    """The wavelengths (nm) a material is compared on in a spectral variant."""
    if traits.is_rgb:
        from ..materials.rgb import CHANNEL_WAVELENGTHS

        return np.asarray(CHANNEL_WAVELENGTHS, float)
    if traits.is_spectral and traits.wavelengths:
        return np.asarray(traits.wavelengths, float)
    return _DEFAULT_BANDS


def _mitsuba_values(mi, node, wi, wo, wavelengths) -> np.ndarray:
    """Mitsuba's f_r (N, C): per RGB channel, or at ``wavelengths`` (four per call)."""
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    n = wi.shape[0]
    if wavelengths is None:
        out = np.empty((n, 3))
        for k in range(n):  # Mitsuba's scalar variants evaluate one pair per call
            si.wi = mi.Vector3f(*wi[k])
            out[k] = np.array(node.eval(ctx, si, mi.Vector3f(*wo[k])), dtype=float) / wo[k, 2]
        return out
    lam = np.asarray(wavelengths, float)
    out = np.empty((n, lam.size))
    for start in range(0, lam.size, 4):
        chunk = lam[start:start + 4]
        si.wavelengths = mi.Spectrum(*np.resize(chunk, 4))
        for k in range(n):
            si.wi = mi.Vector3f(*wi[k])
            v = np.array(node.eval(ctx, si, mi.Vector3f(*wo[k])), dtype=float) / wo[k, 2]
            out[k, start:start + chunk.size] = v[:chunk.size]
    return out


def export_error(material, bsdf: dict, *, n: int = 300, seed: int = 0,
                 theta_max: float = np.radians(80.0), variant: str = "scalar_rgb") -> dict:
    """Relative difference of Mitsuba's evaluation of ``bsdf`` against ``material``.

    Parameters
    ----------
    material : material
    bsdf : dict
        Its Mitsuba 3 export (:func:`brdf.io.mitsuba_export.to_mitsuba_dict`).
    n, seed, theta_max
        Random pairs (wi, wo) up to ``theta_max`` (radians) from the normal.
    variant : {"scalar_rgb", "scalar_spectral"}
        The Mitsuba variant evaluating ``bsdf`` (see the module doc).

    Returns
    -------
    dict
        ``measured`` (bool); when True ``median_rel``, ``p95_rel``, ``max_rel`` (over the
        values above 1e-3 of the largest), ``n``, ``variant`` (and ``wavelengths`` in a
        spectral variant); else ``why``.
    """
    if variant not in ("scalar_rgb", "scalar_spectral"):
        raise BRDFValueError(f"variant must be 'scalar_rgb' or 'scalar_spectral'; got "
                             f"{variant!r}")
    traits = material.traits
    spectral = variant == "scalar_spectral"
    if traits.is_spectral and not spectral:
        return {"measured": False, "why": "spectral material: compared in scalar_spectral "
                "(variant='scalar_spectral'); an RGB variant converts its spectra to RGB"}
    try:
        import mitsuba as mi
    except ImportError:
        return {"measured": False, "why": "Mitsuba 3 is not installed (pip install "
                "'brdf-toolkit[mitsuba]', or pip install mitsuba)"}
    if variant not in mi.variants():
        return {"measured": False, "why": f"this Mitsuba 3 build has no {variant} variant"}
    mi.set_variant(variant)
    node = mi.load_dict(bsdf)
    rng = np.random.default_rng(seed)
    wi, wo = _pairs(rng, n, theta_max), _pairs(rng, n, theta_max)
    lam = _wavelengths(traits) if spectral else None
    if traits.is_rgb or traits.colour == "grey":
        ours = np.asarray(material.eval(wi, wo), dtype=float).reshape(n, -1)
        ours = np.broadcast_to(ours, (n, 3 if lam is None else lam.size))
    else:
        ours = np.asarray(material.eval(wi, wo, wavelength=lam), dtype=float).reshape(n, -1)
    theirs = _mitsuba_values(mi, node, wi, wo, lam)
    scale = np.abs(ours)
    big = scale > 1e-3 * scale.max()
    rel = np.abs(theirs - ours)[big] / scale[big]
    out = {"measured": True, "variant": variant, "n": int(n),
           "median_rel": float(np.median(rel)), "p95_rel": float(np.quantile(rel, 0.95)),
           "max_rel": float(rel.max())}
    if spectral:
        out["wavelengths"] = lam.tolist()
    return out
