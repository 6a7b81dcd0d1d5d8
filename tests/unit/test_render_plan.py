"""The plan: what it leaves out, the error it reports, store slices, materials."""

from __future__ import annotations

import numpy as np
import pytest

import spectra
from brdf import models, store
from brdf.render import (
    DirectionalLight,
    OrthographicCamera,
    Plane,
    Scene,
    SpatialMaterial,
    default_scene,
    delta_e00,
    render,
)

pytestmark = pytest.mark.filterwarnings("ignore::colour.utilities.ColourRuntimeWarning")

WL = np.arange(380.0, 781.0, 10.0)


def _what(report, kind):
    return [e for e in report.left_out if e["what"] == kind]


def test_narrow_band_led_keeps_few_bands_and_reports_error():
    led = spectra.light("led", peak=530.0, width=15.0)
    mat = models.create("lambert", albedo=0.6) + models.create("ggx", alpha=0.2)
    scene = default_scene(mat, [DirectionalLight(led, 1.0, (0.3, 0.2, 1.0))], width=48, height=48)
    img, rep = render(scene, compare_full=True)
    assert rep.wavelengths_used.size < 15
    assert all(480 <= w <= 590 for w in rep.wavelengths_used)
    assert _what(rep, "bands")
    assert rep.dE00_vs_full is not None and rep.dE00_vs_full["max"] < 0.05
    assert rep.seconds_full is not None and rep.time_saved is not None
    full, _ = render(scene, plan=False)
    # the measured dE00 is the one between these two images
    de = delta_e00(render(scene, plan=False, space="XYZ")[0],
                   render(scene, space="XYZ")[0], rep.white_xyz)
    assert float(de.max()) == pytest.approx(rep.dE00_vs_full["max"], rel=1e-9, abs=1e-12)
    assert np.abs(img - full).max() < 1e-3 * np.abs(full).max()


def test_weak_light_left_out_and_zero_tolerance_keeps_it():
    lights = [DirectionalLight("D65", 1.0, (0, 0, 1)), DirectionalLight("A", 1e-5, (1, 0, 1))]
    scene = default_scene(models.create("lambert", albedo=0.5), lights, width=24, height=24)
    _, rep = render(scene, compare_full=True)
    assert [e["name"] for e in _what(rep, "light")] == ["A"]
    assert len(rep.lights_used) == 1
    assert rep.dE00_vs_full["max"] < 0.05
    _, rep0 = render(scene, light_tol=0.0, band_tol=0.0)
    assert len(rep0.lights_used) == 2 and not rep0.left_out


def test_zero_lobe_left_out_and_result_unchanged():
    base = models.create("lambert", albedo=0.4)
    dead = models.create("blinn_phong", kd=0.0, ks=0.0, exponent=50.0)
    lights = [DirectionalLight("FL11", 1.0, (0.2, 0.1, 1.0))]
    img_sum, rep = render(default_scene(base + dead, lights, width=24, height=24))
    img_one, _ = render(default_scene(base, lights, width=24, height=24))
    lobes = _what(rep, "lobe")
    assert len(lobes) == 1 and lobes[0]["lobe"] == "blinn_phong"
    np.testing.assert_array_equal(img_sum, img_one)


def test_black_material_is_never_evaluated(monkeypatch):
    dead = models.create("blinn_phong", kd=0.0, ks=0.0, exponent=50.0)

    def boom(*a, **k):
        raise AssertionError("evaluated a zero material")

    monkeypatch.setattr(type(dead), "eval", boom)
    img, rep = render(default_scene(dead, [DirectionalLight("D65", 1.0, (0, 0, 1))],
                                    width=16, height=16))
    assert np.all(img == 0.0) and _what(rep, "lobe")


def _iso_table(path=None):
    axes = [store.Axis("theta_i", np.linspace(0, np.pi / 2, 10)),
            store.Axis("theta_o", np.linspace(0, np.pi / 2, 10)),
            store.Axis("phi_d", np.linspace(0, 2 * np.pi, 12, endpoint=False)),
            store.Axis("wavelength", np.arange(360.0, 831.0, 10.0))]

    def f(wi, wo, wl, x, y):
        return (0.2 + 0.6 * (wl - 360) / 470) / np.pi

    t = store.from_function(f, axes)
    if path is not None:
        t.save(path)
    return t


class _Recorder:
    """Wraps an h5py dataset and records the slices read from it."""

    def __init__(self, ds):
        self.ds, self.keys = ds, []
        self.shape, self.dtype = ds.shape, ds.dtype

    def __getitem__(self, key):
        self.keys.append(key)
        return self.ds[key]


def test_store_reads_only_needed_wavelengths_and_incident_angles(tmp_path):
    path = tmp_path / "iso.h5"
    _iso_table(path)
    lazy = store.open(path)
    rec = _Recorder(lazy.values)
    lazy._values = rec  # observe what the plan reads
    led = spectra.light("led", peak=600.0, width=10.0)
    plane = Plane(lazy, size=(2.0, 2.0))
    d = np.array([0.0, 0.5, 1.0])
    scene = Scene([plane], [DirectionalLight(led, 1.0, d)], width=12, height=12,
                  camera=OrthographicCamera(height=1.5))
    img, rep = render(scene, space="XYZ")
    slices = [e for e in rep.left_out if e["what"] == "store slice"]
    assert {e["axis"] for e in slices} == {"wavelength", "theta_i"}
    assert len(rec.keys) == 1
    ti, _, _, wl = rec.keys[0]
    wl_stored = np.arange(360.0, 831.0, 10.0)
    read = wl_stored[wl]
    assert read.size < 10 and read.min() >= rep.wavelengths_used.min() - 10
    assert read.max() <= rep.wavelengths_used.max() + 10
    assert ti.stop - ti.start <= 2  # one incident angle, bracketed
    # the reduced read gives the same image as the whole table
    full, _ = render(Scene([Plane(_iso_table(), size=(2.0, 2.0))], scene.lights, width=12,
                           height=12, camera=scene.camera), space="XYZ")
    np.testing.assert_allclose(img, full, rtol=1e-12, atol=1e-15)


def test_full_table_queried_in_isotropic_form():
    axes = [store.Axis("theta_i", np.linspace(0, np.pi / 2, 6)),
            store.Axis("phi_i", np.linspace(0, 2 * np.pi, 8, endpoint=False)),
            store.Axis("theta_o", np.linspace(0, np.pi / 2, 6)),
            store.Axis("phi_o", np.linspace(0, 2 * np.pi, 8, endpoint=False))]
    t = store.from_function(lambda wi, wo, wl, x, y: np.full(wi.shape[0], 0.5 / np.pi), axes)
    scene = default_scene(t, [DirectionalLight("D65", 1.0, (0, 0, 1))], width=9, height=9)
    img, rep = render(scene, space="XYZ", band_tol=0.0)
    dims = [e for e in rep.left_out if e["what"] == "store dimension"]
    assert dims and dims[0]["axis"] == "phi_i"
    assert img[4, 4, 1] == pytest.approx(0.5, rel=1e-12)


def test_spatial_table_and_parameter_maps():
    axes = [store.Axis("theta_i", np.linspace(0, np.pi / 2, 4)),
            store.Axis("theta_o", np.linspace(0, np.pi / 2, 4)),
            store.Axis("phi_d", np.linspace(0, 2 * np.pi, 4, endpoint=False)),
            store.Axis("x", np.linspace(0, 1, 5)), store.Axis("y", [0.0, 1.0])]
    t = store.from_function(lambda wi, wo, wl, x, y: x / np.pi, axes)
    cam = OrthographicCamera(height=2.0)
    light = [DirectionalLight("D65", 1.0, (0, 0, 1))]
    img, _ = render(Scene([Plane(t, size=(2.0, 2.0))], light, width=20, height=20, camera=cam),
                    space="XYZ", plan=False)
    x = (np.arange(20) + 0.5) / 20
    np.testing.assert_allclose(img[10, :, 1], x, rtol=1e-9)
    # a 2 x 2 checker of albedo maps
    checker = np.array([[0.2, 0.8], [0.8, 0.2]])
    sm = SpatialMaterial("lambert", {"albedo": checker})
    img, _ = render(Scene([Plane(sm, size=(2.0, 2.0))], light, width=20, height=20, camera=cam),
                    space="XYZ", plan=False)
    assert img[2, 2, 1] == pytest.approx(0.2) and img[2, 17, 1] == pytest.approx(0.8)
    assert img[17, 2, 1] == pytest.approx(0.8) and img[17, 17, 1] == pytest.approx(0.2)
    # spectral map: per texel spectrum
    spec = np.stack([np.full((2, 2), 0.1), np.full((2, 2), 0.9)], axis=-1)
    sm2 = SpatialMaterial("lambert", {"albedo": spec}, map_wavelengths=[380.0, 780.0])
    img2, _ = render(Scene([Plane(sm2, size=(2.0, 2.0))], light, width=8, height=8, camera=cam),
                     space="XYZ", plan=False)
    ref = spectra.to_xyz(np.interp(WL, [380, 780], [0.1, 0.9]), WL, "D65")
    np.testing.assert_allclose(img2[3, 3], ref, rtol=1e-9)


def test_float32_precision_error_is_bounded():
    mat = models.create("lambert", albedo=0.3) + models.create("ggx", alpha=0.05)
    lights = [DirectionalLight("FL11", 1.0, (0.3, 0.2, 1.0)),
              DirectionalLight("A", 0.5, (-1.0, 0.0, 0.5))]
    scene = default_scene(mat, lights, width=48, height=48)
    a, rep = render(scene, space="XYZ")
    b, _ = render(scene, space="XYZ", precision="float32")
    assert b.dtype == np.float64 and np.all(np.isfinite(b))
    de = delta_e00(a.reshape(-1, 3), b.reshape(-1, 3), rep.white_xyz)
    assert 0.0 < de.max() < 1e-3
    with pytest.raises(ValueError, match="precision"):
        render(scene, precision="float16")


def test_zero_energy_light_is_black_with_a_warning():
    from brdf.errors import BRDFWarning

    ir = spectra.Spectrum([380.0, 550.0, 780.0], [0.0, 0.0, 0.0], name="dark")
    scene = default_scene(models.create("lambert", albedo=0.5),
                          [DirectionalLight(ir, 1.0, (0, 0, 1))], width=8, height=8)
    with pytest.warns(BRDFWarning, match="zero energy"):
        img, rep = render(scene)
    assert np.all(img == 0.0)
    assert _what(rep, "light")[0]["why"].startswith("zero visible energy")
    with pytest.warns(BRDFWarning):
        img, _ = render(scene, plan=False)
    assert np.all(img == 0.0)


def _model_variants():
    """Every registered lobe, with each of its option values that changes the parameters."""
    out = []
    for name in models.available():
        if name == "sum":
            continue
        cls = models.model_class(name)
        out.append((name, {}))
        for opt, (_, choices) in getattr(cls, "OPTIONS", {}).items():
            out += [(name, {opt: c}) for c in choices if not isinstance(c, bool)]
    return out


@pytest.mark.parametrize("name, options", _model_variants(),
                         ids=[f"{n}-{o}" for n, o in _model_variants()])
def test_scale_declarations_are_what_the_models_evaluate(name, options):
    """Params declared ``scale=True`` all 0 -> f_r = 0 everywhere; a model declaring none
    is not zero when its would-be scales (any [0, 1] spectral parameter) are 0."""
    from brdf.render.reduce import is_zero_model
    from tests.conftest import random_hemisphere

    model = models.create(name, **options)
    rng = np.random.default_rng(11)
    wi, wo = random_hemisphere(rng, 300), random_hemisphere(rng, 300)
    scales = [p.name for p in model.params if p.scale]
    if scales:
        zero = model.with_values(**{k: 0.0 for k in scales})
        assert np.all(zero.eval(wi, wo) == 0.0)
        assert is_zero_model(zero, WL)
        assert not is_zero_model(model.with_values(**{scales[-1]: 0.3}), WL)
        return
    # no scale declared: zeroing every reflectance-like parameter still reflects light
    dark = {p.name: 0.0 for p in model.params
            if p.spectral and p.bounds == (0.0, 1.0)}
    lit = model.with_values(**dark) if dark else model
    assert np.any(lit.eval(wi, wo) > 0.0) and not is_zero_model(lit, WL)


def test_a_lafortune_lobe_without_a_diffuse_term_is_rendered():
    """Its kd = 0 with ks_1 > 0 reflects: the plan must keep it (a name list matched kd only)."""
    lights = [DirectionalLight("D65", 1.0, (0.0, 0.0, 1.0))]
    m = models.create("lafortune", kd=0.0, ks_1=0.5, cx_1=-1.0, cy_1=-1.0, cz_1=1.0, n_1=5.0)
    planned, rep = render(default_scene(m, lights, width=16, height=16))
    full, _ = render(default_scene(m, lights, width=16, height=16), plan=False)
    assert not _what(rep, "lobe") and planned.max() > 0.05
    np.testing.assert_allclose(planned, full, rtol=1e-12, atol=1e-15)
