"""The visible-normal pdf against Mitsuba 3's ``roughconductor`` pdf (scalar_rgb).

Mitsuba's ``BSDF.pdf(ctx, si, wo)`` is the density of sampling ``wo`` given ``si.wi``:
with ``si.wi`` = our wi it is our ``pdf(wi, wo)`` (both D_wi(h) / (4 wo·h)).  Mitsuba
computes in float32 and its Beckmann G1 is a rational fit (< 0.35 %), hence the
tolerances: GGX 1e-4 relative, Beckmann 4e-3.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import models
from brdf.geometry import spherical_to_direction

mi = pytest.importorskip("mitsuba")

pytestmark = pytest.mark.mitsuba


@pytest.mark.parametrize("dist, rtol", [("ggx", 1e-4), ("beckmann", 4e-3)])
@pytest.mark.parametrize("alpha", [(0.05, 0.05), (0.3, 0.3), (0.8, 0.8), (0.1, 0.5)])
def test_pdf_matches_mitsuba_roughconductor(dist, rtol, alpha, rng):
    mi.set_variant("scalar_rgb")
    ax, ay = alpha
    bsdf = mi.load_dict(
        {"type": "roughconductor", "distribution": dist, "alpha_u": ax, "alpha_v": ay}
    )
    n = 300
    wi = spherical_to_direction(np.arccos(rng.uniform(0.05, 1.0, n)), rng.uniform(0, 2 * np.pi, n))
    m = models.create(dist, alpha_x=ax, alpha_y=ay, fresnel="none")
    # half the pairs sampled by our sampler (where the pdf is large), half uniform
    wo_s, _, _ = m.sample(wi[: n // 2], rng.random((n // 2, 2)))
    wo_u = spherical_to_direction(
        np.arccos(rng.uniform(0.05, 1.0, n - n // 2)), rng.uniform(0, 2 * np.pi, n - n // 2)
    )
    wo = np.vstack([wo_s, wo_u])
    keep = wo[:, 2] > 0.02
    wi, wo = wi[keep], wo[keep]
    ours = m.pdf(wi, wo)
    ctx = mi.BSDFContext()
    si = mi.SurfaceInteraction3f()
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    ref = []
    for a, b in zip(wi, wo, strict=True):
        si.wi = mi.Vector3f(*a)
        ref.append(float(bsdf.pdf(ctx, si, mi.Vector3f(*b))))
    ref = np.array(ref)
    big = ref > 1e-4 * ref.max()
    assert big.sum() >= 100
    rel = np.abs(ours[big] - ref[big]) / ref[big]
    assert rel.max() <= rtol, f"max relative difference {rel.max():.3g}"
