"""A killed or crashed per-texel run loses at most the blocks in flight; a rerun resumes and
gives the same maps as an uninterrupted run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdf.fit.texels import fit_texels
from brdf.fit.texels import maps as maps_mod
from brdf.fit.texels.maps import NOT_RUN, load_maps

from .test_texels_helpers import NX, NY, sv_file

RUN = {"scheduler": "synchronous", "progress": False}
ROOT = Path(__file__).resolve().parents[2]
SAME = [f for f in maps_mod.FIELDS if f != "fit_seconds"]  # the wall time differs run to run


class Crash(RuntimeError):
    pass


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return sv_file(tmp_path_factory.mktemp("tx") / "sv.h5")


@pytest.fixture(scope="module")
def reference(data, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "ref.h5"
    fit_texels("blinn_phong", data, out, block=1, **RUN)
    return load_maps(out)


def _assert_same(a, b):
    for name in SAME:
        np.testing.assert_array_equal(a.arrays[name], b.arrays[name], err_msg=name)
    assert a.complete and b.complete


def test_crash_after_k_blocks_then_resume(data, reference, tmp_path):
    out = tmp_path / "m.h5"

    def hook(b, n_done):
        if n_done == 2:
            raise Crash("simulated crash")

    with pytest.raises(Crash):
        fit_texels("blinn_phong", data, out, block=1, on_block=hook, **RUN)
    m = load_maps(out)
    assert m.done.sum() == 2 and not m.complete
    assert np.sum(m.status == NOT_RUN) == NX * NY - 2
    seen = []
    run = fit_texels("blinn_phong", data, out, block=1,
                     on_block=lambda b, n: seen.append(b), **RUN)
    assert run.blocks_skipped == 2 and run.blocks_run == NX * NY - 2
    assert not set(seen) & set(np.flatnonzero(m.done))  # done blocks are not fitted again
    _assert_same(load_maps(out), reference)
    again = fit_texels("blinn_phong", data, out, block=1, **RUN)
    assert again.blocks_run == 0 and again.texels_fitted == 0


def test_crash_between_data_and_done_mark(data, reference, tmp_path, monkeypatch):
    """The block whose data were written but not yet marked done is fitted again."""
    out = tmp_path / "m.h5"
    calls = {"n": 0}
    real = maps_mod.MapsWriter._sync

    def sync(self):
        calls["n"] += 1
        if calls["n"] == 3:  # block 0: data + mark; block 1: data written, then the crash
            raise Crash("crash before the done mark")
        real(self)

    monkeypatch.setattr(maps_mod.MapsWriter, "_sync", sync)
    with pytest.raises(Crash):
        fit_texels("blinn_phong", data, out, block=1, fsync=False, **RUN)
    monkeypatch.setattr(maps_mod.MapsWriter, "_sync", real)
    m = load_maps(out)
    assert m.done.sum() == 1
    assert np.sum(m.status != NOT_RUN) == 2  # the second block's data are there, not its mark
    run = fit_texels("blinn_phong", data, out, block=1, **RUN)
    assert run.blocks_run == NX * NY - 1
    _assert_same(load_maps(out), reference)


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
def test_sigkill_then_resume(data, reference, tmp_path):
    """A child process fitting on two threads is SIGKILLed after two blocks are marked done
    (more are in flight); the file stays readable and a rerun completes it identically."""
    out = tmp_path / "m.h5"
    script = textwrap.dedent(f"""
        import sys, time
        from brdf.fit.texels import fit_texels
        def hook(b, n_done):
            print("done", n_done, flush=True)
            if n_done == 2:
                time.sleep(60)
        if __name__ == "__main__":
            fit_texels("blinn_phong", {str(data)!r}, {str(out)!r}, block=1,
                       scheduler="threads", workers=2, progress=False, on_block=hook)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            cwd=ROOT)
    try:
        for line in proc.stdout:
            if line.strip() == "done 2":
                os.kill(proc.pid, signal.SIGKILL)
                break
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    m = load_maps(out)
    assert m.done.sum() == 2
    run = fit_texels("blinn_phong", data, out, block=1, **RUN)
    assert run.blocks_skipped == 2
    _assert_same(load_maps(out), reference)


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
@settings(deadline=None, max_examples=4)
@given(block=st.integers(1, 5), where=st.floats(0.0, 1.0))
def test_any_block_size_any_crash_point(block, where, data, reference, tmp_path_factory):
    """The maps depend neither on the block size nor on where a run was interrupted."""
    n_blocks = -(-(NX * NY) // block)
    k = 1 + int(where * (n_blocks - 2)) if n_blocks > 1 else 0
    out = tmp_path_factory.mktemp("prop") / "m.h5"

    def hook(b, n_done):
        if n_done == k:
            raise Crash

    if k:
        with pytest.raises(Crash):
            fit_texels("blinn_phong", data, out, block=block, on_block=hook, **RUN)
        assert load_maps(out).done.sum() == k
    fit_texels("blinn_phong", data, out, block=block, **RUN)
    _assert_same(load_maps(out), reference)
