"""Independent closed forms the regression tests compare against.

Written from the papers with plain numpy, in the textbook form (normalised half
vector, explicit cosines, Λ functions), not the toolkit's division-free kernels.
"""

from __future__ import annotations

import numpy as np


def ggx_none(wi, wo, alpha):
    """GGX (Walter et al. 2007), F = 1, height-correlated Smith G2 = 1/(1 + Λi + Λo)."""
    wi, wo = np.atleast_2d(wi), np.atleast_2d(wo)
    h = wi + wo
    h = h / np.linalg.norm(h, axis=-1, keepdims=True)
    ch = h[:, 2]
    t2 = (1.0 - ch * ch) / (ch * ch)
    d = 1.0 / (np.pi * alpha**2 * ch**4 * (1.0 + t2 / alpha**2) ** 2)

    def lam(z):
        tan2 = (1.0 - z * z) / (z * z)
        return 0.5 * (-1.0 + np.sqrt(1.0 + alpha**2 * tan2))

    zi, zo = wi[:, 2], wo[:, 2]
    g = 1.0 / (1.0 + lam(zi) + lam(zo))
    return d * g / (4.0 * zi * zo)
