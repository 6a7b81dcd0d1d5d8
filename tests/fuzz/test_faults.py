"""Faults: kill -9 at random points of saves, two concurrent writers, a held lock.

Child processes are forked (``multiprocessing`` "fork" context) from the test process,
so they start in milliseconds with the toolkit already imported.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time

import numpy as np
import pytest

import brdf.store as bs
from brdf._atomic import file_lock
from brdf.errors import BRDFFileLockedError
from brdf.fit import fit, load_result
from brdf.measure import Dataset

FORK = mp.get_context("fork")


def _table(n=24, seed=0):
    axes = [bs.Axis("theta_i", np.linspace(0, 1.5, n)),
            bs.Axis("theta_o", np.linspace(0, 1.5, n)),
            bs.Axis("phi_d", np.linspace(0, 3.0, n)),
            bs.Axis("wavelength", np.linspace(400, 700, 16))]
    return bs.Table(axes, np.random.default_rng(seed).uniform(0.1, 0.5, (n, n, n, 16)))


def _save_forever(path, seed):
    t = _table(seed=seed)
    while True:
        t.save(path)


@pytest.mark.slow
def test_kill_9_mid_save_leaves_old_or_new_and_stale_temporaries_are_removed(tmp_path):
    target = tmp_path / "t.h5"
    rng = np.random.default_rng(7)
    for round_ in range(10):
        p = FORK.Process(target=_save_forever, args=(target, round_))
        p.start()
        time.sleep(float(rng.uniform(0.05, 1.5)))
        os.kill(p.pid, signal.SIGKILL)
        p.join()
        if target.exists():  # the old file or the new one, never half of one
            with bs.open(target) as t:
                assert t.shape == (24, 24, 24, 16)
                assert np.isfinite(t.load().values).all()
    stale = [q for q in tmp_path.iterdir() if q.name.startswith(".t.h5.")]
    _table().save(target)  # the next save removes the temporaries of the dead savers
    left = sorted(q.name for q in tmp_path.iterdir())
    assert left == ["t.h5"], (stale, left)


@pytest.fixture(scope="module")
def result():
    rng = np.random.default_rng(3)
    n = 200
    wi = np.column_stack([np.zeros(n), np.zeros(n), np.ones(n)])
    t = rng.uniform(0, 1.3, n)
    wo = np.column_stack([np.sin(t), np.zeros(n), np.cos(t)])
    values = 0.6 / np.pi + rng.normal(0, 1e-3, n)
    return fit("lambert", Dataset(wi, wo, values, np.full(n, 1e-3)))


def _save_rounds(result, path, who, rounds, barrier):
    for r in range(rounds):
        barrier.wait()  # both writers save at the same moment, every round
        result.save(path, name=f"{who}_{r}")


def test_two_concurrent_writers_lose_no_fit(tmp_path, result):
    path = tmp_path / "fits.h5"
    barrier = FORK.Barrier(2)
    procs = [FORK.Process(target=_save_rounds, args=(result, path, w, 10, barrier))
             for w in ("a", "b")]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
        assert p.exitcode == 0
    names = [f"{w}_{r}" for w in ("a", "b") for r in range(10)]
    for name in names:  # all 20 fits are there
        assert load_result(path, name).model_name == "lambert"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["fits.h5"]


def _hold(path, ready, seconds):
    with file_lock(path):
        ready.set()
        time.sleep(seconds)


def test_a_second_writer_waits_then_gets_one_line(tmp_path, result):
    path = tmp_path / "fits.h5"
    ready = FORK.Event()
    p = FORK.Process(target=_hold, args=(path, ready, 3.0))
    p.start()
    assert ready.wait(30)
    t0 = time.perf_counter()  # the holder lets go about 3 s from now
    with pytest.raises(BRDFFileLockedError, match="being written by another process") as exc:
        with file_lock(path, timeout=0.3):
            pass
    assert 0.3 <= time.perf_counter() - t0 < 2.5 and "\n" not in str(exc.value)
    with file_lock(path, timeout=30):  # waits for the holder, then has it
        assert time.perf_counter() - t0 >= 2.5
    p.join()
