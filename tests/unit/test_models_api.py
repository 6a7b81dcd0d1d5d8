"""API of brdf.models: construction, serialisation, shapes, spectral values, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdf import models
from brdf.errors import BRDFError, BRDFKeyError, BRDFTypeError, BRDFValueError
from tests.conftest import random_hemisphere

ALL = {
    "lambert": dict(albedo=0.4),
    "oren_nayar": dict(albedo=0.4, sigma=0.5),
    "phong": dict(kd=0.2, ks=0.5, exponent=30.0),
    "blinn_phong": dict(kd=0.2, ks=0.5, exponent=30.0),
    "ward": dict(kd=0.2, ks=0.3, alpha_x=0.1, alpha_y=0.3),
    "beckmann": dict(alpha=0.2, eta=1.2, k=3.0),
    "ggx": dict(alpha=0.2, eta=1.2, k=3.0),
    "ashikhmin_shirley": dict(rd=0.3, rs=0.1, nu=10.0, nv=200.0),
    "lafortune": dict(lobes=2, kd=0.1, ks_1=0.3, n_1=20.0, ks_2=0.2, cx_2=0.8, cy_2=0.8,
                      cz_2=0.8, n_2=5.0),
}


def test_available_lists_the_contract_names():
    assert set(ALL) <= set(models.available())


@pytest.mark.parametrize("name", sorted(ALL))
def test_roundtrip_dict_json(name, rng):
    m = models.create(name, **ALL[name])
    d = json.loads(json.dumps(m.to_dict()))
    assert d["type"] == name
    m2 = models.from_dict(d)
    wi, wo = random_hemisphere(rng, 64), random_hemisphere(rng, 64)
    np.testing.assert_array_equal(m.eval(wi, wo), m2.eval(wi, wo))
    assert [p.name for p in m.params] == [p.name for p in m2.params]


@pytest.mark.parametrize("name", sorted(ALL))
def test_shapes_and_broadcast(name, rng):
    m = models.create(name, **ALL[name])
    wi, wo = random_hemisphere(rng, 10), random_hemisphere(rng, 10)
    assert m.eval(wi, wo).shape == (10,)
    assert m.eval(wi, wo, [400.0, 500.0, 600.0]).shape == (10, 3)
    assert m.eval(wi[0], wo).shape == (10,)
    assert m.eval(wi.reshape(2, 5, 3), wo.reshape(2, 5, 3), [500.0]).shape == (2, 5, 1)
    grey = m.eval(wi, wo)
    np.testing.assert_allclose(m.eval(wi, wo, [400.0, 700.0]), np.stack([grey, grey], -1),
                               rtol=1e-15)
    assert m.albedo(wi[:3]).shape == (3,)


def test_spectral_parameter_forms():
    wl = np.array([400.0, 500.0, 600.0])
    wi = np.array([0.0, 0.0, 1.0])
    as_array = models.create("lambert", albedo=[0.1, 0.2, 0.3]).eval(wi, wi, wl)
    np.testing.assert_allclose(as_array * np.pi, [0.1, 0.2, 0.3], rtol=1e-15)
    spec = {"wavelengths": [400.0, 600.0], "values": [0.1, 0.3]}
    np.testing.assert_allclose(models.create("lambert", albedo=spec).eval(wi, wi, wl),
                               as_array, rtol=1e-14)
    call = models.create("lambert", albedo=lambda lam: (lam - 300.0) / 1000.0)
    np.testing.assert_allclose(call.eval(wi, wi, wl), as_array, rtol=1e-14)
    with pytest.raises(BRDFTypeError, match="callable"):
        call.to_dict()
    with pytest.raises(BRDFValueError, match="callable returned shape"):
        models.create("lambert", albedo=lambda lam: np.ones(5) * 0.1).eval(wi, wi, wl)
    with pytest.raises(BRDFValueError, match="albedo"):
        models.create("lambert", albedo=lambda lam: lam / 100.0).eval(wi, wi, wl)

    class Duck:  # the spectra.Spectrum duck type
        wavelengths = np.array([400.0, 600.0])
        values = np.array([0.1, 0.3])

    np.testing.assert_allclose(models.create("lambert", albedo=Duck()).eval(wi, wi, wl),
                               as_array, rtol=1e-14)


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
def test_pointwise_matches_spectral(rng):
    m = models.create("ggx", alpha=0.3, eta=[0.2, 1.1, 1.5], k=[3.9, 2.6, 1.0]) + \
        models.create("lambert", albedo=[0.1, 0.2, 0.3])
    wl = np.array([450.0, 550.0, 650.0])
    wi, wo = random_hemisphere(rng, 30), random_hemisphere(rng, 30)
    full = m.eval(wi, wo, wl)
    idx = rng.integers(0, 3, 30)
    np.testing.assert_allclose(m.eval_pointwise(wi, wo, wl[idx]), full[np.arange(30), idx],
                               rtol=1e-14)
    # a subset of the grid's wavelengths: the arrays are located through grid=
    sub = idx[:10] % 2
    np.testing.assert_allclose(m.eval_pointwise(wi[:10], wo[:10], wl[sub], grid=wl),
                               full[np.arange(10), sub], rtol=1e-14)
    with pytest.raises(BRDFValueError, match="pass grid="):
        m.eval_pointwise(wi[:10], wo[:10], wl[sub])
    with pytest.raises(BRDFValueError, match="not on grid"):
        m.eval_pointwise(wi[:2], wo[:2], [450.0, 500.0], grid=wl)


def test_sum_names_and_values(rng):
    m = models.create("lambert", albedo=0.3) + models.create("ggx", alpha=0.1) + \
        models.create("ggx", alpha=0.4, fresnel="schlick", f0=0.05)
    names = [p.name for p in m.params]
    assert names == ["lambert.albedo", "ggx.alpha", "ggx.eta", "ggx.k", "ggx_2.alpha",
                     "ggx_2.f0"]
    assert len(set(names)) == len(names)
    wi, wo = random_hemisphere(rng, 20), random_hemisphere(rng, 20)
    parts = sum(c.eval(wi, wo) for c in m.components)
    np.testing.assert_allclose(m.eval(wi, wo), parts, rtol=1e-14)
    m2 = m.with_values(**{"ggx_2.alpha": 0.2})
    assert m2.values["ggx_2.alpha"] == 0.2 and m.values["ggx_2.alpha"] == 0.4
    np.testing.assert_allclose(
        m2.eval(wi, wo),
        m.components[0].eval(wi, wo) + m.components[1].eval(wi, wo)
        + models.create("ggx", alpha=0.2, fresnel="schlick", f0=0.05).eval(wi, wo),
        rtol=1e-14)
    assert models.from_dict(json.loads(json.dumps(m.to_dict()))).values == m.values


def test_vector_api(rng):
    m = models.create("ggx", alpha=0.3, eta=[0.2, 1.1], k=2.0)
    assert m.vector_names() == ["alpha", "eta[0]", "eta[1]", "k"]
    np.testing.assert_array_equal(m.vector(), [0.3, 0.2, 1.1, 2.0])
    lo, hi = m.vector_bounds()
    assert lo[0] == 1e-4 and hi[0] == 1.0
    np.testing.assert_array_equal(m.vector_log(), [True, False, False, False])
    wi, wo = random_hemisphere(rng, 10), random_hemisphere(rng, 10)
    theta = np.array([0.1, 0.5, 0.6, 3.0])
    ref = models.create("ggx", alpha=0.1, eta=[0.5, 0.6], k=3.0).eval(wi, wo, [500, 600])
    np.testing.assert_array_equal(m.eval_with(theta, wi, wo, [500, 600]), ref)
    with pytest.raises(BRDFValueError, match="4 entries"):
        m.from_vector([0.1, 0.2])


def test_float32_path(rng):
    wi = random_hemisphere(rng, 100)
    wo = random_hemisphere(rng, 100)
    for name in ALL:
        m = models.create(name, **ALL[name])
        f32 = m.eval(wi.astype(np.float32), wo.astype(np.float32), [500.0, 600.0])
        assert f32.dtype == np.float32
        f64 = m.eval(wi, wo, [500.0, 600.0])
        big = f64 > 1e-6 * f64.max()
        # measured worst: 4.2e-5 (ashikhmin_shirley, exponent 200 via exp(e log c))
        np.testing.assert_allclose(f32[big], f64[big], rtol=1e-4, err_msg=name)


# ----------------------------------------------------------------- bad input
def test_unknown_model_lists_known():
    with pytest.raises(BRDFKeyError, match="known models are .*ggx"):
        models.create("cook_torrance")


def test_unknown_parameter():
    with pytest.raises(BRDFKeyError, match="unknown parameter 'roughness'.*alpha"):
        models.create("ggx", roughness=0.1)
    with pytest.raises(BRDFKeyError, match="unknown parameter"):
        models.create("lambert").with_values(alpha=0.1)


def test_missing_type_in_dict():
    with pytest.raises(BRDFKeyError, match="missing its 'type'"):
        models.from_dict({"alpha": 0.1})
    with pytest.raises(BRDFTypeError):
        models.from_dict([("type", "ggx")])


@pytest.mark.parametrize("name,kw,match", [
    ("ggx", dict(alpha=0.0), r"ggx.alpha.*\[0.0001, 1.0\]"),
    ("ggx", dict(alpha=2.0), r"ggx.alpha"),
    ("lambert", dict(albedo=1.5), r"albedo.*\[0.0, 1.0\]"),
    ("phong", dict(exponent=2e6), r"exponent"),
    ("ggx", dict(alpha=np.nan), r"finite"),
    ("lambert", dict(albedo=[0.2, -0.1]), r"albedo"),
])
def test_out_of_bounds(name, kw, match):
    with pytest.raises(BRDFValueError, match=match):
        models.create(name, **kw)


def test_bad_options_and_types():
    with pytest.raises(BRDFValueError, match="fresnel.*conductor"):
        models.create("ggx", fresnel="metal")
    with pytest.raises(BRDFTypeError, match="not spectral"):
        models.create("ggx", alpha=[0.1, 0.2])
    with pytest.raises(BRDFTypeError, match="numeric"):
        models.create("lambert", albedo="grey")


def test_spectral_length_mismatch_and_missing_wavelength():
    m = models.create("ggx", eta=[0.2, 1.1, 1.5])
    w = np.array([0.0, 0.0, 1.0])
    with pytest.raises(BRDFValueError, match="3 values but wavelength has 2"):
        m.eval(w, w, [500.0, 600.0])
    with pytest.raises(BRDFValueError, match="pass wavelength"):
        m.eval(w, w)
    spec = models.create("lambert", albedo={"wavelengths": [400, 500], "values": [0.1, 0.2]})
    with pytest.raises(BRDFValueError, match="no extrapolation"):
        spec.eval(w, w, [450.0, 650.0])


def test_bad_directions():
    m = models.create("lambert")
    with pytest.raises(BRDFValueError, match="unit vectors"):
        m.eval([0, 0, 2.0], [0, 0, 1.0])
    with pytest.raises(BRDFValueError, match="shape"):
        m.eval([0, 1.0], [0, 0, 1.0])
    with pytest.raises(BRDFValueError, match="broadcast"):
        m.eval(np.tile([0, 0, 1.0], (3, 1)), np.tile([0, 0, 1.0], (2, 1)))
    with pytest.raises(BRDFValueError, match="wavelength"):
        m.eval([0, 0, 1.0], [0, 0, 1.0], [-5.0])
    with pytest.raises(BRDFError, match="one wavelength per direction pair"):
        m.eval_pointwise(np.tile([0, 0, 1.0], (3, 1)), np.tile([0, 0, 1.0], (3, 1)), [500.0])


@pytest.mark.parametrize("n_wl", [1, 7, 8, 17, 31, 40])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_spectral_kernel_layout(n_wl, dtype, rng):
    """The padded SIMD rows and block boundaries of the compiled kernel: every (n, l)
    equals a one-wavelength evaluation; N is not a multiple of the block size."""
    n = 3 * 256 + 37
    wi = random_hemisphere(rng, n).astype(dtype)
    wo = random_hemisphere(rng, n).astype(dtype)
    wi[::50, 2] *= -1  # some below the horizon
    wl = np.linspace(400, 700, n_wl)
    eta, k = np.linspace(0.1, 2.0, n_wl), np.linspace(4.0, 0.5, n_wl)
    m = models.create("ggx", alpha=0.3, eta=eta, k=k)
    full = m.eval(wi, wo, wl)
    for j in range(n_wl):
        one = models.create("ggx", alpha=0.3, eta=eta[j], k=k[j]).eval(wi, wo)
        # float64: bit-identical; float32: the SIMD and scalar loops may differ by 1 ulp
        np.testing.assert_allclose(full[:, j], one, rtol=0 if dtype == np.float64 else 1e-6)
    buf = np.full((n, n_wl), np.nan, dtype=dtype)
    assert m.eval(wi, wo, wl, out=buf) is buf
    np.testing.assert_array_equal(buf, full)


def test_out_argument_all_models(rng):
    wi, wo = random_hemisphere(rng, 40), random_hemisphere(rng, 40)
    for name, kw in ALL.items():
        m = models.create(name, **kw)
        buf = np.empty((40, 2))
        m.eval(wi, wo, [500.0, 600.0], out=buf)
        np.testing.assert_array_equal(buf, m.eval(wi, wo, [500.0, 600.0]))
    with pytest.raises(BRDFValueError, match="out must be"):
        models.create("ggx").eval(wi, wo, [500.0], out=np.empty((40, 2)))


@pytest.mark.parametrize("dtype", [np.float64, pytest.param(np.float32, marks=pytest.mark.slow)])
def test_parallel_and_serial_kernels_agree(dtype, rng):
    """Large calls run multi-threaded (N·L >= PARALLEL_MIN), small ones serially: the
    results agree to a few ulps, chunk by chunk."""
    from brdf.models import kernels

    n, wl = 9000, np.linspace(400, 700, 31)
    assert n * wl.size >= kernels.PARALLEL_MIN > 300 * wl.size
    wi = random_hemisphere(rng, n).astype(dtype)
    wo = random_hemisphere(rng, n).astype(dtype)
    wi[::77, 2] *= -1
    m = models.create("beckmann", alpha=0.2, eta=np.linspace(0.2, 1.5, 31),
                      k=np.linspace(3.9, 1.0, 31))
    big = m.eval(wi, wo, wl)  # the threaded kernel
    small = np.concatenate([m.eval(wi[i:i + 300], wo[i:i + 300], wl) for i in range(0, n, 300)])
    # threaded against serial: two compiled kernels of one microfacet value (~60 operations,
    # each within 2 ulp): 4 ulp x 60 of the dtype; below-horizon zeros stay exact
    rtol = 240 * np.finfo(dtype).eps
    np.testing.assert_allclose(big, small, rtol=rtol, atol=0)
    lam = wl[rng.integers(0, 31, n)]
    big_p = m.eval_pointwise(wi, wo, lam, grid=wl)
    small_p = np.concatenate([m.eval_pointwise(wi[i:i + 300], wo[i:i + 300], lam[i:i + 300],
                                               grid=wl) for i in range(0, n, 300)])
    np.testing.assert_allclose(big_p, small_p, rtol=rtol, atol=0)
