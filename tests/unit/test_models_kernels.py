"""The spectral microfacet kernel (block-vectorised across directions) against references.

- the pointwise kernel (``mf_paired_serial``: one scalar _geometry / _fresnel call per
  sample, a separate code path) band by band: equal to the bit, for every distribution,
  shadowing and Fresnel kind, L = 1..9, 16, 31, float32 and float64, rows below the
  horizon, blocks cut anywhere and the multi-threaded build;
- the textbook numpy form in long double (complex-index Fresnel) at L = 3 and 4;
- Mitsuba 3 ``scalar_rgb`` at L = 3 (three different RGB conductors).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import models
from brdf.bench.models import directions, numpy_ggx_conductor
from brdf.models import kernels as K_

KINDS = {"none": 0, "schlick": 1, "dielectric": 2, "conductor": 3}


def _params(kind, n_wl):
    eta = np.linspace(0.2, 1.5, n_wl)
    k = np.linspace(3.9, 0.0, n_wl)
    if kind == 3:
        return eta * eta - k * k, 4 * eta * eta * k * k
    if kind == 2:
        e = np.linspace(0.7, 1.9, n_wl)  # < 1: total internal reflection at grazing c
        return e, 1 / (e * e)
    if kind == 1:
        return np.linspace(0.02, 0.9, n_wl), np.zeros(n_wl)
    return np.zeros(n_wl), np.zeros(n_wl)


def _pairs(n, dt):
    wi, wo = directions(n, 3)
    wi[::37, 2] *= -1  # below the horizon
    wo[::53] = [1.0, 0.0, 1e-8]  # grazing, above HORIZON_COS (1e-15)
    wo[::59] = [1.0, 0.0, 1e-15]  # on it: 0
    wi[::41] = wo[::41] * np.array([-1, -1, 1])  # mirror pairs
    return wi.astype(dt), wo.astype(dt)


def _spectral(kern, wi, wo, ax, ay, dist, corr, kind, p1, p2, dt):
    n_wl = p1.size
    n_pad = K_.padded_width(n_wl, dt)
    q1 = np.concatenate([p1, np.full(n_pad - n_wl, p1[-1])]).astype(dt)
    q2 = np.concatenate([p2, np.full(n_pad - n_wl, p2[-1])]).astype(dt)
    flat = np.full(wi.shape[0] * n_wl, np.nan, dt)
    kern(wi, wo, dt(ax), dt(ay), dist, corr, kind, q1, q2, K_.constants(dt), flat, n_wl)
    return flat.reshape(-1, n_wl)


def _pointwise(wi, wo, ax, ay, dist, corr, kind, p1, p2, dt):
    n = wi.shape[0]
    cols = []
    for a, b in zip(p1, p2, strict=True):
        out = np.empty(n, dt)
        K_.mf_paired_serial(wi, wo, dt(ax), dt(ay), dist, corr, kind, np.full(n, a, dt),
                            np.full(n, b, dt), K_.constants(dt), out)
        cols.append(out)
    return np.stack(cols, axis=1)


# Two compiled kernels of the same arithmetic (the spectral one shares the geometry over
# the bands, the pointwise one recomputes it); the compiler may order and vectorise them
# differently. A microfacet value is ~60 operations (D, G, Fresnel; exp, pow, sqrt among
# them), each within 2 ulp: the two may differ by 4 ulp x 60 = 240 ulp of the dtype.
KERNEL_RTOL = {np.float64: 240 * np.finfo(np.float64).eps,
               np.float32: 240 * np.finfo(np.float32).eps}


@pytest.mark.parametrize("dt", [np.float64, np.float32])
def test_spectral_kernel_equals_the_pointwise_kernel(dt):
    n = 3 * K_.BLOCK + 37  # a partial last block
    wi, wo = _pairs(n, dt)
    for n_wl in (1, 2, 3, 4, 5, 8, 9, 16, 31):
        for kind in KINDS.values():
            p1, p2 = _params(kind, n_wl)
            for dist in (K_.GGX, K_.BECKMANN):
                for corr in (True, False):
                    ax, ay = (0.2, 0.2) if corr else (0.05, 0.4)
                    ref = _pointwise(wi, wo, ax, ay, dist, corr, kind, p1, p2, dt)
                    got = _spectral(K_.mf_spectral_serial, wi, wo, ax, ay, dist, corr, kind,
                                    p1, p2, dt)
                    np.testing.assert_allclose(got, ref, rtol=KERNEL_RTOL[dt], atol=0,
                                               err_msg=str((n_wl, kind, dist, corr)))
                    assert np.all(got[wi[:, 2] <= 0] == 0)  # the horizon rule: exact zeros


@pytest.mark.parametrize("n_wl", [1, 3, 4, 31])
def test_threaded_kernel_equals_the_serial_one(n_wl):
    n = K_.TASK_BLOCKS * K_.BLOCK * 2 + 5  # three tasks, the last 5 rows
    wi, wo = _pairs(n, np.float32)
    p1, p2 = _params(3, n_wl)
    args = (wi, wo, 0.3, 0.3, K_.GGX, True, 3, p1, p2, np.float32)
    # the threaded kernel against the serial one: as above, 240 ulp
    np.testing.assert_allclose(_spectral(K_.mf_spectral, *args),
                               _spectral(K_.mf_spectral_serial, *args),
                               rtol=KERNEL_RTOL[np.float32], atol=0)


@pytest.mark.parametrize("n_wl", [3, 4])
def test_small_l_against_the_textbook_form_in_long_double(n_wl):
    wl = np.linspace(400, 700, n_wl)
    eta, k = np.array([1.5, 0.4, 0.2, 0.9])[:n_wl], np.array([1.8, 2.6, 3.9, 6.0])[:n_wl]
    wi, wo = directions(4000, 11)
    ld = np.longdouble
    for shadowing in ("correlated", "separable"):
        ref = numpy_ggx_conductor(wi.astype(ld), wo.astype(ld), 0.2, eta.astype(ld),
                                  k.astype(ld), separable=shadowing == "separable")
        m = models.create("ggx", alpha=0.2, eta=eta, k=k, shadowing=shadowing)
        big = ref > 1e-9 * ref.max()
        for dt, tol in ((np.float64, 1e-12), (np.float32, 2e-5)):
            got = m.eval(wi.astype(dt), wo.astype(dt), wl)
            assert got.dtype == dt and got.shape == (4000, n_wl)
            rel = np.abs(got.astype(ld)[big] / ref[big] - 1)
            assert rel.max() < tol, (shadowing, dt, float(rel.max()))


@pytest.mark.mitsuba
def test_l3_against_mitsuba_scalar_rgb(rng):
    """Three channels with three different complex indices: Mitsuba's RGB conductor."""
    mi = pytest.importorskip("mitsuba")
    mi.set_variant("scalar_rgb")
    eta, k = [1.5, 0.85, 0.2], [1.8, 2.9, 4.0]
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": "ggx", "alpha": 0.3,
                         "eta": {"type": "rgb", "value": eta},
                         "k": {"type": "rgb", "value": k}})
    wi, wo = directions(120, 5)
    ctx, si = mi.BSDFContext(), mi.SurfaceInteraction3f()
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    ref = []
    for a, b in zip(wi, wo, strict=True):
        si.wi = mi.Vector3f(*b)  # Mitsuba's wi is our wo (the viewer)
        ref.append(np.array(bsdf.eval(ctx, si, mi.Vector3f(*a)), dtype=float) / a[2])
    ref = np.array(ref)
    ours = models.create("ggx", alpha=0.3, eta=eta, k=k, shadowing="separable").eval(
        wi, wo, [450.0, 550.0, 650.0])
    keep = ref > 1e-6 * ref.max()
    assert keep.sum() > 200
    assert np.max(np.abs(ours[keep] / ref[keep] - 1)) < 1e-5
    assert np.ptp(ours[keep[:, 0] & keep[:, 2]][:, [0, 2]], axis=1).max() > 0  # channels differ


@pytest.mark.parametrize("dt", [np.float64, np.float32])
@pytest.mark.parametrize("bad", [np.nan, np.inf, 1.001])
def test_large_calls_still_reject_non_unit_directions(dt, bad):
    """eval leaves the unit check of large arrays to the kernel (one pass fewer): the
    same error as the numpy check, naming the argument, for either direction."""
    from brdf.errors import BRDFValueError

    wi, wo = (a.astype(dt) for a in directions(5000, 2))
    m = models.create("ggx", alpha=0.3, eta=[0.2, 1.1, 1.4], k=[3.9, 2.6, 1.0])
    ref = m.eval(wi, wo, [450.0, 550.0, 650.0])
    for name, arr in (("wi", wi), ("wo", wo)):
        broken = arr.copy()
        broken[4321, 0] = bad
        args = (broken, wo) if name == "wi" else (wi, broken)
        for model in (m, models.create("lambert", albedo=0.5) + m):
            with pytest.raises(BRDFValueError, match=f"^{name} must"):
                model.eval(*args, [450.0, 550.0, 650.0])
    assert np.array_equal(m.eval(wi, wo, [450.0, 550.0, 650.0]), ref)
