"""``brdf reduce FILE --tol T -o OUT``: apply the symmetry reductions within a tolerance."""

from __future__ import annotations

import argparse

from ..errors import BRDFValueError
from ._output import add_json_flag, emit

HELP = "apply every symmetry reduction whose max relative error is <= --tol; save to -o"
#: value ranges, output and input files checked by brdf.cli._args before run
LIMITS = {"tol": (0.0, None)}
OUTPUTS = ("output",)
INPUTS = ("file",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="an HDF5 store file")
    parser.add_argument(
        "--tol",
        type=float,
        default=None,
        help="max relative error max|r-f|/max|f| allowed (auto_reduce)",
    )
    parser.add_argument(
        "--kind",
        action="append",
        default=None,
        choices=["isotropic", "bilateral", "reciprocal", "spatially_uniform", "grey"],
        help="apply this reduction whatever its error (repeatable; instead of --tol)",
    )
    parser.add_argument("-o", "--output", required=True, help="output store file")
    parser.add_argument("--force", action="store_true",
                        help="let -o replace the input file (FILE)")
    add_json_flag(parser)


def run(args: argparse.Namespace) -> int:
    from .. import store

    if (args.tol is None) == (args.kind is None):
        raise BRDFValueError("give either --tol T or one or more --kind K")
    from .. import formats

    kind = formats.detect(args.file)
    if formats.FORMATS[kind].opens_to == "material":
        raise BRDFValueError(
            f"FILE {args.file} is a measured {kind.upper()} file; reduce works on store "
            f"tables: `brdf convert {args.file} table.h5` makes one")
    with store.open(args.file) as table:
        if args.tol is not None:
            reduced, report = table.auto_reduce(args.tol)
        else:
            reduced, steps = table, []
            for kind in args.kind:
                reduced, rep = reduced.reduce(kind)
                steps.append(rep["steps"][0])
            mx, rms = store.reduce.relative_errors(table, reduced)
            report = {
                "kinds": list(args.kind),
                "steps": steps,
                "max_rel_error": mx,
                "rms_rel_error": rms,
                "shape_before": list(table.shape),
                "shape_after": list(reduced.shape),
            }
    reduced.save(args.output)
    report.update(input=args.file, output=args.output)
    kinds = ", ".join(report["kinds"]) or "none"
    summary = (
        f"{args.file} -> {args.output}: applied {kinds}; shape {report['shape_before']} -> "
        f"{report['shape_after']}; max rel error {report['max_rel_error']:.3g}, "
        f"rms {report['rms_rel_error']:.3g}"
    )
    emit(args, summary, report)
    return 0
