"""Integration weights: the (L, 3) matrix W with XYZ = reflectance @ W.

The light is known finely, the reflectance is smooth: light x CMF is integrated on a
fine grid (1 nm, plus the light's own samples where they are finer, e.g. laser lines)
and the reflectance's interpolation from the coarse grid onto the fine one (a linear
operator, the (fine x L) matrix R of :func:`interp_matrix`) is folded into W:
``W = Rᵀ (S x̄ȳz̄ dλ) / Y_white``.  Beyond its table the light is held at its end
values (CIE 015 practice, and colour-science's), as is the reflectance beyond its grid.
Normalisation (``../shared/CONVENTIONS.md``): a perfect white diffuser (reflectance 1
at every wavelength) has Y = 1 under the same light.
"""

from __future__ import annotations

import functools
import warnings
from typing import Any

import numpy as np

from brdf.checks import as_float_array, check_finite
from brdf.errors import BRDFValueError, BRDFWarning

from ._cache import bound_colour_caches, register
from ._interp import interp1d, resolve_method
from ._matmul import matmul_n3
from .lights import check_light
from .lights import light as make_light
from .observers import Observer
from .observers import observer as get_observer
from .spectrum import Spectrum, as_wavelengths

__all__ = ["xyz_weights", "to_xyz", "light_tristimulus", "white_point", "fine_grid"]

_FINE_STEP = 1.0  # nm
_MIN_STEP = 1e-6  # nm: samples closer than this are merged
_Y_BAR_AREA = 106.857  # nm: ∫ ȳ dλ of the CIE 1931 observer (scale only)
_BLACK_RELATIVE = 1e-12  # visible Y below this x peak power x ∫ȳ counts as zero energy


def _resolve_light(light: Any) -> Spectrum:
    if isinstance(light, Spectrum):
        return check_light(light)
    return make_light(light)


def fine_grid(light: Spectrum, obs: Observer, light_extrapolate: str = "constant") -> np.ndarray:
    """The integration grid for ``light`` (nm).

    The observer's 1 nm samples, merged with the light's own samples where those
    are finer (laser lines, narrow LEDs), over the observer's range
    (``light_extrapolate="constant"``) or over the part the light covers
    (``"zero"``).  May be empty when the light lies outside the observer's range.
    """
    wl = light.wavelengths
    lo, hi = float(obs.wavelengths[0]), float(obs.wavelengths[-1])
    if light_extrapolate == "zero":
        lo, hi = max(lo, float(wl[0])), min(hi, float(wl[-1]))
        if hi < lo:
            return np.empty(0)
    base = np.arange(np.ceil(lo - 1e-9), np.floor(hi + 1e-9) + 0.5, _FINE_STEP)
    own = wl[(wl >= lo) & (wl <= hi)]
    grid = np.union1d(base, own)
    if grid.size > 1:  # drop near-duplicates created by rounding
        grid = grid[np.concatenate([[True], np.diff(grid) > _MIN_STEP])]
    return grid if grid.size else np.array([lo])


def _trapezoid(grid: np.ndarray) -> np.ndarray:
    """Trapezoid-rule weights (nm) on a grid; 1 nm for a single point."""
    if grid.size == 1:
        return np.ones(1)
    d = np.diff(grid)
    w = np.zeros(grid.size)
    w[:-1] += d / 2
    w[1:] += d / 2
    return w


def _light_cmf(light: Spectrum, obs: Observer,
               light_extrapolate: str = "constant") -> tuple[np.ndarray, np.ndarray]:
    """(fine grid, S(λ) x̄ȳz̄(λ) dλ); the light is clipped at 0 after interpolation."""
    grid = fine_grid(light, obs, light_extrapolate)
    if grid.size == 0:
        return grid, np.zeros((0, 3))
    s = np.maximum(light.interp(grid, extrapolate=light_extrapolate), 0.0)
    cmf = np.stack(
        [interp1d(obs.wavelengths, obs.values[:, c], grid, "auto", "zero") for c in range(3)],
        axis=1,
    )
    cmf = np.maximum(cmf, 0.0)  # CMFs are >= 0; removes interpolation round-off
    return grid, cmf * (s * _trapezoid(grid))[:, None]


def _is_black(y_white: float, light: Spectrum) -> bool:
    """Visible Y negligible against the light's peak power (relative 1e-12)."""
    peak = float(np.max(np.abs(light.values)))
    return not y_white > _BLACK_RELATIVE * peak * _Y_BAR_AREA


def light_tristimulus(light: Any, observer: str = "CIE 1931 2") -> np.ndarray:
    """The light's own tristimulus values ∫ S(λ) x̄ȳz̄(λ) dλ (λ in nm), shape (3,)."""
    grid, a = _light_cmf(_resolve_light(light), get_observer(observer))
    return a.sum(axis=0)


def white_point(light: Any, observer: str = "CIE 1931 2") -> np.ndarray:
    """XYZ of the perfect white diffuser under ``light``, normalised to Y = 1.

    Raises
    ------
    BRDFValueError
        The light has no power the observer sees.
    """
    spd = _resolve_light(light)
    xyz = light_tristimulus(spd, observer)
    if _is_black(float(xyz[1]), spd):
        raise BRDFValueError(
            f"light {spd.name!r} has zero visible energy: its white point is undefined")
    return xyz / xyz[1]


def interp_matrix(coarse: np.ndarray, fine: np.ndarray, method: str = "auto",
                  extrapolate: str = "constant") -> np.ndarray:
    """The (fine x L) matrix R with ``R @ r = interpolation of r`` onto ``fine``.

    Every interpolation used here is linear in the samples, so column j is the
    interpolation of the j-th unit vector.
    """
    L = coarse.size
    if L == 1:
        col = np.ones(fine.size) if extrapolate == "constant" else np.isclose(
            fine, coarse[0]).astype(float)
        return col[:, None]
    eye = np.eye(L)
    return np.stack(
        [interp1d(coarse, eye[j], fine, method, extrapolate) for j in range(L)], axis=1
    )


@register
@functools.lru_cache(maxsize=256)
def _weights_cached(light: Spectrum, grid: tuple, obs_name: str, extrapolate: str,
                    interpolation: str) -> tuple[np.ndarray, bool]:
    obs = get_observer(obs_name)
    coarse = np.asarray(grid)
    fine, a = _light_cmf(light, obs)
    bound_colour_caches()
    y_white = float(a[:, 1].sum()) if fine.size else 0.0
    if _is_black(y_white, light):
        w = np.zeros((coarse.size, 3))
        w.setflags(write=False)
        return w, True
    total = a.sum(axis=1)
    support = fine[total > 1e-9 * total.max()]
    if coarse[-1] < support[0] or coarse[0] > support[-1]:
        raise BRDFValueError(
            f"wavelengths {coarse[0]:g}-{coarse[-1]:g} nm do not overlap the range where "
            f"light {light.name!r} x CMF is non-zero ({support[0]:g}-{support[-1]:g} nm)"
        )
    w = interp_matrix(coarse, fine, interpolation, extrapolate).T @ a / y_white
    w.setflags(write=False)
    return w, False


def _weights(light: Any, wavelengths: Any, observer: str, extrapolate: str,
             interpolation: str) -> np.ndarray:
    spd = _resolve_light(light)
    wl = as_wavelengths(wavelengths)
    obs = get_observer(observer)
    if extrapolate not in ("constant", "zero"):
        raise BRDFValueError(f"extrapolate must be 'constant' or 'zero'; got {extrapolate!r}")
    resolve_method(wl, interpolation)  # validates the name
    w, black = _weights_cached(spd, tuple(wl.tolist()), obs.name, extrapolate, interpolation)
    if black:
        warnings.warn(
            f"light {spd.name!r} has zero energy where the {obs.name} observer is sensitive "
            f"(360-830 nm); every colour under it is black (XYZ = 0)",
            BRDFWarning, stacklevel=3,
        )
    return w


def xyz_weights(light: Any, wavelengths: Any, observer: str = "CIE 1931 2", *,
                extrapolate: str = "constant", interpolation: str = "auto") -> np.ndarray:
    """The (L, 3) matrix W such that ``XYZ = reflectance_on_grid @ W``.

    Parameters
    ----------
    light : str, path or Spectrum
        Anything :func:`spectra.light` accepts.
    wavelengths : array_like, shape (L,)
        The reflectance grid in nm (strictly increasing, need not be uniform).
    observer : str
        ``"CIE 1931 2"`` (default) or ``"CIE 1964 10"``.
    extrapolate : {"constant", "zero"}
        The reflectance beyond the grid's ends: held at the end values (default,
        as colour-science does; then white on the grid gives Y = 1 exactly) or 0.
    interpolation : {"auto", "cubic", "sprague", "linear"}
        How the reflectance is interpolated from the grid onto the fine grid (the
        interpolation is folded into W).  ``"auto"`` (default): Sprague on uniform
        grids of >= 6 bands, cubic spline otherwise, as colour-science does for
        spectral data; 4-6x smaller errors than ``"linear"`` on smooth
        reflectances.  ``"linear"`` never overshoots (use it for reflectances with
        sharp steps, e.g. filters).

    Returns
    -------
    numpy.ndarray, shape (L, 3)
        Normalised so that a perfect white diffuser has Y = 1 under ``light``.
        All zeros, with a :class:`BRDFWarning`, for a light of zero visible energy.

    Raises
    ------
    BRDFValueError
        Wavelengths not increasing, negative light power, a grid that does not
        overlap the light's visible range.
    BRDFKeyError
        Unknown light or observer name.

    Examples
    --------
    >>> import numpy as np
    >>> W = xyz_weights("FL2", np.arange(380, 781, 10))
    >>> W.shape, round(float(W[:, 1].sum()), 12)
    ((41, 3), 1.0)
    """
    return np.array(_weights(light, wavelengths, observer, extrapolate, interpolation))


def to_xyz(values: Any, wavelengths: Any, light: Any, observer: str = "CIE 1931 2", *,
           extrapolate: str = "constant", interpolation: str = "auto") -> np.ndarray:
    """Relative XYZ (white diffuser Y = 1) of reflectances sampled at ``wavelengths``.

    Parameters
    ----------
    values : array_like, shape (..., L)
        Reflectance (or reflectance factor) with wavelength last.
    wavelengths : array_like, shape (L,)
        nm, strictly increasing.
    light, observer, extrapolate, interpolation
        As in :func:`xyz_weights`.

    Returns
    -------
    numpy.ndarray, shape (..., 3)

    Raises
    ------
    BRDFValueError
        NaN/Inf values, a last axis that does not match ``wavelengths``, and the
        errors of :func:`xyz_weights`.

    Examples
    --------
    >>> import numpy as np
    >>> to_xyz(np.ones((2, 31)), np.arange(400, 701, 10), "D65")[:, 1].round(6).tolist()
    [1.0, 1.0]
    """
    arr = as_float_array(values, "values", finite=False)
    wl = as_wavelengths(wavelengths)
    if arr.ndim == 0 or arr.shape[-1] != wl.size:
        raise BRDFValueError(
            f"values must have wavelength last with {wl.size} samples (matching "
            f"wavelengths); got shape {arr.shape}"
        )
    w = _weights(light, wl, observer, extrapolate, interpolation)
    xyz = matmul_n3(arr, w)
    # NaN/Inf in values always reach the product (NaN*0 and Inf*0 are NaN), so the
    # cheap (..., 3) check finds them and the full check names the first one.
    if not np.isfinite(xyz).all():
        check_finite(arr, "values")
    return xyz
