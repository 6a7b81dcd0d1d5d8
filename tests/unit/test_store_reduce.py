"""Symmetry reductions: exact on symmetric functions, errors reported on asymmetric ones.

The expected errors are computed here with plain numpy from the functions'
closed forms on the stored grid, independently of the store's code.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import geometry as geo
from brdf.errors import BRDFValueError
from brdf.store import Axis, Table, from_function
from brdf.store.horizon import ghost_support
from brdf.store.interp import axis_weights, gather, interpolate

from .test_store_support import (
    aniso_f,
    aniso_term,
    directions,
    full_axes,
    iso_axes,
    iso_f,
    nonrecip_f,
    phi_axis,
    theta_axis,
    unilateral_f,
)

EXACT = 1e-12
LAMBDAS = [400.0, 550.0, 700.0]


def _grid_dirs(axes):
    c = np.meshgrid(*[a.values for a in axes], indexing="ij")
    return [x.ravel() for x in c]


def _on_grid(fn, wi, wo, read=None):
    """``fn`` as tabulated (``brdf.store.horizon``), for the continuous closed forms here.

    Above the horizon and at it (θ = π/2, where a continuous ``fn`` equals its limit from
    above): ``fn``.  Strictly below (half/difference nodes): the odd reflection across
    the horizon, 2 fn(P w) - fn(R w), P w = (x, y, 0) / |(x, y)|, R w = (x, y, -z),
    floored at 0, where ``read`` (the nodes a query can reach) is True, else 0.
    """
    wi, wo = (np.array(w, dtype=float) for w in np.broadcast_arrays(wi, wo))
    out = fn(wi, wo)
    for w in (wi, wo):
        below = w[..., 2] < -geo.HORIZON_COS
        if not below.any():
            continue
        p = w.copy()
        p[..., 2] = 0.0
        p /= np.where(below, np.hypot(p[..., 0], p[..., 1]), 1.0)[..., None]  # below: > 0
        r = w * np.array([1.0, 1.0, -1.0])
        pw, rw = wi.copy(), wi.copy()
        qw, sw = wo.copy(), wo.copy()
        if w is wi:
            pw[below], rw[below] = p[below], r[below]
        else:
            qw[below], sw[below] = p[below], r[below]
        ghost = np.maximum(2.0 * fn(pw, qw) - fn(rw, sw), 0.0)
        if read is not None:
            ghost = np.where(read, ghost, 0.0)
        out = np.where(below, ghost, out)
    return out


def _read(axes):
    """The grid nodes a query can reach (all but far-below half/difference ones), flat."""
    shape = tuple(len(a) for a in axes)
    names = [a.name for a in axes]
    if "theta_h" not in names:
        return np.ones(int(np.prod(shape)), dtype=bool)
    sup = ghost_support(axes)  # (θh, θd, φd)
    if "phi_h" in names:
        sup = sup[:, None]
    return np.broadcast_to(sup, shape).ravel()


def _rel(r, f):
    d = r - f
    return np.max(np.abs(d)) / np.max(np.abs(f)), np.sqrt(np.sum(d * d) / np.sum(f * f))


def test_isotropic_exact_on_isotropic_function(rng):
    t = from_function(iso_f, full_axes(6, 12, extra=(Axis("wavelength", LAMBDAS),)))
    red, rep = t.reduce("isotropic")
    assert red.axis_set == "isotropic" and red.names == (
        "theta_i",
        "theta_o",
        "phi_d",
        "wavelength",
    )
    assert rep["kinds"] == ["isotropic"]
    assert rep["max_rel_error"] <= EXACT and rep["rms_rel_error"] <= EXACT
    # the reduced table still answers full 4D queries, like the original
    wi, wo = directions(rng, 500), directions(rng, 500)
    ref = np.stack([iso_f(wi, wo, np.full(500, la)) for la in LAMBDAS], axis=-1)
    err_red = np.max(np.abs(red.eval(wi, wo) - ref))
    err_full = np.max(np.abs(t.eval(wi, wo) - ref))
    assert err_red <= err_full, (err_red, err_full)  # interpolating in fewer dimensions


def test_isotropic_error_of_anisotropic_function_is_reported():
    axes = full_axes(6, 12)
    t = from_function(aniso_f, axes)
    red, rep = t.reduce("isotropic")
    ti, pi_, to, po = _grid_dirs(axes)
    wi, wo = geo.angles_to_directions(ti, pi_, to, po)
    f = _on_grid(aniso_f, wi, wo)
    # the φi average of 0.4 (wix^2 - wiy^2) on 12 uniform azimuths is 0: r = iso_f
    mx, rms = _rel(_on_grid(iso_f, wi, wo), f)
    assert mx > 0.1  # clearly anisotropic, and reported as such
    assert rep["max_rel_error"] == pytest.approx(mx, rel=1e-9)
    assert rep["rms_rel_error"] == pytest.approx(rms, rel=1e-9)
    np.testing.assert_allclose(aniso_term(wi).reshape(t.shape).mean(axis=1), 0, atol=1e-14)
    assert t.reduce("reciprocal")[1]["max_rel_error"] <= EXACT  # anisotropic but reciprocal


def test_half_diff_isotropic_exact_and_matches_direct_average(rng):
    names = ("theta_h", "phi_h", "theta_d", "phi_d")
    axes = [phi_axis(n, 8) if n.startswith("phi") else theta_axis(n, 7, 1.4) for n in names]
    t = from_function(iso_f, axes)
    red, rep = t.reduce("isotropic")
    assert red.axis_set == "half_diff_isotropic"
    assert rep["max_rel_error"] <= EXACT
    v = np.asarray(t.values)
    v[:, 3] *= 1.5  # break the φh symmetry at one φh: error = 0.5 f / 8 at most
    red2, rep2 = Table(axes, v).reduce("isotropic")
    np.testing.assert_allclose(red2.values, v.mean(axis=1), rtol=1e-14)
    mx, rms = _rel(np.broadcast_to(v.mean(axis=1)[:, None], v.shape), v)
    assert rep2["max_rel_error"] == pytest.approx(mx, rel=1e-9)
    assert rep2["rms_rel_error"] == pytest.approx(rms, rel=1e-9)


def test_isotropic_on_non_matching_azimuth_grids_interpolates():
    axes = [
        theta_axis("theta_i", 4),
        phi_axis("phi_i", 6),
        theta_axis("theta_o", 4),
        phi_axis("phi_o", 24),
    ]
    t = from_function(iso_f, axes)
    red, rep = t.reduce("isotropic")
    assert len(red.axis("phi_d")) == 24
    assert rep["max_rel_error"] <= EXACT  # φi + φd lands on the finer φo grid


def test_bilateral_exact_and_reported():
    t = from_function(iso_f, iso_axes(6, 24, LAMBDAS))
    red, rep = t.reduce("bilateral")
    pd = red.axis("phi_d")
    assert not pd.periodic and pd.values[-1] == pytest.approx(np.pi) and len(pd) == 13
    assert red.symmetry["bilateral"] and rep["max_rel_error"] <= EXACT
    u = from_function(unilateral_f, iso_axes(6, 24))
    red_u, rep_u = u.reduce("bilateral")
    ti, to, phid = _grid_dirs(u.axes)
    wi, wo = geo.isotropic_to_directions(ti, to, phid)
    f = _on_grid(unilateral_f, wi, wo)
    mx, rms = _rel(_on_grid(iso_f, wi, wo), f)  # the mean of f(φd) and f(-φd) is iso_f
    assert mx > 0.01
    assert rep_u["max_rel_error"] == pytest.approx(mx, rel=1e-9)
    assert rep_u["rms_rel_error"] == pytest.approx(rms, rel=1e-9)
    with pytest.raises(BRDFValueError, match="already bilateral"):
        red.reduce("bilateral")
    with pytest.raises(BRDFValueError, match="needs an isotropic table"):
        from_function(iso_f, full_axes(3, 4)).reduce("bilateral")
    with pytest.raises(BRDFValueError, match="not periodic"):
        t.sel(phi_d=(0.0, 3.0)).reduce("bilateral")
    with pytest.raises(BRDFValueError, match="'phi_o' is not periodic"):
        from_function(iso_f, full_axes(3, 8)).sel(phi_o=(0.0, 3.0)).reduce("isotropic")


@pytest.mark.parametrize(
    "axes_of",
    [
        lambda: full_axes(5, 8),
        lambda: iso_axes(6, 16),
        lambda: [
            theta_axis("theta_h", 6, 1.4),
            theta_axis("theta_d", 6, 1.4),
            phi_axis("phi_d", 16),
        ],
        lambda: [
            theta_axis("theta_h", 5, 1.4),
            phi_axis("phi_h", 4),
            theta_axis("theta_d", 5, 1.4),
            phi_axis("phi_d", 16),
        ],
    ],
)
def test_reciprocal_exact_and_reported(axes_of):
    axes = axes_of()
    t = from_function(iso_f, axes)
    red, rep = t.reduce("reciprocal")
    assert red.symmetry["reciprocal"] and rep["max_rel_error"] <= EXACT
    n = from_function(nonrecip_f, axes)
    red_n, rep_n = n.reduce("reciprocal")
    assert red_n.shape == n.shape
    # closed form: the average of f(wi, wo) and f(wo, wi) is iso_f (1 + 0.25 (cos θi + cos θo))
    wi, wo = [], []
    from brdf.store.axes import coords_to_directions

    c = dict(zip([a.name for a in axes], _grid_dirs(axes), strict=True))
    wi, wo = coords_to_directions(red_n.axis_set, c)
    wi, wo = np.broadcast_to(wi, (len(c[axes[0].name]), 3)), np.broadcast_to(wo, wi.shape)
    read = _read(axes)
    f = _on_grid(nonrecip_f, wi, wo, read)
    r = 0.5 * (f + _on_grid(nonrecip_f, wo, wi, read))
    above = geo.above_horizon(wi[:, 2]) & geo.above_horizon(wo[:, 2])
    closed = iso_f(wi, wo) * (1 + 0.25 * (wi[:, 2] + wo[:, 2]))
    np.testing.assert_allclose(r[above], closed[above], rtol=1e-12)
    # atol: ghost nodes below the horizon are sums of a few values: ~1e-16 of rounding
    np.testing.assert_allclose(np.asarray(red_n.values).ravel(), r, rtol=1e-12, atol=1e-14)
    mx, rms = _rel(r, f)
    assert mx > 0.01
    assert rep_n["max_rel_error"] == pytest.approx(mx, rel=1e-9)


def test_reciprocal_on_bilateral_tables():
    t = from_function(iso_f, iso_axes(6, 16)).reduce("bilateral")[0]
    assert t.reduce("reciprocal")[1]["max_rel_error"] <= EXACT
    hd = [theta_axis("theta_h", 6, 1.4), theta_axis("theta_d", 6, 1.4), phi_axis("phi_d", 16)]
    b = from_function(iso_f, hd).reduce("bilateral")[0]
    assert b.reduce("reciprocal")[1]["max_rel_error"] <= EXACT


def test_spatially_uniform_and_grey():
    axes = iso_axes(4, 8) + [
        Axis("x", [0.0, 0.5, 1.0]),
        Axis("y", [0.0, 1.0]),
        Axis("wavelength", LAMBDAS),
    ]
    t = from_function(iso_f, axes)
    red, rep = t.reduce("spatially_uniform")
    assert red.names == ("theta_i", "theta_o", "phi_d", "wavelength")
    v = np.asarray(t.values)
    np.testing.assert_allclose(red.values, v.mean(axis=(3, 4)), rtol=1e-14)
    # closed form: the x factor averages to 1.1 and the y factor to 1.05
    f = v / ((1 + 0.2 * axes[3].values)[:, None, None] * (1 + 0.1 * axes[4].values)[None, :, None])
    np.testing.assert_allclose(red.values, f[:, :, :, 0, 0] * 1.1 * 1.05, rtol=1e-12)
    mx, rms = _rel(np.broadcast_to(v.mean(axis=(3, 4), keepdims=True), v.shape), v)
    assert rep["max_rel_error"] == pytest.approx(mx, rel=1e-9) and mx > 0.05
    grey, rep_g = red.reduce("grey")
    assert grey.symmetry["grey"] and "wavelength" not in grey.names
    np.testing.assert_allclose(grey.values, np.asarray(red.values).mean(axis=-1), rtol=1e-14)
    flat = from_function(lambda wi, wo, lam, x, y: iso_f(wi, wo), iso_axes(4, 8, LAMBDAS))
    assert flat.reduce("grey")[1]["max_rel_error"] <= EXACT
    with pytest.raises(BRDFValueError, match="already grey"):
        grey.reduce("grey")
    with pytest.raises(BRDFValueError, match="needs an x or y axis"):
        grey.reduce("spatially_uniform")
    with pytest.raises(BRDFValueError, match="kind must be one of"):
        grey.reduce("mirror")


def test_auto_reduce_applies_what_is_below_tol():
    axes = full_axes(5, 8, extra=(Axis("x", [0.0, 1.0]), Axis("wavelength", LAMBDAS)))
    sym = from_function(lambda wi, wo, lam, x, y: iso_f(wi, wo), axes)
    red, rep = sym.auto_reduce(1e-9)
    assert rep["kinds"] == ["spatially_uniform", "grey", "isotropic", "bilateral", "reciprocal"]
    assert red.names == ("theta_i", "theta_o", "phi_d") and rep["max_rel_error"] <= 1e-9
    assert red.symmetry == {k: True for k in red.symmetry}
    assert [s["kind"] for s in red.provenance["reductions"]] == rep["kinds"]
    spectral = from_function(lambda wi, wo, lam, x, y: aniso_f(wi, wo, lam), axes)
    red2, rep2 = spectral.auto_reduce(1e-6)
    assert rep2["kinds"] == ["spatially_uniform", "reciprocal"]
    skipped = {s["kind"]: s for s in rep2["skipped"]}
    assert skipped["grey"]["max_rel_error"] > 0.1 and skipped["isotropic"]["max_rel_error"] > 0.1
    assert skipped["bilateral"]["reason"] == "needs an isotropic table"
    # a loose tolerance takes everything; the cumulative error stays <= tol
    red3, rep3 = spectral.auto_reduce(0.9)
    assert "isotropic" in rep3["kinds"] and rep3["max_rel_error"] <= 0.9
    with pytest.raises(BRDFValueError, match="tol must be >= 0"):
        spectral.auto_reduce(-1)
    with pytest.raises(BRDFValueError, match="tol must be finite"):
        spectral.auto_reduce(np.nan)


@pytest.mark.parametrize("sort_bytes", [0, 1 << 62])
def test_fused_kernel_equals_two_stage_gather(rng, monkeypatch, sort_bytes):
    """interpolate (fused; locality-sorted or not) == axis_weights + gather."""
    import brdf.store.interp as interp

    monkeypatch.setattr(interp, "_SORT_MIN_BYTES", sort_bytes)
    th = np.sort(rng.uniform(0, np.pi / 2, 40))
    axes = [
        Axis("theta_i", th),
        theta_axis("theta_o", 40),
        phi_axis("phi_d", 90),
        Axis("wavelength", np.linspace(400, 700, 16)),
    ]
    vals = rng.random((40, 40, 90, 16)).astype(np.float32)
    n = 50_000
    coords = [rng.uniform(-0.1, 1.7, n), rng.uniform(-0.1, 1.7, n), rng.uniform(-7, 13, n)]
    fused = interpolate(vals, axes[:3], coords)
    two = gather(vals, [axis_weights(a, c) for a, c in zip(axes, coords, strict=False)], 16)
    np.testing.assert_allclose(fused, two, rtol=0, atol=1e-12)
    small = interpolate(vals, axes[:3], [c[:100] for c in coords])  # never sorted
    np.testing.assert_array_equal(small, fused[:100])
