"""A faint diffuse under a strong coloured specular: where the spec leaves the Fresnel
free (``"lambert+ggx"``) and the parser's dielectric coat ends on a bound, the fit tries
the other Fresnel families and keeps the lowest BIC (brdf.fit.initial.fresnel_families),
recovering the generating campaign's albedo instead of draining it to its bound."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from brdf import fit, models
from brdf.errors import BRDFWarning
from brdf.fit.initial import FRESNEL_FAMILIES, fresnel_families
from brdf.measure import Instrument, generate, plans
from brdf.measure.goniometer import GoniometerLimits

WL = np.array([450.0, 550.0, 650.0])
ALBEDO = 0.004  # pi f_r 0.004: ~10^3-10^4 below the peak (pi f_r ~ 40 in the red)
F0 = [0.05, 0.5, 0.95]  # 0.95 is beyond a dielectric's reach (eta <= 50: F0 <= 0.92)


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    truth = models.create("lambert", albedo=ALBEDO) + models.create(
        "ggx", alpha=0.05, fresnel="schlick", f0=F0)
    lim = GoniometerLimits(theta_source=(0.0, np.deg2rad(89.9)),
                           theta_detector=(0.0, np.deg2rad(89.9)))
    with warnings.catch_warnings():  # planned geometries beyond the limits are dropped
        warnings.simplefilter("ignore", BRDFWarning)
        ds, _ = generate(truth, plans.fibonacci(6, 48), Instrument.ideal(WL, limits=lim),
                         seed=3, progress=False, path=tmp_path_factory.mktemp("faint") / "c.h5")
    return ds


def test_the_dielectric_coat_alone_ends_on_a_bound(campaign):
    coat = fit.resolve_model("lambert+ggx")  # a model object: the family is the caller's
    assert coat.components[1].options["fresnel"] == "dielectric"
    res = fit.fit(coat, campaign, measure_eval=False)
    assert res.at_bounds and "fresnel_families" not in res.options


def test_families_recover_the_faint_albedo(campaign):
    res = fit.fit("lambert+ggx", campaign, measure_eval=False)
    assert set(res.options["fresnel_families"]) == set(FRESNEL_FAMILIES)
    assert res.model.components[1].options["fresnel"] == "schlick"
    assert res.converged and res.at_bounds == []
    # noise ~0.26 % a value over ~290 x 3 values: the albedo to ~0.5 %, stated at 5 %
    np.testing.assert_allclose(res.params["lambert.albedo"], ALBEDO, rtol=0.05)
    np.testing.assert_allclose(res.params["ggx.f0"], F0, rtol=0.02)
    assert res.params["ggx.alpha"] == pytest.approx(0.05, rel=0.02)


def test_which_specs_leave_the_fresnel_free():
    m = fit.resolve_model("lambert+ggx")
    alts = fresnel_families("lambert+ggx", m)
    assert [a.components[1].options["fresnel"] for a in alts] == ["schlick", "conductor"]
    assert all(list(a.labels) == list(m.labels) for a in alts)
    assert fresnel_families("lambert+ggx:fresnel=dielectric", m) == []
    assert fresnel_families(m, m) == []  # a model object
    assert fresnel_families('{"type": "sum", "components": []}', m) == []  # JSON
    assert fresnel_families("fit.h5", m) == []  # a result file names its model
    assert fresnel_families("lambert+ggx", m, fixed={"ggx.eta": 1.5}) == []
    assert fresnel_families("lambert+ggx", m, initial={"ggx.k": 1.0}) == []
    assert fresnel_families("lambert", fit.resolve_model("lambert")) == []
