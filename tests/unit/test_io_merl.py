"""MERL .binary: byte layout, the reference look-up, exact round trips, bad files."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from brdf.errors import BRDFFileNotFoundError, BRDFFormatError, BRDFValueError
from brdf.io import detect_format, load
from brdf.io.merl import (
    MERL_SCALES,
    MERL_SHAPE,
    MERLMaterial,
    merl_from_material,
    read_merl,
    write_merl,
)
from tests.conftest import random_hemisphere

N = 90 * 90 * 180


@pytest.fixture(scope="module")
def raw():
    rng = np.random.default_rng(7)
    r = rng.gamma(2.0, 50.0, size=(3,) + MERL_SHAPE)
    r[:, 80:, 85:, :] = -1.0  # an unmeasured block, as in the real files
    return r


@pytest.fixture(scope="module")
def merl_file(tmp_path_factory, raw):
    # Written byte by byte from the format description (not with write_merl).
    p = tmp_path_factory.mktemp("merl") / "m.binary"
    p.write_bytes(struct.pack("<3i", 90, 90, 180) + raw.astype("<f8").tobytes())
    return p


# The reference reader (Matusik et al., BRDFRead.cpp), transcribed scalar-wise.
def _rotate(v, axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    d = sum(a * b for a, b in zip(axis, v, strict=True))
    cross = (axis[1] * v[2] - axis[2] * v[1], axis[2] * v[0] - axis[0] * v[2],
             axis[0] * v[1] - axis[1] * v[0])
    return tuple(v[k] * c + axis[k] * d * (1 - c) + cross[k] * s for k in range(3))


def reference_lookup(raw, wi, wo):
    h = [a + b for a, b in zip(wi, wo, strict=True)]
    n = math.sqrt(sum(x * x for x in h))
    h = [x / n for x in h]
    theta_h, phi_h = math.acos(h[2]), math.atan2(h[1], h[0])
    tmp = _rotate(wi, (0, 0, 1), -phi_h)
    d = _rotate(tmp, (0, 1, 0), -theta_h)
    theta_d, phi_d = math.acos(max(-1.0, min(1.0, d[2]))), math.atan2(d[1], d[0])
    ih = 0 if theta_h <= 0 else min(89, max(0, int(math.sqrt(theta_h / (math.pi / 2) * 90 * 90))))
    idd = min(89, max(0, int(theta_d / (math.pi / 2) * 90)))
    if phi_d < 0:
        phi_d += math.pi
    ip = min(179, max(0, int(phi_d / math.pi * 180)))
    ind = ip + idd * 180 + ih * 180 * 90
    flat = raw.reshape(3, -1)
    return [flat[0, ind] * (1.0 / 1500.0), flat[1, ind] * (1.15 / 1500.0),
            flat[2, ind] * (1.66 / 1500.0)]


def test_reads_hand_built_file(merl_file, raw):
    m = read_merl(merl_file)
    np.testing.assert_array_equal(m.raw, raw)
    assert m.values.shape == (90, 90, 180, 3)
    np.testing.assert_array_equal(m.values[..., 1], raw[1] * (1.15 / 1500.0))
    assert m.measured[85, 88, 3] == False and m.measured[0, 0, 0]  # noqa: E712
    assert 0 < m.unmeasured_fraction < 0.01
    assert detect_format(merl_file) == "merl" and isinstance(load(merl_file), MERLMaterial)


def test_eval_matches_reference_lookup(merl_file, raw):
    m = read_merl(merl_file)
    rng = np.random.default_rng(11)
    wi, wo = random_hemisphere(rng, 400), random_hemisphere(rng, 400)
    mine = m.eval(wi, wo)
    ref = np.array([reference_lookup(raw, tuple(a), tuple(b)) for a, b in zip(wi, wo, strict=True)])
    same = np.all(mine == ref, axis=1)
    assert same.mean() >= 0.99, f"{(~same).sum()} of 400 pairs differ"  # cell-boundary ties
    assert np.all(m.eval([0, 0, -1.0], [0, 0, 1.0]) == 0)
    from brdf.materials.rgb import basis  # RGB asked at wavelengths: upsampled spectra

    np.testing.assert_allclose(m.eval(wi[:1], wo[:1], [550.0]),
                               m.eval(wi[:1], wo[:1]) @ basis([550.0]))
    with pytest.raises(BRDFValueError, match="same number of directions"):
        m.eval(wi[:3], wo[:2])
    np.testing.assert_array_equal(m.measured_at(wi[:5], wo[:5]), np.all(ref[:5] >= 0, axis=1))


def test_byte_exact_round_trip(merl_file, tmp_path):
    out = tmp_path / "copy.binary"
    write_merl(out, read_merl(merl_file))
    assert out.read_bytes() == merl_file.read_bytes()


def test_table_round_trip_is_exact(merl_file, tmp_path, raw):
    m = read_merl(merl_file)
    tables = m.to_table()
    t = tables.channel("R")
    assert t.names == ("theta_h", "theta_d", "phi_d") and t.axes[2].periodic
    assert t.shape == (90, 90, 360)
    np.testing.assert_array_equal(t.values[..., :180], t.values[..., 180:])
    out = tmp_path / "from_table.binary"
    write_merl(out, tables)
    back = read_merl(out).to_table()
    for c in "RGB":
        np.testing.assert_array_equal(back.channel(c).values, tables.channel(c).values)
    # f_r values are exact; the stored numbers may move by one ulp where x -> x * scale is
    # not injective in float64 (several x give the same f_r)
    again = read_merl(out).raw
    np.testing.assert_allclose(again, raw, rtol=3e-16, atol=0)
    # table eval at a cell start agrees with the nearest-cell look-up
    from brdf.geometry import half_diff_to_directions

    th, td, pd = (a.values for a in t.axes)
    wi, wo = half_diff_to_directions(th[40], 0.3, td[20] + 1e-9, pd[33] + 1e-9)
    np.testing.assert_allclose(tables.eval(wi, wo), m.eval(wi, wo)[0], rtol=1e-6)


def test_unmeasured_zero_and_bad_option(merl_file):
    m = read_merl(merl_file)
    z = m.to_table(unmeasured="zero")
    assert np.all(np.asarray(z.channel("B").values) >= 0)
    assert np.asarray(m.to_table().channel("B").values).min() < 0
    with pytest.raises(BRDFValueError, match="unmeasured"):
        m.to_table(unmeasured="drop")


def test_from_values_exact():
    rng = np.random.default_rng(1)
    raw = rng.random((3,) + MERL_SHAPE) * 1000
    vals = np.moveaxis(raw, 0, -1) * MERL_SCALES
    again = MERLMaterial.from_values(vals)
    np.testing.assert_array_equal(again.values, vals)
    with pytest.raises(BRDFValueError, match="shape"):
        MERLMaterial.from_values(np.zeros((90, 90, 90, 3)))


@pytest.mark.parametrize("kind", ["truncated", "extra", "dims", "short"])
def test_wrong_files_rejected(tmp_path, merl_file, kind):
    data = merl_file.read_bytes()
    bad = tmp_path / f"{kind}.binary"
    if kind == "truncated":
        bad.write_bytes(data[:-8])
        match = "bytes"
    elif kind == "extra":
        bad.write_bytes(data + b"\0")
        match = "bytes"
    elif kind == "dims":  # a lying header asking for 2^31 cells: rejected before reading
        bad.write_bytes(struct.pack("<3i", 2**31 - 1, 90, 180) + data[12:])
        match = "dimensions"
    else:
        bad.write_bytes(data[:7])
        match = "too short"
    with pytest.raises(BRDFFormatError, match=match):
        read_merl(bad)
    with pytest.raises(BRDFFileNotFoundError):
        read_merl(tmp_path / "none.binary")


def test_writer_rejects_nan_and_is_atomic(tmp_path, raw):
    out = tmp_path / "n.binary"
    write_merl(out, MERLMaterial(raw))
    before = out.stat().st_size
    bad = raw.copy()
    bad[0, 0, 0, 0] = np.nan
    with pytest.raises(BRDFValueError, match="NaN"):
        write_merl(out, MERLMaterial(bad))
    assert out.stat().st_size == before and len(list(tmp_path.iterdir())) == 1


def test_merl_from_material_samples_cell_centres():
    class Grey:
        wavelengths = None

        def eval(self, wi, wo):
            # f_r = cos θi (a simple, direction-dependent function), negative never
            return np.repeat(wi[:, 2:3], 3, axis=1) * np.array([1.0, -1.0, 2.0])

    m = merl_from_material(Grey(), progress=False)
    th = ((np.arange(90) + 0.5) / 90) ** 2 * np.pi / 2
    td = (np.arange(90) + 0.5) * np.pi / 180
    pd = (np.arange(180) + 0.5) * np.pi / 180
    from brdf.geometry import half_diff_to_directions

    wi, wo = half_diff_to_directions(th[10], 0.0, td[30], pd[50])
    np.testing.assert_allclose(m.values[10, 30, 50], [wi[2], 0.0, 2 * wi[2]], rtol=1e-12)
    # grazing cells (θh + θd > π/2 in the incidence plane) are unmeasured, as in MERL
    assert not m.measured[89, 89, 0] and m.measured[0, 0, 0]
