"""``brdf plot``: lobe plots of a measured material against fits, and renders with dE00."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._output import add_json_flag, add_quiet_flag, emit

HELP = "plot a measured material against fits: in-plane/polar lobes and renders with dE00"
#: value ranges, output and input files checked by brdf.cli._args before run
LIMITS = {"exposure": (-64.0, 64.0)}
OUTPUTS = ("output", "spheres")
INPUTS = ("measured", "fits")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from .render import _LIGHT_HELP, add_colour_space_flag

    parser.add_argument("measured", metavar="MEASURED",
                        help="the reference material: any material spec (an RGL .bsdf, a "
                             "MERL .binary, a store table, a fit result, a model spec)")
    parser.add_argument("fits", nargs="*", metavar="FIT",
                        help="materials to compare with it (fit.h5[#NAME], model specs, ...)")
    parser.add_argument("-o", "--output", required=True, metavar="LOBES.png",
                        help="PNG of the in-plane (log f_r) and polar lobe plots")
    parser.add_argument("--spheres", metavar="SPHERES.png",
                        help="PNG of the sphere renders and dE00 maps "
                             "(default: LOBES_spheres.png)")
    parser.add_argument("--no-spheres", action="store_true", help="skip the sphere renders")
    parser.add_argument("--theta-i", default="0,30,60", metavar="DEG[,DEG...]",
                        help="incidence angles in DEGREES, in [0, 90) (default 0,30,60)")
    parser.add_argument("--bands", metavar="NM[,NM...]",
                        help="plot these wavelengths (nm) instead of the measured "
                             "material's channels (spectral default: 450,550,650)")
    add_colour_space_flag(parser)
    parser.add_argument("--light", action="append", metavar="LIGHT",
                        help=_LIGHT_HELP + "; repeat for several lights (default D65)")
    parser.add_argument("--size", default="128x128", metavar="WxH",
                        help="sphere image size (128x128)")
    parser.add_argument("--wavelengths", default="380:780:10", metavar="START:STOP:STEP",
                        help="renderer band grid in nm (380:780:10)")
    parser.add_argument("--exposure", type=float, default=0.0,
                        help="display exposure of the renders in stops")
    parser.add_argument("--tonemap", default="clip", choices=("clip", "reinhard"),
                        help="display tone mapping of the renders")
    add_json_flag(parser)
    add_quiet_flag(parser)


def _numbers(text: str, what: str) -> list[float]:
    from ..errors import BRDFValueError

    try:
        return [float(p) for p in text.split(",") if p.strip()] or [float("nan")]
    except ValueError:
        raise BRDFValueError(f"{what} must be comma-separated numbers; got {text!r}") from None


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from ..plots import check_incidences, plot
    from .render import parse_colour_space, parse_grid, parse_light, parse_size

    theta_deg = check_incidences(_numbers(args.theta_i, "--theta-i"), "--theta-i (degrees)",
                                 degrees=True)
    bands = _numbers(args.bands, "--bands") if args.bands else None
    width, height = parse_size(args.size)
    lights = [parse_light(t) for t in (args.light or ["D65"])]
    spheres = None
    if not args.no_spheres:
        out = Path(args.output)
        spheres = args.spheres or str(out.with_name(f"{out.stem}_spheres{out.suffix or '.png'}"))
    from ..materials import load

    space = parse_colour_space(args.colour_space)
    mats = [load(args.measured, what="MEASURED", colour_space=space)]
    mats += [load(f, what=f"FIT {f!r}", colour_space=space) for f in args.fits]
    from ..plots import short_name

    names = [short_name(s) for s in [args.measured, *args.fits]]
    result = plot(mats, args.output, theta_i=np.radians(theta_deg), names=names, bands=bands,
                  lights=lights, spheres_path=spheres, size=(width, height),
                  wavelengths=parse_grid(args.wavelengths), exposure=args.exposure,
                  tonemap=args.tonemap)
    de = result["dE00"] or {}
    stats = "; ".join(f"{n}: dE00 over {s['pixels']} lit sphere pixels median "
                      f"{s['median']:.3g}, p95 {s['p95']:.3g}, max {s['max']:.3g}"
                      for n, s in de.items())
    summary = (f"plotted {len(mats)} material(s) at θi = "
               f"{', '.join(f'{t:g}' for t in theta_deg)} deg -> {', '.join(result['paths'])}"
               + (f" ({stats})" if stats else ""))
    emit(args, summary, {**result, "theta_i_deg": theta_deg.tolist(),
                         "lights": [li.describe() for li in lights]})
    return 0
