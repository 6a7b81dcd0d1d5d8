"""The benchmark's own reference code against independent references (fast)."""

from __future__ import annotations

import numpy as np
import pytest

from brdf.bench import models as bm
from brdf.bench import store as bs


def test_numpy_reference_matches_closed_form_at_normal_incidence():
    # wi = wo = +z: D = 1/(pi alpha^2), G = 1, F = |(1 - n)/(1 + n)|^2, f = D G F / 4
    z = np.array([[0.0, 0.0, 1.0]])
    alpha, eta, k = 0.3, np.array([0.5, 1.5]), np.array([2.0, 0.0])
    n = eta + 1j * k
    f_exact = 1 / (np.pi * alpha**2) * np.abs((1 - n) / (1 + n)) ** 2 / 4
    for separable in (False, True):
        f = bm.numpy_ggx_conductor(z, z, alpha, eta, k, separable=separable)
        np.testing.assert_allclose(f[0], f_exact, rtol=1e-12)


def test_numpy_reference_agrees_with_the_models():
    from brdf import models

    wi, wo = bm.directions(500, seed=3)
    wl = bm.wavelength_grid(4)
    eta, k = bm.optical_constants(wl)
    for shadowing, sep in (("correlated", False), ("separable", True)):
        m = models.create("ggx", alpha=0.2, eta=eta, k=k, shadowing=shadowing)
        ref = bm.numpy_ggx_conductor(wi, wo, 0.2, eta, k, separable=sep)
        np.testing.assert_allclose(m.eval(wi, wo, wl), ref, rtol=1e-10)
    f32 = bm.numpy_ggx_conductor(wi.astype(np.float32), wo.astype(np.float32), 0.2,
                                 eta.astype(np.float32), k.astype(np.float32))
    assert f32.dtype == np.float32


def test_grids_and_constants():
    assert bm.wavelength_grid(31)[[0, -1]].tolist() == [400.0, 700.0]
    assert bm.wavelength_grid(81)[[0, -1]].tolist() == [380.0, 780.0]
    eta, k = bm.optical_constants(bm.wavelength_grid(81))
    assert eta.min() > 0 and k.min() > 0
    wi, wo = bm.directions(100)
    np.testing.assert_allclose(np.linalg.norm(wi, axis=1), 1.0, rtol=1e-12)
    assert wi[:, 2].min() > 0 and np.array_equal(bm.directions(100)[1], wo)


def test_corner_gather_sums_the_eight_corner_rows():
    rng = np.random.default_rng(0)
    vals = rng.random((4, 5, 6, 3)).astype(np.float32)
    strides = np.array([s // vals.itemsize for s in vals.strides[:3]], dtype=np.int64)
    ijk = np.array([[0, 0, 0], [2, 3, 4], [1, 2, 0]])
    cells = ijk @ strides
    got = bs.corner_gather(vals.reshape(-1), cells, strides, 3, np.zeros((3, 3)))
    for q, (i, j, k) in enumerate(ijk):
        want = vals[i:i + 2, j:j + 2, k:k + 2].reshape(-1, 3).sum(axis=0)
        np.testing.assert_allclose(got[q], want, rtol=1e-6)


def test_mitsuba_absent_is_reported_not_zero(monkeypatch):
    monkeypatch.setattr(bm, "LLVM", "/nonexistent/libLLVM.so")
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    calls = []
    monkeypatch.setattr(bm.subprocess, "run", lambda *a, **k: calls.append(a))
    out = bm.run_mitsuba([{"n": 10, "L": 4}], 1, 1)
    assert out["status"].startswith("absent") and "results" not in out
    assert "/nonexistent/libLLVM.so" in out["status"] and "libllvm19" in out["status"]
    assert calls == []  # no package manager, no worker: the peer is just reported absent


@pytest.mark.slow
def test_mitsuba_worker_agrees_with_the_models():
    pytest.importorskip("mitsuba")
    out = bm.run_mitsuba([{"n": 2000, "L": 31}], 1, 1, n_check=500, timeout=120)
    if not out["status"] == "present":
        pytest.skip(out["status"])
    assert out["results"][0]["ns_median"] > 0
    assert bm._mitsuba_error(out["check"]) < 1e-4  # float32 vs float64, separable Smith G


def test_headline_ratios_per_band_count():
    """The models row's ratios: ours / llvm_ad_spectral per L and dtype, and at L = 3
    against llvm_ad_rgb too; a case without our interleaved timings is left out."""
    peer = {"results": [
        {"n": 10, "L": 3, "spectrum": "regular", "ns_median": 8.0, "repeat": 7,
         "ours_float32_ns_median": 2.0, "ours_float64_ns_median": 4.0,
         "mitsuba_rgb_ns_median": 1.0},
        {"n": 10, "L": 31, "spectrum": "regular", "ns_median": 5.0, "repeat": 7,
         "ours_float32_ns_median": 2.5, "ours_float64_ns_median": 6.0},
        {"n": 10, "L": 31, "spectrum": "constant", "ns_median": 1.0, "repeat": 7},
        {"n": 5, "L": 4, "spectrum": "regular", "ns_median": 1.0, "repeat": 7}]}
    h = bm._headline(peer, 10)
    assert sorted(h) == [3, 31]
    assert h[3]["ratio_float32"] == 0.25 and h[3]["ratio_float64"] == 0.5
    assert h[3]["ratio_float32_vs_rgb"] == 2.0 and h[3]["ratio_float64_vs_rgb"] == 4.0
    assert h[31]["ratio_float64"] == 1.2 and h[31]["ratio_float32_vs_rgb"] is None
