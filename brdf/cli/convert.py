"""``brdf convert IN OUT``: export a material to Mitsuba 3, or convert measured formats.

See :mod:`brdf.io.convert` for the table of conversions.
"""

from __future__ import annotations

import argparse

from ._output import add_json_flag, add_quiet_flag, emit

HELP = "export any material to Mitsuba 3 (.xml/.json); RGL/MERL/scans to store HDF5 or MERL"
#: value ranges, output and input files checked by brdf.cli._args before run
LIMITS = {"n_theta": (2, None), "n_phi": (1, None)}
OUTPUTS = ("output",)
INPUTS = ("input",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="IN",
                        help="a material (fit.h5[#NAME], model spec or JSON, RGL .bsdf) for "
                             "Mitsuba; an RGL, MERL or scan file for .h5/.binary")
    parser.add_argument("output", metavar="OUT",
                        help="output file: .xml or .json (Mitsuba 3), .h5 (store table / "
                             "dataset), .binary (MERL), .bsdf (RGL, any isotropic "
                             "material)")
    parser.add_argument("--grid", choices=("half_diff", "isotropic"), default="half_diff",
                        help="RGL -> store: theta_h/theta_d/phi_d (default) or "
                             "theta_i/theta_o/phi_d axes")
    parser.add_argument("--n-theta", type=int, default=45,
                        help="RGL -> store: samples per polar axis (45)")
    parser.add_argument("--n-phi", type=int, default=90,
                        help="RGL -> store: azimuth samples on [0, 2pi) (90)")
    parser.add_argument("--theta-max", type=float, default=88.0,
                        help="RGL -> store: largest polar angle of theta_i/theta_o grids and "
                             "the cos(theta_o) floor, in degrees (88)")
    parser.add_argument("--unmeasured", choices=("keep", "zero"), default="keep",
                        help="MERL -> store: keep the negative 'not measured' markers or zero them")
    parser.add_argument("--strict", action="store_true",
                        help="Mitsuba: refuse an export that is not exact (default: export the "
                             "nearest plugin, flag it and measure its error)")
    parser.add_argument("--variant", metavar="NAME", default=None,
                        help="Mitsuba: the variant the file is for (scalar_rgb, "
                             "scalar_spectral, llvm_ad_spectral ...); a spectral one gets "
                             "RGB-fitted eta/k as spectra (default: RGB values, exact in "
                             "the RGB variants)")
    parser.add_argument("--bsdf-only", action="store_true",
                        help="Mitsuba .xml: write the <bsdf> alone (in a <scene>, for an "
                             "<include>) instead of a scene that renders as it is (the "
                             "material on a sphere under a light, a camera)")
    parser.add_argument("--channels", choices=("rgb", "spectral"), default="rgb",
                        help="RGL .bsdf output: an rgb field (default; grey or RGB "
                             "materials) or spectra + wavelengths (any material)")
    parser.add_argument("--approximate", action="store_true",
                        help="accepted for compatibility: approximations are the default now")
    add_json_flag(parser)
    add_quiet_flag(parser)


def run(args: argparse.Namespace) -> int:
    from ..errors import BRDFValueError
    from ..io.convert import convert

    if not 0.0 < args.theta_max <= 90.0:
        raise BRDFValueError(f"--theta-max is in degrees, in (0, 90]; got {args.theta_max!r}")
    rep = convert(args.input, args.output, strict=args.strict, grid=args.grid,
                  n_theta=args.n_theta, n_phi=args.n_phi, theta_max_deg=args.theta_max,
                  unmeasured=args.unmeasured, progress=False if args.quiet else None,
                  variant=args.variant, bsdf_only=args.bsdf_only,
                  channels=args.channels)
    if rep.get("kind") == "mitsuba":
        err = rep.get("error_vs_mitsuba") or {}
        how = "exact" if rep["exact"] else "APPROXIMATE: " + "; ".join(rep["approximations"])
        meas = (f"; vs Mitsuba 3 median rel. {err['median_rel']:.2g}, max {err['max_rel']:.2g}"
                f" ({err['n']} pairs, {rep['checked_in']})" if err.get("measured") else
                f"; error not measured ({err.get('why', 'skipped')})")
        what = {"render": f"a Mitsuba 3 scene to {args.output} (renders as it is, "
                          f"mitsuba -m {args.variant or 'scalar_rgb'} {args.output}: "
                          f"{rep['plugin']} on a sphere under a light, a camera",
                "bsdf": f"the Mitsuba 3 {rep['plugin']} <bsdf> alone to {args.output} (",
                "dict": f"the Mitsuba 3 {rep['plugin']} BSDF dict to {args.output} ("}
        sep = "; " if rep["scene"] == "render" else ""
        summary = f"wrote {what[rep['scene']]}{sep}{how}){meas}"
    elif rep.get("kind") == "rgl":
        e = rep.get("resampling_error")
        err = (f"; resampling error of f_r cos(theta_o) at {e['n']} random pairs: median "
               f"{e['median']:.2g}, p99 {e['p99']:.2g}" if e else "")
        fields = ", ".join(f"{k} {'x'.join(map(str, s))}" for k, s in rep["fields"].items())
        summary = (f"wrote the RGL .bsdf {args.output} ({rep['channels']}, {rep['bytes']} "
                   f"bytes: {fields}){err}")
    else:
        extra = ""
        if "resampling_error" in rep:
            e = rep["resampling_error"]
            extra = (f" (resampling error: median {e['median_rel']:.2e}, "
                     f"nrmse {e['nrmse']:.2e})")
        summary = f"converted {args.input} ({rep['kind']}) -> {', '.join(rep['written'])}{extra}"
    emit(args, summary, rep)
    return 0
