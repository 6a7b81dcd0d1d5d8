"""Scene-aware wavelength grids: leave out bands the lights make invisible, and
pick the coarsest grid that meets a CIEDE2000 tolerance.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import colour
import numpy as np

from brdf.checks import check_in_range
from brdf.errors import BRDFValueError, BRDFWarning

from .spectrum import Spectrum, as_wavelengths
from .weights import _resolve_light, white_point, xyz_weights

__all__ = ["significant_bands", "choose_grid", "GridChoice", "reference_reflectances",
           "delta_e00", "lab_white", "LAB_WHITE_MIN", "DEFAULT_STEPS"]

#: candidate steps (nm) tried by :func:`choose_grid`, coarsest first
DEFAULT_STEPS = (50.0, 40.0, 30.0, 25.0, 20.0, 15.0, 10.0, 8.0, 5.0, 4.0, 2.0, 1.0)
_REF_GRID = np.arange(360.0, 831.0, 1.0)


def _as_lights(lights: Any) -> list[Spectrum]:
    if isinstance(lights, (str, Spectrum)) or not isinstance(lights, Sequence):
        lights = [lights]
    if len(lights) == 0:
        raise BRDFValueError("lights must name at least one light; got an empty list")
    return [_resolve_light(x) for x in lights]


def significant_bands(lights: Any, wavelengths: Any, tol: float = 1e-3,
                      observer: str = "CIE 1931 2") -> np.ndarray:
    """Which bands of ``wavelengths`` the scene's lights make visible.

    A band's share of channel c under a light is its (linear-interpolation)
    weight W[b, c] divided by that light's largest white tristimulus.  Bands are
    left out smallest share first while, for every light and channel, the summed
    share of the left-out bands stays <= ``tol``.  So a reflectance of 1 on every
    left-out band changes no tristimulus value by more than ``tol`` (relative to
    the white's); light x CMF there contributes (almost) nothing.

    Parameters
    ----------
    lights : light or sequence of lights
        Anything :func:`spectra.light` accepts.
    wavelengths : array_like, shape (L,)
        The candidate grid (nm).
    tol : float
        Allowed relative tristimulus loss, in [0, 1).
    observer : str

    Returns
    -------
    numpy.ndarray of bool, shape (L,)
        True for bands to keep.  Render only those and use
        ``xyz_weights(light, wavelengths[mask])``.

    Examples
    --------
    >>> import numpy as np
    >>> from spectra import light
    >>> keep = significant_bands(light("laser", peak=532, width=2), np.arange(380, 781, 10))
    >>> np.arange(380, 781, 10)[keep].tolist()
    [530, 540]
    """
    wl = as_wavelengths(wavelengths)
    check_in_range(tol, "tol", 0, 1, hi_open=True)
    shares = []
    for spd in _as_lights(lights):
        w = xyz_weights(spd, wl, observer, interpolation="linear")
        total = w.sum(axis=0).max()
        if total > 0:
            shares.append(np.abs(w) / total)
    if not shares:
        return np.zeros(wl.size, dtype=bool)
    f = np.concatenate(shares, axis=1)  # (L, 3 * lights)
    order = np.argsort(f.max(axis=1), kind="stable")
    dropped = np.cumsum(f[order], axis=0).max(axis=1) <= tol
    n_drop = int(np.argmin(dropped)) if not dropped.all() else wl.size
    keep = np.ones(wl.size, dtype=bool)
    keep[order[:n_drop]] = False
    return keep


def reference_reflectances(n_random: int = 40, seed: int = 20240601) -> np.ndarray:
    """The test set on a 1 nm grid 360-830 nm: 24 ColorChecker (Ohta) + random smooth.

    Random reflectances are a logistic of a sum of 1-4 Gaussians (widths 25-100 nm),
    so they are smooth and lie in [0.02, 0.98].  Shape (24 + n_random, 471).
    """
    rng = np.random.default_rng(seed)
    cc = [Spectrum.from_sd(sd).interp(_REF_GRID, extrapolate="constant")
          for sd in colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"].values()]
    out = []
    for _ in range(n_random):
        g = np.full(_REF_GRID.size, rng.normal(0.0, 1.0))
        for _ in range(int(rng.integers(1, 5))):
            centre, width = rng.uniform(380, 780), rng.uniform(25, 100)
            g += rng.normal(0.0, 1.5) * np.exp(-0.5 * ((_REF_GRID - centre) / width) ** 2)
        out.append(0.02 + 0.96 / (1.0 + np.exp(-g)))
    return np.array(cc + out)


#: CIELAB divides each tristimulus value by the white's: a white whose smallest
#: component is at or below this fraction of its largest (a 650 nm laser: Z/X = 1.6e-6,
#: 700 nm: Z = 0) makes L*a*b* undefined or ill-conditioned (one part in 1e5 of the
#: white moves b* by tens of units).  :func:`lab_white` then substitutes an
#: equal-energy white of the same Y.
LAB_WHITE_MIN = 1e-5


def lab_white(white_xyz: Any, name: str = "white_xyz") -> tuple[np.ndarray, str | None]:
    """The white to take CIELAB against, and why it differs from ``white_xyz``.

    Returns ``(white, None)`` when every component of ``white_xyz`` is above
    :data:`LAB_WHITE_MIN` times its largest, else ``([Y, Y, Y], reason)``: the
    equal-energy (illuminant E) white of the same Y, with a one-line reason for a
    warning or a report.

    Raises
    ------
    BRDFValueError
        ``white_xyz`` is not three finite numbers with Y > 0.

    Examples
    --------
    >>> lab_white([2.769, 1.0, 0.0])[0].tolist()
    [1.0, 1.0, 1.0]
    >>> lab_white([0.9505, 1.0, 1.089])[1] is None
    True
    """
    w = np.asarray(white_xyz, dtype=float)
    if w.shape != (3,) or not np.all(np.isfinite(w)) or not w[1] > 0:
        raise BRDFValueError(f"{name} must be three finite XYZ values with Y > 0; got {w.tolist()}")
    if w.min() > LAB_WHITE_MIN * w.max():
        return w, None
    k = "XYZ"[int(np.argmin(w))]
    reason = (f"{name} {np.round(w, 6).tolist()} has {k}/max = {w.min() / w.max():.3g} "
              f"<= {LAB_WHITE_MIN:g}: CIELAB against it is undefined or ill-conditioned; "
              "dE00 is taken against an equal-energy white of the same Y")
    return np.full(3, w[1]), reason


def delta_e00(xyz_a: np.ndarray, xyz_b: np.ndarray, white_xyz: np.ndarray) -> np.ndarray:
    """CIEDE2000 between relative XYZ (white Y = 1) sets, through colour-science.

    Raises
    ------
    BRDFValueError
        A white component <= 0 (CIELAB divides by it; see :func:`lab_white`) or a
        non-finite result (NaN input), instead of returning NaN.
    """
    w = np.asarray(white_xyz, dtype=float)
    if w.shape != (3,) or not np.all(w > 0) or not np.all(np.isfinite(w)):
        raise BRDFValueError(
            f"white_xyz must be three finite values > 0 (CIELAB divides by each); got "
            f"{w.tolist()} (for a white with Z = 0, e.g. a red laser, use spectra.grids.lab_white)")
    xy = colour.XYZ_to_xy(w)
    de = np.asarray(colour.delta_E(colour.XYZ_to_Lab(xyz_a, xy), colour.XYZ_to_Lab(xyz_b, xy),
                                   method="CIE 2000"))
    if not np.all(np.isfinite(de)):
        raise BRDFValueError(
            f"dE00 is not finite for {int(np.sum(~np.isfinite(de)))} of {de.size} colour(s) "
            "(NaN or Inf in xyz_a / xyz_b)")
    return de


@dataclass
class GridChoice:
    """What :func:`choose_grid` found."""

    wavelengths: np.ndarray
    step: float
    max_de00: float
    mean_de00: float
    tol: float
    per_light: dict = field(default_factory=dict)  # name -> (max, mean)
    notes: list = field(default_factory=list)  # e.g. a white substituted (lab_white)

    def to_dict(self) -> dict:
        return {"wavelengths": self.wavelengths.tolist(), "step": self.step,
                "max_de00": self.max_de00, "mean_de00": self.mean_de00, "tol": self.tol,
                "per_light": {k: list(v) for k, v in self.per_light.items()},
                "notes": list(self.notes)}


def _aligned(lo: float, hi: float, step: float) -> np.ndarray:
    start = np.floor(lo / step + 1e-9) * step
    stop = np.ceil(hi / step - 1e-9) * step
    return start + step * np.arange(int(round((stop - start) / step)) + 1)


def choose_grid(lights: Any, tol: float = 0.1, observer: str = "CIE 1931 2", *,
                steps: Sequence[float] = DEFAULT_STEPS, reflectances: Any = None,
                band_tol: float = 1e-4) -> GridChoice:
    """The coarsest uniform grid whose XYZ stay within ``tol`` dE00 of a 1 nm reference.

    The grid spans the bands :func:`significant_bands` keeps at 1 nm (with
    ``band_tol``) for all ``lights``, aligned to multiples of the step.  Each
    candidate step (coarsest first) is scored on the test reflectances (default
    :func:`reference_reflectances`), sampled on the grid, against the same
    reflectances integrated at 1 nm, under every light; the first whose worst
    dE00 is <= ``tol`` wins.  A light whose white has a zero (or vanishing) X or Z,
    such as a red laser, is scored against an equal-energy white of the same Y with
    a :class:`~brdf.errors.BRDFWarning` (see :func:`lab_white`); a NaN dE00 is an
    error, never a pass.

    Parameters
    ----------
    lights : light or sequence of lights
    tol : float
        Largest CIEDE2000 allowed (> 0).
    observer : str
    steps : sequence of float
        Candidate steps in nm, tried in the given order.
    reflectances : array_like, shape (M, 471), optional
        Test set on the 1 nm grid 360-830 nm.
    band_tol : float
        Tolerance of the range trimming (see :func:`significant_bands`).

    Returns
    -------
    GridChoice
        ``wavelengths``, ``step``, ``max_de00``, ``mean_de00`` (measured), per light.
        When no candidate meets ``tol`` the finest candidate is returned; check
        ``max_de00``.

    Examples
    --------
    >>> g = choose_grid("D65", tol=0.5)
    >>> g.step >= 10 and g.max_de00 <= 0.5
    True
    """
    check_in_range(tol, "tol", 0, None, lo_open=True)
    spds = _as_lights(lights)
    refl = reference_reflectances() if reflectances is None else np.asarray(reflectances, float)
    if refl.ndim != 2 or refl.shape[1] != _REF_GRID.size:
        raise BRDFValueError(
            f"reflectances must have shape (M, {_REF_GRID.size}) on 360-830 nm at 1 nm; "
            f"got {refl.shape}"
        )
    keep = significant_bands(spds, _REF_GRID, band_tol, observer)
    if not keep.any():
        raise BRDFValueError("lights have zero visible energy: no grid can show them")
    lo, hi = _REF_GRID[keep][0], _REF_GRID[keep][-1]
    refs, notes = [], []
    for spd in spds:
        wp, why = lab_white(white_point(spd, observer), f"white of light {spd.name!r}")
        if why is not None:
            warnings.warn(why, BRDFWarning, stacklevel=2)
            notes.append(why)
        refs.append((refl @ xyz_weights(spd, _REF_GRID, observer), wp))
    best = None
    for step in steps:
        grid = _aligned(lo, hi, float(step))
        idx = np.clip(np.searchsorted(_REF_GRID, grid), 0, _REF_GRID.size - 1)
        exact = np.abs(_REF_GRID[idx] - grid) < 1e-9
        sampled = refl[:, idx] if exact.all() else np.stack(
            [np.interp(grid, _REF_GRID, r) for r in refl])
        per = {}
        worst, means = 0.0, []
        for spd, (ref, wp) in zip(spds, refs, strict=True):
            de = delta_e00(sampled @ xyz_weights(spd, grid, observer), ref, wp)
            per[spd.name or spd.key[:8]] = (float(de.max()), float(de.mean()))
            worst = max(worst, float(de.max()))  # finite: delta_e00 refuses NaN
            means.append(float(de.mean()))
        best = GridChoice(grid, float(step), worst, float(np.mean(means)), float(tol), per,
                          notes)
        if worst <= tol:
            return best
    return best
