"""The one HDF5 layer (brdf._hdf5): hostile files refused in one line before anything is read."""

from __future__ import annotations

import os
import signal

import h5py
import numpy as np
import pytest

import brdf.store as bs
from brdf import _h5walk, _hdf5
from brdf._atomic import atomic_path, remove_stale_temporaries
from brdf.errors import BRDFFileNotFoundError, BRDFFormatError, BRDFValueError


def _toolkit_file(path, kind="fit", **datasets):
    with _hdf5.atomic_h5(path, kind) as f:
        for name, data in datasets.items():
            _hdf5.create_dataset(f, name, data=data)
    return path


def _refused(path, match, kind=None):
    with pytest.raises(BRDFFormatError, match=match) as exc:
        _hdf5.open_untrusted(path, kind).close()
    assert "\n" not in str(exc.value) and repr(str(path)) in str(exc.value)


def test_sound_file_opens_and_records_format(tmp_path):
    p = _toolkit_file(tmp_path / "a.h5", x=np.arange(10.0))
    with _hdf5.open_untrusted(p, "fit") as f:
        assert f.attrs["format"] == "brdf-toolkit/fit" and int(f.attrs["schema_version"]) == 1
        assert f["x"].fletcher32  # every array the toolkit writes carries a checksum
    assert open(p, "rb").read(9)[8] == 2  # superblock 2: metadata checksummed by libhdf5


def test_missing_folder_and_not_hdf5(tmp_path):
    with pytest.raises(BRDFFileNotFoundError):
        _hdf5.open_untrusted(tmp_path / "none.h5")
    _refused(tmp_path, "folder")
    (tmp_path / "t.h5").write_text("secret line\n" * 50)
    _refused(tmp_path / "t.h5", "not an HDF5 file")


def test_truncated_file_is_refused_from_the_superblock(tmp_path):
    p = _toolkit_file(tmp_path / "a.h5", x=np.arange(5000.0))
    data = p.read_bytes()
    q = tmp_path / "cut.h5"
    q.write_bytes(data[: len(data) // 2])
    with pytest.raises(_h5walk.Refusal, match="truncated"):
        _h5walk.superblock(q)
    _refused(q, "truncated")


@pytest.mark.parametrize(("edit", "match"), [
    ("external_link", "external link"), ("soft_link", "soft link"),
    ("external_storage", "external storage"), ("virtual", "virtual"),
    ("huge_chunked", "memory budget"), ("huge_contiguous", "the file has"),
])
def test_hostile_structure_is_refused(tmp_path, edit, match):
    p = _toolkit_file(tmp_path / "a.h5", x=np.arange(4.0))
    secret = tmp_path / "secret.bin"
    secret.write_bytes(b"\x01" * 4096)
    with h5py.File(p, "r+") as f:
        if edit == "external_link":
            f["values"] = h5py.ExternalLink(str(secret), "/x")
        elif edit == "soft_link":
            f["values"] = h5py.SoftLink("/x")
        elif edit == "external_storage":
            f.create_dataset("values", shape=(512,), dtype="f8", external=[(str(secret), 0, 4096)])
        elif edit == "virtual":
            layout = h5py.VirtualLayout(shape=(4,), dtype="f8")
            layout[...] = h5py.VirtualSource(str(secret), "x", shape=(4,))
            f.create_virtual_dataset("values", layout)
        elif edit == "huge_chunked":
            f.create_dataset("values", shape=(1 << 20, 1 << 20), dtype="f8", chunks=(64, 64))
        else:  # 80 MB claimed, well inside the budget, by a file of a few KiB
            f.create_dataset("values", shape=(10_000_000,), dtype="f8")
    _refused(p, match)


def test_budget_is_configurable(tmp_path, monkeypatch):
    p = _toolkit_file(tmp_path / "a.h5", x=np.zeros(100_000))  # 800 kB
    _hdf5.open_untrusted(p).close()
    monkeypatch.setenv("BRDF_MEMORY_BUDGET", "100KiB")
    assert _hdf5.memory_budget() == 100 * 1024
    _refused(p, "memory budget")
    monkeypatch.setenv("BRDF_MEMORY_BUDGET", "lots")
    with pytest.raises(BRDFValueError, match="BRDF_MEMORY_BUDGET"):
        _hdf5.memory_budget()


def test_require_memory_names_argument_value_and_budget():
    _hdf5.require_memory(1e6, "size", "10x10")
    with pytest.raises(BRDFValueError, match=r"size '100000x100000' needs about .* GiB"):
        _hdf5.require_memory(256.0 * 1e10, "size", "100000x100000")


def test_format_rule(tmp_path):
    p = _toolkit_file(tmp_path / "a.h5")
    cases = [(np.int64(2), "newer than this toolkit"), (np.int64(0), "expected 1 to 1"),
             (np.array([1, 1]), "integer scalar"), ("1", "integer scalar"),
             (np.float64(1.0), "integer scalar")]
    for version, match in cases:
        with h5py.File(p, "r+") as f:
            f.attrs["schema_version"] = version
        _refused(p, match, "fit")
    with h5py.File(p, "r+") as f:
        f.attrs["schema_version"] = 1
        f.attrs["format"] = "brdf-fit"  # the name earlier versions wrote
    _hdf5.open_untrusted(p, "fit").close()
    _refused(p, "not a store table", "store")
    with h5py.File(p, "r+") as f:
        del f.attrs["format"]
    _refused(p, "format is missing", "fit")


def test_checksum_mismatch_is_one_line(tmp_path):
    p = _toolkit_file(tmp_path / "a.h5", x=np.arange(1000.0))
    with h5py.File(p, "r") as f:
        offset = f["x"].id.get_chunk_info(0).byte_offset
    data = bytearray(p.read_bytes())
    data[offset + 100] ^= 0x10  # one bit of the raw data
    q = tmp_path / "flip.h5"
    q.write_bytes(bytes(data))
    with _hdf5.open_untrusted(q, "fit", probe_mode="never") as f, \
            pytest.raises(BRDFFormatError, match="cannot be read"):
        _hdf5.read(f["x"], repr(str(q)))
    _refused(q, "cannot read it", "fit")  # the probe reads small files whole


def test_store_values_read_lazily_are_checked(tmp_path, monkeypatch):
    axes = [bs.Axis("theta_i", [0, 1.0]), bs.Axis("theta_o", [0, 1.0]),
            bs.Axis("phi_d", [0, 1.0, 2.0])]
    p = tmp_path / "t.h5"
    from brdf.store.hdf5 import save_table

    save_table(bs.Table(axes, np.full((2, 2, 3), 0.25)), p, compression=None)
    with h5py.File(p, "r") as f:
        offset = f["values"].id.get_chunk_info(0).byte_offset
        assert f["values"].fletcher32 and f["theta_i"].is_scale  # scales at the root
    data = bytearray(p.read_bytes())
    data[offset + 3] ^= 0x01
    p.write_bytes(bytes(data))
    os.utime(p, ns=(1, 1))
    monkeypatch.setenv("BRDF_HDF5_PROBE", "never")  # what a reader sees after the open
    with bs.open(p) as t, pytest.raises(BRDFFormatError, match="cannot be read"):
        t.load()
    monkeypatch.delenv("BRDF_HDF5_PROBE")
    with pytest.raises(BRDFFormatError, match="cannot read it"):  # the probe's verdict
        bs.open(p)


def test_probe_survives_a_hang_and_a_crash(tmp_path, monkeypatch):
    p = _toolkit_file(tmp_path / "a.h5", x=np.arange(4.0))
    assert _hdf5.probe(p) is None
    # the fork path, where the child runs the patched walker below (with other threads
    # alive, as after a dask test in the same process, the probe starts a fresh
    # interpreter instead, which the patch cannot reach)
    monkeypatch.setattr(_hdf5.threading, "active_count", lambda: 1)
    monkeypatch.setattr(_h5walk, "probe", lambda *a: __import__("time").sleep(60))
    assert "did not finish" in _hdf5.probe(p, timeout=0.5)
    monkeypatch.setattr(_h5walk, "probe", lambda *a: os.kill(os.getpid(), signal.SIGSEGV))
    assert "crashed" in _hdf5.probe(p)


def test_files_of_other_processes_are_probed_once(tmp_path, monkeypatch):
    p = _toolkit_file(tmp_path / "a.h5", x=np.arange(4.0))
    calls = []
    real = _hdf5.probe
    monkeypatch.setattr(_hdf5, "probe", lambda *a, **k: calls.append(1) or real(*a, **k))
    _hdf5.open_untrusted(p).close()
    assert calls == []  # written by this process
    os.utime(p, ns=(1, 1))  # as if another process had changed it
    _hdf5.open_untrusted(p).close()
    _hdf5.open_untrusted(p).close()
    assert calls == [1]


def test_temporaries_carry_the_pid_and_stale_ones_go(tmp_path):
    target = tmp_path / "x.h5"
    dead = tmp_path / ".x.h5.999999999.abcd1234.h5.tmp"  # no such process
    live = tmp_path / f".x.h5.{os.getppid()}.abcd1234.h5.tmp"  # a running process
    other = tmp_path / ".y.h5.999999999.abcd1234.h5.tmp"  # another target
    for q in (dead, live, other):
        q.write_text("partial")
    with atomic_path(target, suffix=".h5.tmp") as tmp:
        assert tmp.name.startswith(f".x.h5.{os.getpid()}.")
        tmp.write_text("new")
    assert not dead.exists() and live.exists() and other.exists()
    assert remove_stale_temporaries(tmp_path / "y.h5") == [other]
