"""HDF5 format: round trip, self-description (read back with raw h5py), lazy reads, bad files."""

from __future__ import annotations

import io
import os

import h5py
import numpy as np
import pytest

import brdf
import brdf.store as bs
from brdf.errors import BRDFFileNotFoundError, BRDFFormatError, BRDFTypeError
from brdf.store import Axis, Table, from_function

from .test_store_support import directions, full_axes, iso_axes, iso_f


def _assert_interpolations_agree(lazy, full, table):
    """The lazy path (numpy weights + gather of a slab) against the in-memory one (the fused
    compiled pass): the same multilinear form in another order. Each corner weight is a
    product of d factors (d roundings) and the 2^d positive terms sum with at most 2^d
    roundings: |difference| <= 2 (d + 2^d) ulp of the cell's largest value."""
    d = len(table.axes)  # a wavelength axis counted too: an upper bound
    eps = np.finfo(np.asarray(full).dtype).eps
    atol = 2 * (d + 2**d) * eps * float(np.max(np.abs(table.values)))
    np.testing.assert_allclose(lazy, full, rtol=0, atol=atol)


def _table(rng, shape=(5, 6, 16, 4)):
    axes = iso_axes(shape[0], shape[2], np.linspace(400, 700, shape[3]))
    axes[1] = Axis("theta_o", np.linspace(0, np.pi / 2, shape[1]))
    return Table(axes, rng.random(shape), provenance={"source": "unit test", "seed": 7})


def test_round_trip_and_schema(tmp_path, rng):
    t = _table(rng)
    path = tmp_path / "t.h5"
    t.save(path)
    with h5py.File(path, "r") as f:  # the file describes itself, read without the toolkit
        assert f.attrs["schema_version"] == 1 and np.issubdtype(
            f.attrs["schema_version"].dtype, np.integer
        )
        assert f.attrs["format"] == "brdf-toolkit/store"
        assert f.attrs["quantity"] == "brdf"
        ds = f["values"]
        assert ds.compression == "gzip" and ds.shuffle and ds.chunks is not None
        for k, name in enumerate(("theta_i", "theta_o", "phi_d", "wavelength")):
            scale = ds.dims[k][0]
            assert ds.dims[k].label == name and scale.is_scale
            np.testing.assert_array_equal(scale[()], t.axes[k].values)
            assert scale.attrs["units"] == t.axes[k].units
            assert bool(scale.attrs["periodic"]) == t.axes[k].periodic
        assert dict(f["symmetry"].attrs) == {k: v for k, v in t.symmetry.items()}
        prov = f["provenance"].attrs
        assert prov["creator"] == "brdf-toolkit" and prov["version"] == brdf.__version__
        assert prov["source"] == "unit test"
    with bs.open(path) as back:
        assert back.is_lazy and back.axes == t.axes and back.quantity == "brdf"
        assert back.provenance == t.provenance and back.provenance["seed"] == 7
        np.testing.assert_array_equal(back.load().values, t.values)
        wi, wo = directions(rng, 300), directions(rng, 300)
        _assert_interpolations_agree(back.eval(wi, wo), t.eval(wi, wo), t)
        _assert_interpolations_agree(
            back.eval(wi, wo, wavelength=555.0), t.eval(wi, wo, wavelength=555.0), t
        )
        back.save(tmp_path / "copy.h5")  # a lazy table is copied slab by slab
    with bs.open(tmp_path / "copy.h5") as again:
        np.testing.assert_array_equal(again.load().values, t.values)
        assert again.provenance == t.provenance


def test_chunks_are_one_incident_direction_and_one_band(tmp_path, rng):
    axes = iso_axes(30, 90, np.linspace(400, 700, 31))
    t = from_function(iso_f, axes, dtype=np.float32)
    t.save(tmp_path / "c.h5")
    with h5py.File(tmp_path / "c.h5", "r") as f:
        chunks = f["values"].chunks
    assert chunks == (1, 30, 90, 1)
    nbytes = np.prod(chunks) * 4
    assert 10 * 1024 <= nbytes <= 1024 * 1024
    big = bs.hdf5.chunk_shape(
        ("theta_i", "phi_i", "theta_o", "phi_o", "wavelength"), (90, 360, 90, 360, 31), 8
    )
    assert big[0] == big[1] == big[-1] == 1 and np.prod(big) * 8 <= 1024 * 1024


class CountingFile(io.RawIOBase):
    """A read-only file object that counts the bytes h5py reads through it."""

    def __init__(self, path):
        self._f = open(path, "rb")  # noqa: SIM115
        self.bytes_read = 0

    def readable(self):
        return True

    def seekable(self):
        return True

    def seek(self, offset, whence=os.SEEK_SET):
        return self._f.seek(offset, whence)

    def tell(self):
        return self._f.tell()

    def readinto(self, b):
        n = self._f.readinto(b)
        self.bytes_read += n
        return n

    def close(self):
        self._f.close()
        super().close()


def test_open_is_lazy_and_sel_reads_only_needed_chunks(tmp_path, rng):
    # noise does not compress: the bytes read measure the chunks read
    t = _table(rng, shape=(24, 30, 90, 8))
    path = tmp_path / "lazy.h5"
    t.save(path)
    size = os.path.getsize(path)
    fobj = CountingFile(path)
    lazy = bs.open(fobj)
    after_open = fobj.bytes_read
    assert after_open < 0.05 * size, (after_open, size)
    s = lazy.sel(theta_i=lazy.axes[0].values[5])  # one incident direction of 24
    first = fobj.bytes_read - after_open  # includes the chunk index (B-tree) of the dataset
    assert first < 3.0 * size / 24, (first, size)
    np.testing.assert_array_equal(s.values[0], t.values[5])
    before = fobj.bytes_read
    lazy.sel(theta_i=lazy.axes[0].values[6])
    one_dir = fobj.bytes_read - before  # steady state: that direction's chunks only
    assert one_dir < 1.2 * size / 24, (one_dir, size)
    before = fobj.bytes_read
    band = lazy.sel(wavelength=lazy.wavelengths[3])  # one band
    one_band = fobj.bytes_read - before
    assert one_band < 2.0 * size / 8, (one_band, size)
    np.testing.assert_array_equal(band.values[..., 0], t.values[..., 3])
    before = fobj.bytes_read
    lazy.load()
    everything = fobj.bytes_read - before
    assert everything > 0.6 * size and one_dir < everything / 10  # (the chunk cache keeps some)
    # eval of queries near one incident direction reads a slab, not the table
    before = fobj.bytes_read
    wi = brdf.geometry.spherical_to_direction(
        np.full(50, lazy.axes[0].values[5] + 1e-3), np.zeros(50)
    )
    wo = directions(rng, 50)
    np.testing.assert_allclose(lazy.eval(wi, wo), t.eval(wi, wo), atol=1e-14)
    assert fobj.bytes_read - before < 3.0 * size / 24
    lazy.close()
    fobj.close()


def test_save_is_atomic_and_leaves_nothing_behind(tmp_path, rng):
    t = _table(rng)
    path = tmp_path / "keep.h5"
    t.save(path)
    before = path.read_bytes()
    bad = Table(t.axes, t.values, provenance={"source": object()})  # not JSON-serialisable
    with pytest.raises(BRDFTypeError, match=r"provenance\['source'\]"):
        bad.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.h5"]
    with pytest.raises(BRDFTypeError, match="path must be"):
        t.save(12)


def test_bad_files(tmp_path, rng):
    with pytest.raises(BRDFFileNotFoundError, match="no such file"):
        bs.open(tmp_path / "missing.h5")
    with pytest.raises(FileNotFoundError):
        bs.open(tmp_path / "missing.h5")
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    with pytest.raises(BRDFFormatError, match="is not an HDF5 file"):
        bs.open(text)
    with pytest.raises(BRDFFormatError, match="folder"):
        bs.open(tmp_path)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(BRDFFormatError, match="not a store table"):
        bs.open(other)
    t = _table(rng)
    for version in (2, 0, "1", 1.0):
        p = tmp_path / f"v{version}.h5"
        t.save(p)
        with h5py.File(p, "r+") as f:
            f.attrs["schema_version"] = version
        with pytest.raises(BRDFFormatError, match="schema_version"):
            bs.open(p)
    broken = tmp_path / "broken.h5"
    t.save(broken)
    with h5py.File(broken, "r+") as f:
        f["phi_d"][0] = 5.0  # no longer increasing
    with pytest.raises(BRDFFormatError, match="axis 'phi_d' is invalid"):
        bs.open(broken)
    with pytest.raises(BRDFFormatError):
        bs.open(io.BytesIO(b"garbage" * 100))


def test_full_7d_round_trip(tmp_path, rng):
    axes = full_axes(
        3,
        4,
        extra=(Axis("x", [0.0, 1.0]), Axis("y", [0.0, 1.0]), Axis("wavelength", [450.0, 650.0])),
    )
    t = from_function(iso_f, axes)
    t.save(tmp_path / "7d.h5")
    with bs.open(tmp_path / "7d.h5") as back:
        wi, wo = directions(rng, 100), directions(rng, 100)
        x, y = rng.random(100), rng.random(100)
        _assert_interpolations_agree(back.eval(wi, wo, x=x, y=y), t.eval(wi, wo, x=x, y=y), t)
        assert back.sel(x=0.0, y=(0.5, 1.0)).shape == (3, 4, 3, 4, 1, 1, 2)
