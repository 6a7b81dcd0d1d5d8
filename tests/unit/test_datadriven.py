"""The data-driven microfacet model (Dupuy 2015) and the bivariate table (Romeiro 2008).

Independent references: the closed-form GGX and Beckmann NDFs and Smith Λ (Heitz 2014,
eqs. 72 and 80, transcribed here, not imported), the toolkit's compiled GGX / Beckmann
models as the truth of a synthetic campaign, and a direct re-computation of the
bivariate reduction's error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from brdf import geometry as geo
from brdf import measure, models
from brdf.cli import main
from brdf.errors import BRDFKeyError, BRDFValueError
from brdf.fit import load_result
from brdf.fit.tabulated import fit_tabulated
from brdf.models.ndf_tabulated import TabulatedNDF, default_nodes, ndf_from_retroreflection
from brdf.store import Axis, Table
from brdf.store.bivariate import bivariate_from_samples, reduce_bivariate
from brdf.store.reduce import DEFINITION

ERF = np.vectorize(math.erf)


def ggx_d(t, a):
    c, t2 = np.cos(t), np.tan(t) ** 2
    return 1.0 / (np.pi * a * a * c ** 4 * (1.0 + t2 / (a * a)) ** 2)


def ggx_lambda(t, a):
    return 0.5 * (-1.0 + np.sqrt(1.0 + a * a * np.tan(t) ** 2))


def beckmann_d(t, a):
    c, t2 = np.cos(t), np.tan(t) ** 2
    return np.exp(-t2 / (a * a)) / (np.pi * a * a * c ** 4)


def beckmann_lambda(t, a):
    nu = 1.0 / (a * np.tan(t))
    return 0.5 * (ERF(nu) - 1.0) + np.exp(-nu * nu) / (2.0 * nu * np.sqrt(np.pi))


@pytest.mark.parametrize("alpha", [0.05, 0.2, 0.5])
def test_sigma_matches_ggx_projected_area(alpha):
    """σ(θ) = cos θ (1 + Λ(θ)) for GGX; the tabulated NDF integrates to 1."""
    nodes = default_nodes(128)
    ndf = TabulatedNDF(nodes, ggx_d(nodes, alpha))
    assert ndf.normalisation()[0] == pytest.approx(1.0, abs=1e-12)
    th = np.linspace(0.01, 1.50, 200)
    want = np.cos(th) * (1.0 + ggx_lambda(th, alpha))
    np.testing.assert_allclose(ndf.sigma(th)[:, 0], want, rtol=1e-3)
    np.testing.assert_allclose(ndf.g1(th)[:, 0], 1.0 / (1.0 + ggx_lambda(th, alpha)), rtol=1e-3)


def test_sigma_matches_beckmann_projected_area():
    nodes = default_nodes(128)
    ndf = TabulatedNDF(nodes, beckmann_d(np.minimum(nodes, 1.5), 0.3))
    th = np.linspace(0.05, 1.45, 100)
    want = np.cos(th) * (1.0 + beckmann_lambda(th, 0.3))
    np.testing.assert_allclose(ndf.smith_lambda(th)[:, 0] + 1.0, want / np.cos(th), rtol=2e-3)


def test_vndf_integrates_to_one():
    nodes = default_nodes(96)
    ndf = TabulatedNDF(nodes, ggx_d(nodes, 0.3))
    w = geo.spherical_to_direction(0.7, 0.0)
    # midpoint rule over the hemisphere of m
    t = (np.arange(400) + 0.5) * (np.pi / 2) / 400
    p = (np.arange(200) + 0.5) * 2 * np.pi / 200
    tt, pp = np.meshgrid(t, p, indexing="ij")
    m = geo.spherical_to_direction(tt.ravel(), pp.ravel())
    dw = np.sin(tt.ravel()) * (np.pi / 2 / 400) * (2 * np.pi / 200)
    assert float(np.sum(ndf.vndf(w, m)[:, 0] * dw)) == pytest.approx(1.0, abs=3e-3)


@pytest.mark.parametrize("shadowing", ["correlated", "separable", "retro"])
def test_power_iteration_recovers_ggx(shadowing):
    a = 0.3
    nodes = default_nodes(128)
    lam = ggx_lambda(nodes, a)
    g = {"correlated": 1 / (1 + 2 * lam), "separable": 1 / (1 + lam) ** 2,
         "retro": 1 / (1 + lam)}[shadowing]
    with np.errstate(divide="ignore", invalid="ignore"):
        fr = 0.9 * ggx_d(nodes, a) * g / (4 * np.cos(nodes) ** 2)
    theta_max = nodes[-2]
    fr[-1] = fr[-2]
    ndf, info = ndf_from_retroreflection(nodes, fr, shadowing=shadowing, theta_max=theta_max)
    assert info["converged"] and info["iterations"] < 60
    th = np.linspace(0, np.radians(80), 100)
    np.testing.assert_allclose(ndf.d(th)[:, 0], ggx_d(th, a), rtol=1e-2)
    assert 4 * info["f0_over_4"][0] == pytest.approx(0.9, rel=1e-2)


def _campaign(truth, tmp_path):
    """A campaign that samples the retro-reflection (1° steps) and the lobe (5° grid)."""
    th = np.radians(np.arange(0.0, 81.0, 1.0))
    w = geo.spherical_to_direction(th, np.zeros_like(th))
    ti = np.radians(np.arange(0.0, 81.0, 5.0))
    po = np.radians(np.arange(0.0, 181.0, 30.0))
    a, b, c = (x.ravel() for x in np.meshgrid(ti, ti, po, indexing="ij"))
    wi = np.concatenate((w, geo.spherical_to_direction(a, np.zeros_like(a))))
    wo = np.concatenate((w, geo.spherical_to_direction(b, c)))
    y = truth.eval(wi, wo)
    path = tmp_path / "campaign.h5"
    measure.Dataset(wi, wo, y, np.zeros_like(y),
                    provenance={"source": truth.to_dict()}).save(path)
    return path, wi, wo, y


@pytest.mark.parametrize("name,d_true,lam_true", [("ggx", ggx_d, ggx_lambda),
                                                   ("beckmann", beckmann_d, beckmann_lambda)])
def test_campaign_recovers_ndf_and_values(name, d_true, lam_true, tmp_path):
    alpha = 0.3
    truth = models.create(name, alpha=alpha)
    path, wi, wo, y = _campaign(truth, tmp_path)
    r = fit_tabulated("datadriven", path)
    mat = r.material
    # the NDF where the retro-reflection carries signal (f_r > 1e-3 of its peak)
    th = np.radians(np.arange(0.0, 80.5, 0.5))
    w = geo.spherical_to_direction(th, np.zeros_like(th))
    fr = truth.eval(w, w)
    sampled = fr > 1e-3 * fr.max()
    np.testing.assert_allclose(mat.ndf.d(th[sampled])[:, 0], d_true(th[sampled], alpha),
                               rtol=1e-2)
    # the projected area of the recovered NDF: cos θ (1 + Λ) of the truth
    ts = np.radians(np.arange(1.0, 80.5, 0.5))
    np.testing.assert_allclose(mat.ndf.sigma(ts)[:, 0], np.cos(ts) * (1 + lam_true(ts, alpha)),
                               rtol=1e-2)
    keep = y > 1e-3 * y.max()
    np.testing.assert_allclose(mat.eval(wi[keep], wo[keep]), y[keep], rtol=1e-2)
    # a pure microfacet truth keeps no diffuse term worth the name
    assert np.max(mat.diffuse) / np.pi < 1e-4 * y.max()


@pytest.mark.slow
@pytest.mark.parametrize("name,d_true,alpha", [("ggx", ggx_d, 0.1), ("beckmann", beckmann_d, 0.3)])
def test_goniometer_campaign(name, d_true, alpha, tmp_path):
    """`brdf generate` cannot measure wi = wo (its detector hides the source within 6°):
    the near-retro pairs, carried to the retro-reflection, still give D and f_r to 1 %."""
    out = tmp_path / "campaign.h5"
    assert main(["generate", "--model", name, "--param", f"alpha={alpha}", "--plan", "grid",
                 "--plan-param", "theta_i=0:80:2", "--plan-param", "theta_o=0:80:2",
                 "--plan-param", "phi_o=0,180", "--wavelengths", "none", "--ideal",
                 "--noise", "none", "--seed", "0", "-o", str(out), "-q"]) == 0
    r = fit_tabulated("datadriven", out)
    assert r.info["retro_corrected"]
    truth = models.create(name, alpha=alpha)
    th = np.radians(np.arange(0.0, 76.5, 0.5))  # the half vectors of the near-retro pairs
    w = geo.spherical_to_direction(th, np.zeros_like(th))
    fr = truth.eval(w, w)
    s = fr > 1e-3 * fr.max()
    np.testing.assert_allclose(r.material.ndf.d(th[s])[:, 0], d_true(th[s], alpha), rtol=1e-2)
    d = measure.open(out)
    wi, wo, y = np.asarray(d.wi), np.asarray(d.wo), np.asarray(d.values).reshape(-1)
    keep = y > 1e-3 * y.max()
    np.testing.assert_allclose(r.material.eval(wi[keep], wo[keep]), y[keep], rtol=1e-2)


def test_lambert_plus_ggx_values(tmp_path):
    truth = models.create("lambert", albedo=0.3) + models.create("ggx", alpha=0.2)
    path, wi, wo, y = _campaign(truth, tmp_path)
    mat = fit_tabulated("datadriven", path).material
    rel = np.abs(mat.eval(wi, wo) / y - 1)
    assert np.median(rel) < 0.01 and np.percentile(rel, 95) < 0.05
    # the diffuse level where θd is small (beyond, F and ρ trade against each other)
    near = mat.fresnel_nodes <= np.radians(30.0)
    np.testing.assert_allclose(mat.diffuse[near, 0], 0.3, rtol=0.1)


def test_save_load_round_trip(tmp_path):
    truth = models.create("ggx", alpha=0.2)
    path, wi, wo, _ = _campaign(truth, tmp_path)
    out = tmp_path / "fit.h5"
    for spec in ("datadriven", "bivariate"):
        r = fit_tabulated(spec, path)
        r.save(out)
        back = load_result(out, spec)
        assert back.kind == spec and back.material.traits == r.material.traits
        np.testing.assert_allclose(back.eval(wi, wo), r.eval(wi, wo), rtol=1e-12, atol=1e-300)
        assert back.metrics["rmse"] == pytest.approx(r.metrics["rmse"], rel=1e-12)


def test_cli_fit_render_plot(tmp_path, capsys):
    truth = models.create("lambert", albedo=0.3) + models.create("ggx", alpha=0.2)
    path, *_ = _campaign(truth, tmp_path)
    out = tmp_path / "fit.h5"
    assert main(["fit", str(path), "--model", "datadriven", "-o", str(out), "-q"]) == 0
    assert "datadriven" in capsys.readouterr().out
    assert main(["render", "--material", str(out), "--light", "D65", "--size", "16x16",
                 "-o", str(tmp_path / "r.exr"), "-q"]) == 0
    assert main(["plot", str(out), "-o", str(tmp_path / "p.png"), "--no-spheres",
                 "-q"]) == 0
    assert (tmp_path / "p.png").stat().st_size > 0


def test_bad_input(tmp_path):
    truth = models.create("ggx", alpha=0.2)
    rng = np.random.default_rng(0)
    wi = geo.spherical_to_direction(rng.uniform(0, 1.2, 50), np.zeros(50))
    wo = geo.spherical_to_direction(rng.uniform(0, 1.2, 50), np.full(50, np.pi))
    data = {"wi": wi, "wo": wo, "values": truth.eval(wi, wo)}
    with pytest.raises(BRDFValueError, match="retro-reflection"):
        fit_tabulated("datadriven", data)
    with pytest.raises(BRDFValueError, match="empty"):
        fit_tabulated("datadriven", {"wi": np.zeros((0, 3)), "wo": np.zeros((0, 3)),
                                     "values": np.zeros(0)})
    with pytest.raises(BRDFValueError, match="unknown option"):
        fit_tabulated("datadriven:alpha=0.1", data)
    with pytest.raises(BRDFKeyError, match="tabulated model"):
        models.create("datadriven")
    with pytest.raises(BRDFValueError, match="retro-reflection f_r"):
        ndf_from_retroreflection(default_nodes(16), np.zeros(16))


def test_bivariate_reduction_error_report():
    """Lambert is exactly bivariate (error 0); lambert+ggx's error is re-computed directly."""
    th = np.radians(np.linspace(0, 85, 12))
    pd = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    axes = [Axis("theta_i", th), Axis("theta_o", th), Axis("phi_d", pd)]
    flat = models.create("lambert", albedo=0.4).tabulate(axes)
    _, rep = reduce_bivariate(flat, 32, 32)
    assert rep["max_rel_error"] < 1e-12 and rep["kinds"] == ["bivariate"]
    assert rep["definition"] == DEFINITION and rep["shape_after"] == [32, 32, 1]
    truth = models.create("lambert", albedo=0.3) + models.create("ggx", alpha=0.3)
    table = truth.tabulate(axes)
    red, rep = reduce_bivariate(table, 64, 64)
    a, b, c = (x.ravel() for x in np.meshgrid(th, th, pd, indexing="ij"))
    wi, wo = geo.isotropic_to_directions(a, b, c)
    ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    f = np.asarray(table.values).reshape(-1)[ok]
    r = red.eval(wi[ok], wo[ok])
    assert rep["max_rel_error"] == pytest.approx(np.max(np.abs(r - f)) / np.max(np.abs(f)),
                                                 rel=1e-9)
    assert rep["rms_rel_error"] == pytest.approx(
        np.sqrt(np.sum((r - f) ** 2) / np.sum(f ** 2)), rel=1e-9)
    assert 0 < rep["max_rel_error"] < 0.5


def test_bivariate_from_samples_median():
    """Each node holds the median of its samples (three values per node here)."""
    th = np.array([0.0, 0.3])
    wi, wo = geo.half_diff_to_directions(np.repeat(th, 3), np.zeros(6), np.full(6, 0.2),
                                         np.tile([0.3, 1.0, 2.0], 2))
    vals = np.array([1.0, 5.0, 2.0, 7.0, 3.0, 4.0])
    t = bivariate_from_samples(wi, wo, vals, None, 2, 2)
    assert isinstance(t, Table) and t.shape == (2, 2, 1)
    # theta_h nodes are 0 and pi/2: both theta_h samples bin to node 0 -> median of six
    assert float(t.values[0, 0, 0]) == pytest.approx(np.median(vals))


@pytest.mark.slow
@pytest.mark.parametrize("model,bound", [("datadriven", 3.0), ("bivariate", 1.0)])
def test_shared_satin_colour(model, bound, shared_data, tmp_path, capsys):
    """The render of each fit against the satin file's: dE00 median under D65 (lambert+ggx:
    5.6 measured, docs/models.md) below ``bound``."""
    path = shared_data / "rgl" / "satin_rosaline_rgb.bsdf"
    out = tmp_path / "fit.h5"
    assert main(["fit", str(path), "--model", model, "-o", str(out), "-q"]) == 0
    capsys.readouterr()
    assert main(["render", "--material", str(out), "--reference", str(path), "--light",
                 "D65:1:1,1,2", "--size", "64x64", "--no-compare", "-o",
                 str(tmp_path / "r.exr"), "--json", "-q"]) == 0
    import json

    de = json.loads(capsys.readouterr().out)["dE00_vs_reference"]
    assert de["median"] < bound


def test_from_store_table_and_spectral_campaign(tmp_path):
    """A store table is a material source (the bivariate fit reports its reduction error);
    a spectral campaign gets one NDF, F and ρ per band."""
    th = np.radians(np.linspace(0, 85, 18))
    pd = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    truth = models.create("lambert", albedo=0.3) + models.create("ggx", alpha=0.3)
    table = truth.tabulate([Axis("theta_i", th), Axis("theta_o", th), Axis("phi_d", pd)])
    b = fit_tabulated("bivariate", table)
    assert b.info["reduction"]["kinds"] == ["bivariate"]
    assert b.info["reduction"]["max_rel_error"] < 0.5
    d = fit_tabulated("datadriven", table)
    assert d.metrics["rel_error_median"] < 0.05  # against the table's interpolated values
    wl = np.array([450.0, 550.0, 650.0])
    spec = models.create("ggx", alpha=0.2, eta=[1.2, 0.9, 0.3], k=[2.0, 3.0, 4.0])
    th1 = np.radians(np.arange(0.0, 81.0, 1.0))
    w = geo.spherical_to_direction(th1, np.zeros_like(th1))
    ti = np.radians(np.arange(0.0, 81.0, 5.0))
    a, bb, c = (x.ravel() for x in np.meshgrid(ti, ti, np.radians([0.0, 90.0, 180.0]),
                                               indexing="ij"))
    wi = np.concatenate((w, geo.spherical_to_direction(a, np.zeros_like(a))))
    wo = np.concatenate((w, geo.spherical_to_direction(bb, c)))
    y = spec.eval(wi, wo, wl)
    r = fit_tabulated("datadriven", {"wi": wi, "wo": wo, "values": y, "wavelengths": wl})
    assert r.material.traits.is_spectral and r.material.ndf.n_channels == 3
    keep = y > 1e-3 * y.max()
    np.testing.assert_allclose(r.material.eval(wi, wo)[keep], y[keep], rtol=1e-2)


@pytest.mark.parametrize("name", ["satin_rosaline_rgb", "paper_white_rgb"])
def test_sigma_matches_rgl_files(name, shared_data):
    """The RGL files carry an NDF and its projected area σ computed by Dupuy & Jakob's
    pipeline (on θ = (π/2) u², the nodes of :func:`default_nodes`): the σ this module
    computes from the file's NDF matches the file's σ to 3e-4 (measured 1.3e-4, 1.7e-4)."""
    from brdf import io

    m = io.load(shared_data / "rgl" / f"{name}.bsdf")
    ndf = np.asarray(m.fields["ndf"], float)[0]
    sigma = np.asarray(m.fields["sigma"], float)[0]
    nodes = default_nodes(ndf.size)
    mine = TabulatedNDF(nodes, ndf).sigma(nodes)[:, 0]
    np.testing.assert_allclose(mine, sigma, rtol=3e-4)
