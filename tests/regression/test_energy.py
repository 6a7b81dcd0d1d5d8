"""Issue 15 item 5: energy at grazing incidence, against scipy's adaptive cubature.

Before: model.albedo() at θi = 89.9° was off by 7.4e-4 (GGX alpha = 1), 6.7e-4
(anisotropic GGX 1e-4/1 at φi = 0.3) and 2.65e-3 (dielectric eta = 0.7, total
internal reflection); Oren-Nayar (qualitative) reached albedo 1.0151 at sigma = 0.2
while its docstring said 0.8 %.  The reference integrates f cosθo over wo directly
(scipy.integrate.cubature, split at the integrand's kinks), independently of the
half-vector quadrature.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import cubature

from brdf import geometry as g
from brdf import models

GRAZING = np.radians(89.9)


def scipy_albedo(m, theta_i, split_theta=(), split_phi=(), rtol=1e-9):
    """∫ f cosθo dωo for wi at (θi, φi = 0); f is symmetric in φo -> -φo."""
    wi = g.spherical_to_direction(theta_i, 0.0)

    def f(x):
        wo = g.spherical_to_direction(x[:, 0], x[:, 1])
        return m.eval(wi, wo) * np.cos(x[:, 0]) * np.sin(x[:, 0])

    ts, ps = [0.0, *split_theta, np.pi / 2], [0.0, *split_phi, np.pi]
    total = 0.0
    for a, b in zip(ts[:-1], ts[1:], strict=True):
        for c, d in zip(ps[:-1], ps[1:], strict=True):
            total += cubature(f, [a, c], [b, d], rtol=rtol, atol=1e-14,
                              max_subdivisions=20000).estimate
    return 2.0 * total


def test_oren_nayar_excess_is_the_documented_one():
    m = models.create("oren_nayar", albedo=1.0, sigma=0.2)
    ref = scipy_albedo(m, GRAZING, (GRAZING,), (np.pi / 2,))
    assert ref == pytest.approx(1.0151, abs=1e-4)  # "at most ~1.5 %" (OrenNayar docstring)
    a = float(m.albedo(g.spherical_to_direction(GRAZING, 0.0)))
    assert a == pytest.approx(ref, abs=3e-4)  # the kinks (max, min of θ) cost accuracy
    f = models.create("oren_nayar", variant="fujii", albedo=1.0, sigma=0.2)
    assert scipy_albedo(f, GRAZING, (), (np.pi / 2,), rtol=1e-7) <= 1.0


@pytest.mark.slow
def test_ggx_alpha_1_at_grazing_incidence():
    m = models.create("ggx", alpha=1.0, fresnel="none")
    ref = scipy_albedo(m, GRAZING)
    assert float(m.albedo(g.spherical_to_direction(GRAZING, 0.0))) == pytest.approx(
        ref, abs=1e-8)  # was 7.4e-4


@pytest.mark.slow
def test_dielectric_with_total_internal_reflection_at_grazing_incidence():
    m = models.create("ggx", alpha=0.3, fresnel="dielectric", eta=0.7)
    ref = scipy_albedo(m, GRAZING, rtol=1e-7)
    got = float(m.albedo(g.spherical_to_direction(GRAZING, 0.0)))
    assert got == pytest.approx(ref, abs=3e-5)  # was 2.65e-3 (1.5e-5 measured)


def test_anisotropic_lobe_at_grazing_incidence_is_converged():
    """No independent reference resolves a 1e-4 x 1 lobe in wo space; the quadrature
    must at least agree with itself at 4x the nodes (it was 6.7e-4 off)."""
    m = models.create("ggx", alpha_x=1e-4, alpha_y=1.0, fresnel="none")
    wi = g.spherical_to_direction(GRAZING, 0.3)
    a = float(m.albedo(wi))
    b = float(m.albedo(wi, n_theta=24, n_phi=16))
    assert a == pytest.approx(b, abs=1e-9) and a <= 1.0
