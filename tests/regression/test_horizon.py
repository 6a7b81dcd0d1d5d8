"""The horizon rule: queries at or below it read 0; table nodes at it hold the limit.

Issue 15: an axis ending at numpy.pi/2 was tabulated at cos = 6.1e-17 and held
5.1e14 (isotropic, GGX alpha 0.1) or 1.3e18 (half/difference); a grazing mirror pair
read 5.1e14 / 1.3e18 from the tables.  The fix made those nodes hold 0.

Issue 25 item 2: a node holding 0 made every query in the last cell interpolate
towards 0, 51 % off (0.999 at pairs uniform in cos θ) near grazing on a 19-node axis.
A node at the horizon now holds the one-sided limit of f_r from above
(``brdf.store.horizon``); GGX with both directions grazing, which diverges, gets the
extrapolation from the nodes before it (finite: no 1e14).  Only queries read 0 at
and below the horizon, exactly as the models do.

The convergence tests below live in ``test_horizon_convergence.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import geometry as geo
from brdf.errors import BRDFValueError
from brdf.models import create
from brdf.store import Axis, from_function
from brdf.store.axes import coords_to_directions
from brdf.store.horizon import ghost_support

from ._reference import ggx_none

ALPHA = 0.1
TH19 = np.linspace(0.0, np.pi / 2, 19)
PHI = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)


def _ggx():
    return create("ggx", alpha=ALPHA, fresnel="none")


def _iso_axes(th=TH19):
    return [Axis("theta_i", th), Axis("theta_o", th), Axis("phi_d", PHI)]


def _merl_axes(th=TH19):
    return [Axis("theta_h", th), Axis("theta_d", th), Axis("phi_d", PHI)]


def _grazing(phi, z):
    """Unit directions at elevation asin(z) above the horizon, azimuths ``phi``."""
    phi = np.asarray(phi, dtype=float)
    s = np.sqrt(1.0 - z * z)
    return np.stack(np.broadcast_arrays(s * np.cos(phi), s * np.sin(phi), z), axis=-1)


def ggx_grazing_limit(wo, alpha):
    """lim f_r as wi -> (1, 0, 0) from above, GGX, F = 1, height-correlated Smith.

    With Λ(z) = (sqrt(z² + α²(1 - z²)) - z) / (2z), z G2 = z / (1 + Λi + Λo) ->
    2 zi / α as zi -> 0, so f_r = D G2 / (4 zi zo) -> D(h0) / (2 α zo), h0 the half
    vector of (1, 0, 0) and wo; D(h) = α² / (π ((α² - 1) cos² θh + 1)²).
    """
    h = np.array([1.0, 0.0, 0.0]) + wo
    c = h[:, 2] / np.linalg.norm(h, axis=1)
    d = alpha**2 / (np.pi * ((alpha**2 - 1.0) * c * c + 1.0) ** 2)
    return d / (2.0 * alpha * wo[:, 2])


def test_horizon_rule_is_one_threshold():
    z = np.cos(np.array([np.pi / 2, np.pi / 2 - 1e-14, np.pi / 2 + 1e-13]))
    assert geo.above_horizon(z).tolist() == [False, True, False]
    assert not geo.above_horizon(0.0) and geo.above_horizon(1e-12)


def test_model_is_zero_at_the_pi_over_2_node_and_exact_at_grazing():
    m = _ggx()
    wi = geo.spherical_to_direction(np.pi / 2, 0.0)
    wo = geo.spherical_to_direction(np.pi / 2, np.pi)
    assert m.eval(wi, wo) == 0.0
    # cos 1e-12: still above the horizon and equal to the textbook closed form
    for z in (1e-12, 1e-9, 1e-3):
        a = np.array([np.sqrt(1 - z * z), 0.0, z])
        b = np.array([-0.6, 0.0, 0.8])
        assert m.eval(a, b) == pytest.approx(ggx_none(a, b, ALPHA)[0], rel=1e-9)


def test_the_analytic_grazing_limit_is_the_textbook_ggx_at_a_tiny_elevation():
    """The reference limit against the textbook form (numpy; mpmath at 1e-30 if present)."""
    wo = geo.spherical_to_direction(np.array([0.0, 0.4, 1.2, 1.5]), np.array([0, 2, 3, 3.1]))
    lim = ggx_grazing_limit(wo, ALPHA)
    z = 1e-9  # the textbook form's error ~ z / α = 1e-8
    wi = np.broadcast_to(np.array([np.sqrt(1 - z * z), 0.0, z]), wo.shape)
    np.testing.assert_allclose(ggx_none(wi, wo, ALPHA), lim, rtol=1e-7)
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 50
    a = mp.mpf(ALPHA)
    for o, ref in zip(wo.tolist(), lim, strict=True):
        zi = mp.mpf("1e-30")
        wi_ = [mp.sqrt(1 - zi * zi), mp.mpf(0), zi]
        wo_ = [mp.mpf(x) for x in o]
        h = [p + q for p, q in zip(wi_, wo_, strict=True)]
        ch = h[2] / mp.sqrt(sum(x * x for x in h))
        d = a**2 / (mp.pi * ((a**2 - 1) * ch**2 + 1) ** 2)

        def lam(zz, a=a):
            return (mp.sqrt(zz * zz + a * a * (1 - zz * zz)) - zz) / (2 * zz)

        f = d / (1 + lam(zi) + lam(wo_[2])) / (4 * zi * wo_[2])
        assert float(f) == pytest.approx(ref, rel=1e-13)


def _pairs_uniform_in_cos(rng, n):
    def one():
        return geo.spherical_to_direction(np.arccos(rng.uniform(0, 1, n)), rng.uniform(0, 6.28, n))

    return one(), one()


def _smooth(wi, wo, lam=None, x=None, y=None):
    """The issue's smooth isotropic closed form."""
    dot = wi[:, 0] * wo[:, 0] + wi[:, 1] * wo[:, 1]
    return 0.3 + 0.2 * np.exp(2.0 * (dot - 1.0)) * (1.0 + wi[:, 2] * wo[:, 2])


def test_issue_25_table_with_pi_over_2_nodes_is_within_2_percent(tmp_path):
    """The reproducer: 19 θ nodes to π/2, 36 φi, 72 φo; saved, reopened, 2000 pairs."""
    import brdf.store as bs

    axes = [
        Axis("theta_i", TH19),
        Axis("phi_i", PHI[::2]),
        Axis("theta_o", TH19),
        Axis("phi_o", PHI),
    ]
    from_function(_smooth, axes).save(tmp_path / "t.h5")
    rng = np.random.default_rng(25)
    wi, wo = _pairs_uniform_in_cos(rng, 2000)
    # and 2000 with wi in the last cell, θi in [85°, 90°)
    wl = geo.spherical_to_direction(rng.uniform(TH19[-2], np.pi / 2, 2000), rng.uniform(0, 6, 2000))
    with bs.open(tmp_path / "t.h5") as t:
        for a, b in ((wi, wo), (wl, wo)):
            f = _smooth(a, b)
            err = np.max(np.abs(t.eval(a, b) - f) / f)
            assert err < 0.02, err  # measured 4.1e-3 and 4.5e-3 (0.999 with 0 nodes)


@pytest.mark.parametrize("layout", ["isotropic", "half_diff_isotropic", "full"])
def test_lambert_table_holds_rho_over_pi_at_the_horizon(layout):
    rho = 0.6
    m = create("lambert", albedo=rho)
    th = np.linspace(0.0, np.pi / 2, 7)
    phi = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    axes = {
        "isotropic": _iso_axes(th),
        "half_diff_isotropic": _merl_axes(th),
        "full": [Axis("theta_i", th), Axis("phi_i", phi), Axis("theta_o", th), Axis("phi_o", phi)],
    }[layout]
    t = m.tabulate(axes)
    names = [a.name for a in axes]
    c = dict(
        zip(
            names,
            [g.ravel() for g in np.meshgrid(*[a.values for a in axes], indexing="ij")],
            strict=True,
        )
    )
    wi, wo = np.broadcast_arrays(*coords_to_directions(t.axis_set, c))
    v = t.values.ravel()
    ok = (wi[:, 2] >= -geo.HORIZON_COS) & (wo[:, 2] >= -geo.HORIZON_COS)
    at = ok & ~(geo.above_horizon(wi[:, 2]) & geo.above_horizon(wo[:, 2]))
    assert at.any()
    # every node at or above the horizon: rho/π (the limit is the constant itself)
    np.testing.assert_allclose(v[ok], rho / np.pi, rtol=1e-13)
    # ghosts below the horizon: 2 rho/π - rho/π, the same constant, where a query can
    # reach them (ghost_support); 0 elsewhere
    if layout == "half_diff_isotropic":
        read = ghost_support(axes).ravel()
        assert not read.all() and read[ok].all()
        np.testing.assert_allclose(v[read], rho / np.pi, rtol=1e-13)
        assert np.all(v[~read] == 0.0)
    rng = np.random.default_rng(1)
    for z in (1e-12, 1e-6, 1e-2):  # grazing queries read the model's limit
        a = _grazing(rng.uniform(0, 6.28, 50), z)
        b = _grazing(rng.uniform(0, 6.28, 50), rng.uniform(1e-12, 1, 50))
        np.testing.assert_allclose(t.eval(a, b), rho / np.pi, rtol=1e-12)
        np.testing.assert_allclose(t.eval(b, a), rho / np.pi, rtol=1e-12)


def test_ggx_isotropic_table_holds_the_analytic_grazing_limit():
    t = _ggx().tabulate(_iso_axes())
    to, pd = np.meshgrid(TH19[:-1], PHI, indexing="ij")
    wo = geo.spherical_to_direction(to.ravel(), pd.ravel())
    lim = ggx_grazing_limit(wo, ALPHA)  # wi = (1, 0, 0): φi = 0
    # nodes at θi = π/2 (θo below π/2): the limit, to the Richardson error ~(δ/α)² = 2e-14
    np.testing.assert_allclose(t.values[-1, :-1].ravel(), lim, rtol=1e-11)
    # reciprocity: θo = π/2 nodes hold the same limits
    np.testing.assert_allclose(t.values[:-1, -1].ravel(), lim, rtol=1e-11)
    # queries just above the horizon read the node (the last cell's interpolant there)
    z = 1e-12
    wi = np.broadcast_to(_grazing(0.0, z), wo.shape)
    np.testing.assert_allclose(t.eval(wi, wo), lim, rtol=1e-9)


def test_ggx_half_diff_table_holds_the_analytic_grazing_limit():
    """MERL layout: the nodes where θh + θd = π/2 at φd = 0 put wi on the horizon."""
    t = _ggx().tabulate(_merl_axes())
    n = TH19.size - 1
    k = np.arange(1, n)  # θh = k h, θd = (n - k) h: wi at the horizon, wo above
    c = {"theta_h": TH19[k], "theta_d": TH19[n - k], "phi_d": np.zeros(k.size)}
    wi, wo = coords_to_directions("half_diff_isotropic", c)
    assert np.all(np.abs(wi[:, 2]) <= geo.HORIZON_COS) and np.all(wo[:, 2] > 0.1)
    # the limit at that wi's azimuth: rotate the pair so wi is (1, 0, 0)
    phi = np.arctan2(wi[:, 1], wi[:, 0])
    cs, sn = np.cos(phi), np.sin(phi)
    wo_rot = np.stack([cs * wo[:, 0] + sn * wo[:, 1], -sn * wo[:, 0] + cs * wo[:, 1], wo[:, 2]], 1)
    np.testing.assert_allclose(t.values[k, n - k, 0], ggx_grazing_limit(wo_rot, ALPHA), rtol=1e-10)


@pytest.mark.parametrize("axes_of", [_iso_axes, _merl_axes])
def test_grazing_mirror_pair_is_finite_and_nodes_bounded(axes_of):
    """Both directions grazing: GGX diverges like 1 / (cos θi + cos θo); no 1e14 node."""
    t = _ggx().tabulate(axes_of())
    v = t.values
    assert np.isfinite(v).all() and v.min() >= 0.0
    # was 5.1e14 (isotropic) / 1.3e18 (half/diff).  Isotropic: the largest node is the
    # extrapolated mirror corner, 2288, from GGX at the 85° mirror pair (490) and 80°.
    # Half/diff: the θd = π/2 row has nodes a few 1e-3 from the horizon where GGX itself
    # is ~1e4 (θh = 5°: wi, wo at elevations -/+0.0076; the reflected pair reads 1.04e4,
    # the grazing limit 2.1e4, so the ghost 3.1e4)
    assert v.max() < (3e3 if axes_of is _iso_axes else 4e4)
    for z in (1e-9, 1e-6):
        wi = _grazing(0.0, z)
        wo = _grazing(np.pi, z)
        got = float(t.eval(wi, wo))
        assert np.isfinite(got) and 100.0 < got <= v.max()


def test_divergent_limit_extrapolates_from_the_nodes_before_it():
    th = np.linspace(0.0, np.pi / 2, 7)
    axes = _iso_axes(th)[:2] + [Axis("phi_d", PHI[::9])]
    t = from_function(lambda wi, wo, lam, x, y: 1.0 / (wi[:, 2] * wo[:, 2]), axes)
    c = np.cos(th)
    # θi = π/2 node, θo interior: linear from θi = 75° and 60° (uniform step)
    expect = (2.0 / c[-2] - 1.0 / c[-3]) / c[:-1]
    np.testing.assert_allclose(t.values[-1, :-1, 0], expect, rtol=1e-12)
    np.testing.assert_allclose(t.values[:-1, -1, 0], expect, rtol=1e-12)
    # the corner, from its (extrapolated) θo = π/2 neighbours
    e = 2.0 / c[-2] - 1.0 / c[-3]
    assert t.values[-1, -1, 0] == pytest.approx(e * e, rel=1e-12)  # 2 e/c[-2] - e/c[-3]
    np.testing.assert_allclose(t.values[0, 0], 1.0)
    assert np.isfinite(t.values).all() and t.values.max() < 1e2


def test_queries_at_and_below_the_horizon_read_zero():
    t = from_function(lambda wi, wo, lam, x, y: np.full(wi.shape[0], 1 / np.pi), _iso_axes())
    up = np.array([0.0, 0.0, 1.0])
    for z in (np.cos(np.pi / 2), 0.0, -1e-15, -1e-9, -0.5):  # the node direction itself too
        w = np.array([np.sqrt(1 - z * z), 0.0, z])
        assert float(t.eval(w, up)) == 0.0 and float(t.eval(up, w)) == 0.0
    assert float(t.eval(_grazing(0.3, 1e-14), up)) == pytest.approx(1 / np.pi, rel=1e-14)
    # like the models: GGX reads 0 at θ = π/2 and its limit just above it
    m, tg = _ggx(), _ggx().tabulate(_iso_axes())
    wo = geo.spherical_to_direction(0.7, 2.0)
    at = geo.spherical_to_direction(np.pi / 2, 0.0)
    assert float(m.eval(at, wo)) == 0.0 and float(tg.eval(at, wo)) == 0.0
    near = _grazing(0.0, 1e-12)
    assert float(tg.eval(near, wo)) == pytest.approx(float(m.eval(near, wo)), rel=2e-3)


def test_half_diff_ghost_nodes_hold_the_reflection_and_queries_below_read_zero():
    axes = _merl_axes()
    t = from_function(_smooth, axes)
    c = np.meshgrid(TH19, TH19, PHI, indexing="ij")
    names = ("theta_h", "theta_d", "phi_d")
    wi, wo = coords_to_directions(
        "half_diff_isotropic", dict(zip(names, [g.ravel() for g in c], strict=True))
    )
    v = t.values.ravel()
    below = wi[:, 2] < -geo.HORIZON_COS
    assert below.sum() > v.size // 6 and not (wo[below, 2] < 0).any()
    p = wi[below].copy()
    p[:, 2] = 0.0
    p /= np.hypot(p[:, 0], p[:, 1])[:, None]
    ghost = np.zeros(v.size)
    ghost[below] = 2 * _smooth(p, wo[below]) - _smooth(wi[below] * [1, 1, -1], wo[below])
    ghost = np.maximum(ghost, 0.0)
    read = ghost_support(axes).ravel()
    assert 0 < (below & read).sum() < below.sum() // 2  # a band along the horizon
    np.testing.assert_allclose(v[below & read], ghost[below & read], rtol=1e-12, atol=1e-13)
    assert np.all(v[below & ~read] == 0.0)
    # the band is all a query reads: the table with ghosts at every below node (built
    # here) interpolates the same at pairs above the horizon, most of them grazing
    full = np.where(below, ghost, v).reshape(t.shape)
    from brdf.store import Table

    ref_table = Table(axes, full)
    rng = np.random.default_rng(8)
    a = _grazing(rng.uniform(0, 6.28, 4000), rng.uniform(1e-12, 1, 4000) ** 3)
    b = _grazing(rng.uniform(0, 6.28, 4000), rng.uniform(1e-12, 1, 4000))
    np.testing.assert_allclose(t.eval(a, b), ref_table.eval(a, b), rtol=1e-13)
    a = _grazing(rng.uniform(0, 6.28, 100), -rng.uniform(1e-12, 1, 100))
    assert np.all(t.eval(a, b[:100]) == 0.0) and np.all(t.eval(b[:100], a) == 0.0)


def test_bad_sources_at_the_horizon_raise_naming_the_grid_point():
    def nan_at_grazing(wi, wo, lam, x, y):
        return np.where(wi[:, 2] < 1e-3, np.nan, 1.0)

    with pytest.raises(BRDFValueError, match=r"nan approaching the horizon.*theta_i"):
        from_function(nan_at_grazing, _iso_axes(np.linspace(0, np.pi / 2, 4)))
    only = [Axis("theta_i", [np.pi / 2]), Axis("theta_o", [0.0]), Axis("phi_d", [0.0])]
    with pytest.raises(BRDFValueError, match="no finite limit at the horizon"):
        from_function(lambda wi, wo, lam, x, y: 1.0 / wi[:, 2], only)


@pytest.mark.parametrize(
    "g, limit",
    [
        (lambda z: 0.5 + z, 0.5),  # smooth: increments halve
        (lambda z: z, 0.0),  # limit 0 (an f_r cos θ source): not a divergence
        (lambda z: 1.0 + np.sqrt(z), 1.0),  # infinite slope: increments shrink by 1/√2
        (lambda z: 1.0 - np.log(z), None),  # log divergence: equal increments
        (lambda z: 1.0 / np.sqrt(z), None),  # increments grow by √2
    ],
)
def test_limit_or_divergence_is_told_from_the_increments(g, limit):
    th = np.linspace(0.0, np.pi / 2, 5)
    t = from_function(
        lambda wi, wo, lam, x, y: g(wi[:, 2]), _iso_axes(th)[:2] + [Axis("phi_d", [0.0])]
    )
    node = t.values[-1, 0, 0]
    if limit is not None:  # Richardson from 1.5e-8 rad: exact for linear g; √δ ~ 1e-4 else
        assert node == pytest.approx(limit, abs=1e-4 if limit == 1.0 else 1e-15)
    else:  # no finite limit: linear extrapolation from the nodes at 67.5° and 45°
        c = np.cos(th)
        assert node == pytest.approx(2 * g(c[-2]) - g(c[-3]), rel=1e-12)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_divergent_nodes_fill_in_either_storage_type(dtype):
    th = np.linspace(0.0, np.pi / 2, 4)
    t = from_function(
        lambda wi, wo, lam, x, y: 1.0 / (wi[:, 2] + wo[:, 2]), _iso_axes(th), dtype=dtype
    )
    assert t.values.dtype == dtype and np.isfinite(t.values).all()
    c = np.cos(th)
    tol = 1e-6 if dtype == np.float32 else 1e-12
    # one direction grazing: the finite limit 1 / cos θ of the other
    np.testing.assert_allclose(t.values[-1, :-1, 0], 1.0 / c[:-1], rtol=tol)
    np.testing.assert_allclose(t.values[:-1, -1, 0], 1.0 / c[:-1], rtol=tol)
    # both grazing (divergent): from the θi = 67.5° and 45° nodes of the θo = π/2 edge
    assert t.values[-1, -1, 0] == pytest.approx(2 / c[-2] - 1 / c[-3], rel=tol)
