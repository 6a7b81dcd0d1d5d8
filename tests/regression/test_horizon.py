"""Issue 15 item 1: polar nodes at exactly π/2 are the horizon (0), in one rule.

Before: an axis ending at numpy.pi/2 was tabulated at cos = 6.1e-17 and held
5.1e14 (isotropic, GGX alpha 0.1) or 1.3e18 (half/difference); a grazing mirror pair
at z = 1e-9 read 5.1e14 / 1.3e18 from the tables.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import geometry as geo
from brdf.models import create
from brdf.store import Axis, from_function

from ._reference import ggx_none

TH = np.linspace(0.0, np.pi / 2, 7)
PHI = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)


def _model():
    return create("ggx", alpha=0.1, fresnel="none")


def test_horizon_rule_is_one_threshold():
    z = np.cos(np.array([np.pi / 2, np.pi / 2 - 1e-14, np.pi / 2 + 1e-13]))
    assert geo.above_horizon(z).tolist() == [False, True, False]
    assert not geo.above_horizon(0.0) and geo.above_horizon(1e-12)


def test_model_is_zero_at_the_pi_over_2_node_and_exact_at_grazing():
    m = _model()
    wi = geo.spherical_to_direction(np.pi / 2, 0.0)
    wo = geo.spherical_to_direction(np.pi / 2, np.pi)
    assert m.eval(wi, wo) == 0.0
    # cos 1e-12: still above the horizon and equal to the textbook closed form
    for z in (1e-12, 1e-9, 1e-3):
        a = np.array([np.sqrt(1 - z * z), 0.0, z])
        b = np.array([-0.6, 0.0, 0.8])
        assert m.eval(a, b) == pytest.approx(ggx_none(a, b, 0.1)[0], rel=1e-9)


@pytest.mark.parametrize("layout", ["isotropic", "half_diff_isotropic"])
def test_tabulated_horizon_nodes_hold_zero_and_interpolation_stays_bounded(layout):
    m = _model()
    if layout == "isotropic":
        axes = [Axis("theta_i", TH), Axis("theta_o", TH), Axis("phi_d", PHI)]
    else:
        axes = [Axis("theta_h", TH), Axis("theta_d", TH), Axis("phi_d", PHI)]
    t = m.tabulate(axes)
    names = [a.name for a in axes]
    grid = np.meshgrid(*[a.values for a in axes], indexing="ij")
    from brdf.store.axes import coords_to_directions

    c = {n: g.ravel() for n, g in zip(names, grid, strict=True)}
    wi, wo = coords_to_directions(layout, c)
    wi, wo = np.broadcast_arrays(wi, wo)
    above = geo.above_horizon(wi[:, 2]) & geo.above_horizon(wo[:, 2])
    vals = t.values.ravel()
    assert np.all(vals[~above] == 0.0)
    ref = ggx_none(wi[above], wo[above], 0.1)
    np.testing.assert_allclose(vals[above], ref, rtol=1e-9)
    # every node value is a finite model value (largest ~1e2), never 1e14-1e18
    assert vals.max() == pytest.approx(ref.max())
    assert vals.max() < 1e3
    # a grazing mirror pair interpolates between its neighbour nodes
    z = 1e-9
    wi_q = np.array([np.sqrt(1 - z * z), 0.0, z])
    wo_q = np.array([-np.sqrt(1 - z * z), 0.0, z])
    got = float(t.eval(wi_q, wo_q))
    assert 0.0 <= got <= vals.max()


def test_from_function_zeroes_horizon_nodes_even_when_f_diverges():
    axes = [Axis("theta_i", TH), Axis("theta_o", TH), Axis("phi_d", PHI)]
    t = from_function(lambda wi, wo, lam, x, y: 1.0 / (wi[:, 2] * wo[:, 2]), axes)
    assert np.all(t.values[-1] == 0.0) and np.all(t.values[:, -1] == 0.0)
    np.testing.assert_allclose(t.values[0, 0], 1.0)
    assert np.isfinite(t.values).all() and t.values.max() < 1e2


def test_store_eval_at_the_horizon_reads_zero():
    axes = [Axis("theta_i", TH), Axis("theta_o", TH), Axis("phi_d", PHI)]
    t = from_function(lambda wi, wo, lam, x, y: np.full(wi.shape[0], 1 / np.pi), axes)
    w = geo.spherical_to_direction(np.pi / 2, 0.0)
    assert float(t.eval(w, [0, 0, 1.0])) == 0.0
    assert float(t.eval([0, 0, 1.0], [0, 0, 1.0])) == pytest.approx(1 / np.pi)
