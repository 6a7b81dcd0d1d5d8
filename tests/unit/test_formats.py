"""The format registry (brdf.formats): every format the toolkit writes or reads is detected
and opened through it, and the commands that open files agree with it."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from brdf import formats, io, materials
from brdf.errors import BRDFFormatError, BRDFValueError
from brdf.fit import FitResult
from brdf.fit.bayes import Posterior
from brdf.fit.texels.maps import TexelMaps
from brdf.io.merl import MERL_SHAPE, MERLMaterial, write_merl
from brdf.io.tensor_file import MAGIC
from brdf.measure import Dataset
from brdf.store import Axis, Table
from brdf.traits import Traits
from tests.conftest import random_hemisphere
from tests.unit.test_io_rgl import make_rgl

#: what each ``opens_to`` is, as a test of the object a reader returned
OPENED = {
    "material": lambda o: isinstance(getattr(o, "traits", None), Traits) and callable(o.eval),
    "data": lambda o: isinstance(o, Dataset),
    "table": lambda o: isinstance(o, Table),
    "fit": lambda o: isinstance(o, FitResult),
    "maps": lambda o: isinstance(o, TexelMaps),
    "chains": lambda o: isinstance(o, Posterior),
}


def _lambert_data(n=60, seed=3):
    rng = np.random.default_rng(seed)
    wi, wo = random_hemisphere(rng, n), random_hemisphere(rng, n)
    return wi, wo, np.full(n, 0.4 / np.pi)


def _write(name, tmp_path):
    """A small file of format ``name``, written by the toolkit's own writer."""
    if name == "rgl":
        return make_rgl(tmp_path / "m.bsdf")
    if name == "merl":
        path = tmp_path / "a.binary"
        write_merl(path, MERLMaterial(np.ones((3,) + MERL_SHAPE)))
        return path
    if name == "scan":
        path = tmp_path / "s.txt"
        path.write_text("# theta_i 10\n10 0 0.3\n20 0 0.2\n")
        return path
    if name == "store":
        path = tmp_path / "t.h5"
        Table(
            [Axis("theta_i", [0, 1.0]), Axis("theta_o", [0, 1.0]), Axis("phi_d", [0, 3.0])],
            np.ones((2, 2, 2)),
        ).save(path)
        return path
    wi, wo, f = _lambert_data()
    if name == "measure":
        path = tmp_path / "d.h5"
        Dataset(wi, wo, f).save(path)
        return path
    if name == "fit":
        from brdf.fit import fit

        path = tmp_path / "fit.h5"
        fit("lambert", {"wi": wi, "wo": wo, "values": f}).save(path)
        return path
    if name == "maps":
        from brdf.fit.texels import fit_texels

        from .test_texels_helpers import sv_file

        path = tmp_path / "maps.h5"
        fit_texels(
            "blinn_phong",
            sv_file(tmp_path / "sv.h5"),
            path,
            block=4,
            scheduler="synchronous",
            progress=False,
        )
        return path
    if name == "chains":
        from brdf.fit import sample

        path = tmp_path / "chains.h5"
        sig = np.full(f.shape, 1e-3)
        sample(
            "lambert",
            {"wi": wi, "wo": wo, "values": f, "sigma": sig},
            max_steps=100,
            progress=False,
        ).save(path)
        return path
    raise AssertionError(f"no writer for {name!r} in this test: add one beside the entry")


def test_entries_are_complete_and_readers_resolve():
    assert tuple(formats.FORMATS) == io.FORMATS
    for name, f in formats.FORMATS.items():
        assert f.name == name and f.opens_to in formats.OPENS_TO and f.description
        assert f.magic or f.hdf5_kind or f.suffixes or f.text_header, name
        module, _, attr = f.reader.partition(":")
        assert callable(formats.reader(name)), f.reader
        assert importlib.import_module(module) is not None and attr
    hdf5 = [f.hdf5_kind for f in formats.FORMATS.values() if f.hdf5]
    assert len(hdf5) == len(set(hdf5))  # one format per root `format` kind
    from brdf import _hdf5

    assert set(hdf5) == set(_hdf5.KINDS)  # every toolkit HDF5 kind is a format


def test_magic_bytes_are_the_writers():
    """The registry spells the magic bytes itself (it may not import brdf.io): they must be
    the bytes the writers write."""
    assert formats.FORMATS["rgl"].magic == MAGIC
    assert formats.FORMATS["merl"].magic == np.asarray(MERL_SHAPE, "<i4").tobytes()


@pytest.mark.slow  # the fit, texel and chain files take 5-20 s to make (numba compiles)
@pytest.mark.parametrize("name", list(formats.FORMATS))
def test_every_format_is_detected_and_opened(name, tmp_path):
    path = _write(name, tmp_path)
    assert formats.detect(path) == name == io.detect_format(path)
    f = formats.FORMATS[name]
    obj = formats.open_file(path)
    assert OPENED[f.opens_to](obj), (name, type(obj))
    assert type(io.load(path)) is type(obj)
    if f.opens_to in ("material", "table", "fit", "maps"):  # a material names each of these
        assert isinstance(materials.load(path).traits, Traits)
    else:
        with pytest.raises(BRDFValueError, match="not a material|data, not a material"):
            materials.load(path)


@pytest.mark.parametrize("name", ["rgl", "merl", "scan", "store", "measure"])
def test_quick_formats_are_detected_and_opened(name, tmp_path):
    path = _write(name, tmp_path)
    assert formats.detect(path) == name
    assert OPENED[formats.FORMATS[name].opens_to](formats.open_file(path, name))


def test_unknown_file_gets_one_error_listing_the_formats(tmp_path):
    p = tmp_path / "x.dat"
    p.write_bytes(b"\x00\x01garbage")
    with pytest.raises(BRDFFormatError, match="unrecognised format") as exc:
        formats.detect(p)
    msg = str(exc.value)
    assert all(f"{n}: " in msg for n in formats.FORMATS) and "\n" not in msg
    with pytest.raises(BRDFFormatError, match="format must be one of"):
        formats.open_file(p, "pdf")


def test_adding_a_format_is_one_entry(tmp_path, monkeypatch):
    """A new entry is detected by its magic bytes and opened by the reader it names."""
    entry = formats.Format("npy", "NumPy array", "data", "numpy:load", magic=b"\x93NUMPY")
    monkeypatch.setitem(formats.FORMATS, "npy", entry)
    p = tmp_path / "a.npy"
    np.save(p, np.arange(3.0))
    assert formats.detect(p) == "npy"
    np.testing.assert_array_equal(formats.open_file(p), [0.0, 1.0, 2.0])
