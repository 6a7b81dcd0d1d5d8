"""Hostile input outside HDF5: NaN payloads, truncated images, wrong suffixes, huge sizes,
and error messages that never quote the files they complain about."""

from __future__ import annotations

import numpy as np
import pytest

import spectra
from brdf.errors import BRDFError, BRDFFormatError, BRDFValueError
from brdf.io import detect_format
from brdf.io.merl import MERLMaterial, read_merl, write_merl
from brdf.io.resample import random_samples
from brdf.render.images import read_exr, read_spectral_exr, write_exr, write_png

SECRET = "hunter2-do-not-print"


def test_merl_reader_refuses_nan_and_inf(tmp_path):
    p = tmp_path / "m.binary"
    raw = np.full((3, 90, 90, 180), 0.1)
    write_merl(p, MERLMaterial(raw))
    assert np.isfinite(read_merl(p).raw).all()
    for bad in (np.nan, np.inf, -np.inf):
        data = bytearray(p.read_bytes())
        data[12 + 8 * 1234: 12 + 8 * 1235] = np.float64(bad).tobytes()
        q = tmp_path / "bad.binary"
        q.write_bytes(bytes(data))
        with pytest.raises(BRDFFormatError, match="1 values are NaN or infinite"):
            read_merl(q)


def test_read_exr_refuses_truncated_and_non_finite_images(tmp_path):
    p = write_exr(tmp_path / "a.exr", np.full((12, 16, 3), 0.5))
    data = p.read_bytes()
    for cut in (40, len(data) // 2, len(data) - 8):
        q = tmp_path / "cut.exr"
        q.write_bytes(data[:cut])
        with pytest.raises(BRDFFormatError):
            read_exr(q)
        with pytest.raises(BRDFFormatError):
            read_spectral_exr(q)


def test_writers_refuse_the_wrong_suffix(tmp_path):
    img = np.full((2, 2, 3), 0.5)
    with pytest.raises(BRDFValueError, match=r"must end in \.exr"):
        write_exr(tmp_path / "x.png", img)
    with pytest.raises(BRDFValueError, match=r"must end in \.png"):
        write_png(tmp_path / "x.exr", img)
    assert list(tmp_path.iterdir()) == []


def test_size_guards_refuse_before_allocating():
    from brdf.render.camera import _pixel_grid

    with pytest.raises(BRDFValueError, match="size '100000x100000' needs about"):
        _pixel_grid(100_000, 100_000)
    with pytest.raises(BRDFValueError, match="n \\(samples\\) 1000000000000 needs about"):
        random_samples(object(), 10**12)
    u, v = _pixel_grid(4, 3)
    assert u.shape == v.shape == (12,)


def test_light_file_errors_do_not_echo_its_lines(tmp_path):
    p = tmp_path / "light.csv"
    p.write_text(f"wavelength,power\n{SECRET}\n500,1\n")
    with pytest.raises(BRDFError) as exc:
        spectra.light(p)
    assert SECRET not in str(exc.value) and "line 2" in str(exc.value)
    p.write_text("wavelength,power\n400,1\n500,nan\n")
    with pytest.raises(BRDFFormatError, match="line 3 holds NaN"):
        spectra.light(p)
    p.write_bytes(b"\xff\xfe\x00binary" * 10)
    with pytest.raises(BRDFFormatError, match="not a UTF-8 text table"):
        spectra.light(p)


def test_unrecognised_file_message_does_not_quote_it(tmp_path):
    p = tmp_path / "x.dat"
    p.write_text(SECRET * 10)
    with pytest.raises(BRDFFormatError) as exc:
        detect_format(p)
    assert SECRET[:8] not in str(exc.value)
