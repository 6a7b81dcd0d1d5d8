"""Standard observers (colour-matching functions) from colour-science."""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

import colour
import numpy as np

from brdf.checks import did_you_mean
from brdf.errors import BRDFKeyError, BRDFTypeError

__all__ = ["Observer", "observer", "OBSERVERS"]

#: canonical name -> colour-science dataset key
OBSERVERS = {
    "CIE 1931 2": "CIE 1931 2 Degree Standard Observer",
    "CIE 1964 10": "CIE 1964 10 Degree Standard Observer",
}
_ALIASES = {
    "cie19312": "CIE 1931 2", "19312": "CIE 1931 2", "2": "CIE 1931 2", "cie2": "CIE 1931 2",
    "cie19312degreestandardobserver": "CIE 1931 2",
    "cie196410": "CIE 1964 10", "196410": "CIE 1964 10", "10": "CIE 1964 10",
    "cie10": "CIE 1964 10", "cie196410degreestandardobserver": "CIE 1964 10",
}


@dataclass(frozen=True, eq=False)
class Observer:
    """Colour-matching functions x̄, ȳ, z̄ at 1 nm (360-830 nm), read-only."""

    name: str
    wavelengths: np.ndarray  # (N,) nm
    values: np.ndarray  # (N, 3)


def _canonical(name: str) -> str:
    if isinstance(name, Observer):
        return name.name
    if not isinstance(name, str):
        raise BRDFTypeError(f"observer must be a name (str); got {type(name).__name__}")
    if name in OBSERVERS:
        return name
    key = re.sub(r"[^a-z0-9]", "", name.lower().replace("°", ""))
    if key in _ALIASES:
        return _ALIASES[key]
    hint = did_you_mean(name, OBSERVERS, n=2, cutoff=0.3)
    raise BRDFKeyError(
        f"observer {name!r} is unknown; expected one of {list(OBSERVERS)}"
        + (f"; {hint}" if hint else "")
    )


@functools.lru_cache(maxsize=4)
def _load(canonical: str) -> Observer:
    msds = colour.MSDS_CMFS[OBSERVERS[canonical]]
    wl = np.array(msds.wavelengths, dtype=np.float64)
    vals = np.array(msds.values, dtype=np.float64)
    wl.setflags(write=False)
    vals.setflags(write=False)
    return Observer(canonical, wl, vals)


def observer(name: str | Observer = "CIE 1931 2") -> Observer:
    """The standard observer ``name``.

    Parameters
    ----------
    name : str
        ``"CIE 1931 2"`` (default; also ``"2"``, ``"CIE 1931 2°"``) or
        ``"CIE 1964 10"`` (also ``"10"``); case and punctuation are ignored.

    Returns
    -------
    Observer
        ``.wavelengths`` (471,) nm and ``.values`` (471, 3) x̄ȳz̄, read-only.

    Raises
    ------
    BRDFKeyError
        Unknown name (the message lists the valid ones).

    Examples
    --------
    >>> observer("cie 1964 10").values.shape
    (471, 3)
    """
    return _load(_canonical(name))
