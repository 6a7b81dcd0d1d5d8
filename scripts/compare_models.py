#!/usr/bin/env python3
"""The model ladder of ``brdf fit --model auto`` on measured files: a Markdown table.

Usage
-----
    python3 scripts/compare_models.py [FILE ...] [--light FL11] [--doc docs/fit.md]
                                      [--max-seconds S] [--json out.json]

Runs :func:`brdf.verdict.ladder.run_ladder` on each file (default: the RGL files in
``../shared/data/rgl`` beside the checkout) and writes a table of models x files (rmse,
dE00 median/p95 of 64 x 64 renders against the file's under D65 and ``--light``,
parameters or bytes, fit seconds) into ``--doc`` between the marker comments
``<!-- compare_models:begin -->`` and ``<!-- compare_models:end -->`` (printed when
``--doc`` is ``-``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- compare_models:begin -->", "<!-- compare_models:end -->"


def _cell(row: dict, light: str) -> str:
    de = (row.get("dE00") or {}).get(light)
    return "-" if de is None else f"{de['median']:.2f} / {de['p95']:.2f}"


def table(runs: dict, light: str, command: str) -> str:
    """Markdown: one block of rows per file, the chosen model in bold."""
    lines = [f"Made by `{command}` on this machine "
             f"({time.strftime('%Y-%m-%d', time.gmtime())}; 2 cores shared by several "
             "jobs, so the seconds are loaded wall times, not a benchmark).  dE00: median / "
             "p95 of 64 x 64 renders of the fit against the file's, light from (1, 1, 2), "
             "over the lit sphere pixels.", "",
             f"| file | model | size | rmse (sr^-1) | dE00 D65 | dE00 {light} | fit (s) |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for name, lad in runs.items():
        for r in lad.rows:
            model = f"**{r['model']}**" if r["model"] == lad.chosen else r["model"]
            if r.get("failed"):
                lines.append(f"| {name} | {model} | | | failed: {r['failed'][:60]} | | |")
                continue
            size = f"{r['n_params']} params" if r["n_params"] else f"{r['size_bytes']} B"
            lines.append(f"| {name} | {model} | {size} | {r['rmse']:.4g} | "
                         f"{_cell(r, 'D65')} | {_cell(r, light)} | {r['fit_seconds']:.1f} |")
        for s in lad.skipped:
            lines.append(f"| {name} | {s} | | | skipped (budget) | | |")
        lines.append(f"| {name} | *ladder* | | | {lad.conclusion()} | | "
                     f"{lad.seconds:.1f} |")
    return "\n".join(lines)


def write_doc(doc: Path, text: str) -> None:
    """Replace the text between the markers of ``doc`` (atomically)."""
    from brdf._atomic import atomic_path

    old = doc.read_text()
    if BEGIN not in old or END not in old:
        raise SystemExit(f"{doc}: the markers {BEGIN} ... {END} are missing")
    head, rest = old.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    with atomic_path(doc) as tmp:
        Path(tmp).write_text(f"{head}{BEGIN}\n{text}\n{END}{tail}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="*", type=Path)
    p.add_argument("--light", default="FL11", help="the verdict's second light")
    p.add_argument("--max-seconds", type=float, default=None)
    p.add_argument("--doc", default=str(ROOT / "docs" / "fit.md"),
                   help="Markdown page to write the table into ('-': print it)")
    p.add_argument("--json", type=Path, help="also write the ladders as JSON")
    args = p.parse_args(argv)
    from brdf.verdict.ladder import run_ladder

    files = args.files or sorted((ROOT.parent / "shared" / "data" / "rgl").glob("*.bsdf"))
    if not files:
        raise SystemExit("no files given and ../shared/data/rgl holds none")
    runs = {}
    for f in files:
        print(f"{f.name}:", file=sys.stderr)
        runs[f.name] = run_ladder(str(f), light=args.light, max_seconds=args.max_seconds,
                                  progress=True)
        print(f"  ladder {runs[f.name].seconds:.1f} s: {runs[f.name].conclusion()}",
              file=sys.stderr)
    command = "python3 scripts/compare_models.py " + " ".join(
        [f"../shared/data/rgl/{f.name}" if "shared" in str(f) else str(f) for f in files]
        + ([f"--light {args.light}"] if args.light != "FL11" else [])
        + ([f"--max-seconds {args.max_seconds:g}"] if args.max_seconds else []))
    text = table(runs, args.light, command.strip())
    if args.doc == "-":
        print(text)
    else:
        write_doc(Path(args.doc), text)
    if args.json:
        args.json.write_text(json.dumps({k: v.to_dict() for k, v in runs.items()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
