"""Native values of a material -> values at the wavelengths a caller asks for.

A material's ``eval(wi, wo)`` gives its native values: one per pair (grey), one per stored
band (a sampled spectral material), or one per RGB channel.  :func:`at_wavelengths` turns
them into (N, L) at any wavelengths by the rule its traits declare: grey is constant,
stored bands are interpolated linearly (the end band is held outside them, the store's
``clamp`` rule), RGB is upsampled (:mod:`brdf.materials.rgb`).

Outside its domain a material answers with held end values, an extrapolation the caller
should know about: :func:`warn_outside_domain` issues one
:class:`~brdf.errors.BRDFDomainWarning` per material naming its domain and the range
asked.  The domain of stored bands is their range; of an RGB material the CIE
observers' 360-830 nm (the upsampling basis is tabulated over 380-780 nm and held
beyond, where the observers see almost nothing).
"""

from __future__ import annotations

import threading
import warnings
import weakref

import numpy as np

from .._checks import as_float_array
from ..errors import BRDFDomainWarning, BRDFValueError
from ..traits import Traits

__all__ = ["at_wavelengths", "band_matrix", "as_wavelengths", "warn_outside_domain",
           "RGB_DOMAIN"]

#: nm: where an RGB material's upsampled spectra are meant to be asked (CIE observers)
RGB_DOMAIN = (360.0, 830.0)
_DOMAIN_SLACK = 1e-6  # nm: rounding of a grid end is not an extrapolation
_warned: dict[int, weakref.ref] = {}  # id(owner) -> the owner, warned once
_warned_lock = threading.Lock()


def warn_outside_domain(owner, wavelengths, domain, name: str) -> None:
    """One :class:`~brdf.errors.BRDFDomainWarning` per ``owner`` asked outside ``domain``.

    Parameters
    ----------
    owner : object
        What "once" counts: the material (or its traits object); held weakly.
    wavelengths : array_like (L,)
        The wavelengths asked, nm.
    domain : (float, float)
        The range the material knows, nm; outside it the end values are held.
    name : str
        How the message names the material.
    """
    wl = np.asarray(wavelengths, dtype=float).reshape(-1)
    if wl.size == 0:
        return
    lo, hi = float(np.min(wl)), float(np.max(wl))
    if lo >= domain[0] - _DOMAIN_SLACK and hi <= domain[1] + _DOMAIN_SLACK:
        return
    key = id(owner)
    with _warned_lock:
        ref = _warned.get(key)
        if ref is not None and ref() is owner:
            return
        try:
            _warned[key] = weakref.ref(owner, lambda _r, k=key: _warned.pop(k, None))
        except TypeError:  # not weakly referenceable: warn every time rather than never
            pass
    warnings.warn(
        f"{name}: wavelengths {lo:g}-{hi:g} nm asked, outside its domain "
        f"{domain[0]:g}-{domain[1]:g} nm; the values at the domain's ends are held there "
        "(an extrapolation; warned once per material)",
        BRDFDomainWarning, stacklevel=3,
    )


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


def _owner_name(owner) -> str:
    path = getattr(owner, "path", None)
    label = getattr(path, "name", None) or getattr(owner, "name", None)
    return f"{type(owner).__name__} {label}" if isinstance(label, str) else type(owner).__name__


def at_wavelengths(values: np.ndarray, traits: Traits, wavelength, owner=None) -> np.ndarray:
    """(N, L) values at ``wavelength`` from a material's native ``values``.

    ``values`` is (N,) for a grey material, (N, S) on ``traits.wavelengths`` for a
    sampled spectral one, (N, C) on ``traits.channels`` for an RGB one.  ``owner`` (the
    material) is what the out-of-domain warning names and counts once
    (:func:`warn_outside_domain`); default the ``traits`` object.
    """
    wl = as_wavelengths(wavelength)
    owner = traits if owner is None else owner
    v = np.asarray(values, dtype=float)
    if traits.colour == "rgb":
        from .rgb import rgb_to_spectral

        warn_outside_domain(owner, wl, RGB_DOMAIN, f"{_owner_name(owner)} (RGB, upsampled)")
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
    if stored.size:
        warn_outside_domain(owner, wl, (float(stored.min()), float(stored.max())),
                            f"{_owner_name(owner)} ({stored.size} stored band(s))")
    return v @ band_matrix(stored, wl)
