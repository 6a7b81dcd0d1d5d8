"""``brdf demo``: the main job, tabulate -> store -> generate -> fit -> estimate -> render.

Writes every output (tables, the campaign, the fit, the chains, the renders,
``summary.json`` and ``report.md``) to ``--out`` and prints one summary line, or
the whole summary as JSON with ``--json``.
"""

from __future__ import annotations

import argparse

from ._output import add_json_flag, add_quiet_flag, emit

HELP = ("run the main job (tabulate, reduce, generate, fit, estimate, render) and write "
        "its report to --out")
#: value ranges, output and input files checked by brdf.cli._args before run
LIMITS = {"seed": (0, 2**32 - 1)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    add_json_flag(parser)
    add_quiet_flag(parser)


def run(args: argparse.Namespace) -> int:
    import time

    from ..demo import run as run_demo

    t0 = time.perf_counter()
    ctx = run_demo(args.out, quiet=args.quiet or args.json, seed=args.seed)
    r = ctx.results
    red = r["reduce"]["5d"]
    fit, est = r["fit"], r["estimate"]
    worst_render = max(v["dE00_fitted_vs_truth_median"] for v in r["render"]["lights"].values())
    summary = (
        f"brdf demo: {time.perf_counter() - t0:.0f} s; table 5d {'+'.join(red['kinds'])} "
        f"(err {red['max_rel_error']:.1g}); {r['generate']['n_samples']} samples; "
        f"fit lambert+ggx alpha {fit['alpha']:.4f} (truth 0.12); posterior "
        f"{'converged' if est['converged'] else 'NOT converged'} (R-hat {est['rhat_max']:.3f});"
        f" render dE00 fitted vs truth <= {worst_render:.2f}; report {ctx.out / 'report.md'}"
    )
    emit(args, summary, {"out": str(ctx.out), "steps": list(r), **r})
    return 0
