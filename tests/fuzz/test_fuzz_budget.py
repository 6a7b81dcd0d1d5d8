"""Decompression bombs: small HDF5 files whose datasets claim more than the budget together.

Hypothesis builds a toolkit file (every kind) of a few KB whose compressed, never
written datasets claim from a few MiB to far beyond the budget, each one below it or
not, in one or several datasets; every reader (and ``brdf info``) then runs in a
worker (``_runner.Worker``: 1 GiB of address space, ``BRDF_MEMORY_BUDGET=256MiB``).
A file that claims more than the budget in all must be refused with a ``BRDFError``
before anything is read; one that fits may be read or refused, but a ``MemoryError``
(a check missing before an allocation), a traceback, a hang or a crash fails.
Issue 26, item 2 ("summed over the whole file, not per dataset").
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz._runner import Worker

ROOT = Path(__file__).resolve().parents[2]
BUDGET = 256 << 20
FAST, FULL = 6, 150
#: file kind -> (format attribute, the worker's reader, dataset names a reader looks for)
FILES = {
    "dataset": ("brdf-toolkit/measurement", "dataset", ("wi", "wo", "values", "sigma")),
    "store": ("brdf-toolkit/store", "store", ("values", "theta_i", "theta_o", "phi_d")),
    "fit": ("brdf-toolkit/fit", "fit", ("lambert/theta", "lambert/covariance")),
    "maps": ("brdf-toolkit/texel-maps", "maps", ("params", "has_data", "status")),
}


@pytest.fixture(scope="module")
def worker():
    w = Worker(ROOT, timeout=30.0, budget=1 << 30, env={"BRDF_MEMORY_BUDGET": str(BUDGET)})
    yield w
    w.close()


def _bomb(path: Path, fmt: str, names, rows: list[int], cols: int) -> int:
    """Write the file; return the bytes its datasets claim in all."""
    total = 0
    with h5py.File(path, "w", libver=("v108", "latest")) as f:
        f.attrs["format"] = fmt
        f.attrs["schema_version"] = np.int64(1)
        for name, n in zip(names, rows, strict=True):
            f.create_dataset(name, shape=(n, cols), dtype="f8",
                             chunks=(min(n, 4096), cols), compression="gzip")
            total += n * cols * 8
    return total


cases = st.tuples(st.sampled_from(sorted(FILES)), st.booleans(),
                  # rows; 3 Mi rows x 3 columns: 72 MiB a dataset, four of them 288 MiB
                  st.lists(st.one_of(st.integers(1, 1 << 24),
                                     st.sampled_from([3 << 20, 1 << 22, 1 << 23])),
                           min_size=1, max_size=4),
                  st.sampled_from([1, 2, 3, 16]))


def _check(worker, tmp_path, kind, via_info, rows, cols):
    fmt, reader, names = FILES[kind]
    rows = rows[: len(names)]
    path = tmp_path / f"bomb-{kind}.h5"
    claimed = _bomb(path, fmt, names[: len(rows)], rows, cols)
    assert path.stat().st_size < 1 << 20  # the bomb itself is small
    ans = worker.run("info" if via_info else reader, path)
    what = f"{kind} via {'info' if via_info else reader}: {len(rows)} datasets {rows} x {cols}"
    if claimed > BUDGET:
        assert ans["outcome"] == "brdf_error", (what, claimed, ans)
        if not via_info:
            assert "budget" in ans.get("msg", ""), (what, ans)
    else:
        assert ans["outcome"] in ("ok", "brdf_error"), (what, claimed, ans)


@pytest.mark.slow
def test_files_claiming_more_than_the_budget_in_all_are_refused(worker, tmp_path):
    @settings(max_examples=FAST, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=cases)
    def run(case):
        _check(worker, tmp_path, *case)

    run()


@pytest.mark.fuzz
@pytest.mark.slow
def test_files_claiming_more_than_the_budget_many(worker, tmp_path):
    @settings(max_examples=FULL, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(case=cases)
    def run(case):
        _check(worker, tmp_path, *case)

    run()
