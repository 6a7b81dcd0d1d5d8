"""Mitsuba 3 export: the exported BSDF evaluates like our model, and renders.

References: Mitsuba's own ``BSDF.eval`` (divided by cos θo) for the values, and a
white-furnace render (a plane under a uniform environment of radiance 1 shows
the directional albedo) against our model's albedo quadrature.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from brdf import models
from brdf.errors import BRDFValueError, BRDFWarning
from brdf.io.mitsuba_export import to_mitsuba_dict, to_mitsuba_xml, write_mitsuba_xml
from tests.conftest import random_hemisphere

mi = pytest.importorskip("mitsuba")
pytestmark = pytest.mark.mitsuba

RGB = np.array([600.0, 550.0, 450.0])  # wavelengths that index 3-vector parameters


def _cases():
    c = models.create
    return [
        ("lambert", c("lambert", albedo=0.6), 1e-5),
        ("ggx", c("ggx", alpha=0.3, shadowing="separable", eta=0.2, k=3.0), 1e-5),
        ("ggx_aniso_none", c("ggx", alpha_x=0.15, alpha_y=0.4, shadowing="separable",
                             fresnel="none"), 1e-5),
        ("beckmann", c("beckmann", alpha=0.3, shadowing="separable", eta=0.2, k=3.0), 1e-2),
        ("sum", c("lambert", albedo=[0.2, 0.4, 0.6]) + c("ggx", alpha=0.25, shadowing="separable")
         + c("ggx", alpha=0.08, shadowing="separable", fresnel="none"), 1e-5),
    ]


def _mitsuba_fr(bsdf, wi, wo):
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    out = []
    for a, b in zip(wi, wo, strict=True):
        si.wi = mi.Vector3f(*a)
        out.append(np.array(bsdf.eval(ctx, si, mi.Vector3f(*b)), float) / b[2])
    return np.array(out)


def _ours(model, wi, wo):
    try:
        v = model.eval(wi, wo)
    except BRDFValueError:  # 3-vector parameters: evaluate per channel
        v = model.eval(wi, wo, wavelength=RGB)
    return v[:, None] if v.ndim == 1 else v


@pytest.mark.parametrize("name, model, tol", _cases(), ids=[c[0] for c in _cases()])
def test_exported_dict_and_xml_evaluate_like_the_model(tmp_path, name, model, tol):
    mi.set_variant("scalar_rgb")
    rng = np.random.default_rng(4)
    wi, wo = random_hemisphere(rng, 200), random_hemisphere(rng, 200)
    keep = (wi[:, 2] > 0.05) & (wo[:, 2] > 0.05)
    wi, wo = wi[keep], wo[keep]
    ref = _ours(model, wi, wo)
    from_dict = _mitsuba_fr(mi.load_dict(to_mitsuba_dict(model)), wi, wo)
    rel = np.abs(from_dict - ref) / np.maximum(np.abs(ref), 1e-8)
    assert rel.max() < tol, f"{name}: max rel {rel.max():.3g}"
    path = tmp_path / f"{name}.xml"
    write_mitsuba_xml(path, model)
    scene = mi.load_file(str(path))
    assert scene is not None
    text = to_mitsuba_xml(model, bsdf_id="mat")
    assert text.startswith('<bsdf id="mat"')
    bsdf = mi.load_string(text.replace("<bsdf ", '<bsdf version="3.0.0" ', 1))
    from_xml = _mitsuba_fr(bsdf, wi, wo)
    np.testing.assert_allclose(from_xml, from_dict, rtol=1e-6, atol=1e-9)


def test_white_furnace_render_matches_albedo():
    mi.set_variant("scalar_rgb")
    c = models.create
    model = c("lambert", albedo=0.25) + c("ggx", alpha=0.3, shadowing="separable", eta=0.2, k=3.0)
    theta = np.radians(40.0)
    view = np.array([np.sin(theta), 0.0, np.cos(theta)])
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 3},
        "emitter": {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}},
        "plane": {"type": "rectangle", "bsdf": to_mitsuba_dict(model)},
        "sensor": {
            "type": "perspective", "fov": 1.0,
            "to_world": mi.ScalarTransform4f().look_at(
                origin=(5 * view).tolist(), target=[0, 0, 0], up=[0, 1, 0]),
            "film": {"type": "hdrfilm", "width": 8, "height": 8, "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": 1024, "seed": 1},
        },
    })
    image = np.array(mi.render(scene, seed=1), dtype=np.float64)
    expect = float(model.albedo(view))
    got = image[..., :3].mean()
    # Monte Carlo noise of 64 px x 1024 spp is ~0.2 %; 1.5 % would catch a wrong lobe scale
    assert abs(got - expect) < 0.015 * expect, (got, expect)


def test_approximate_mappings_need_consent():
    c = models.create
    correlated = c("ggx", alpha=0.2)  # height-correlated Smith: not Mitsuba's
    with pytest.raises(BRDFValueError, match="separable"):
        to_mitsuba_dict(correlated)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        d = to_mitsuba_dict(correlated, strict=False, keep_notes=True)
    assert any(issubclass(w.category, BRDFWarning) for w in rec)
    assert d["type"] == "roughconductor" and "separable" in d["_approximations"][0]
    # a Lambert base + dielectric coat is exact: a blend of diffuse and a roughconductor
    # with k = 0 (the conductor Fresnel at k = 0 is the dielectric one from outside)
    plastic = c("lambert", albedo=0.5) + c("ggx", alpha=0.2, fresnel="dielectric", eta=1.5,
                                             shadowing="separable")
    d = to_mitsuba_dict(plastic)
    mi.set_variant("scalar_rgb")
    assert d["type"] == "blendbsdf" and d["bsdf_1"]["k"] == 0.0
    rng = np.random.default_rng(5)
    wi, wo = random_hemisphere(rng, 100), random_hemisphere(rng, 100)
    keep = (wi[:, 2] > 0.05) & (wo[:, 2] > 0.05)
    got = _mitsuba_fr(mi.load_dict(d), wi[keep], wo[keep])
    ref = _ours(plastic, wi[keep], wo[keep])
    assert np.max(np.abs(got - ref) / ref) < 1e-5
    with pytest.raises(BRDFValueError, match="no Mitsuba 3 export"):
        to_mitsuba_dict({"type": "oren_nayar", "albedo": 0.5, "sigma": 0.3})
    with pytest.raises(BRDFValueError, match="wavelengths="):
        to_mitsuba_dict({"type": "lambert", "albedo": [0.1, 0.2, 0.3, 0.4]})
    spec = to_mitsuba_dict({"type": "lambert", "albedo": [0.1, 0.2, 0.3, 0.4]},
                           wavelengths=[400, 500, 600, 700])
    assert spec["reflectance"]["type"] == "spectrum"
    assert mi.load_dict(spec) is not None


def test_an_rgb_fitted_conductor_agrees_with_mitsuba_in_rgb_and_spectral_variants(tmp_path):
    """eta/k of RGB channels: rgb for an RGB variant, spectra for a spectral one; each
    evaluated by Mitsuba in its variant equals our eval (per channel; at the channels'
    wavelengths in the spectral variant), measured by brdf.io.mitsuba_check."""
    from brdf.io.mitsuba_check import export_error
    from brdf.materials.adapters import FittedMaterial
    from brdf.materials.rgb import CHANNEL_WAVELENGTHS

    fit = FittedMaterial(models.create("ggx", alpha=0.2, fresnel="conductor",
                                       eta=[0.2, 0.9, 1.1], k=[3.5, 2.6, 2.3],
                                       shadowing="separable"), channels=("R", "G", "B"))
    for variant in ("scalar_rgb", "scalar_spectral"):
        d = to_mitsuba_dict(fit, variant=variant)
        err = export_error(fit, d, variant=variant, n=60)
        assert err["measured"] and err["max_rel"] < 1e-5, (variant, err)
    spectral = to_mitsuba_dict(fit, variant="scalar_spectral", keep_notes=True)
    assert spectral["eta"]["type"] == "spectrum"
    assert [w for w, _ in spectral["eta"]["value"]] == [360.0, *sorted(CHANNEL_WAVELENGTHS),
                                                         830.0]
    assert any("eta/k" in n for n in spectral["_conversions"])
    # why: the rgb hand-over read by a spectral variant is another conductor
    wrong = export_error(fit, to_mitsuba_dict(fit), variant="scalar_spectral", n=30)
    assert wrong["median_rel"] > 0.1
    # the XML written for a spectral variant loads there and evaluates as the dict
    mi.set_variant("scalar_spectral")
    path = tmp_path / "fit.xml"
    write_mitsuba_xml(path, fit, variant="scalar_spectral")
    assert "<!-- hand-over:" in path.read_text()
    bsdf = mi.load_string(to_mitsuba_xml(fit, variant="scalar_spectral").split("-->\n", 1)[1]
                          .replace("<bsdf ", '<bsdf version="3.0.0" ', 1))
    d = mi.load_dict({k: v for k, v in spectral.items() if not k.startswith("_")})
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    si.wavelengths = mi.Spectrum(*CHANNEL_WAVELENGTHS, 600.0)
    si.wi = mi.Vector3f(0.3, 0.1, 0.9487)
    wo = mi.Vector3f(-0.2, 0.0, 0.9798)
    np.testing.assert_allclose(np.array(bsdf.eval(ctx, si, wo)), np.array(d.eval(ctx, si, wo)),
                               rtol=1e-6)
    with pytest.raises(BRDFValueError, match="variant must name"):
        to_mitsuba_dict(fit, variant="cuda")
