"""Helmholtz reciprocity f(wi, wo) == f(wo, wi) to 1e-12 relative, every model."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdf import models
from brdf.geometry import spherical_to_direction

alpha = st.floats(1e-4, 1.0)
expo = st.floats(1.0, 1e6)
unit = st.floats(0.0, 1.0)
MODELS = st.one_of(
    st.builds(lambda a: models.create("lambert", albedo=a), unit),
    st.builds(lambda a, s: models.create("oren_nayar", albedo=a, sigma=s), unit,
              st.floats(0, 1.5)),
    st.builds(lambda n: models.create("phong", exponent=n), expo),
    st.builds(lambda n: models.create("blinn_phong", exponent=n), expo),
    st.builds(lambda a, b: models.create("ward", alpha_x=a, alpha_y=b), alpha, alpha),
    st.builds(lambda u, v: models.create("ashikhmin_shirley", nu=u, nv=v), expo, expo),
    st.builds(lambda n, x, y, z: models.create("lafortune", n_1=n, cx_1=x, cy_1=y, cz_1=z),
              expo, st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
    st.builds(
        lambda d, a, b, sh, fr: models.create(d, alpha_x=a, alpha_y=b, shadowing=sh,
                                              fresnel=fr),
        st.sampled_from(["ggx", "beckmann"]), alpha, alpha,
        st.sampled_from(["correlated", "separable"]),
        st.sampled_from(["conductor", "dielectric", "schlick", "none"])),
)


@st.composite
def directions(draw, n=8):
    mu = draw(st.lists(st.floats(1e-8, 1.0), min_size=2 * n, max_size=2 * n))
    phi = draw(st.lists(st.floats(0.0, 2 * np.pi), min_size=2 * n, max_size=2 * n))
    w = spherical_to_direction(np.arccos(np.array(mu)), np.array(phi))
    return w[:n], w[n:]


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
@settings(deadline=None, max_examples=300)
@given(MODELS, directions())
def test_reciprocity(model, dirs):
    wi, wo = dirs
    wl = [450.0, 600.0]
    a = model.eval(wi, wo, wl)
    b = model.eval(wo, wi, wl)
    assert np.all(np.isfinite(a)) and np.all(a >= 0)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)
    a32 = model.eval(wi.astype(np.float32), wo.astype(np.float32), wl)
    assert a32.dtype == np.float32 and np.all(np.isfinite(a32)) and np.all(a32 >= 0)
