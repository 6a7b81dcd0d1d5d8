"""The analytic Jacobian of the fit objective (brdf.fit.objective) against finite
differences, and fits with it against fits with scipy's finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from brdf import fit, models
from brdf.errors import BRDFValueError
from brdf.fit.data import as_fit_data
from brdf.fit.layout import Layout
from brdf.fit.objective import Objective

WL = np.array([450.0, 550.0, 650.0])


def _data(truth, n=150, seed=0, sigma=True):
    rng = np.random.default_rng(seed)

    def cap():
        v = rng.normal(size=(n, 3))
        v[:, 2] = np.abs(v[:, 2]) + 0.1
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    wi, wo = cap(), cap()
    f = truth.eval(wi, wo, wavelength=WL)
    s = 0.02 * f + 1e-3
    d = {"wi": wi, "wo": wo, "wavelengths": WL, "values": f + s * rng.normal(size=f.shape)}
    if sigma:
        d["sigma"] = s
    return d


TRUTH = models.create("lambert", albedo=[0.2, 0.3, 0.5]) + models.create(
    "ggx", alpha=0.2, eta=[1.2, 0.9, 0.6], k=[3.0, 4.0, 5.0])


@pytest.mark.parametrize("loss", ["wls", "l2", "cosine", "log", "cbrt", "relative"])
@pytest.mark.parametrize("sparse", [False, True])
def test_objective_jacobian_matches_central_differences(loss, sparse):
    fd = as_fit_data(_data(TRUTH))
    layout = Layout(TRUTH, fd.wavelengths, spectral=["lambert.albedo", "ggx.eta"])
    obj = Objective(layout, fd, loss)
    obj.use_sparse = sparse
    u = layout.to_free({"lambert.albedo": np.array([0.25, 0.35, 0.45]), "ggx.alpha": 0.15,
                        "ggx.eta": np.array([1.0, 1.0, 0.8]), "ggx.k": 3.5})
    assert obj.use_analytic
    ja = obj.jacobian(u)
    obj.use_analytic = False
    jn = obj.jacobian(u, central=True)
    if sparse:
        ja, jn = ja.toarray(), jn.toarray()
    assert ja.shape == (fd.n_values, layout.n_free)
    np.testing.assert_allclose(ja, jn, rtol=0, atol=1e-6 * np.max(np.abs(jn)))


@pytest.mark.parametrize("name", ["lambert+ggx", "lambert+beckmann", "lambert+blinn_phong",
                                  "ward"])
def test_fit_with_analytic_jacobian_reaches_the_finite_difference_optimum(name):
    data = _data(TRUTH, seed=1)
    a = fit.fit(name, data, spectral="shared", measure_eval=False)
    b = fit.fit(name, data, spectral="shared", measure_eval=False, jac="2-point")
    assert a.options["analytic_jacobian"] and not b.options["analytic_jacobian"]
    # lambert + blinn_phong has a degenerate pair (only albedo + kd is determined): the
    # analytic Jacobian has rank 3 of 4 and the diagnosis says so; the finite-difference
    # one hides the degeneracy in its rounding noise (rank 4)
    if name == "lambert+blinn_phong":
        assert a.fit_status == "rank_deficient" and not a.converged
    else:
        assert a.converged and b.converged
    ca, cb = a.metrics["cost"], b.metrics["cost"]
    assert abs(ca - cb) <= 1e-9 * cb
    # lambert.albedo + blinn_phong.kd is determined, not each: compare the fitted values
    fa = a.model.eval(data["wi"], data["wo"], wavelength=WL)
    fb = b.model.eval(data["wi"], data["wo"], wavelength=WL)
    np.testing.assert_allclose(fa, fb, rtol=1e-4, atol=1e-8 * np.max(fb))


def test_analytic_jacobian_demanded_for_a_model_without_derivatives():
    data = _data(TRUTH, n=40)
    with pytest.raises(BRDFValueError, match="jac='analytic'"):
        fit.fit("lafortune", data, jac="analytic", measure_eval=False)
    with pytest.raises(BRDFValueError, match="jac must be one of"):
        fit.fit("lambert", data, jac="exact", measure_eval=False)
    r = fit.fit("lafortune", data, spectral="shared", measure_eval=False, n_starts=1)
    assert not r.options["analytic_jacobian"]  # finite differences, the fallback
