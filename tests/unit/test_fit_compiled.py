"""The compiled solver (brdf.fit.compiled) against scipy's least_squares with finite
differences on the same problems, and its block form against one fit at a time."""

from __future__ import annotations

import numpy as np
import pytest

from brdf import fit, models
from brdf.errors import BRDFValueError
from brdf.fit import compiled
from brdf.fit.data import as_fit_data
from brdf.fit.layout import Layout
from brdf.measure.truth import lobe_plan, noisy

WL = np.array([450.0, 550.0, 650.0])


def _problem(truth, n=300, width=0.15, seed=2):
    wi, wo = lobe_plan(n, width, seed=seed)
    y, s = noisy(truth.eval(wi, wo, wavelength=WL), seed)
    return {"wi": wi, "wo": wo, "values": y, "sigma": s, "wavelengths": WL}


CASES = [
    ("lambert+ggx", dict(fresnel="schlick", f0=[0.03, 0.04, 0.05], alpha=0.15), "per_band"),
    ("lambert+ggx", dict(fresnel="schlick", f0=0.04, alpha=0.15), "shared"),
    ("lambert+ggx", dict(eta=[1.2, 0.9, 0.6], k=[3.0, 4.0, 5.0], alpha=0.2), "per_band"),
    ("lambert+beckmann", dict(fresnel="dielectric", eta=1.5, alpha=0.1), "shared"),
    ("lambert+ggx", dict(fresnel="none", shadowing="separable", alpha=0.3), "per_band"),
]


@pytest.mark.parametrize(("name", "spec", "spectral"), CASES)
def test_same_optimum_as_scipy_least_squares_with_finite_differences(name, spec, spectral):
    lobe = name.split("+")[1]
    truth = models.create("lambert", albedo=[0.2, 0.3, 0.5]) + models.create(lobe, **spec)
    opts = {k: v for k, v in spec.items() if k in ("fresnel", "shadowing")}
    start = models.create("lambert") + models.create(lobe, **opts)
    data = _problem(truth)
    a = fit.fit(start, data, spectral=spectral, measure_eval=False)
    b = fit.fit(start, data, spectral=spectral, measure_eval=False, solver="scipy",
                jac="2-point")
    assert a.options["solver"] == "compiled" and b.options["solver"] == "scipy"
    assert a.converged and b.converged
    ca, cb = a.metrics["cost"], b.metrics["cost"]
    assert ca <= cb * (1 + 1e-10)
    assert abs(ca - cb) <= 1e-10 * cb
    np.testing.assert_allclose(a.theta, b.theta, rtol=2e-5, atol=1e-9)
    np.testing.assert_allclose(np.sqrt(np.diag(a.covariance)),
                               np.sqrt(np.diag(b.covariance)), rtol=1e-3)


def test_noise_free_per_band_recovery():
    truth = models.create("lambert", albedo=[0.1, 0.4, 0.7]) + models.create(
        "ggx", alpha=0.05, fresnel="schlick", f0=[0.03, 0.05, 0.08])
    wi, wo = lobe_plan(400, 0.05, seed=1)
    data = {"wi": wi, "wo": wo, "values": truth.eval(wi, wo, wavelength=WL), "wavelengths": WL}
    res = fit.fit(models.create("lambert") + models.create("ggx", fresnel="schlick"), data,
                  loss="l2", measure_eval=False, solver="compiled")
    for k, v in truth.values.items():
        np.testing.assert_allclose(res.params[k], v, rtol=1e-6)


def test_plan_covers_only_the_common_lobes():
    data = as_fit_data(_problem(models.create("lambert") + models.create("ggx")))
    for model, loss in [("lambert+ggx", "wls"), ("ggx", "l2"), ("lambert", "cosine"),
                        ("beckmann", "relative"), ("lambert+ggx", "log"),
                        ("lambert+beckmann", "cbrt")]:
        m = fit.resolve_model(model)
        assert compiled.plan(Layout(m, data.wavelengths), loss) is not None
    for model, loss in [("lambert+phong", "wls"), ("ggx+ggx", "wls")]:
        m = fit.resolve_model(model)
        assert compiled.plan(Layout(m, data.wavelengths), loss) is None
    aniso = models.create("ggx", alpha_x=0.1, alpha_y=0.2)
    assert compiled.plan(Layout(aniso, data.wavelengths), "wls") is None
    with pytest.raises(BRDFValueError, match="solver='compiled' covers"):
        fit.fit("lambert+phong", data, solver="compiled", measure_eval=False)
    with pytest.raises(BRDFValueError, match="solver must be one of"):
        fit.fit("lambert", data, solver="fast", measure_eval=False)


def test_block_solver_equals_one_problem_at_a_time():
    rng = np.random.default_rng(4)
    start = models.create("lambert") + models.create("ggx", fresnel="schlick")
    fds = []
    for t in range(5):
        truth = models.create("lambert", albedo=rng.uniform(0.1, 0.8, 3)) + models.create(
            "ggx", fresnel="schlick", f0=0.04, alpha=float(rng.uniform(0.05, 0.4)))
        wi, wo = lobe_plan(60 + 20 * t, 0.2, seed=t)  # unequal sample counts: padded
        y, s = noisy(truth.eval(wi, wo, wavelength=WL), t)
        fds.append(as_fit_data({"wi": wi, "wo": wo, "values": y, "sigma": s,
                                "wavelengths": WL}))
    layout = Layout(start, WL)
    pl = compiled.plan(layout, "wls")
    n = max(f.n_samples for f in fds)
    wi, wo = np.zeros((5, n, 3)), np.zeros((5, n, 3))
    y, w = np.zeros((5, n, 3)), np.zeros((5, n, 3))
    for t, f in enumerate(fds):
        m = f.n_samples
        wi[t, :m], wo[t, :m] = f.wi, f.wo
        y[t, :m], w[t, :m] = compiled.weights("wls", f)
    u, cost, _, status, _, _ = compiled.solve_many(pl, wi, wo, y, w,
                                                   [f.n_samples for f in fds])
    for t, f in enumerate(fds):
        u1, c1, _, s1, _, _ = compiled.solve(pl, f, "wls")
        np.testing.assert_array_equal(u[t], u1)
        assert cost[t] == c1 and status[t] == s1 > 0
