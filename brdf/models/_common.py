"""Small numerically guarded helpers shared by the numpy-evaluated lobes."""

from __future__ import annotations

import numpy as np

from .params import Param

__all__ = ["powc", "half_terms", "EXPONENT", "KD", "KS"]

KD = Param("kd", 0.5, (0.0, 1.0), "", spectral=True, scale=True,
           doc="diffuse albedo (reflectance)")
KS = Param("ks", 0.5, (0.0, 1.0), "", spectral=True, scale=True,
           doc="specular albedo at normal incidence")
EXPONENT = Param("exponent", 10.0, (1.0, 1e6), "", log=True, doc="lobe exponent")


def powc(c, n):
    """max(c, 0)**n as exp(n log c): exact for exponents up to 1e6, 0 for c <= 0."""
    pos = c > 0
    return np.where(pos, np.exp(n * np.log(np.where(pos, c, 1.0))), 0.0)


def half_terms(xi, yi, zi, xo, yo, zo):
    """Unnormalised half vector H = wi + wo and |H|², symmetric in wi <-> wo."""
    hx, hy, hz = xi + xo, yi + yo, zi + zo
    return hx, hy, hz, hx * hx + hy * hy + hz * hz
