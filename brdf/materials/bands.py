"""Native values of a material -> values at the wavelengths a caller asks for.

A material's ``eval(wi, wo)`` gives its native values: one per pair (grey), one per stored
band (a sampled spectral material), or one per RGB channel.  :func:`at_wavelengths` turns
them into (N, L) at any wavelengths by the rule its traits declare: grey is constant,
stored bands are interpolated linearly (the end band is held outside them, the store's
``clamp`` rule), RGB is upsampled (:mod:`brdf.materials.rgb`).
"""

from __future__ import annotations

import numpy as np

from .._checks import as_float_array
from ..errors import BRDFValueError
from ..traits import Traits

__all__ = ["at_wavelengths", "band_matrix", "as_wavelengths"]


def as_wavelengths(wavelength, what: str = "wavelength") -> np.ndarray:
    """A 1-D float array of wavelengths (nm), validated."""
    wl = np.atleast_1d(as_float_array(wavelength, what))
    if wl.ndim != 1:
        raise BRDFValueError(f"{what} must be 1-D (L,) in nm; got shape {wl.shape}")
    if np.any(wl <= 0):
        raise BRDFValueError(f"{what} must be positive, in nanometres; got {wl[:6].tolist()}")
    return wl


def band_matrix(stored, wavelengths) -> np.ndarray:
    """(S, L) linear-interpolation matrix from stored bands to ``wavelengths``.

    Outside the stored range the end band is used (the store's "clamp" rule).

    Examples
    --------
    >>> band_matrix([400.0, 500.0], [400.0, 450.0, 600.0]).tolist()
    [[1.0, 0.5, 0.0], [0.0, 0.5, 1.0]]
    """
    stored = np.asarray(stored, dtype=float).reshape(-1)
    wavelengths = np.asarray(wavelengths, dtype=float).reshape(-1)
    r = np.zeros((stored.size, wavelengths.size))
    if stored.size == 1:
        r[0] = 1.0
        return r
    w = np.clip(wavelengths, stored[0], stored[-1])
    j = np.clip(np.searchsorted(stored, w, side="right") - 1, 0, stored.size - 2)
    t = (w - stored[j]) / (stored[j + 1] - stored[j])
    cols = np.arange(wavelengths.size)
    r[j, cols] += 1.0 - t
    r[j + 1, cols] += t
    return r


def at_wavelengths(values: np.ndarray, traits: Traits, wavelength) -> np.ndarray:
    """(N, L) values at ``wavelength`` from a material's native ``values``.

    ``values`` is (N,) for a grey material, (N, S) on ``traits.wavelengths`` for a
    sampled spectral one, (N, C) on ``traits.channels`` for an RGB one.
    """
    wl = as_wavelengths(wavelength)
    v = np.asarray(values, dtype=float)
    if traits.colour == "rgb":
        from .rgb import rgb_to_spectral

        return rgb_to_spectral(v, wl, traits.colour_space)
    if traits.colour == "grey" or v.ndim == 1:
        v = v.reshape(v.shape[0], -1)
        if v.shape[1] != 1:
            raise BRDFValueError(f"a grey material gave values of shape {values.shape}")
        return np.broadcast_to(v, (v.shape[0], wl.size)).copy()
    stored = np.asarray(traits.wavelengths, dtype=float)
    if stored.size != v.shape[1]:
        raise BRDFValueError(
            f"a material declared {stored.size} bands but gave values of shape {v.shape}")
    if stored.size == wl.size and np.array_equal(stored, wl):
        return v
    return v @ band_matrix(stored, wl)
