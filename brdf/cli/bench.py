"""``brdf bench``: the benchmark suite (error against run time, beside the peers)."""

from __future__ import annotations

import argparse
import json

from ._output import add_json_flag, add_quiet_flag, to_jsonable

HELP = "run the benchmark suite and write JSON, Markdown and PNG plots"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true",
                        help="the CI smoke configuration (< 2 minutes)")
    parser.add_argument("--out", default="bench-results", metavar="DIR",
                        help="folder of bench.json, bench.md and the PNG plots "
                             "(default: bench-results)")
    parser.add_argument("--only", default=None, metavar="NAME,...",
                        help="run only these measurements: models, store, xyz, fit, mcmc, "
                             "render, tables")
    parser.add_argument("--page", default=None, metavar="FILE",
                        help="also write the documentation page of the run (the project's "
                             "is docs/bench.md: brdf bench --page docs/bench.md)")
    add_json_flag(parser)
    add_quiet_flag(parser)


def run(args: argparse.Namespace) -> int:
    from ..bench import resolve_names, summary_line, write_report
    from ..bench import run as run_suite

    names = resolve_names(args.only)  # a bad name is a user error before anything runs
    report = run_suite(names, quick=args.quick, progress=not args.quiet)
    files = write_report(report, args.out)
    if args.page:
        from ..bench.report import write_page

        files["page"] = str(write_page(report, args.page))
    if args.json:
        print(json.dumps(to_jsonable(dict(report, files=files))))
    else:
        print(f"{summary_line(report)}; report in {files['markdown']}")
    return 0 if all(e["status"] != "failed" for e in report["measurements"]) else 3


def script_main(argv: list[str] | None = None, only: str | None = None) -> int:
    """The body of ``scripts/bench*.py``: this command's options, ``only`` preset."""
    from . import Parser

    parser = Parser(description=HELP)  # usage errors: one line, exit 1, as in brdf bench
    add_arguments(parser)
    args = parser.parse_args(argv)
    if only is not None:
        args.only = only
    return run(args)
