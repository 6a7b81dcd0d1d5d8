"""RGL .bsdf evaluation against Mitsuba 3's ``measured`` plugin (the reference).

Mitsuba evaluates in float32; we evaluate in float64.  Where the value depends
steeply on the warped table coordinate (grazing incidence next to a zero
column of the table), float32 rounding alone moves Mitsuba's result by more
than 1e-4; such pairs are detected (value change > 1e-4 when the table
coordinate moves by 1e-6, about Mitsuba's own rounding) and excluded from the
1e-4 check, and their share is bounded.  θi ≈ 0 and φd ≈ ±π are excluded as
the data README says.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdf.errors import BRDFFormatError, BRDFValueError
from brdf.io._marginal2d import Marginal2D
from brdf.io.rgl import read_rgl
from brdf.io.tensor_file import read_tensor_file, write_tensor_file
from tests.conftest import random_hemisphere

REAL = ("paper_white_rgb.bsdf", "satin_rosaline_rgb.bsdf")


# ----------------------------------------------------------------- helpers
def make_rgl(path, *, n_phi=1, phi_lo=-np.pi, phi_hi=np.pi, wavelengths=None, seed=0,
             negative=True):
    """A small synthetic RGL file with smooth positive warps and some negative colours.

    Isotropic files (n_phi = 1) are made bilaterally symmetric.
    """
    rng = np.random.default_rng(seed)
    n_theta, nv, nl = 5, 16, 8
    theta_i = np.linspace(0, np.pi / 2, n_theta)
    phi_i = np.array([0.0]) if n_phi == 1 else np.linspace(phi_lo, phi_hi, n_phi)
    u = np.linspace(0, 1, nv)
    ux, uy = np.meshgrid(u, u)  # (rows = y = phi, cols = x = theta)
    vndf = np.empty((n_phi, n_theta, nv, nv))
    for p in range(n_phi):
        for t in range(n_theta):
            vndf[p, t] = np.exp(-((ux - 0.3 - 0.1 * t / n_theta) / 0.25) ** 2) * (
                1.2 + np.cos(2 * np.pi * uy + 0.7 * p)) + 0.05
    n_rows = 2 if n_phi == 1 else 6
    x = np.linspace(0, 1, 32)
    ndf = np.outer(1 + 0.2 * np.sin(np.linspace(0, 2 * np.pi, n_rows)) * (n_phi > 1),
                   np.exp(-(x / 0.4) ** 2) + 0.01)
    sigma = np.outer(np.ones(n_rows), 1.0 - 0.5 * x ** 2)
    n_l = 3 if wavelengths is None else len(wavelengths)
    colour = 0.2 + rng.random((n_phi, n_theta, n_l, nl, nl))
    if negative:
        colour[..., 0, :, :3] -= 0.9  # out-of-gamut red at small warped theta_m
    if n_phi == 1:
        # Bilateral symmetry (u_phi <-> 1 - u_phi), as in real isotropic files.  Mitsuba 3.9
        # leaves m_reduction uninitialised for isotropic files and, after an anisotropic
        # file with reduction 4 was loaded, mirrors (wi, wo): harmless only for such data.
        colour = 0.5 * (colour + colour[..., ::-1, :])
    fields = {
        "version": np.array([1, 0], np.uint32),
        "description": "synthetic test material",
        "phi_i": phi_i.astype(np.float32),
        "theta_i": theta_i.astype(np.float32),
        "sigma": sigma.astype(np.float32),
        "ndf": ndf.astype(np.float32),
        "vndf": vndf.astype(np.float32),
        "luminance": np.abs(colour).mean(axis=2).astype(np.float32),
        "jacobian": np.array([1], np.uint8),
    }
    if wavelengths is None:
        fields["rgb"] = colour.astype(np.float32)
    else:
        fields["spectra"] = colour.astype(np.float32)
        fields["wavelengths"] = np.asarray(wavelengths, np.float32)
    write_tensor_file(path, fields)
    return path


def pairs(rng, n):
    """float32-representable random pairs away from θi = 0 and φd = ±π."""
    wi = random_hemisphere(rng, 3 * n).astype(np.float32).astype(np.float64)
    wo = random_hemisphere(rng, 3 * n).astype(np.float32).astype(np.float64)
    phi_d = np.angle(np.exp(1j * (np.arctan2(wo[:, 1], wo[:, 0]) - np.arctan2(wi[:, 1], wi[:, 0]))))
    keep = (wi[:, 2] < np.cos(1e-2)) & (np.pi - np.abs(phi_d) > 1e-2) & (wo[:, 2] > 1e-3)
    return wi[keep][:n], wo[keep][:n]


def mitsuba_eval(path, wi, wo, variant="scalar_rgb", wavelengths=None):
    mi = pytest.importorskip("mitsuba")
    mi.set_variant(variant)
    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    if wavelengths is not None:
        si.wavelengths = mi.UnpolarizedSpectrum(*wavelengths)
    out = []
    for a, b in zip(wi, wo, strict=True):
        si.wi = mi.Vector3f(*a)
        out.append(np.array(bsdf.eval(ctx, si, mi.Vector3f(*b)), dtype=np.float64))
    return np.array(out)


def well_conditioned(mat, wi, wo, lam=None):
    """False where a 1e-6 move of the table coordinate changes the value by > 1e-4."""
    sample, phi_i, theta_i, _ = mat._lookup(wi, wo)
    lam = mat._lam if lam is None else np.asarray(lam, float)
    n = len(wi)

    def spec(s):
        return np.stack([mat._spectra.eval(s, (phi_i, theta_i, np.full(n, c))) for c in lam], 1)

    v0 = spec(sample)
    worst = np.zeros(n)
    for d in ((1e-6, 0), (-1e-6, 0), (0, 1e-6), (0, -1e-6)):
        v = spec(np.clip(sample + np.array(d), 0, 1))
        worst = np.maximum(worst, (np.abs(v - v0) / np.maximum(np.abs(v0), 1e-300)).max(1))
    return worst <= 1e-4


def relative(mine, ref):
    scale = np.abs(ref).max(axis=1)
    ok = scale > 0
    err = np.zeros(len(ref))
    err[ok] = np.abs(mine - ref).max(axis=1)[ok] / scale[ok]
    err[~ok] = np.abs(mine[~ok]).max(axis=1)  # both must be 0
    return err


# ----------------------------------------------------------------- real files
@pytest.mark.mitsuba
@pytest.mark.parametrize("name", REAL)
def test_real_file_matches_mitsuba(shared_data, name, rng):
    path = shared_data / "rgl" / name
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    mat = read_rgl(path)
    wi, wo = pairs(rng, 1500)
    ref = mitsuba_eval(path, wi, wo) / wo[:, 2:3]   # Mitsuba returns f_r cos θo
    mine = mat.eval(wi, wo)
    err = relative(mine, ref)
    good = well_conditioned(mat, wi, wo)
    assert good.mean() > 0.85, f"too many ill-conditioned pairs: {1 - good.mean():.1%}"
    assert err[good].max() <= 1e-4, f"max rel err {err[good].max():.3g}"
    assert np.median(err) < 2e-6
    assert mat.isotropic and mat.wavelengths is None and mat.channels == 3


def test_real_file_metadata_and_albedo(shared_data):
    path = shared_data / "rgl" / "paper_white_rgb.bsdf"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    mat = read_rgl(path)
    assert "paper" in mat.description.lower()
    assert mat.theta_i.shape == (8,) and mat.jacobian
    # Directional albedo at θi = 30° by Monte Carlo over a cosine-weighted hemisphere;
    # the data README quotes "albedo about 0.83".
    rng = np.random.default_rng(3)
    u1, u2 = rng.random(200000), rng.random(200000)
    r, phi = np.sqrt(u1), 2 * np.pi * u2
    wo = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u1)], 1)
    wi = np.array([np.sin(np.pi / 6), 0, np.cos(np.pi / 6)])
    albedo = np.pi * mat.eval(wi, wo).mean(axis=0)
    assert abs(albedo[1] - 0.83) < 0.05 and np.all((albedo > 0.75) & (albedo < 1.0)), albedo


@pytest.mark.parametrize("name", REAL)
def test_real_file_to_table_reports_resampling_error(shared_data, name):
    from brdf.geometry import half_diff_to_directions, spherical_to_direction

    path = shared_data / "rgl" / name
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    mat = read_rgl(path)
    tables = mat.to_table(n_theta=16, n_phi=16, n_check=3000, progress=False)
    err = tables.provenance["resampling_error"]
    assert set(err) >= {"nrmse", "median_rel", "p95_rel", "max_rel", "max_abs"}
    assert 0 < err["median_rel"] < 0.2 and np.isfinite(err["nrmse"])
    t = tables.channel("G")
    assert t.names == ("theta_h", "theta_d", "phi_d")
    # at a grid node the table holds exactly the material's value
    th, td, pd = (a.values for a in t.axes)
    wi, wo = half_diff_to_directions(th[3], 0.0, td[5], pd[7])
    np.testing.assert_allclose(tables.eval(wi, wo)[1], mat.eval(wi, wo)[0, 1], rtol=1e-9)
    iso = mat.to_table(grid="isotropic", n_theta=16, n_phi=16, n_check=3000, progress=False)
    assert iso.channel("R").names == ("theta_i", "theta_o", "phi_d")
    ti, to, pdi = (a.values for a in iso.channel("R").axes)
    wi, wo = spherical_to_direction(ti[4], 0.0), spherical_to_direction(to[9], pdi[3])
    np.testing.assert_allclose(iso.eval(wi, wo)[2], mat.eval(wi, wo)[0, 2], rtol=1e-9)
    if "satin" in name:  # the specular peak needs the half-vector grid
        assert err["nrmse"] < 0.5 * iso.provenance["resampling_error"]["nrmse"]
    with pytest.raises(BRDFValueError, match="grid must be one of"):
        mat.to_table(grid="polar")


# ----------------------------------------------------------------- synthetic files
@pytest.mark.mitsuba
def test_marginal2d_matches_mitsuba_primitives(tmp_path):
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    rng = np.random.default_rng(5)
    data = (rng.random((3, 4, 9, 7)) + 0.1).astype(np.float32)
    params = [[0.0, 0.5, 1.5], [0.0, 0.2, 0.3, 1.0]]
    ref = mi.MarginalContinuous2D2(data, params, normalize=True)
    mine = Marginal2D(data, [np.array(p) for p in params])
    pos, p0, p1 = rng.random((400, 2)), rng.uniform(-0.2, 1.7, 400), rng.uniform(-0.1, 1.2, 400)
    got, pdf = mine.invert(pos, (p0, p1))
    for k in range(400):
        s, d = ref.invert(mi.Point2f(*pos[k]), [p0[k], p1[k]])
        np.testing.assert_allclose(got[k], [s[0], s[1]], atol=2e-6)
        np.testing.assert_allclose(pdf[k], d, rtol=2e-5)
        np.testing.assert_allclose(mine.eval(pos[k:k + 1], (p0[k:k + 1], p1[k:k + 1]))[0],
                                   ref.eval(mi.Point2f(*pos[k]), [p0[k], p1[k]]), rtol=2e-5)


@pytest.mark.mitsuba
@pytest.mark.parametrize("n_phi, lo, hi", [(1, 0, 0), (5, -np.pi, np.pi), (3, -np.pi, 0.0),
                                           (3, -np.pi, -np.pi / 2)])
def test_synthetic_rgb_iso_and_aniso_match_mitsuba(tmp_path, n_phi, lo, hi):
    path = make_rgl(tmp_path / "s.bsdf", n_phi=n_phi, phi_lo=lo, phi_hi=hi)
    mat = read_rgl(path)
    assert mat.isotropic == (n_phi == 1)
    assert mat.reduction == {1: 1, 5: 1, 3: 2 if hi == 0.0 else 4}[n_phi]
    wi, wo = pairs(np.random.default_rng(n_phi), 600)
    ref = mitsuba_eval(path, wi, wo)
    mine = mat.eval_cos(wi, wo)
    good = well_conditioned(mat, wi, wo)
    err = relative(mine, ref)
    assert good.mean() > 0.9
    assert err[good].max() <= 1e-4


@pytest.mark.mitsuba
def test_negative_values_are_kept_like_mitsuba(tmp_path):
    path = make_rgl(tmp_path / "neg.bsdf", negative=True)
    mat = read_rgl(path)
    assert mat.has_negative
    rng = np.random.default_rng(9)
    wi, wo = pairs(rng, 4000)
    mine = mat.eval_cos(wi, wo)
    neg = mine[:, 0] < 0
    assert neg.sum() > 10  # the out-of-gamut corner is reachable
    k = np.flatnonzero(neg)[:50]
    ref = mitsuba_eval(path, wi[k], wo[k])
    assert np.all(ref[:, 0] < 0)
    np.testing.assert_allclose(mine[k], ref, rtol=1e-4, atol=1e-7)


@pytest.mark.mitsuba
def test_spectral_file_matches_mitsuba_spectral(tmp_path):
    lam = [400.0, 480.0, 560.0, 640.0, 720.0]
    path = make_rgl(tmp_path / "spec.bsdf", wavelengths=lam)
    mat = read_rgl(path)
    assert mat.channels == 5 and np.array_equal(mat.wavelengths, lam)
    wi, wo = pairs(np.random.default_rng(2), 400)
    query = [390.0, 455.0, 560.0, 731.0]  # outside the range: held constant (Mitsuba)
    ref = mitsuba_eval(path, wi, wo, "scalar_spectral", query)
    mine = mat.eval_cos(wi, wo, np.array(query))
    good = well_conditioned(mat, wi, wo, lam=[400.0, 480.0, 560.0, 720.0])
    err = relative(mine, ref)
    assert err[good].max() <= 1e-4
    # shapes: None -> stored bands, float -> (N,), array -> (N, L)
    assert mat.eval(wi[:3], wo[:3]).shape == (3, 5)
    assert mat.eval(wi[:3], wo[:3], 500.0).shape == (3,)
    np.testing.assert_allclose(mat.eval(wi[:3], wo[:3], 480.0), mat.eval(wi[:3], wo[:3])[:, 1])


def test_edges_horizon_grazing_and_normal(tmp_path):
    mat = read_rgl(make_rgl(tmp_path / "e.bsdf"))
    up = np.array([0.0, 0.0, 1.0])
    below = np.array([0.6, 0.0, -0.8])
    horizon = np.array([1.0, 0.0, 0.0])
    assert np.all(mat.eval(below, up) == 0) and np.all(mat.eval(up, below) == 0)
    assert np.all(mat.eval(horizon, up) == 0) and np.all(mat.eval(up, horizon) == 0)
    grazing = np.array([np.sqrt(1 - 1e-20), 0.0, 1e-10])
    for a, b in ((up, up), (up, grazing), (grazing, up), (grazing, -grazing * [1, 1, -1])):
        v = mat.eval(a, b)
        assert np.all(np.isfinite(v)), (a, b, v)


def test_bad_inputs(tmp_path):
    mat = read_rgl(make_rgl(tmp_path / "b.bsdf"))
    up = [0.0, 0.0, 1.0]
    # RGB data asked at wavelengths are upsampled to spectra (brdf.materials.rgb)
    np.testing.assert_allclose(
        mat.eval(up, up, [550.0]),
        mat.eval(up, up) @ __import__("brdf.materials.rgb", fromlist=["x"]).basis([550.0]))
    with pytest.raises(BRDFValueError, match="unit vectors"):
        mat.eval([0, 0, 2.0], up)
    with pytest.raises(BRDFValueError, match="finite"):
        mat.eval([np.nan, 0, 1], up)
    with pytest.raises(BRDFValueError, match="same number of directions"):
        mat.eval(np.tile(up, (3, 1)), np.tile(up, (2, 1)))
    assert mat.eval(up, np.tile(up, (4, 1))).shape == (4, 3)
    spec = read_rgl(make_rgl(tmp_path / "s.bsdf", wavelengths=[500.0, 600.0]))
    with pytest.raises(BRDFValueError, match="> 0 nm"):
        spec.eval(up, up, -5.0)


@pytest.mark.parametrize("change, message", [
    (lambda f: f.update(vndf=f["vndf"][:, :3]), "'vndf' has shape"),
    (lambda f: f.update(rgb=f["rgb"][:, :, :2]), "'rgb' has shape"),
    (lambda f: f.pop("rgb"), "neither an 'rgb' field"),
    (lambda f: f.pop("sigma"), "missing field"),
    (lambda f: f.update(theta_i=f["theta_i"][::-1].copy()), "strictly increasing"),
    (lambda f: f.update(ndf=f["ndf"][:1]), "'ndf' has shape"),
    (lambda f: f.update(jacobian=np.array([1, 1], np.uint8)), "'jacobian'"),
    (lambda f: f["vndf"].__setitem__((0, 0, 0, 0), np.nan), "NaN or Inf"),
])
def test_inconsistent_structure_is_rejected(tmp_path, change, message):
    good = read_tensor_file(make_rgl(tmp_path / "g.bsdf"))
    change(good)
    bad = tmp_path / "bad.bsdf"
    write_tensor_file(bad, good)
    with pytest.raises(BRDFFormatError, match=message):
        read_rgl(bad)


def test_to_table_anisotropic_and_spectral(tmp_path):
    aniso = read_rgl(make_rgl(tmp_path / "a.bsdf", n_phi=5))
    t = aniso.to_table(n_theta=4, n_phi=6, n_check=500, progress=False)
    assert t.channel("R").names == ("theta_i", "phi_i", "theta_o", "phi_o")
    wi = np.array([np.sin(0.7) * np.cos(t.channel("R").axes[1].values[2]),
                   np.sin(0.7) * np.sin(t.channel("R").axes[1].values[2]), np.cos(0.7)])
    assert np.isfinite(t.provenance["resampling_error"]["nrmse"])
    spec = read_rgl(make_rgl(tmp_path / "s.bsdf", wavelengths=[450.0, 550.0, 650.0]))
    ts = spec.to_table(n_theta=5, n_phi=8, n_check=500, progress=False)
    assert ts.names[-1] == "wavelength" and np.array_equal(ts.wavelengths, [450, 550, 650])
    assert ts.eval(wi, wi * [-1, -1, 1]).shape == (3,)
    with pytest.raises(BRDFValueError, match="n_theta"):
        spec.to_table(n_theta=1)
    with pytest.raises(BRDFValueError, match="theta_max"):
        spec.to_table(theta_max=2.0)


def test_random_samples_feed_a_fit(tmp_path):
    from brdf.io.resample import random_samples

    mat = read_rgl(make_rgl(tmp_path / "f.bsdf", negative=False))
    data = random_samples(mat, 500, seed=3, channel="G")
    assert data["values"].shape == (500,) and data["wavelengths"] is None
    np.testing.assert_array_equal(data["values"], mat.eval(data["wi"], data["wo"])[:, 1])
    assert np.all(data["wi"][:, 2] >= np.cos(np.radians(80)) - 1e-12)
    with pytest.raises(BRDFValueError, match="channel"):
        random_samples(mat, 10, channel="X")
    fit = pytest.importorskip("brdf.fit")
    result = fit.fit("lambert", data, loss="l2")
    assert result.converged
    # least squares of a constant f = albedo / pi: the mean of the samples (closed form)
    np.testing.assert_allclose(result.model.to_dict()["albedo"], np.pi * data["values"].mean(),
                               rtol=1e-5)


def test_marginal2d_degenerate_slices_stay_finite():
    data = np.ones((2, 4, 5))
    data[1] = 0.0  # an all-zero slice: normalisation and the CDF inversion divide by 0
    m = Marginal2D(data, [np.array([0.0, 1.0])])
    pos = np.array([[0.3, 0.7], [1.0, 1.0], [0.0, 0.0]])
    s, pdf = m.invert(pos, (np.ones(3),))
    assert np.all(np.isfinite(s)) and np.all(s == 0) and np.all(pdf == 0)
    # the constant slice: the inverse of a uniform density is the identity
    s, pdf = m.invert(pos, (np.zeros(3),))
    np.testing.assert_allclose(s, pos, atol=1e-15)
    np.testing.assert_allclose(pdf, 1.0)
    # out-of-range positions and parameters are clamped, like Mitsuba
    np.testing.assert_allclose(m.eval(np.array([[-1.0, 2.0]]), (np.array([-5.0]),)), [1.0])
    with pytest.raises(ValueError, match=">= 2"):
        Marginal2D(np.ones((1, 5)))


def _rotz(w, angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * w[:, 0] - s * w[:, 1], s * w[:, 0] + c * w[:, 1], w[:, 2]], axis=1)


@settings(deadline=None, max_examples=25)
@given(angle=st.floats(-10.0, 10.0), seed=st.integers(0, 2**16))
def test_isotropic_rotation_invariance_and_reduction_symmetry(tmp_path_factory, angle, seed):
    # Laws of the parameterisation: an isotropic material depends on φo - φi only; an
    # anisotropic file with reduction 2 tabulates half the azimuths, so a rotation by π
    # of the whole configuration leaves the value unchanged.
    folder = tmp_path_factory.getbasetemp()
    iso_path, red2_path = folder / "iso_prop.bsdf", folder / "red2_prop.bsdf"
    if not iso_path.exists():
        make_rgl(iso_path)
        make_rgl(red2_path, n_phi=3, phi_lo=-np.pi, phi_hi=0.0)
    iso, red2 = read_rgl(iso_path), read_rgl(red2_path)
    rng = np.random.default_rng(seed)
    wi, wo = random_hemisphere(rng, 64), random_hemisphere(rng, 64)
    base = iso.eval(wi, wo)
    np.testing.assert_allclose(iso.eval(_rotz(wi, angle), _rotz(wo, angle)), base,
                               rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(red2.eval(_rotz(wi, np.pi), _rotz(wo, np.pi)), red2.eval(wi, wo),
                               rtol=1e-6, atol=1e-9)
