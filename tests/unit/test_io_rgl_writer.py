"""The RGL .bsdf writer: write -> read back -> eval against the source material.

The reference is the source material itself (a closed-form model, or the shared RGL
file for re-encoding), evaluated at 10^4 random direction pairs (uniform on the
hemisphere); Mitsuba 3's ``measured`` plugin is the independent reader where installed.
The bounds are the measured resampling error of the parameterisation (8 θi, 32 x 32
warped grid, as the RGL database files) with a ~25 % margin: the error of
``f_r cos θo`` relative to ``|ref| + 1 % mean |ref|`` (:func:`resampling_error`).
The p99 is dominated by grazing pairs (θi or θo > 80°), where the value is bilinear
across a cell that spans most of the drop to 0 (docs/io.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf.errors import BRDFValueError
from brdf.io._marginal2d import Marginal2D
from brdf.io.convert import convert
from brdf.io.rgl import read_rgl
from brdf.io.rgl_writer import (
    NDF_FLOOR,
    _sample_slice,
    resampling_error,
    rgl_fields,
    write_rgl,
)
from brdf.materials import load
from brdf.models.ndf_tabulated import default_nodes

#: source -> (median, p99) bounds of the resampling error (measured: see docs/io.md)
SOURCES = {
    "ggx:alpha=0.1,fresnel=conductor": (0.095, 0.65),
    "ggx:alpha=0.3,fresnel=conductor": (0.0045, 1.25),
    "lambert:albedo=0.5+ggx:alpha=0.2": (0.0125, 1.8),
}


@pytest.mark.parametrize("spec", sorted(SOURCES))
def test_written_file_reads_back_to_the_source(tmp_path, spec):
    material = load(spec)
    path = tmp_path / "m.bsdf"
    fields = write_rgl(path, material)
    back = read_rgl(path)
    # every field Mitsuba's measured plugin needs, with the database files' dtypes
    for name, dtype in (
        ("ndf", np.float32),
        ("sigma", np.float32),
        ("vndf", np.float32),
        ("luminance", np.float32),
        ("rgb", np.float32),
        ("theta_i", np.float32),
        ("phi_i", np.float32),
        ("jacobian", np.uint8),
        ("description", np.uint8),
    ):
        assert back.fields[name].dtype == dtype, name
    assert back.fields["rgb"].shape == (1, 8, 3, 32, 32)
    assert back.fields["vndf"].shape == (1, 8, 128, 128)
    assert back.jacobian and back.isotropic and back.wavelengths is None
    # luminance is the Rec. 709 Y of the rgb residual (float32 rounding)
    y = np.einsum("c,pkcij->pkij", [0.2126, 0.7152, 0.0722], fields["rgb"].astype(float))
    assert np.allclose(back.fields["luminance"], y, rtol=1e-5, atol=1e-6 * y.max())
    err = resampling_error(material, back, n=10_000, seed=1)
    median, p99 = SOURCES[spec]
    assert err["median"] < median, err
    assert err["p99"] < p99, err


def test_exact_at_the_warped_grid(tmp_path):
    """At the grid points themselves the reader returns the material (float32 storage)."""
    material = load("ggx:alpha=0.3,fresnel=conductor")
    fields = rgl_fields(material)
    k = 3
    th = float(fields["theta_i"][k])
    wi = np.array([np.sin(th), 0.0, np.cos(th)])
    s = np.stack(np.meshgrid(np.linspace(0, 1, 32), np.linspace(0, 1, 32)), -1).reshape(-1, 2)
    u = _sample_slice(fields["vndf"][0, k].astype(float), s)
    tm, pm = u[:, 0] ** 2 * np.pi / 2, 2 * np.pi * u[:, 1] - np.pi
    m = np.stack([np.sin(tm) * np.cos(pm), np.sin(tm) * np.sin(pm), np.cos(tm)], 1)
    wo = 2 * (m @ wi)[:, None] * m - wi
    keep = wo[:, 2] > 0.05
    from brdf.io.tensor_file import write_tensor_file

    write_tensor_file(tmp_path / "g.bsdf", fields)
    back = read_rgl(tmp_path / "g.bsdf")
    wi_n = np.broadcast_to(wi, (int(keep.sum()), 3))
    got = back.eval(wi_n, wo[keep])[:, 0]
    ref = material.eval(wi_n, wo[keep])
    assert np.allclose(got, ref, rtol=2e-4, atol=1e-6 * ref.max())


def test_sampling_map_inverts_the_readers_warp():
    rng = np.random.default_rng(3)
    data = rng.random((16, 24)) + 0.05
    s = rng.random((2000, 2))
    u = _sample_slice(data, s)
    back, _ = Marginal2D(data[None], [np.zeros(1)]).invert(u, (np.zeros(len(s)),))
    assert np.abs(back - s).max() < 1e-12


@pytest.fixture(scope="module")
def paper_white():
    from tests.conftest import SHARED_DATA

    src = SHARED_DATA / "rgl" / "paper_white_rgb.bsdf"
    if not src.is_file():
        pytest.skip(f"the shared RGL file {src} is absent (../shared lives beside the checkout)")
    return read_rgl(src)


def test_reencoding_keeps_ndf_sigma_and_places_theta_i_like_the_database(paper_white, tmp_path):
    orig = paper_white
    fields = write_rgl(tmp_path / "p.bsdf", orig)  # ndf_source="auto": the file's own
    d0, d1 = orig.fields["ndf"].astype(float), fields["ndf"].astype(float)
    kept = d0 >= NDF_FLOOR * d0.max()  # all but the last node (2e-19 x the peak)
    assert kept.mean() > 0.99
    assert np.allclose(d1[kept], d0[kept], rtol=1e-7, atol=0)
    assert np.allclose(fields["sigma"], orig.fields["sigma"], rtol=1e-7, atol=0)
    # θi uniform in σ (the paper's placement) lands within 0.7° of the database's
    assert np.degrees(np.abs(fields["theta_i"] - orig.theta_i)).max() < 0.7
    err = resampling_error(orig, read_rgl(tmp_path / "p.bsdf"), n=10_000, seed=2)
    assert err["median"] < 1e-3 and err["p99"] < 0.95, err


def test_reencoding_by_power_iteration(paper_white, tmp_path):
    """The NDF re-derived from the file's own retro-reflection: within 25 % of the
    database's where the NDF carries its mass (θm < 45°), σ within 0.04."""
    orig = paper_white
    fields = write_rgl(tmp_path / "p.bsdf", orig, ndf_source="retro")
    inner = default_nodes(128) < np.radians(45)
    d0, d1 = orig.fields["ndf"][0].astype(float), fields["ndf"][0].astype(float)
    assert np.max(np.abs(d1[inner] - d0[inner]) / d0[inner]) < 0.25
    assert np.max(np.abs(fields["sigma"].astype(float) - orig.fields["sigma"])) < 0.04
    err = resampling_error(orig, read_rgl(tmp_path / "p.bsdf"), n=10_000, seed=2)
    assert err["median"] < 0.005 and err["p99"] < 1.1, err


@pytest.mark.mitsuba
def test_mitsuba_loads_the_written_file(tmp_path):
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    material = load("lambert:albedo=0.5+ggx:alpha=0.2")
    path = tmp_path / "m.bsdf"
    write_rgl(path, material)
    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    rng = np.random.default_rng(4)
    v = rng.normal(size=(2, 10_000, 3))
    v[..., 2] = np.abs(v[..., 2]) + 1e-9
    v /= np.linalg.norm(v, axis=2, keepdims=True)
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    got = np.empty((v.shape[1], 3))
    for i, (a, b) in enumerate(zip(v[0], v[1], strict=True)):
        si.wi = mi.Vector3f(*a)
        got[i] = np.array(bsdf.eval(ctx, si, mi.Vector3f(*b)), dtype=float)
    ref = material.eval(v[0], v[1])[:, None] * v[1][:, 2:3]
    rel = np.abs(got - ref) / (np.abs(ref) + 0.01 * np.abs(ref).mean())
    assert np.median(rel) < SOURCES["lambert:albedo=0.5+ggx:alpha=0.2"][0]
    assert np.quantile(rel, 0.99) < SOURCES["lambert:albedo=0.5+ggx:alpha=0.2"][1]
    # and Mitsuba agrees with the toolkit's reader of the same file (float32 vs float64)
    mine = read_rgl(path).eval_cos(v[0], v[1])
    assert np.median(np.abs(got - mine) / (np.abs(mine) + 1e-3 * np.abs(mine).mean())) < 1e-4


@pytest.mark.mitsuba
@pytest.mark.parametrize("theta", [0.3, 1.2])
def test_mitsuba_importance_samples_the_written_file(tmp_path, theta):
    """Mitsuba's sampling uses ``luminance`` and ``vndf`` (eval does not): with the
    residual's luminance as the density, the sample weight f cos / pdf is nearly the
    albedo (measured coefficient of variation 0.04-0.08), and its mean is the source's
    albedo (Monte Carlo, 2e5 uniform directions: ~0.5 % noise; resampling: ~1.5 %)."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    material = load("lambert:albedo=0.5+ggx:alpha=0.2")
    write_rgl(tmp_path / "m.bsdf", material)
    bsdf = mi.load_dict({"type": "measured", "filename": str(tmp_path / "m.bsdf")})
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    wi = np.array([np.sin(theta), 0.0, np.cos(theta)])
    si.wi = mi.Vector3f(*wi)
    rng = np.random.default_rng(6)
    weights = []
    for u in rng.random((4000, 3)):
        _, w = bsdf.sample(ctx, si, float(u[0]), mi.Point2f(float(u[1]), float(u[2])))
        weights.append(float(np.array(w, dtype=float) @ [0.2126, 0.7152, 0.0722]))
    weights = np.array(weights)
    v = rng.normal(size=(200_000, 3))
    v[:, 2] = np.abs(v[:, 2])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    albedo = np.mean(material.eval(np.broadcast_to(wi, v.shape), v) * v[:, 2]) * 2 * np.pi
    assert weights.std() / weights.mean() < 0.12
    assert abs(weights.mean() / albedo - 1) < 0.03


RGB_SPEC = "lambert:albedo=rgb(0.8,0.2,0.1)+ggx:alpha=0.2"


def test_spectral_file_reads_back_to_the_source(tmp_path):
    """channels='spectral': spectra + wavelengths (an RGB source is upsampled by its eval)."""
    material = load(RGB_SPEC)
    path = tmp_path / "s.bsdf"
    lam = np.arange(400.0, 701.0, 20.0)
    fields = write_rgl(path, material, channels="spectral", wavelengths=lam)
    assert "rgb" not in fields and fields["spectra"].shape == (1, 8, lam.size, 32, 32)
    assert fields["wavelengths"].dtype == np.float32
    back = read_rgl(path)
    assert np.array_equal(back.wavelengths, lam)
    err = resampling_error(material, back, n=10_000, seed=1)
    # the Lambert + GGX bounds: the spectra carry the same warp as the RGB channels
    median, p99 = SOURCES["lambert:albedo=0.5+ggx:alpha=0.2"]
    assert err["median"] < median and err["p99"] < p99, err


@pytest.mark.mitsuba
def test_mitsuba_spectral_loads_the_written_file(tmp_path):
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_spectral")
    material = load(RGB_SPEC)
    path = tmp_path / "s.bsdf"
    write_rgl(path, material, channels="spectral")
    bsdf = mi.load_dict({"type": "measured", "filename": str(path)})
    rng = np.random.default_rng(5)
    v = rng.normal(size=(2, 10_000, 3))
    v[..., 2] = np.abs(v[..., 2]) + 1e-9
    v /= np.linalg.norm(v, axis=2, keepdims=True)
    lam = np.array([450.0, 525.0, 600.0, 675.0])  # Mitsuba evaluates 4 wavelengths at once
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    si.wavelengths = mi.UnpolarizedSpectrum(*lam)
    got = np.empty((v.shape[1], lam.size))
    for i, (a, b) in enumerate(zip(v[0], v[1], strict=True)):
        si.wi = mi.Vector3f(*a)
        got[i] = np.array(bsdf.eval(ctx, si, mi.Vector3f(*b)), dtype=float)
    # the source on the file's own wavelengths, linear between them as Mitsuba reads them
    # (an RGB material's spectrum is exact under D65 on the band grid it is asked on, so
    # it is asked on the grid the file stores)
    wl_file = read_rgl(path).wavelengths
    full = material.eval(v[0], v[1], wavelength=wl_file)
    ref = np.stack([np.interp(lam, wl_file, row) for row in full]) * v[1][:, 2:3]
    rel = np.abs(got - ref) / (np.abs(ref) + 0.01 * np.abs(ref).mean())
    median, p99 = SOURCES["lambert:albedo=0.5+ggx:alpha=0.2"]
    assert np.median(rel) < median and np.quantile(rel, 0.99) < p99
    mine = read_rgl(path).eval_cos(v[0], v[1], lam)
    assert np.median(np.abs(got - mine) / (np.abs(mine) + 1e-3 * np.abs(mine).mean())) < 1e-4


def test_convert_cli_path_and_summary(tmp_path):
    out = tmp_path / "g.bsdf"
    rep = convert("ggx:alpha=0.2,fresnel=conductor", out)
    assert rep["kind"] == "rgl" and out.is_file()
    assert rep["fields"]["rgb"] == [1, 8, 3, 32, 32]
    assert rep["resampling_error"]["n"] == 10_000


def test_bad_input_is_one_clear_error(tmp_path):
    with pytest.raises(BRDFValueError, match="channels must be one of"):
        convert("ggx:alpha=0.2", tmp_path / "a.bsdf", channels="cmyk")
    with pytest.raises(BRDFValueError, match="anisotropic"):
        write_rgl(tmp_path / "b.bsdf", load("ggx:alpha_x=0.1,alpha_y=0.3"))
    with pytest.raises(BRDFValueError, match="n_theta_i must be an integer >= 2"):
        rgl_fields(load("ggx:alpha=0.2"), n_theta_i=1)
    with pytest.raises(BRDFValueError, match="wavelengths must be"):
        rgl_fields(load("ggx:alpha=0.2"), channels="spectral", wavelengths=[500, 450])
    with pytest.raises(BRDFValueError, match="channels must be one of"):
        rgl_fields(load("ggx:alpha=0.2"), channels="xyz")
    with pytest.raises(BRDFValueError, match="ndf_source must be"):
        rgl_fields(load("ggx:alpha=0.2"), ndf_source="beckmann")
    assert not (tmp_path / "b.bsdf").exists()
