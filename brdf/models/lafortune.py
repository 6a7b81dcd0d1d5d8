"""Lafortune et al. (1997) generalised cosine lobes, one or more.

    f_r = kd/π + Σ_j ks_j (n_j + 2)/(2π) max(0, cx_j wix wox + cy_j wiy woy + cz_j wiz woz)^n_j

The Phong-like normalisation (n+2)/(2π) separates the lobe's magnitude (ks_j,
spectral) from its shape (cx, cy, cz in [-1, 1], grey); cx = cy = -1, cz = 1 is
the modified Phong lobe, cx = cy = cz = 1 a retro-reflective lobe, |cx| > cz an
off-specular lobe.  Option ``lobes`` (1-4) sets the number of lobes; their
parameters are suffixed ``_1``, ``_2``...  The albedo quadrature is tuned for
lobes about the mirror direction.
"""

from __future__ import annotations

import numpy as np

from ._common import KD, powc
from .base import Model, columns
from .params import Param
from .registry import register

__all__ = ["Lafortune"]


@register
class Lafortune(Model):
    """Sum of generalised cosine lobes plus a Lambert term (see module doc)."""

    name = "lafortune"
    OPTIONS = {"lobes": (1, (1, 2, 3, 4))}

    def _declare(self, lobes):
        out = [KD]
        for j in range(1, lobes + 1):
            out += [
                Param(f"ks_{j}", 0.5 if j == 1 else 0.0, (0.0, 1.0), "", spectral=True, scale=True,
                      doc=f"albedo of lobe {j} at its peak orientation"),
                Param(f"cx_{j}", -1.0, (-1.0, 1.0), "", doc=f"x weight of lobe {j}"),
                Param(f"cy_{j}", -1.0, (-1.0, 1.0), "", doc=f"y weight of lobe {j}"),
                Param(f"cz_{j}", 1.0, (-1.0, 1.0), "", doc=f"z weight of lobe {j}"),
                Param(f"n_{j}", 10.0, (1.0, 1e6), "", log=True, doc=f"exponent of lobe {j}"),
            ]
        return tuple(out)

    def _lobe_scale(self):
        n = max(self._values[f"n_{j}"] for j in range(1, self._options["lobes"] + 1))
        return 0.5 / np.sqrt(n)

    def _evaluate(self, wi, wo, p, mode, out=None):
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        total = p["kd"] / np.pi
        for j in range(1, self._options["lobes"] + 1):  # loop over lobes, not samples
            n = p[f"n_{j}"]
            c = p[f"cx_{j}"] * (xi * xo) + p[f"cy_{j}"] * (yi * yo) + p[f"cz_{j}"] * (zi * zo)
            total = total + p[f"ks_{j}"] * (n + 2.0) / (2.0 * np.pi) * powc(c, n)
        return total
