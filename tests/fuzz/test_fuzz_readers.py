"""Hypothesis-driven mutation of every format the toolkit reads: no hang, no crash, no traceback.

Each case mutates a seed file written by the code under test (bit flips, byte runs,
truncation, HDF5 attribute edits, hostile HDF5 structure: external links and storage,
virtual datasets, huge claimed sizes; text-line edits for scans; NaN/Inf for MERL) and
reads it in a worker process limited to 10 s and 2 GiB of address space
(``_runner.Worker``).  The only acceptable outcomes are a successful read with finite
values or a ``BRDFError``.

Chain files are also read back through ``brdf.io.load`` (reader ``posterior``) and
resumed by ``brdf sample --more-steps 2`` (format ``resume``: the chain seed under the
mutations of what a resumed sampler reads; slow, up to :data:`RESUME_TIMEOUT` s a case).

The default run draws :data:`FAST` cases per reader (a few hundred in all); ``-m fuzz``
draws :data:`FULL` per reader (>= 10 000 in all).  A failure prints the reader, the
mutation kind and its integer seed: ``_mutate.mutate(seed_file, out, kind, seed)``
remakes the file.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz._mutate import HDF5, KINDS, mutate
from tests.fuzz._runner import Worker

ROOT = Path(__file__).resolve().parents[2]
FAST, FULL = 8, 700
RESUME_TIMEOUT = 60.0  # a resumed run fits, samples 2 steps and diagnoses: seconds here
#: (format of the seed, reader); "resume" mutates the chain seed
PAIRS = ([(fmt, fmt) for fmt in KINDS if fmt != "resume"] + [(fmt, "info") for fmt in HDF5]
         + [("chains", "posterior")])
SLOW_PAIRS = [("resume", "resume")]
GOOD = ("ok", "brdf_error")


@pytest.fixture(scope="module")
def seeds(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("fuzz-seeds")
    res = subprocess.run([sys.executable, str(ROOT / "tests" / "fuzz" / "_seeds.py"), str(out)],
                         env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=str(ROOT),
                         capture_output=True, text=True, timeout=600, check=True)
    out = {line.split()[0]: Path(line.split()[1]) for line in res.stdout.splitlines()}
    out["resume"] = out["chains"]
    return out


@pytest.fixture(scope="module")
def worker():
    w = Worker(ROOT, timeout=10.0, budget=2 << 30)
    yield w
    w.close()


def _check(worker, seeds, fmt, reader, kind, seed):
    if fmt not in seeds:
        pytest.skip(f"no seed file for {fmt} (the reference data folder is absent)")
    src = seeds[fmt]
    dst = src.parent / f"case-{fmt}-{reader}{src.suffix}"
    what = mutate(src, dst, kind, seed)
    extra = {"data": seeds["dataset"], "timeout": RESUME_TIMEOUT} if reader == "resume" else {}
    try:
        ans = worker.run(reader, dst, **extra)
    finally:
        dst.unlink(missing_ok=True)
    assert ans["outcome"] in GOOD, (
        f"reader {reader} on {fmt} mutated by {kind} seed {seed} ({what}): {ans['outcome']} "
        f"{ans.get('type')}: {ans.get('msg', '')}\n{ans.get('tb', '')}")


def _strategy(fmt):
    return st.tuples(st.sampled_from(KINDS[fmt]), st.integers(0, 2**31 - 1))


@pytest.mark.parametrize(("fmt", "reader"), PAIRS)
def test_mutated_files_are_read_or_refused(seeds, worker, fmt, reader):
    @settings(max_examples=FAST, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=_strategy(fmt))
    def run(case):
        _check(worker, seeds, fmt, reader, *case)

    run()


@pytest.mark.slow
@pytest.mark.parametrize(("fmt", "reader"), SLOW_PAIRS)
def test_mutated_chain_files_resume_or_refuse(seeds, worker, fmt, reader):
    @settings(max_examples=FAST, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=_strategy(fmt))
    def run(case):
        _check(worker, seeds, fmt, reader, *case)

    run()


@pytest.mark.fuzz
@pytest.mark.slow
@pytest.mark.parametrize(("fmt", "reader"), PAIRS + SLOW_PAIRS)
def test_mutated_files_many(seeds, worker, fmt, reader):
    @settings(max_examples=FULL, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=_strategy(fmt))
    def run(case):
        _check(worker, seeds, fmt, reader, *case)

    run()
