"""Issue 15 item 8: property tests CI cannot see fail, and longer explorations.

Before: test_isotropic_round_trip failed when hypothesis explored freely: at
theta_i = 5e-324 (a subnormal) the difference azimuth came out 0.45 rad off, at
2.2e-313 by 2.9e-12, because the products of the horizontal components underflow.
The fix scales such components by 2**600 (exact).  Reference: the input angles.

The ``extreme`` tests run only with ``pytest -m extreme`` (tests/conftest.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdf import geometry as g
from brdf import models


@pytest.mark.parametrize("ti", [5e-324, 2.2e-313, 1e-300, 1e-160, 1e-12])
def test_isotropic_round_trip_near_the_pole(ti):
    wi, wo = g.isotropic_to_directions(ti, 1.0, 1.0)
    ti2, to2, pd2 = g.directions_to_isotropic(wi, wo)
    assert ti2 == ti and to2 == pytest.approx(1.0, abs=1e-15)
    assert pd2 == pytest.approx(1.0, abs=1e-15)
    # relative + absolute tolerance on the vectors
    np.testing.assert_allclose(g.isotropic_to_directions(ti2, to2, pd2)[1], wo,
                               rtol=1e-15, atol=1e-15)


def test_difference_azimuth_of_subnormal_horizontal_parts():
    a = np.array([5e-324, 0.0, 1.0])
    b = np.array([np.cos(2.0), np.sin(2.0), 0.0])
    assert g.difference_azimuth(a, b) == pytest.approx(2.0, abs=1e-15)
    tiny = np.array([3e-320, 3e-320, 1.0])  # azimuth π/4
    assert g.difference_azimuth(tiny, b) == pytest.approx(2.0 - np.pi / 4, abs=1e-15)


polar = st.floats(0.0, np.pi / 2, allow_subnormal=True)
azimuth = st.floats(0.0, 2 * np.pi, exclude_max=True)


@pytest.mark.extreme
@settings(max_examples=4_000, deadline=None)
@given(polar, polar, azimuth)
def test_isotropic_round_trip_explored(ti, to, pd):
    wi, wo = g.isotropic_to_directions(ti, to, pd)
    ti2, to2, pd2 = g.directions_to_isotropic(wi, wo)
    assert abs(ti2 - ti) <= 1e-15 * max(1.0, ti) and abs(to2 - to) <= 1e-15 * max(1.0, to)
    wo2 = g.isotropic_to_directions(ti2, to2, pd2)[1]
    assert np.max(np.abs(wo2 - wo)) <= 1e-12


@pytest.mark.extreme
@settings(max_examples=1_000, deadline=None)
@given(st.floats(1e-4, 1.0), polar, polar, azimuth)  # alpha over its whole range
def test_ggx_reciprocity_explored(alpha, ti, to, pd):
    m = models.create("ggx", alpha=alpha, fresnel="dielectric", eta=1.5)
    wi, wo = g.isotropic_to_directions(ti, to, pd)
    a, b = m.eval(wi, wo), m.eval(wo, wi)
    assert np.isfinite(a) and a >= 0 and abs(a - b) <= 1e-12 * max(a, 1e-300)
