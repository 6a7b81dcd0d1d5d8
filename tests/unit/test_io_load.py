"""brdf.io.load format detection and the ``brdf convert`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest

from brdf.cli import main
from brdf.errors import BRDFFileNotFoundError, BRDFFormatError
from brdf.io import detect_format, load
from brdf.io.merl import MERL_SHAPE, MERLMaterial, read_merl, write_merl
from brdf.io.rgl import RGLMaterial
from tests.unit.test_io_rgl import make_rgl


@pytest.fixture
def rgl(tmp_path):
    return make_rgl(tmp_path / "m.bsdf")


def test_detects_every_format(tmp_path, rgl):
    assert detect_format(rgl) == "rgl" and isinstance(load(rgl), RGLMaterial)
    merl = tmp_path / "a.binary"
    write_merl(merl, MERLMaterial(np.ones((3,) + MERL_SHAPE)))
    assert detect_format(merl) == "merl"
    scan = tmp_path / "s.txt"
    scan.write_text("# theta_i 10\n10 0 0.3\n")
    assert detect_format(scan) == "scan"
    from brdf.measure import Dataset
    from brdf.store import Axis, Table

    t = Table([Axis("theta_i", [0, 1.0]), Axis("theta_o", [0, 1.0]), Axis("phi_d", [0, 3.0])],
              np.ones((2, 2, 2)))
    t.save(tmp_path / "t.h5")
    assert detect_format(tmp_path / "t.h5") == "store"
    np.testing.assert_allclose(load(tmp_path / "t.h5").eval([0, 0, 1.0], [0, 0, 1.0]), 1.0)
    Dataset([[0, 0, 1.0]], [[0, 0, 1.0]], [0.3]).save(tmp_path / "d.h5")
    assert detect_format(tmp_path / "d.h5") == "measure"
    assert load(tmp_path / "d.h5").values[0] == 0.3


def test_unknown_and_missing(tmp_path):
    p = tmp_path / "x.dat"
    p.write_bytes(b"\x00\x01garbage")
    with pytest.raises(BRDFFormatError, match="unrecognised format"):
        load(p)
    q = tmp_path / "bad.binary"
    q.write_bytes(b"\x00" * 100)
    with pytest.raises(BRDFFormatError, match="dimensions"):
        load(q)
    with pytest.raises(BRDFFileNotFoundError):
        load(tmp_path / "nothing.bsdf")
    with pytest.raises(BRDFFormatError, match="format must be one of"):
        load(p, format="pdf")


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
def test_convert_rgl_to_store_and_merl(tmp_path, rgl, capsys):
    out = tmp_path / "t.h5"
    assert main(["convert", str(rgl), str(out), "--n-theta", "6", "--n-phi", "8", "--json",
                 "-q"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["kind"] == "RGLMaterial" and len(payload["written"]) == 1
    assert payload["resampling_error"]["n"] > 0
    from brdf.store import open as open_table

    rgb = open_table(tmp_path / "t.h5")  # one file: a channel axis R, G, B (linear sRGB)
    assert rgb.shape == (6, 6, 8, 3) and rgb.channels == ("R", "G", "B")
    assert rgb.colour_space == "sRGB"
    t = rgb.channel("G")
    assert t.shape == (6, 6, 8)
    mat = load(rgl)
    wi, wo = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(t.eval(wi, wo), mat.eval(wi, wo)[0, 1], rtol=1e-12)
    merl = tmp_path / "m.binary"
    assert main(["convert", str(rgl), str(merl), "-q"]) == 0
    assert "converted" in capsys.readouterr().out
    assert read_merl(merl).measured.mean() > 0.5


def test_convert_merl_scan_and_model(tmp_path, capsys):
    merl = tmp_path / "a.binary"
    write_merl(merl, MERLMaterial(np.full((3,) + MERL_SHAPE, 15.0)))
    assert main(["convert", str(merl), str(tmp_path / "a.h5")]) == 0
    assert "a.h5" in capsys.readouterr().out
    from brdf.store import open as open_table

    assert open_table(tmp_path / "a.h5").channels == ("R", "G", "B")
    scan = tmp_path / "s.txt"
    scan.write_text("# theta_i 10\n10 0 0.3\n20 0 0.2\n")
    assert main(["convert", str(scan), str(tmp_path / "s.h5")]) == 0
    model = tmp_path / "model.json"
    model.write_text(json.dumps({"type": "lambert", "albedo": 0.4}))
    assert main(["convert", str(model), str(tmp_path / "scene.xml")]) == 0
    assert 'type="diffuse"' in (tmp_path / "scene.xml").read_text()
    capsys.readouterr()
    assert main(["convert", str(scan), str(tmp_path / "s.png")]) == 1
    assert "OUT must end in" in capsys.readouterr().err


def test_convert_for_a_spectral_variant_writes_eta_k_as_spectra(tmp_path, capsys):
    """An RGB conductor: rgb eta/k for the RGB variants, spectra through the channel
    wavelengths for a spectral one; Mitsuba's own evaluation checks the export."""
    pytest.importorskip("mitsuba", reason="Mitsuba 3 (test extra) measures the export")
    spec = "ggx:alpha=0.3,eta=rgb(0.2,0.9,1.1),k=rgb(3.9,2.4,2.2)"
    rgb_xml, spec_xml = tmp_path / "rgb.xml", tmp_path / "spec.xml"
    assert main(["convert", spec, str(rgb_xml), "-q"]) == 0
    assert main(["convert", spec, str(spec_xml), "--variant", "scalar_spectral", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rep["checked_in"] == "scalar_spectral"
    assert rep["error_vs_mitsuba"]["median_rel"] < 5e-3  # the Smith term, as in RGB
    assert '<rgb name="eta"' in rgb_xml.read_text()
    assert '<spectrum name="eta"' in spec_xml.read_text()
    assert main(["convert", spec, str(tmp_path / "x.xml"), "--variant", "cycles"]) == 1
    assert "variant" in capsys.readouterr().err
