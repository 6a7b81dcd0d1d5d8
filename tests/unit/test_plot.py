"""``brdf plot`` and brdf.plots: lobe plots and sphere renders with dE00 maps.

References: the in-plane samples against the model evaluated at directions built by
``brdf.geometry.spherical_to_direction`` (φo = π forward, 0 back); the dE00 map against
colour-science's ``delta_E(method="CIE 2000")`` computed from the two rendered linear
sRGB images with colour-science's own sRGB -> XYZ -> Lab; the RGB basis of a spectral
material against the RGB it was upsampled from (Mallett-Yuksel 2019 under D65).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdf import measure
from brdf.cli import main
from brdf.errors import BRDFValueError
from brdf.geometry import spherical_to_direction
from brdf.materials import Traits, load
from brdf.plots import basis_for, channel_values, compare_on_sphere, in_plane, plot
from brdf.render import DirectionalLight
from tests.conftest import random_hemisphere

D65_LIGHT = [DirectionalLight("D65", 1.0, (0.3, 0.2, 1.0))]


def _png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def test_in_plane_samples_are_the_model_in_the_plane_of_incidence():
    m = load("lambert:albedo=0.2+ggx:alpha=0.15,fresnel=none")
    th_i = np.radians([0.0, 40.0])
    data = in_plane([m], th_i, n_theta_o=31)
    t = data.theta_o
    for j, ti in enumerate(th_i):
        wi = spherical_to_direction(np.full(t.size, ti), np.zeros(t.size))
        wo = spherical_to_direction(np.abs(t), np.where(t > 0, np.pi, 0.0))
        np.testing.assert_allclose(data.values[0][j, :, 0], m.eval(wi, wo), rtol=1e-12)
    # the lobe of a smooth, Fresnel-free GGX peaks on the forward side near the mirror
    peak = np.degrees(t[np.argmax(data.values[0][1, :, 0])])
    assert 40.0 - 6.1 <= peak <= 40.0 + 6.1


def test_rgb_basis_of_a_spectral_material_is_its_d65_colour(shared_data):
    rgl = load(shared_data / "rgl" / "satin_rosaline_rgb.bsdf")

    class Upsampled:  # the RGB material seen as a spectral one (defined at every wavelength)
        traits = Traits(colour="spectral", lobes=("diffuse", "glossy"))

        def eval(self, wi, wo, wavelength=None, x=None, y=None):
            if wavelength is None:
                raise BRDFValueError("wavelength is required")
            return rgl.eval(wi, wo, wavelength=wavelength)

    rng = np.random.default_rng(2)
    wi, wo = random_hemisphere(rng, 50), random_hemisphere(rng, 50)
    keep = (wi[:, 2] > 0.1) & (wo[:, 2] > 0.1)
    wi, wo = wi[keep], wo[keep]
    basis = basis_for(rgl)
    assert basis.labels == ("R", "G", "B")
    native = rgl.eval(wi, wo)
    np.testing.assert_allclose(channel_values(rgl, wi, wo, basis), native, rtol=1e-12)
    back = channel_values(Upsampled(), wi, wo, basis)
    np.testing.assert_allclose(back, native, rtol=2e-3, atol=2e-3 * np.abs(native).max())
    # an RGB fit (the material of a fit to RGB data) draws its own channels
    from brdf.materials.adapters import FittedMaterial
    from brdf.models import create

    fit = FittedMaterial(create("lambert", albedo=[0.6, 0.3, 0.2]) + create(
        "ggx", alpha=0.2, fresnel="dielectric", eta=[1.6, 1.5, 1.4]), channels=("R", "G", "B"))
    np.testing.assert_allclose(channel_values(fit, wi, wo, basis), fit.eval(wi, wo), rtol=1e-12)
    # a grey material in an RGB plot: the same value on every channel, drawn once
    grey = load("lambert:albedo=0.5")
    data = in_plane([rgl, grey], [0.3], n_theta_o=5)
    assert data.grey == [False, True]
    np.testing.assert_allclose(data.values[1][0], 0.5 / np.pi)
    # a spectral reference gets bands; RGB is upsampled there
    bands = basis_for(Upsampled())
    assert bands.kind == "bands" and bands.bands == (450.0, 550.0, 650.0)
    np.testing.assert_allclose(channel_values(rgl, wi, wo, bands),
                               rgl.eval(wi, wo, wavelength=[450.0, 550.0, 650.0]))


def test_de00_of_a_material_against_itself_is_zero():
    m = load("lambert:albedo=0.4+ggx:alpha=0.2")
    cmp = compare_on_sphere([m, m], D65_LIGHT, width=24, height=24)
    assert cmp.mask.sum() > 300
    assert cmp.stats[0]["max"] == 0.0 and cmp.stats[0]["pixels"] == cmp.mask.sum()


def test_de00_map_matches_colour_science_on_the_rendered_images():
    import colour

    a = load("lambert:albedo=0.5")
    b = load("lambert:albedo=0.3+ggx:alpha=0.3")
    cmp = compare_on_sphere([a, b], D65_LIGHT, width=32, height=32)
    space = colour.RGB_COLOURSPACES["sRGB"]
    white_xy = space.whitepoint  # both renders are relative to a white diffuser under D65

    def lab(rgb):
        xyz = colour.RGB_to_XYZ(rgb[cmp.mask], space, apply_cctf_decoding=False)
        return colour.XYZ_to_Lab(xyz, white_xy)

    ref = colour.delta_E(lab(cmp.rgb[0]), lab(cmp.rgb[1]), method="CIE 2000")
    ours = cmp.de00[0][cmp.mask]
    assert np.nanmedian(ref) > 5  # the two materials do look different
    np.testing.assert_allclose(ours, ref, rtol=2e-3, atol=2e-3)
    s = cmp.stats[0]
    assert s["median"] == pytest.approx(np.median(ref), rel=2e-3)
    assert s["p95"] == pytest.approx(np.percentile(ref, 95), rel=2e-3)
    assert s["max"] == pytest.approx(ref.max(), rel=2e-3)
    assert np.all(np.isnan(cmp.de00[0][~cmp.mask]))


@pytest.mark.slow
def test_plot_writes_both_figures(tmp_path):
    out = plot(["lambert:albedo=0.5", "lambert:albedo=0.45"], tmp_path / "l.png",
               theta_i=np.radians([45.0]), spheres_path=tmp_path / "s.png", size=(16, 16))
    assert [p.rsplit("/", 1)[-1] for p in out["paths"]] == ["l.png", "s.png"]
    w, h = _png_size(tmp_path / "l.png")
    assert w > 400 and h > 400
    assert _png_size(tmp_path / "s.png")[0] > 300
    assert set(out["dE00"]) == {"lambert:albedo=0.45"}
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


@pytest.mark.slow
def test_cli_on_a_measured_rgb_file(tmp_path, shared_data, capsys):
    rgl = str(shared_data / "rgl" / "satin_rosaline_rgb.bsdf")
    code = main(["plot", rgl, "lambert:albedo=0.3+ggx:alpha=0.2", "-o",
                 str(tmp_path / "lobes.png"), "--theta-i", "0,60", "--size", "24x24",
                 "--light", "FL11", "--json"])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["theta_i_deg"] == [0.0, 60.0]
    assert payload["basis"] == "linear sRGB channels"
    assert payload["paths"][1].endswith("lobes_spheres.png")
    stats = payload["dE00"]["lambert:albedo=0.3+ggx:alpha=0.2"]
    assert 0 < stats["median"] <= stats["p95"] <= stats["max"]
    assert (tmp_path / "lobes.png").is_file() and (tmp_path / "lobes_spheres.png").is_file()


@pytest.mark.slow
def test_cli_summary_line_and_no_spheres(tmp_path, capsys):
    code = main(["plot", "lambert:albedo=0.5", "-o", str(tmp_path / "a.png"), "--no-spheres",
                 "--bands", "500,600", "--theta-i", "20"])
    assert code == 0
    line = capsys.readouterr().out.strip()
    assert line.count("\n") == 0 and "a.png" in line and "θi = 20 deg" in line
    assert not (tmp_path / "a_spheres.png").exists()


@pytest.mark.parametrize("argv, expected", [
    (["--theta-i", "0,90"], "--theta-i (degrees) must be incidence angles in [0, 90)"),
    (["--theta-i", "ten"], "--theta-i must be comma-separated numbers"),
    (["--bands", "-5"], "bands must be positive wavelengths in nm"),
    (["--light", "NOPE"], "NOPE"),
])
def test_cli_errors_are_one_line(tmp_path, capsys, argv, expected):
    code = main(["plot", "lambert:albedo=0.5", "-o", str(tmp_path / "a.png"), *argv])
    assert code == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and expected in err, err
    assert not (tmp_path / "a.png").exists()


def test_a_measurement_dataset_is_refused_with_loads_line(tmp_path, rng, capsys):
    wi, wo = random_hemisphere(rng, 5), random_hemisphere(rng, 5)
    ds = measure.Dataset(wi, wo, rng.random(5), np.full(5, 0.01))
    ds.save(tmp_path / "scan.h5")
    code = main(["plot", str(tmp_path / "scan.h5"), "-o", str(tmp_path / "a.png")])
    assert code == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "MEASURED: scan.h5 is a measurement dataset (data, not a material)" in err
    assert "brdf fit scan.h5" in err


def test_a_spectral_store_table_is_plotted_on_bands(tmp_path):
    from brdf.models import create
    from brdf.store import Axis

    th = np.linspace(0, 1.5, 4)  # a node at pi/2 would hold 0 (the horizon rule)
    axes = [Axis("theta_i", th), Axis("theta_o", th),
            Axis("phi_d", np.linspace(0, 2 * np.pi, 6, endpoint=False)),
            Axis("wavelength", [450.0, 650.0])]
    create("lambert", albedo=[0.2, 0.6]).tabulate(axes).save(tmp_path / "t.h5")
    table = load(str(tmp_path / "t.h5"))
    grey = load("lambert:albedo=0.4")
    data = in_plane([table, grey], np.radians([10.0, 50.0]), n_theta_o=7)
    assert data.basis.kind == "bands" and data.basis.bands == (450.0, 550.0, 650.0)
    # the table's bands exactly, linear between them; the grey model the same everywhere
    np.testing.assert_allclose(data.values[0], np.broadcast_to([0.2, 0.4, 0.6], (2, 7, 3))
                               / np.pi, rtol=1e-9)
    np.testing.assert_allclose(data.values[1], 0.4 / np.pi, rtol=1e-12)
    cmp = compare_on_sphere([table, grey], D65_LIGHT, width=16, height=16)
    assert cmp.stats[0]["median"] > 1  # reddish against grey


def test_axis_range_of_a_constant_power_of_ten_is_one_decade():
    from brdf.plots.lobes import _decade_range

    data = in_plane([load("lambert:albedo=0.5")], [0.2], n_theta_o=5)
    data.values[0][:] = 1.0  # f_r = 1 sr^-1 everywhere: the range must not collapse
    assert _decade_range(data) == (0.1, 1.0)
