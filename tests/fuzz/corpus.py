"""The fuzz corpus run: N mutated files over every reader, counts per reader and outcome.

Usage (from the checkout to measure, or any folder with ``--code``)::

    nice python tests/fuzz/corpus.py --n 10000 --code . --out corpus.json

Seeds are made by the code under test (``_seeds.py``), each case is one mutation
(``_mutate.py``) read by one reader in a worker process limited to ``--timeout`` seconds
and ``--budget`` bytes of address space (``_runner.py``).  The HDF5 formats are also
read by ``brdf info`` (reader ``info``), the CLI's inspection of a file; chain files
also by ``brdf.io.load`` (reader ``posterior``) and resumed by ``brdf sample`` (format
``resume``).  ``--formats`` runs only some formats (e.g. ``--formats fit,maps,chains,resume``).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent))

from tests.fuzz._mutate import HDF5, KINDS, mutate  # noqa: E402
from tests.fuzz._runner import Worker  # noqa: E402

# share of the cases per format (MERL files are 11 MB: fewer of them)
WEIGHTS = {"store": 14, "dataset": 13, "fit": 10, "maps": 10, "chains": 10, "resume": 3,
           "exr": 8, "spectral_exr": 8, "rgl": 8, "merl": 6, "scan": 8}
RESUME_TIMEOUT = 60.0
INFO_SHARE = 0.25  # of the HDF5 cases, the share read by `brdf info` instead


def cases(n: int, start: int = 0, formats=None):
    """(index, format, reader, kind, seed) of cases start .. start + n - 1."""
    order = [f for f, w in WEIGHTS.items() for _ in range(w) if not formats or f in formats]
    for i in range(start, start + n):
        fmt = order[i % len(order)]
        kinds = KINDS[fmt]
        kind = kinds[(i // len(order)) % len(kinds)]
        reader = fmt
        if fmt in HDF5 and (i * 2654435761 % 1000) / 1000 < INFO_SHARE:
            reader = "info"
        elif fmt == "chains" and (i * 40503 % 1000) / 1000 < INFO_SHARE:
            reader = "posterior"
        yield i, fmt, reader, kind, i


def make_seeds(code: Path, out: Path) -> dict[str, Path]:
    env = dict(os.environ, PYTHONPATH=str(code))
    res = subprocess.run([sys.executable, str(HERE / "_seeds.py"), str(out)], env=env,
                         cwd=str(code), capture_output=True, text=True, check=True)
    return {line.split()[0]: Path(line.split()[1]) for line in res.stdout.splitlines()}


def run(n: int, code: Path, timeout: float, budget: int, start: int = 0,
        out: Path | None = None, formats=None) -> dict:
    counts: dict = collections.defaultdict(collections.Counter)
    examples: dict = collections.defaultdict(list)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="brdf-fuzz-") as tmp:
        tmp = Path(tmp)
        seeds = make_seeds(code, tmp / "seeds")
        worker = Worker(code, timeout=timeout, budget=budget)
        try:
            for i, fmt, reader, kind, seed in cases(n, start, formats):
                src = seeds["chains" if fmt == "resume" else fmt]
                dst = tmp / f"case{src.suffix}"
                what = mutate(src, dst, kind, seed)
                extra = ({"data": seeds["dataset"], "timeout": RESUME_TIMEOUT}
                         if reader == "resume" else {})
                ans = worker.run(reader, dst, **extra)
                counts[reader][ans["outcome"]] += 1
                if ans["outcome"] not in ("ok", "brdf_error") and len(examples[reader]) < 8:
                    examples[reader].append({"case": i, "format": fmt, "kind": kind,
                                             "mutation": what, **ans})
                dst.unlink(missing_ok=True)
                if out is not None and (i - start + 1) % 100 == 0:  # partial report so far
                    out.write_text(json.dumps({"done": i - start + 1, "counts": {
                        k: dict(v) for k, v in sorted(counts.items())},
                        "examples": examples}, indent=1))
        finally:
            worker.close()
    return {"n": n, "seconds": round(time.perf_counter() - t0, 1), "code": str(code),
            "counts": {k: dict(v) for k, v in sorted(counts.items())},
            "examples": examples}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--code", default=str(HERE.parent.parent))
    ap.add_argument("--timeout", type=float, default=10.0)
    ap.add_argument("--budget", type=int, default=2 << 30)
    ap.add_argument("--out", default=None)
    ap.add_argument("--formats", default="", help="comma-separated formats (default: all)")
    a = ap.parse_args()
    formats = [f for f in a.formats.split(",") if f] or None
    report = run(a.n, Path(a.code).resolve(), a.timeout, a.budget, a.start,
                 Path(a.out + ".partial") if a.out else None, formats)
    text = json.dumps(report, indent=1)
    if a.out:
        Path(a.out).write_text(text)
    print(json.dumps({"seconds": report["seconds"], "counts": report["counts"]}, indent=1))


if __name__ == "__main__":
    main()
