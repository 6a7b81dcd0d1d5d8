"""Issue 15 item 6: float32 directions (|w| - 1 ~ 1e-7) at grazing mirror pairs.

Before: the kernels took H = wi + wo and cosθd = |H|/2 from the directions as given;
float32-rounded directions are not unit, which tilts H by ~1e-7/|H| and moved f by
1e-4 at grazing near-mirror pairs (GGX alpha 0.01) even in float64 arithmetic.  The
kernels now renormalise wi and wo first.  Reference: an independent textbook GGX
(tests/regression/_reference.py) on the normalised directions, and float64.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import geometry as g
from brdf import models

from ._reference import ggx_none


def _grazing_pairs(n=500, seed=0, jitter=1e-3):
    rng = np.random.default_rng(seed)
    th = np.radians(rng.uniform(80.0, 89.99, n))
    ph = rng.uniform(0, 2 * np.pi, n)
    wi = g.spherical_to_direction(th, ph)
    wo = g.spherical_to_direction(np.clip(th + rng.normal(0, jitter, n), 0, 1.5707),
                                  np.mod(ph + np.pi + rng.normal(0, jitter, n), 2 * np.pi))
    return wi, wo


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@pytest.mark.parametrize("alpha", [0.01, 0.05, 0.3])
def test_float32_rounded_directions_mean_the_directions_they_point_to(alpha):
    wi, wo = _grazing_pairs()
    a = wi.astype(np.float32).astype(np.float64)  # |a| - 1 ~ 1e-7
    b = wo.astype(np.float32).astype(np.float64)
    m = models.create("ggx", alpha=alpha, fresnel="none")
    got = m.eval(a, b)
    ref = ggx_none(_unit(a), _unit(b), alpha)
    keep = ref > 1e-9 * ref.max()
    assert np.max(np.abs(got[keep] / ref[keep] - 1)) < 1e-9  # was 1e-4 at alpha 0.01


@pytest.mark.parametrize("kw", [dict(alpha=0.01, fresnel="conductor"),
                                dict(alpha=0.3, fresnel="dielectric", eta=1.5),
                                dict(alpha=0.05, fresnel="dielectric", eta=0.7)])
def test_float32_at_grazing_mirror_pairs_within_1e_6_of_float64(kw):
    wi, _ = _grazing_pairs(jitter=0.0)
    wo = wi * np.array([-1.0, -1.0, 1.0])  # exact mirror pairs, 80-89.99 degrees
    m = models.create("ggx", **kw)
    f64 = m.eval(wi, wo)
    f32 = m.eval(wi.astype(np.float32), wo.astype(np.float32))
    assert f32.dtype == np.float32
    assert np.max(np.abs(f32 / f64 - 1)) < 1e-6
