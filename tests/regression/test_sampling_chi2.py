"""Chi-square goodness-of-fit of every sampled lobe at 10^6 samples (slow).

The grid: GGX and Beckmann at alpha 0.05, 0.2, 0.8 and anisotropic (0.05, 0.4),
incidences 0°, 46°, 74.5° and 86° (near grazing); Phong and Blinn-Phong at exponents
10 and 1000; a sum of lobes.  p > 0.01 for each, with the bins resolving the pdf
(quadrature_error < 0.1 standard deviations of the counts).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf.geometry import spherical_to_direction
from brdf.models import create
from brdf.models.chi2 import chi2_test

pytestmark = pytest.mark.slow
N = 1_000_000
THETAS = [0.0, 0.8, 1.3, 1.5]


def _check(m, theta, n_quad=6):
    wi = spherical_to_direction(np.array(theta), np.array(0.4))
    r = chi2_test(
        lambda u: m.sample(wi, u)[0],
        lambda w: m.pdf(np.broadcast_to(wi, w.shape), w),
        N,
        seed=11,
        n_quad=n_quad,
    )
    assert r.quadrature_error < 0.1, r.quadrature_error
    assert r.p_value > 0.01, (r.statistic, r.dof, r.integral, r.valid_fraction)


@pytest.mark.parametrize("dist", ["ggx", "beckmann"])
@pytest.mark.parametrize("alpha", [(0.05, 0.05), (0.2, 0.2), (0.8, 0.8), (0.05, 0.4)])
@pytest.mark.parametrize("theta", THETAS)
def test_microfacet_chi2(dist, alpha, theta):
    m = create(dist, alpha_x=alpha[0], alpha_y=alpha[1], fresnel="none")
    _check(m, theta, n_quad=12 if min(alpha) < 0.1 else 6)


@pytest.mark.parametrize("name", ["phong", "blinn_phong"])
@pytest.mark.parametrize("n", [10.0, 1000.0])
@pytest.mark.parametrize("theta", THETAS)
def test_phong_family_chi2(name, n, theta):
    _check(create(name, kd=0.3, ks=0.7, exponent=n), theta, n_quad=12 if n > 100 else 6)


@pytest.mark.parametrize("theta", THETAS)
def test_sum_chi2(theta):
    m = (
        create("oren_nayar", albedo=0.4, sigma=0.3)
        + create("ggx", alpha=0.1)
        + create("beckmann", alpha_x=0.3, alpha_y=0.6, fresnel="dielectric", eta=1.5)
    )
    _check(m, theta, n_quad=12)
