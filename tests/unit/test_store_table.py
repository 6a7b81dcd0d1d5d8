"""Table construction, eval (against scipy), from_function, sel, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

import brdf.store as bs
from brdf import geometry as geo
from brdf.errors import BRDFError, BRDFKeyError, BRDFTypeError, BRDFValueError
from brdf.store import Axis, Table, from_function

from .test_store_support import (
    TWO_PI,
    directions,
    full_axes,
    iso_axes,
    iso_f,
    phi_axis,
    theta_axis,
)


# ----------------------------------------------------------------- axes
def test_axis_defaults_and_periodic_flags():
    for name in ("phi_i", "phi_o", "phi_h", "phi_d"):
        a = Axis(name, [0.0, 1.0])
        assert a.periodic and a.units == "rad"
    for name in ("theta_i", "theta_o", "theta_h", "theta_d"):
        a = Axis(name, [0.0, 1.0])
        assert not a.periodic and a.units == "rad"
    assert Axis("wavelength", [400, 500]).units == "nm"
    assert Axis("x", [0, 1]).units == "normalized" and not Axis("x", [0, 1]).periodic
    assert Axis("x", [0, 1], units="m").units == "m"


@pytest.mark.parametrize(
    "values, word",
    [
        ([0.0, 0.2, 0.1], "decreasing"),
        ([0.0, 0.1, 0.1], "duplicate"),
        ([0.0, np.nan, 0.3], "finite"),
        ([], "at least one"),
        ([[0.0, 0.1]], "one-dimensional"),
    ],
)
def test_axis_bad_coordinates(values, word):
    with pytest.raises(BRDFValueError, match=word) as err:
        Axis("theta_i", values)
    assert "theta_i" in str(err.value)


def test_axis_bad_names_units_ranges():
    with pytest.raises(BRDFKeyError, match="unknown axis name 'theta_r'"):
        Axis("theta_r", [0, 1])
    with pytest.raises(KeyError):  # also the built-in
        Axis("foo", [0, 1])
    with pytest.raises(BRDFValueError, match="radians"):
        Axis("theta_i", [0, 10], units="deg")
    with pytest.raises(BRDFValueError, match=r"\[0, 2π\)"):
        Axis("phi_d", np.linspace(0, TWO_PI, 5))  # endpoint included
    with pytest.raises(BRDFValueError, match=r"\[0, π/2\]"):
        Axis("theta_o", [0, 2.0])
    with pytest.raises(BRDFValueError, match="cannot be periodic"):
        Axis("theta_i", [0, 1], periodic=True)
    with pytest.raises(BRDFTypeError):
        Axis("theta_i", ["a", "b"])


# ----------------------------------------------------------------- table construction
def test_table_bad_input_names_the_problem():
    axes = iso_axes(4, 8)
    with pytest.raises(
        BRDFValueError, match=r"values shape \(4, 4, 7\).*expected shape \(4, 4, 8\)"
    ):
        Table(axes, np.zeros((4, 4, 7)))
    with pytest.raises(BRDFValueError, match="do not describe a BRDF"):
        Table(axes[:2], np.zeros((4, 4)))
    with pytest.raises(BRDFValueError, match="do not describe a BRDF"):
        Table(
            [theta_axis("theta_i", 4), theta_axis("theta_h", 4), phi_axis("phi_d", 8)],
            np.zeros((4, 4, 8)),
        )
    with pytest.raises(BRDFValueError, match="distinct"):
        Table(axes + [theta_axis("theta_i", 4)], np.zeros((4, 4, 8, 4)))
    with pytest.raises(BRDFValueError, match="wavelength axis must be the last"):
        Table([Axis("wavelength", [400, 500])] + axes, np.zeros((2, 4, 4, 8)))
    with pytest.raises(BRDFValueError, match="finite.*index \\(1, 2, 3\\)"):
        v = np.zeros((4, 4, 8))
        v[1, 2, 3] = np.nan
        Table(axes, v)
    with pytest.raises(BRDFValueError, match="quantity"):
        Table(axes, np.zeros((4, 4, 8)), quantity="radiance")
    with pytest.raises(BRDFTypeError):
        Table("theta_i", np.zeros(3))
    with pytest.raises(BRDFTypeError):
        Table(axes, np.zeros((4, 4, 8), dtype=complex))


@pytest.mark.parametrize(
    "names",
    [
        ("theta_i", "phi_i", "theta_o", "phi_o"),
        ("theta_i", "theta_o", "phi_d"),
        ("theta_h", "phi_h", "theta_d", "phi_d"),
        ("theta_h", "theta_d", "phi_d"),
    ],
)
def test_every_axis_set_with_optional_axes(names):
    for extra in ((), ("x",), ("x", "y"), ("wavelength",), ("x", "y", "wavelength")):
        axes = [phi_axis(n, 4) if n.startswith("phi") else theta_axis(n, 3) for n in names]
        axes += [Axis(n, [400.0, 700.0] if n == "wavelength" else [0.0, 1.0]) for n in extra]
        t = Table(axes, np.ones(tuple(len(a) for a in axes)))
        assert t.ndim if hasattr(t, "ndim") else True
        assert t.symmetry["grey"] == ("wavelength" not in extra)
        assert t.symmetry["spatially_uniform"] == ("x" not in extra)


# ----------------------------------------------------------------- eval
def _rgi_reference(axes, values, coords):
    """Multilinear reference with scipy: periodic axes padded with their first sample."""
    grids, v = [], values
    for k, a in enumerate(axes):
        if a.periodic:
            grids.append(np.append(a.values, a.values[0] + TWO_PI))
            v = np.concatenate([v, np.take(v, [0], axis=k)], axis=k)
        else:
            grids.append(a.values)
    pts = []
    for a, c in zip(axes, coords, strict=True):
        pts.append(a.values[0] + np.mod(c - a.values[0], TWO_PI) if a.periodic else c)
    return RegularGridInterpolator(grids, v)(np.stack(pts, axis=-1))


def test_eval_matches_scipy_on_nonuniform_grids(rng):
    th = np.array([0.0, 0.1, 0.35, 0.6, 1.0, 1.3, np.pi / 2])
    pd = np.sort(rng.uniform(0, TWO_PI, 9))
    axes = [
        Axis("theta_i", th),
        Axis("theta_o", np.linspace(0, np.pi / 2, 5)),
        Axis("phi_d", pd),
        Axis("wavelength", [400.0, 550.0, 700.0]),
    ]
    values = rng.random((7, 5, 9, 3))
    t = Table(axes, values)
    wi, wo = directions(rng, 2000), directions(rng, 2000)
    got = t.eval(wi, wo)
    ti, to, phid = geo.directions_to_isotropic(wi, wo)
    for band in range(3):
        ref = _rgi_reference(axes[:3], values[..., band], [ti, to, phid])
        np.testing.assert_allclose(got[:, band], ref, rtol=0, atol=1e-12)
    # one wavelength per query: interpolation along wavelength too
    lam = rng.uniform(400, 700, 2000)
    ref4 = _rgi_reference(axes, values, [ti, to, phid, lam])
    np.testing.assert_allclose(t.eval(wi, wo, wavelength=lam), ref4, rtol=0, atol=1e-12)


def test_eval_full_set_matches_scipy_and_grid_nodes(rng):
    axes = full_axes(5, 8)
    values = rng.random(tuple(len(a) for a in axes))
    t = Table(axes, values)
    wi, wo = directions(rng, 1000), directions(rng, 1000)
    ref = _rgi_reference(axes, values, list(geo.directions_to_angles(wi, wo)))
    np.testing.assert_allclose(t.eval(wi, wo), ref, atol=1e-12)
    # at the stored nodes (off the pole) eval returns the stored value
    i, j, k, m = 2, 3, 4, 5
    wi1, wo1 = geo.angles_to_directions(
        axes[0].values[i],
        axes[1].values[j],
        axes[2].values[k] * 0 + axes[2].values[3],
        axes[3].values[m],
    )
    assert t.eval(wi1, wo1) == pytest.approx(values[i, j, 3, m], abs=1e-12)


def test_eval_half_diff_sets(rng):
    for names in (("theta_h", "phi_h", "theta_d", "phi_d"), ("theta_h", "theta_d", "phi_d")):
        axes = [phi_axis(n, 8) if n.startswith("phi") else theta_axis(n, 6) for n in names]
        values = rng.random(tuple(len(a) for a in axes))
        t = Table(axes, values)
        wi, wo = directions(rng, 500), directions(rng, 500)
        th, ph, td, pd = geo.directions_to_half_diff(wi, wo)
        c = {"theta_h": th, "phi_h": ph, "theta_d": td, "phi_d": pd}
        ref = _rgi_reference(axes, values, [c[n] for n in names])
        np.testing.assert_allclose(t.eval(wi, wo), ref, atol=1e-12)


def test_eval_shapes_horizon_and_positions(rng):
    t = from_function(iso_f, iso_axes(6, 12, [400.0, 500.0, 700.0]) + [])
    wi, wo = directions(rng, 6), directions(rng, 6)
    assert t.eval(wi, wo).shape == (6, 3)
    assert t.eval(wi, wo, wavelength=450.0).shape == (6,)
    assert t.eval(wi[0], wo[0]).shape == (3,)
    assert t.eval(wi.reshape(2, 3, 3), wo.reshape(2, 3, 3)).shape == (2, 3, 3)
    assert t.eval(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0, 3)
    below = wo.copy()
    below[:, 2] *= -1
    assert np.all(t.eval(wi, below) == 0.0)
    grazing = np.array([[1.0, 0.0, 0.0]])
    assert np.all(t.eval(grazing, wo[:1]) == 0.0)  # z = 0 is below the horizon
    # x required when the table has an x axis, ignored otherwise
    tx = from_function(iso_f, iso_axes(4, 8) + [Axis("x", [0.0, 0.5, 1.0])])
    with pytest.raises(BRDFValueError, match="x is required"):
        tx.eval(wi, wo)
    np.testing.assert_allclose(tx.eval(wi, wo, x=0.5), tx.eval(wi, wo, x=np.full(6, 0.5)))
    t3 = from_function(iso_f, iso_axes(4, 8))
    np.testing.assert_array_equal(t3.eval(wi, wo, x=0.3, wavelength=500.0), t3.eval(wi, wo))


def test_eval_bad_queries_name_the_argument(rng):
    t = from_function(iso_f, iso_axes(4, 8))
    wi, wo = directions(rng, 5), directions(rng, 5)
    bad = wi.copy()
    bad[2, 1] = np.nan
    with pytest.raises(BRDFValueError, match=r"wi must be finite.*index \(2, 1\)"):
        t.eval(bad, wo)
    with pytest.raises(BRDFValueError, match="wo must be finite"):
        t.eval(wi, bad)
    with pytest.raises(BRDFValueError, match="unit vectors"):
        t.eval(wi * 2, wo)
    with pytest.raises(BRDFValueError, match="shape"):
        t.eval(wi[:, :2], wo)
    with pytest.raises(BRDFValueError, match="broadcast"):
        t.eval(wi, wo[:3])
    tl = from_function(iso_f, iso_axes(4, 8, [400.0, 700.0]))
    with pytest.raises(BRDFValueError, match="wavelength must be finite"):
        tl.eval(wi, wo, wavelength=np.nan)
    with pytest.raises(BRDFValueError, match="wavelength must be a scalar or broadcast"):
        tl.eval(wi, wo, wavelength=[500.0, 600.0])
    for err in (BRDFValueError, ValueError, BRDFError):
        with pytest.raises(err):
            t.eval(bad, wo)


def test_out_of_range_policy(rng):
    axes = [
        theta_axis("theta_i", 5, hi=1.0),
        theta_axis("theta_o", 5, hi=1.0),
        phi_axis("phi_d", 8),
        Axis("wavelength", [450.0, 550.0, 650.0]),
    ]
    t = from_function(iso_f, axes)
    wi = geo.spherical_to_direction(np.array([1.3]), np.array([0.0]))  # θi beyond the last sample
    wo = geo.spherical_to_direction(np.array([0.5]), np.array([1.0]))
    wi_edge = geo.spherical_to_direction(np.array([1.0]), np.array([0.0]))
    np.testing.assert_allclose(t.eval(wi, wo), t.eval(wi_edge, wo), atol=1e-15)  # clamped
    with pytest.raises(
        BRDFValueError, match=r"theta_i = 1.3.*outside the stored range \[0.0, 1.0\]"
    ):
        t.eval(wi, wo, bounds="raise")
    assert t.eval(wi_edge, wo, bounds="raise").shape == (1, 3)
    np.testing.assert_allclose(
        t.eval(wi_edge, wo, wavelength=300.0), t.eval(wi_edge, wo, wavelength=450.0)
    )
    with pytest.raises(BRDFValueError, match="wavelength = 800"):
        t.eval(wi_edge, wo, wavelength=800.0, bounds="raise")
    with pytest.raises(BRDFValueError, match="bounds must be one of"):
        t.eval(wi, wo, bounds="wrap")


def test_periodic_wrap_is_continuous(rng):
    axes = iso_axes(5, 7)
    t = Table(axes, rng.random((5, 5, 7)))
    last = axes[2].values[-1]
    ti, to = 0.4, 0.7
    for frac in (0.0, 0.25, 0.5, 0.999):
        pd = last + frac * (TWO_PI - last)
        wi, wo = geo.isotropic_to_directions(ti, to, pd)
        coords = [np.array([ti]), np.array([to]), np.array([pd])]
        ref = _rgi_reference(axes, t.values, coords)
        assert t.eval(wi, wo) == pytest.approx(ref[0], abs=1e-12)


# ----------------------------------------------------------------- accuracy: multilinear rate
def _max_error(n_theta, n_phi, rng):
    axes = [
        theta_axis("theta_i", n_theta, 1.2),
        theta_axis("theta_o", n_theta, 1.2),
        phi_axis("phi_d", n_phi),
        Axis("wavelength", [400.0, 550.0, 700.0]),
    ]
    t = from_function(iso_f, axes)
    wi, wo = directions(rng, 4000, 1.2), directions(rng, 4000, 1.2)
    lam = np.array([400.0, 550.0, 700.0])
    exact = np.stack([iso_f(wi, wo, np.full(len(wi), la)) for la in lam], axis=-1)
    return np.max(np.abs(t.eval(wi, wo) - exact))


def test_error_falls_at_the_multilinear_rate(rng):
    e1 = _max_error(9, 24, np.random.default_rng(1))
    e2 = _max_error(17, 48, np.random.default_rng(1))  # every step halved
    ratio = e1 / e2
    assert 3.0 < ratio < 5.5, (e1, e2, ratio)
    assert e2 < 1e-2  # the function peaks at ~1.3


# ----------------------------------------------------------------- from_function
def test_from_function_tabulates_exactly_at_grid_points(rng):
    axes = full_axes(
        4,
        6,
        extra=(
            Axis("x", [0.0, 1.0]),
            Axis("y", [0.0, 0.5, 1.0]),
            Axis("wavelength", [400.0, 600.0]),
        ),
    )
    seen = {}

    def f(wi, wo, lam, x, y):
        seen["args"] = (wi.shape, wo.shape, lam.shape, x.shape, y.shape)
        return iso_f(wi, wo, lam, x, y)

    t = from_function(f, axes, block_size=100)  # many blocks: block stitching is exercised
    assert t.shape == (4, 6, 4, 6, 2, 3, 2)
    ti, pi_, to, po, x, y, lam = np.meshgrid(*[a.values for a in axes], indexing="ij")
    wi, wo = geo.angles_to_directions(ti.ravel(), pi_.ravel(), to.ravel(), po.ravel())
    ref = iso_f(wi, wo, lam.ravel(), x.ravel(), y.ravel()).reshape(t.shape)
    above = (geo.above_horizon(wi[:, 2]) & geo.above_horizon(wo[:, 2])).reshape(t.shape)
    np.testing.assert_allclose(t.values[above], ref[above], rtol=1e-14)
    # nodes at θ = π/2 hold the limit from above of the (continuous) f: its value there,
    # to the Richardson error of the limit, (1.5e-8 rad)^2 x f'' ~ 1e-16
    assert not above.all()
    np.testing.assert_allclose(t.values[~above], ref[~above], rtol=1e-13)
    assert seen["args"][0][1] == 3 and len(set(s[0] for s in seen["args"])) == 1
    assert "from_function" in t.provenance["source"]


def test_from_function_bad_functions():
    axes = iso_axes(3, 4)
    with pytest.raises(BRDFTypeError, match="callable"):
        from_function(3.0, axes)
    with pytest.raises(BRDFValueError, match=r"shape \(N,\)"):
        from_function(lambda wi, wo, lam, x, y: np.zeros((len(wi), 2)), axes)
    with pytest.raises(BRDFValueError, match="not finite.*grid point"):
        from_function(lambda wi, wo, lam, x, y: np.where(wi[:, 2] > 0.5, np.nan, 1.0), axes)
    with pytest.raises(BRDFValueError, match="dtype"):
        from_function(iso_f, axes, dtype=np.int32)


def test_from_function_float32():
    t = from_function(iso_f, iso_axes(5, 8), dtype=np.float32)
    assert t.values.dtype == np.float32
    ref = from_function(iso_f, iso_axes(5, 8))
    np.testing.assert_allclose(t.values, ref.values, rtol=1e-6)


# ----------------------------------------------------------------- sel (in memory)
def test_sel_values_and_ranges(rng):
    axes = iso_axes(6, 12, [400.0, 500.0, 600.0, 700.0])
    t = Table(axes, rng.random((6, 6, 12, 4)))
    s = t.sel(theta_i=(0.3, 1.0), wavelength=(450, 650))
    keep = (axes[0].values >= 0.3) & (axes[0].values <= 1.0)
    np.testing.assert_array_equal(s.values, t.values[keep][..., 1:3])
    assert s.axis("theta_i").values.tolist() == axes[0].values[keep].tolist()
    # a value between samples interpolates; the axis keeps that one coordinate
    v = t.sel(theta_o=0.5, wavelength=550.0)
    lo = axes[1].values
    k = np.searchsorted(lo, 0.5) - 1
    w = (0.5 - lo[k]) / (lo[k + 1] - lo[k])
    ref = (1 - w) * t.values[:, k] + w * t.values[:, k + 1]
    np.testing.assert_allclose(v.values[:, 0, :, 0], 0.5 * (ref[..., 1] + ref[..., 2]), atol=1e-14)
    assert v.shape == (6, 1, 12, 1)
    # a partial periodic range is no longer periodic
    p = t.sel(phi_d=(1.0, 3.0))
    assert not p.axis("phi_d").periodic
    assert t.sel(phi_d=(0, TWO_PI)).axis("phi_d").periodic
    with pytest.raises(BRDFKeyError, match="no axis 'phi_i'"):
        t.sel(phi_i=0.2)
    with pytest.raises(BRDFValueError, match="holds no stored sample"):
        t.sel(wavelength=(410, 420))
    with pytest.raises(BRDFValueError, match="lo <= hi"):
        t.sel(wavelength=(600, 500))
    with pytest.raises(BRDFValueError, match="outside the stored range"):
        t.sel(wavelength=800.0)


def test_bilateral_table_validation():
    axes = [theta_axis("theta_i", 3), theta_axis("theta_o", 3), Axis("phi_d", [0.0, 1.0, np.pi])]
    t = Table(axes, np.ones((3, 3, 3)), symmetry={"bilateral": True})
    assert not t.axis("phi_d").periodic and t.symmetry["bilateral"]
    with pytest.raises(BRDFValueError, match="folded into"):
        Table(iso_axes(3, 8), np.ones((3, 3, 8)), symmetry={"bilateral": True})
    with pytest.raises(BRDFValueError, match="isotropic axis set"):
        Table(full_axes(2, 4), np.ones((2, 4, 2, 4)), symmetry={"bilateral": True})
    with pytest.raises(BRDFKeyError, match="unknown symmetry"):
        Table(axes, np.ones((3, 3, 3)), symmetry={"mirror": True})


def test_public_names():
    for name in ("Axis", "Table", "from_function", "open"):
        assert hasattr(bs, name)
