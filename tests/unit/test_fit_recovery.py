"""Noise-free synthetic data: parameters recovered to 1e-6 relative, from the defaults.

Ground truth: hand-picked stiff cases and "real-looking" materials drawn from the
published MERL ABC fits (../shared/data/fits, mapped to Lambert + GGX/Beckmann as
documented in brdf.measure.truth).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdf import models
from brdf.fit import fit
from brdf.measure.truth import WAVELENGTHS_RGB, lobe_plan, material_model, merl_materials

ABC = "fits/merl_abc_low2012_from_dj_brdf.csv"


def rel_errors(found: dict, true: dict) -> dict:
    return {k: float(np.max(np.abs(np.asarray(found[k]) / np.asarray(true[k]) - 1)))
            for k in true}


def check(true, start, n=800, width=0.1, seed=0, wavelengths=None, tol=1e-6, **kw):
    wi, wo = lobe_plan(n, width, seed=seed)
    y = true.eval(wi, wo, wavelength=wavelengths)
    kw.setdefault("measure_eval", False)  # timing is not what these tests check
    res = fit(start, {"wi": wi, "wo": wo, "values": y, "wavelengths": wavelengths},
              loss=kw.pop("loss", "l2"), **kw)
    err = rel_errors(res.params, true.values)
    assert res.converged, res.message
    assert max(err.values()) < tol, (err, res.params)
    return res


@pytest.mark.parametrize("name, params, start", [
    ("lambert", {"albedo": 0.37}, "lambert"),
    ("oren_nayar", {"albedo": 0.6, "sigma": 0.35}, "oren_nayar"),
    ("phong", {"kd": 0.3, "ks": 0.4, "exponent": 80.0}, "phong"),
    ("blinn_phong", {"kd": 0.1, "ks": 0.6, "exponent": 300.0}, "blinn_phong"),
    ("ward", {"kd": 0.2, "ks": 0.1, "alpha": 0.15}, "ward"),
    ("beckmann", {"alpha": 0.2, "fresnel": "dielectric", "eta": 1.6},
     {"type": "beckmann", "fresnel": "dielectric"}),
])
def test_single_models_from_defaults(name, params, start):
    true = models.create(name, **params)
    width = np.sqrt(2 / params["exponent"]) if "exponent" in params else params.get("alpha", 0.3)
    check(true, start, width=width)


def test_lambert_plus_ggx_schlick_grey():
    true = models.create("lambert", albedo=0.25) + models.create(
        "ggx", alpha=0.07, fresnel="schlick", f0=0.04)
    res = check(true, models.create("lambert") + models.create("ggx", fresnel="schlick"),
                width=0.07)
    assert res.init["linear"] == ["ggx.f0", "lambert.albedo"]  # found numerically


def test_spectral_per_band_and_shared():
    wl = np.linspace(420.0, 680.0, 5)
    true = models.create("lambert", albedo=np.linspace(0.1, 0.7, 5)) + models.create(
        "ggx", alpha=0.12, fresnel="schlick", f0=np.linspace(0.03, 0.08, 5))
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    res = check(true, start, width=0.12, wavelengths=wl)
    assert res.params["lambert.albedo"].shape == (5,)
    assert len(res.labels) == 11  # 5 + 1 + 5
    # grey truth, shared fit: one scalar per parameter
    grey = models.create("lambert", albedo=0.3) + models.create(
        "ggx", alpha=0.12, fresnel="schlick", f0=0.05)
    res = check(grey, start, width=0.12, wavelengths=wl, spectral="shared")
    assert isinstance(res.params["ggx.f0"], float)


def test_fixed_parameter_is_kept_and_others_recovered():
    true = models.create("lambert", albedo=0.25) + models.create(
        "ggx", alpha=0.07, fresnel="schlick", f0=0.04)
    res = check(true, models.create("lambert") + models.create("ggx", fresnel="schlick"),
                width=0.07, fixed={"ggx.f0": 0.04})
    assert res.fixed == ["ggx.f0"] and "ggx.f0" not in res.stderr
    # names only: held at the starting model's value
    res = check(true, models.create("lambert") + models.create("ggx", fresnel="schlick", f0=0.04),
                width=0.07, fixed=["ggx.f0"])
    assert res.params["ggx.f0"] == 0.04


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
@settings(deadline=None, max_examples=15)
@given(albedo=st.floats(0.01, 0.9), log_alpha=st.floats(np.log(0.005), np.log(0.6)),
       f0=st.floats(0.02, 0.95), seed=st.integers(0, 1000))
def test_property_lambert_ggx_recovered_anywhere_in_range(albedo, log_alpha, f0, seed):
    alpha = float(np.exp(log_alpha))
    true = models.create("lambert", albedo=albedo) + models.create(
        "ggx", alpha=alpha, fresnel="schlick", f0=f0)
    check(true, models.create("lambert") + models.create("ggx", fresnel="schlick"),
          n=400, width=alpha, seed=seed)


# ------------------------------------------------------------------ stiff cases
def test_stiff_blinn_phong_exponent_1e4():
    true = models.create("blinn_phong", kd=0.2, ks=0.5, exponent=1e4)
    res = check(true, "blinn_phong", n=1000, width=np.sqrt(2 / 1e4), seed=1)
    assert res.init["grid"]["exponent"][2] >= 20  # the log grid spans 1..1e6


def test_stiff_ggx_alpha_0_01():
    true = models.create("ggx", alpha=0.01, fresnel="schlick", f0=0.9)
    check(true, {"type": "ggx", "fresnel": "schlick"}, n=1000, width=0.01, seed=2)


@pytest.mark.parametrize("loss", ["l2", "log", "cbrt", "relative", "cosine"])
def test_stiff_data_spanning_six_decades(loss):
    true = models.create("lambert", albedo=1e-3) + models.create(
        "ggx", alpha=0.003, fresnel="schlick", f0=0.9)
    wi, wo = lobe_plan(1000, 0.003, seed=3)
    y = true.eval(wi, wo)
    assert y.max() / y.min() > 1e6
    check(true, models.create("lambert") + models.create("ggx", fresnel="schlick"),
          n=1000, width=0.003, seed=3, loss=loss)


# ------------------------------------------------------------------ MERL anchors
def _merl_cases(shared_data, every):
    mats = merl_materials(shared_data / ABC)
    assert len(mats) == 100
    return mats[::every]


@pytest.mark.parametrize("lobe", ["ggx", "beckmann"])
def test_merl_materials_recovered_sample(shared_data, lobe):
    for i, mat in enumerate(_merl_cases(shared_data, 10)):
        true = material_model(mat, lobe, spectral=True)
        start = models.create("lambert") + models.create(lobe, fresnel="schlick")
        check(true, start, n=400, width=mat["alpha_ggx"], seed=i, wavelengths=WAVELENGTHS_RGB)


@pytest.mark.slow
def test_merl_materials_recovered_all(shared_data):
    worst = 0.0
    for i, mat in enumerate(_merl_cases(shared_data, 1)):  # all 100, lobes alternating
        for lobe in (("ggx", "beckmann")[i % 2],):
            true = material_model(mat, lobe, spectral=True)
            start = models.create("lambert") + models.create(lobe, fresnel="schlick")
            res = check(true, start, n=400, width=mat["alpha_ggx"], seed=i,
                        wavelengths=WAVELENGTHS_RGB)
            worst = max(worst, max(rel_errors(res.params, true.values).values()))
    assert worst < 1e-6


def test_store_table_in_memory_and_on_disk(tmp_path):
    from brdf import store

    true = models.create("lambert", albedo=[0.2, 0.5]) + models.create(
        "ggx", alpha=0.2, fresnel="schlick", f0=0.05)
    axes = [store.Axis("theta_i", np.linspace(0, 1.4, 6)),
            store.Axis("theta_o", np.linspace(0, 1.4, 12)),
            store.Axis("phi_d", np.linspace(0, 2 * np.pi, 16, endpoint=False)),
            store.Axis("wavelength", np.array([500.0, 600.0]))]
    table = true.tabulate(axes)
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    path = tmp_path / "table.h5"
    table.save(path)
    for data in (table, path):
        res = fit(start, data, loss="l2")
        assert res.n_samples == 6 * 12 * 16
        assert max(rel_errors(res.params, true.values).values()) < 1e-6
    assert res.default_path() == tmp_path / "table.fit.h5"


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
def test_sparse_jacobian_path_equals_dense():
    """Per-band problems with many bands use a sparse Jacobian (LSMR); same optimum and
    standard errors (normal-matrix route) as the dense Jacobian with exact SVD steps."""
    from brdf.measure.truth import noisy

    wl = np.linspace(400.0, 700.0, 8)
    true = models.create("lambert", albedo=np.linspace(0.1, 0.8, 8)) + models.create(
        "ggx", alpha=0.08, fresnel="schlick", f0=np.linspace(0.03, 0.06, 8))
    wi, wo = lobe_plan(400, 0.08, seed=5)
    y, s = noisy(true.eval(wi, wo, wavelength=wl), 6)
    data = {"wi": wi, "wo": wo, "values": y, "sigma": s, "wavelengths": wl}
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    dense = fit(start, data, sparse=False, solver="scipy")
    sparse = fit(start, data, solver="scipy")  # 8 bands: sparse by default
    assert sparse.options["sparse_jacobian"] and not dense.options["sparse_jacobian"]
    assert sparse.converged and dense.converged
    np.testing.assert_allclose(sparse.theta, dense.theta, rtol=1e-7)
    np.testing.assert_allclose(np.sqrt(np.diag(sparse.covariance)),
                               np.sqrt(np.diag(dense.covariance)), rtol=1e-5)
