"""``brdf sample DATA --model NAME [--walkers N] [--max-steps N] [--light NAME] [--json]``.

Bayesian estimation with emcee (:func:`brdf.fit.sample`): prints one summary line
(or the full report with ``--report``, or one JSON object with ``--json``: per-parameter
mean, sd, q05, q50, q95, and tau, ess, rhat, acceptance, converged, wall_seconds; with
``--light`` a ``colour`` entry).  ``-o`` keeps the chains in an HDF5 file (emcee's
layout, one group per run and ensemble); running a finished run again with the same
file, ``--run`` and arguments returns the stored result unchanged; ``--more-steps N``
continues it.  The summary line carries the verdict, and "model does not fit the
data" when the held-out check says so.
"""

from __future__ import annotations

import argparse

from ._output import add_json_flag, add_quiet_flag, emit

HELP = "sample the posterior of a model's parameters with emcee (converged, or said plainly)"
#: value ranges, output and input files checked by brdf.cli._args before run
LIMITS = {"samples": (1, None), "walkers": (2, None), "ensembles": (1, None),
          "max_steps": (1, None), "more_steps": (0, None), "nu": (1e-6, None),
          "ess_target": (1.0, None), "seed": (0, 2**32 - 1)}
OUTPUTS = ("output", "corner")
INPUTS = ("data",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("data", metavar="DATA",
                        help="measurement dataset, store table (spectral or RGB), RGL .bsdf, "
                             "MERL .binary or scan: the same DATA as brdf fit")
    parser.add_argument("--samples", type=int, default=4000,
                        help="measured material files: random direction pairs drawn (4000)")
    add_model_arguments(parser)
    parser.add_argument("--walkers", type=int, default=32, help="walkers per ensemble (32)")
    parser.add_argument("--ensembles", type=int, default=4,
                        help="independent ensembles for R-hat (4)")
    parser.add_argument("--max-steps", type=int, default=5000, help="step budget per ensemble")
    parser.add_argument("--likelihood", choices=("gaussian", "student_t"), default="gaussian")
    parser.add_argument("--nu", type=float, default=4.0, help="Student-t degrees of freedom")
    parser.add_argument("--discrepancy", action="store_true",
                        help="also sample a fractional model-discrepancy term")
    parser.add_argument("--spectral", choices=("per_band", "shared"), default="per_band",
                        help="spectral parameters per band or channel (default, as brdf fit) "
                             "or shared by all bands")
    parser.add_argument("--light", metavar="NAME",
                        help="carry the posterior to colour under this light (e.g. D65, FL11)")
    parser.add_argument("-o", "--output", metavar="FILE", help="HDF5 file of the chains")
    parser.add_argument("--run", default="default", help="run (group) name in the chain file")
    parser.add_argument("--no-resume", action="store_true", help="start the run afresh")
    parser.add_argument("--more-steps", type=int, default=0, metavar="N",
                        help="continue a stored run for N more steps per ensemble")
    parser.add_argument("--moves", choices=("de", "stretch"), default="de",
                        help="emcee moves: differential evolution (de) or stretch")
    parser.add_argument("--ess-target", type=float, default=400.0,
                        help="bulk and tail ESS every parameter must reach (400)")
    parser.add_argument("--no-instrument", action="store_true",
                        help="ignore the dataset's declared apertures in the likelihood")
    parser.add_argument("--corner", metavar="PNG", help="write a corner plot")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--report", action="store_true", help="print the full report")
    add_json_flag(parser)
    add_quiet_flag(parser)


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """The model arguments: the material spec every command shares."""
    parser.add_argument("--model", required=True, metavar="SPEC",
                        help="model spec as for brdf fit (lambert+ggx, JSON, ...) or a fit "
                             "result fit.h5[#NAME], whose fitted model seeds the chains")
    parser.add_argument("--fix", action="append", metavar="NAME=VALUE",
                        help="hold a parameter fixed (repeatable)")


def model_of(args: argparse.Namespace) -> tuple:
    """``(model, fixed)`` from the parsed model arguments (:func:`brdf.materials.model_of`)."""
    from ..materials import model_of as _model_of
    from ._output import name_value_pairs

    return _model_of(args.model, what="--model"), name_value_pairs(args.fix, "--fix") or None


def run(args: argparse.Namespace) -> int:
    from .._budget import require_memory
    from ..fit import as_fit_data
    from ..fit.bayes import sample

    # emcee keeps every stored step: steps x walkers x ensembles x (dims + log-prob) x 8
    # bytes, here with one dimension (a lower bound) so the check never refuses a real run
    steps = args.max_steps + args.more_steps
    require_memory(16.0 * steps * args.walkers * args.ensembles,
                   "--max-steps x --walkers x --ensembles",
                   f"{steps} x {args.walkers} x {args.ensembles}")
    model, fixed = model_of(args)
    post = sample(
        model, as_fit_data(args.data, n_samples=args.samples), fixed=fixed,
        n_walkers=args.walkers, n_ensembles=args.ensembles, max_steps=args.max_steps,
        likelihood=args.likelihood, nu=args.nu, discrepancy=args.discrepancy,
        spectral=args.spectral, light=args.light, backend=args.output, run=args.run,
        resume=not args.no_resume, more_steps=args.more_steps, moves=args.moves,
        ess_target=args.ess_target, instrument=not args.no_instrument,
        seed=args.seed, progress=not (args.quiet or args.json),
    )
    if args.corner:
        post.corner(args.corner)
    d = post.to_dict()
    if args.report and not args.json:
        print(post.report())
        return 0
    parts = ", ".join(f"{k} {v['mean']:.4g} ± {v['sd']:.2g}" for k, v in d["params"].items())
    verdict = post.status
    rhat = max((r for r in d["rhat"].values() if r is not None), default=float("nan"))
    summary = (f"{d['model']}: {parts}; {verdict}; R-hat max {rhat:.4f}, "
               f"{post.wall_seconds:.1f} s ({post.steps_per_second:.0f} steps/s)")
    if post.colour:
        c = post.colour
        summary += (f"; colour under {c['light']} dE00 median {c['dE00_median']:.3g}")
    emit(args, summary, d)
    return 0
