"""Locks and save paths under hostile or concurrent use (issue 26, items 5 and 7).

- a lock sidecar ``.<name>.lock`` planted as a symbolic link (or a FIFO, a folder) is
  refused, and the file it points to is never created;
- a path stored inside a fit file (``data.path``) does not decide where
  ``FitResult.save()`` writes;
- a second per-texel run into the maps file another run is writing waits for it, then
  resumes (every block skipped), instead of failing on HDF5's file lock.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from brdf._atomic import file_lock
from brdf.errors import BRDFFileLockedError, BRDFValueError
from brdf.fit import fit, load_result

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("target_exists", [False, True])
def test_a_symlinked_lock_sidecar_is_refused_and_its_target_untouched(tmp_path, target_exists):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    victim = elsewhere / "x"
    if target_exists:
        victim.write_text("keep")
    out = tmp_path / "g.h5"
    (tmp_path / ".g.h5.lock").symlink_to(victim)
    with pytest.raises(BRDFValueError, match=r"\.g\.h5\.lock.*symbolic link"):
        with file_lock(out):
            pass
    assert victim.exists() == target_exists  # not created
    if target_exists:
        assert victim.read_text() == "keep"
    assert (tmp_path / ".g.h5.lock").is_symlink()  # left for the user to look at


@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_a_lock_sidecar_that_is_no_regular_file_is_refused(tmp_path, kind):
    side = tmp_path / ".g.h5.lock"
    os.mkfifo(side) if kind == "fifo" else side.mkdir()
    with pytest.raises(BRDFValueError, match="not a regular file"):
        with file_lock(tmp_path / "g.h5", timeout=1):
            pass


def test_a_fit_save_through_a_planted_lock_link_writes_nothing(tmp_path):
    wi = np.tile([0.0, 0.0, 1.0], (6, 1))
    res = fit("lambert", {"wi": wi, "wo": wi, "values": np.full(6, 0.1)})
    victim = tmp_path / "elsewhere-x"
    (tmp_path / ".g.h5.lock").symlink_to(victim)
    with pytest.raises(BRDFValueError, match="symbolic link"):
        res.save(tmp_path / "g.h5")
    assert not victim.exists() and not (tmp_path / "g.h5").exists()


def _edit_data_path(path: Path, new: str) -> None:
    with h5py.File(path, "r+") as f:
        g = f["fits/lambert"]
        d = json.loads(g.attrs["json"])
        d["data"]["path"] = new
        g.attrs["json"] = json.dumps(d)


def test_the_data_path_inside_a_fit_file_does_not_choose_where_save_writes(tmp_path):
    data = tmp_path / "data" / "campaign.h5"
    data.parent.mkdir()
    wi = np.tile([0.0, 0.0, 1.0], (6, 1))
    from brdf import measure

    measure.Dataset(wi, wi, np.full(6, 0.1), np.full(6, 0.01)).save(data)
    first = fit("lambert", data)
    assert first.save() == tmp_path / "data" / "campaign.fit.h5"  # a new fit: beside the data
    saved = tmp_path / "shared.fit.h5"
    first.save(saved)
    target = tmp_path / "victim" / "important.h5"
    _edit_data_path(saved, str(target))
    back = load_result(saved)
    assert back.data_path == target  # kept as a record of where the data came from
    with pytest.raises(BRDFValueError, match=r"read from .*shared\.fit\.h5.*give save\(\) a path"):
        back.save()
    assert not target.exists() and not target.parent.exists()
    assert not target.with_name("important.fit.h5").exists()
    assert back.save(tmp_path / "mine.h5") == tmp_path / "mine.h5"  # an explicit path works
    assert load_result(tmp_path / "mine.h5").model_name == "lambert"


def test_the_refusal_quotes_at_most_80_characters_of_the_path(tmp_path):
    wi = np.tile([0.0, 0.0, 1.0], (6, 1))
    res = fit("lambert", {"wi": wi, "wo": wi, "values": np.full(6, 0.1)})
    long_dir = tmp_path / ("d" * 200)
    long_dir.mkdir()
    saved = res.save(long_dir / "f.h5")
    with pytest.raises(BRDFValueError) as info:
        load_result(saved).save()
    assert "d" * 81 not in str(info.value)


# ------------------------------------------------------------ a second per-texel run

_HOLDER = textwrap.dedent("""
    import sys, time
    from brdf.fit.texels import fit_texels
    def hook(b, n_done):
        print("done", n_done, flush=True)
        if n_done == 1:
            time.sleep(float(sys.argv[3]))  # holds the maps file (and its lock) meanwhile
    if __name__ == "__main__":
        fit_texels("blinn_phong", sys.argv[1], sys.argv[2], block=1, scheduler="synchronous",
                   progress=False, on_block=hook)
""")


def _hold(data, out, seconds: float) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, str(data), str(out), str(seconds)],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
    )
    for line in proc.stdout:
        if line.strip() == "done 1":
            return proc
    proc.wait(timeout=60)
    raise AssertionError(f"the holder ended ({proc.returncode}) before its first block")


@pytest.fixture(scope="module")
def sv(tmp_path_factory):
    from .test_texels_helpers import sv_file

    return sv_file(tmp_path_factory.mktemp("tx") / "sv.h5")


@pytest.mark.slow  # two processes fit a 6-texel map (~10-30 s under load)
def test_a_second_per_texel_run_waits_for_the_first_then_resumes(sv, tmp_path):
    from brdf.fit.texels import fit_texels
    from brdf.fit.texels.maps import load_maps

    out = tmp_path / "maps.h5"
    holder = _hold(sv, out, 3.0)
    try:
        run = fit_texels("blinn_phong", sv, out, block=1, scheduler="synchronous", progress=False)
    finally:
        holder.wait(timeout=120)
    assert holder.returncode == 0
    assert run.blocks_run == 0 and run.blocks_skipped == run.n_blocks == 6  # all done by it
    assert load_maps(out).complete


@pytest.mark.slow
def test_a_second_run_gives_one_line_when_the_first_outlasts_the_wait(sv, tmp_path, monkeypatch):
    from brdf.fit.texels import fit_texels

    out = tmp_path / "maps.h5"
    holder = _hold(sv, out, 20.0)
    monkeypatch.setenv("BRDF_LOCK_TIMEOUT", "0.5")
    try:
        with pytest.raises(BRDFFileLockedError, match=r"maps\.h5.*another process"):
            fit_texels("blinn_phong", sv, out, block=1, scheduler="synchronous", progress=False)
    finally:
        holder.kill()
        holder.wait(timeout=60)
