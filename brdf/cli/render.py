"""``brdf render``: render a material on a unit sphere under spectral lights."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._output import add_json_flag, add_quiet_flag, emit

HELP = "render a material on a sphere under spectral lights (EXR, PNG, JSON report)"
#: value ranges, output and input files checked by brdf.cli._args before run
LIMITS = {"exposure": (-64.0, 64.0)}
OUTPUTS = ("output", "png", "spectral")

_LIGHT_HELP = (
    "NAME[:intensity[:direction]]; NAME is any spectra light (D65, A, FL11, LED-B3, ...), "
    "or led@PEAK[/WIDTH], laser@PEAK[/WIDTH], blackbody@T, daylight@CCT; intensity 1 puts a "
    "white diffuser facing the light at Y = 1; direction x,y,z points from the scene towards "
    "the light (default 0,0,1, the camera side), or p=x,y,z for a point light at that position"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--material", required=True, metavar="SPEC",
                        help="any material: a model spec (lambert:albedo=0.5+ggx:alpha=0.05; "
                             "a value may be rgb(R,G,B) or a CSV spectrum path), model JSON "
                             "(text or .json file), a store table, a fit result "
                             "(fit.h5[#NAME]), per-texel maps, an RGL .bsdf or a MERL "
                             ".binary (RGB data are upsampled to spectra, Mallett-Yuksel "
                             "2019)")
    add_colour_space_flag(parser)
    parser.add_argument("--light", action="append", required=True, metavar="LIGHT",
                        help=_LIGHT_HELP + "; repeat for several lights")
    parser.add_argument("--ambient", metavar="NAME[:intensity[:ka]]",
                        help="ambient term k_a I_a (e.g. D65:0.1 or D65:1:0.05)")
    parser.add_argument("--size", default="256x256", metavar="WxH", help="image size (256x256)")
    parser.add_argument("--wavelengths", default="380:780:10", metavar="START:STOP:STEP",
                        help="band grid in nm (380:780:10)")
    parser.add_argument("--observer", default="CIE 1931 2", help="CIE 1931 2 | CIE 1964 10")
    parser.add_argument("--space", default="linear Rec.709",
                        help="linear output space of the EXR (linear Rec.709)")
    parser.add_argument("--white-balance", default="none", choices=("none", "scene"),
                        help="none: the lights' colour shows; scene: adapt (Bradford) to D65")
    parser.add_argument("--exposure", type=float, default=0.0, help="PNG exposure in stops")
    parser.add_argument("--tonemap", default="clip", choices=("clip", "reinhard"),
                        help="PNG tone mapping")
    parser.add_argument("--no-plan", action="store_true", help="render everything (no plan)")
    parser.add_argument("--no-compare", action="store_true",
                        help="skip the full reference render (no dE00_vs_full)")
    parser.add_argument("--reference", metavar="SPEC",
                        help="also render this material (any --material kind) in the same "
                             "scene and report the CIEDE2000 between the two images (e.g. the "
                             "measured file against its fit)")
    parser.add_argument("-o", "--output", required=True, metavar="OUT.exr",
                        help="float32 linear EXR")
    parser.add_argument("--png", metavar="OUT.png", help="also write an sRGB 8-bit PNG")
    parser.add_argument("--spectral", metavar="OUT.exr", help="also write a spectral EXR")
    add_json_flag(parser)
    add_quiet_flag(parser)


def add_colour_space_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--colour-space", default="sRGB", metavar="NAME",
                        help="linear RGB space of rgb(R,G,B) values in model specs (a "
                             "colour-science name: sRGB, ACEScg, Display P3, ...; default sRGB)")


def parse_colour_space(text: str) -> str:
    """``--colour-space``: a colour-science RGB space name, or one line naming the flag."""
    from ..errors import BRDFValueError
    from ..materials.rgb import check_space

    try:
        return check_space(text)
    except BRDFValueError as exc:
        raise BRDFValueError(str(exc).replace("colour_space", "--colour-space", 1)) from None


def _number(text: str, what: str) -> float:
    from ..errors import BRDFValueError

    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not abs(value) < float("inf"):  # NaN, inf, or not a number at all
        raise BRDFValueError(f"{what} must be a finite number; got {text[:40]!r}")
    return value


def _vector(text: str, what: str):
    from ..errors import BRDFValueError

    parts = text.split(",")
    if len(parts) != 3:
        raise BRDFValueError(f"{what} must be x,y,z; got {text!r}")
    return [_number(p, what) for p in parts]


def parse_spectrum_name(name: str):
    """A spectra light from NAME or NAME@a[/b] (led, laser, blackbody, daylight)."""
    import spectra

    base, at, args = name.partition("@")
    if not at:
        return spectra.light(name)
    first, _, second = args.partition("/")
    key = base.strip().lower()
    if key in ("led", "laser"):
        kw = {"peak": _number(first, f"{base} peak (nm)")}
        if second:
            kw["width"] = _number(second, f"{base} width (nm)")
        spd = spectra.light(key, **kw)
    elif key == "blackbody":
        spd = spectra.light("blackbody", T=_number(first, "blackbody temperature (K)"))
    else:
        spd = spectra.light(key, cct=_number(first, f"{base} CCT (K)"))
    return spd.with_name(name)


def parse_light(text: str):
    """``NAME[:intensity[:direction | p=position]]`` -> a light."""
    from ..render import DirectionalLight, PointLight

    parts = text.split(":")
    spd = parse_spectrum_name(parts[0])
    intensity = _number(parts[1], f"--light {text!r} intensity") if len(parts) > 1 else 1.0
    where = parts[2] if len(parts) > 2 else "0,0,1"
    if where.startswith("p="):
        position = _vector(where[2:], f"--light {text!r} position")
        reach = sum(v * v for v in position) ** 0.5
        if not reach > 1.0:  # the commands render the unit sphere at the origin
            from ..errors import BRDFValueError

            raise BRDFValueError(
                f"--light {text!r}: the point light lies inside the rendered unit sphere "
                f"(|p| = {reach:.3g} <= 1), so it lights no surface the camera sees; "
                "give a position with |p| > 1")
        return PointLight(spd, intensity, position, name=parts[0])
    return DirectionalLight(spd, intensity, _vector(where, f"--light {text!r} direction"),
                            name=parts[0])


def parse_ambient(text: str):
    from ..render import Ambient

    parts = text.split(":")
    spd = parse_spectrum_name(parts[0])
    intensity = _number(parts[1], "--ambient intensity") if len(parts) > 1 else 1.0
    ka = _number(parts[2], "--ambient ka") if len(parts) > 2 else 1.0
    return Ambient(spd, intensity, ka, name=parts[0])


def parse_size(text: str) -> tuple[int, int]:
    from ..errors import BRDFValueError

    w, x, h = text.lower().partition("x")
    try:
        size = (int(w), int(h))
    except ValueError:
        size = (0, 0)
    if not x or min(size) < 1:
        raise BRDFValueError(f"--size must be WxH with positive integers; got {text!r}")
    return size


def parse_grid(text: str):
    import numpy as np

    from ..errors import BRDFValueError

    parts = text.split(":")
    if len(parts) != 3:
        raise BRDFValueError(f"--wavelengths must be START:STOP:STEP (nm); got {text!r}")
    a, b, s = (_number(p, "--wavelengths") for p in parts)
    if not all(np.isfinite((a, b, s))) or s <= 0 or b < a:
        raise BRDFValueError(f"--wavelengths needs finite numbers, STOP >= START and STEP > 0; "
                             f"got {text!r}")
    from .._budget import require_memory

    count = np.floor((b - a) / s + 0.5) + 1
    # the colour weights interpolate through an L x L matrix (spectra.weights.interp_matrix)
    require_memory(8.0 * count * count, "--wavelengths", f"{text} ({count:.4g} bands)")
    return np.arange(a, b + 0.5 * s, s)


def image_delta_e00(a, b) -> dict:
    """CIEDE2000 statistics between two renders of one scene (RenderReports), over the
    pixels :func:`brdf.render.compare_renders` compares (the object's lit pixels)."""
    from ..render import compare_renders

    return compare_renders(a, b).stats


def run(args: argparse.Namespace) -> int:
    from ..render import default_scene, render, write_exr, write_png, write_spectral_exr

    width, height = parse_size(args.size)
    from ..materials import load

    space = parse_colour_space(args.colour_space)
    material = load(args.material, what="--material", colour_space=space)
    lights = [parse_light(t) for t in args.light]
    ambient = parse_ambient(args.ambient) if args.ambient else None
    scene = default_scene(material, lights, ambient=ambient, width=width, height=height)
    wb = None if args.white_balance == "none" else "scene"
    image, report = render(
        scene, wavelengths=parse_grid(args.wavelengths), observer=args.observer,
        space=args.space, white_balance=wb, plan=not args.no_plan,
        compare_full=not args.no_compare, spectral=bool(args.spectral),
        progress=not (args.quiet or args.json),
    )
    meta = report.metadata()
    meta["material"] = args.material
    write_exr(args.output, image, meta)
    if args.png:
        write_png(args.png, image, exposure=args.exposure, tonemap=args.tonemap,
                  metadata={"observer": args.observer, "white_balance": args.white_balance})
    if args.spectral:
        write_spectral_exr(args.spectral, report.spectral, report.wavelengths_used, meta)
    payload = {"path": str(args.output), "png": args.png, "spectral": args.spectral,
               **report.to_dict()}
    versus = ""
    if args.reference:
        ref = load(args.reference, what="--reference", colour_space=space)
        ref_scene = default_scene(ref, lights, ambient=ambient, width=width, height=height)
        _, ref_report = render(ref_scene, wavelengths=parse_grid(args.wavelengths),
                               observer=args.observer, space=args.space, white_balance=wb,
                               plan=not args.no_plan, compare_full=False, progress=False)
        payload["dE00_vs_reference"] = de = image_delta_e00(report, ref_report)
        payload["reference"] = args.reference
        versus = (f", dE00 vs {Path(args.reference).name} over {de['pixels']} lit object "
                  f"pixels: median {de['median']:.3g}, p95 {de['p95']:.3g}, "
                  f"max {de['max']:.3g}")
    payload["size"] = [width, height]
    payload["wavelengths_used"] = report.wavelengths_used.tolist()
    de = report.dE00_vs_full
    summary = (
        f"rendered {width}x{height} -> {args.output}: {report.wavelengths_used.size}/"
        f"{report.wavelengths.size} bands, {len(report.lights_used)}/{len(lights)} lights, "
        f"{len(report.left_out)} item(s) left out, {report.seconds:.3f} s"
        + (f", dE00 vs full max {de['max']:.3g}" if de else "") + versus
    )
    emit(args, summary, payload)
    return 0
