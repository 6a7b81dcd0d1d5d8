"""model.tabulate -> brdf.store table: values at the grid points, provenance."""

from __future__ import annotations

import numpy as np
import pytest

from brdf import models, store
from brdf.geometry import half_diff_to_directions, isotropic_to_directions
from brdf.store.horizon import ghost_support


def test_tabulate_isotropic_spectral():
    th = np.linspace(0, 1.5, 6)
    pd = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    wl = np.array([450.0, 550.0, 650.0])
    axes = [store.Axis("theta_i", th), store.Axis("theta_o", th), store.Axis("phi_d", pd),
            store.Axis("wavelength", wl)]
    m = models.create("ggx", alpha=0.3, eta=[0.2, 0.6, 1.1], k=[3.9, 3.0, 2.6]) + \
        models.create("lambert", albedo=[0.1, 0.2, 0.3])
    t = m.tabulate(axes, block_size=1000)  # blocks end mid-spectrum
    assert t.values.shape == (6, 6, 8, 3)
    assert t.provenance["model"] == m.to_dict()
    ti, to, p = np.meshgrid(th, th, pd, indexing="ij")
    wi, wo = isotropic_to_directions(ti.ravel(), to.ravel(), p.ravel())
    ref = m.eval(wi, wo, wl).reshape(6, 6, 8, 3)
    np.testing.assert_allclose(t.values, ref, rtol=1e-13)
    # the table evaluates back to the model at its grid points
    np.testing.assert_allclose(t.eval(wi, wo, None), ref.reshape(-1, 3), rtol=1e-12)


def test_tabulate_grey_half_diff():
    axes = [store.Axis("theta_h", np.linspace(0, 1.5, 7)),
            store.Axis("theta_d", np.linspace(0, 1.5, 5)),
            store.Axis("phi_d", np.linspace(0, np.pi, 4))]
    m = models.create("blinn_phong", kd=0.2, ks=0.5, exponent=50.0)
    t = m.tabulate(axes)
    h, d, p = np.meshgrid(*[a.values for a in axes], indexing="ij")
    wi, wo = half_diff_to_directions(h.ravel(), 0.0, d.ravel(), p.ravel())
    v = t.values.ravel()
    above = (wi[:, 2] > 1e-15) & (wo[:, 2] > 1e-15)
    np.testing.assert_allclose(v[above], m.eval(wi[above], wo[above]), rtol=1e-13)
    # nodes with a direction below the horizon (θh + θd > π/2) hold the odd reflection of
    # the model across it, 2 f(grazing) - f(mirrored), floored at 0 (brdf.store.horizon)
    t_up = 1e-12  # elevation of the grazing direction: the limit to ~1e-12
    read = ghost_support(axes).ravel()
    assert np.all(v[~read] == 0.0) and not read.all()
    for low, other, first in ((wi, wo, True), (wo, wi, False)):
        below = (low[:, 2] < -1e-15) & read  # the others, which no query reaches, hold 0
        assert below.any()
        r = low[below] * [1.0, 1.0, -1.0]
        g = np.hypot(r[:, 0], r[:, 1])[:, None]
        graze = np.column_stack([r[:, :2] / g * np.cos(t_up), np.full(len(r), np.sin(t_up))])
        o = other[below]
        lim, mirror = (m.eval(graze, o), m.eval(r, o)) if first else (m.eval(o, graze),
                                                                      m.eval(o, r))
        ghost = np.maximum(2 * lim - mirror, 0.0)
        np.testing.assert_allclose(v[below], ghost, rtol=1e-9, atol=1e-12)


def test_tabulate_spectral_needs_wavelength_axis():
    axes = [store.Axis("theta_i", [0.0, 0.5]), store.Axis("theta_o", [0.0, 0.5]),
            store.Axis("phi_d", [0.0, 1.0])]
    with pytest.raises(ValueError, match="pass wavelength"):
        models.create("lambert", albedo=[0.1, 0.2]).tabulate(axes)
