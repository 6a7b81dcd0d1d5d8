"""Planted lock sidecars: a ``.NAME.lock`` symlink, FIFO or folder beside an output.

Every writer that takes the sidecar lock (``brdf fit -o``, ``brdf sample -o``, ``brdf fit
--per-texel -o``) must refuse it in one line on stderr (exit 1) and create nothing: not
the symlink's target (which a followed ``O_CREAT`` would make), not the output.  The
command lines run in one warm worker process (``_runner.Worker``, reader ``cli``: 60 s,
1 GiB of address space), so the nine cases take seconds.  Issue 26, item 5.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tests.fuzz._runner import Worker

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "datasets" / "generated" / "samples"
WHITE, SPOTS = SAMPLES / "white-inplane.h5", SAMPLES / "svbrdf-spots.h5"

#: writer -> argv given the output path (small runs: the lock refuses before the work ends)
WRITERS = {
    "fit": lambda out: ["fit", str(WHITE), "--model", "lambert", "-o", str(out), "-q"],
    "sample": lambda out: ["sample", str(WHITE), "--model", "lambert", "--walkers", "8",
                           "--max-steps", "20", "-o", str(out), "-q"],
    "per-texel": lambda out: ["fit", str(SPOTS), "--model", "lambert", "--per-texel",
                              "-o", str(out), "-q"],
}
PLANTS = ("symlink", "fifo", "folder")


@pytest.fixture(scope="module")
def worker():
    if not (WHITE.exists() and SPOTS.exists()):
        pytest.skip(f"sample datasets missing under {SAMPLES} (made by the repository's "
                    "datasets/generate script)")
    w = Worker(ROOT, timeout=60.0, budget=1 << 30)
    yield w
    w.close()


def _plant(folder: Path, out: Path, kind: str) -> Path | None:
    """Plant ``.<out>.lock`` of ``kind``; returns the symlink's target (not created)."""
    lock = folder / f".{out.name}.lock"
    if kind == "symlink":
        victim = folder / "elsewhere" / "victim"
        victim.parent.mkdir()
        lock.symlink_to(victim)
        return victim
    os.mkfifo(lock) if kind == "fifo" else lock.mkdir()
    return None


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_a_planted_lock_sidecar_is_refused_in_one_line(worker, tmp_path, writer, plant):
    out = tmp_path / "out.h5"
    victim = _plant(tmp_path, out, plant)
    ans = worker.run("cli", json.dumps(WRITERS[writer](out)))
    assert ans["outcome"] == "brdf_error", ans  # exit 1, exactly one stderr line
    assert "lock file" in ans["msg"] and ".out.h5.lock" in ans["msg"], ans["msg"]
    assert "symbolic link or not a regular file" in ans["msg"], ans["msg"]
    assert not out.exists()
    if victim is not None:
        assert not victim.exists() and not os.path.lexists(victim)
        assert (tmp_path / ".out.h5.lock").is_symlink()  # left as found
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
