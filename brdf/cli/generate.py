"""``brdf generate``: a synthetic gonioreflectometer campaign written to HDF5.

Example::

    brdf generate --model ggx --param alpha=0.2 --plan grid \\
        --plan-param theta_o=0:80:10 --wavelengths 400:700:10 --seed 1 -o ggx.h5 --json

Angles on the command line are degrees; see :mod:`brdf.measure.specs` for the
plan kinds and their parameters.  ``--noise none`` turns every noise source off
(detector noise, stray light, saturation and the arms' jitter).
"""

from __future__ import annotations

import argparse
import time

from ._output import add_json_flag, add_quiet_flag, emit

HELP = "simulate a goniometer campaign (model or table -> measurement dataset .h5)"
#: value ranges, output and input files checked by brdf.cli._args before run
LIMITS = {"seed": (0, 2**128 - 1), "fwhm": (0.0, 1000.0)}
OUTPUTS = ("output",)
INPUTS = ("table",)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--model", metavar="SPEC",
                     help="the true material: a model spec as for brdf fit "
                          "(ggx, lambert:albedo=0.3+ggx:alpha=0.1, JSON, a fit result)")
    src.add_argument("--table", metavar="FILE",
                     help="a tabulated or measured material to measure instead of a model: a "
                          "store table (spectral or RGB), an RGL .bsdf, a MERL .binary, a "
                          "fit result or texel maps (RGB is upsampled to spectra)")
    parser.add_argument("--param", action="append", default=[], metavar="K=V",
                        help="model parameter or option (repeatable), e.g. alpha=0.2")
    parser.add_argument("--plan", default="grid",
                        help="grid | inplane | fibonacci | goniometer | pairs (grid)")
    parser.add_argument("--plan-param", action="append", default=[], metavar="K=V",
                        help="plan parameter in degrees (repeatable), e.g. theta_i=0:60:15, "
                             "exposure=0.1, file=arms.csv, x=0,0.5,1")
    parser.add_argument("--wavelengths", default="400:700:10",
                        help="band centres in nm: start:stop:step or a,b,c; 'none' = broadband")
    parser.add_argument("--fwhm", type=float, default=14.0,
                        help="band FWHM in nm (14, NIST STARR); 0 = point sampling")
    parser.add_argument("--light", default="A", help="light source (spectra.light name; A)")
    parser.add_argument("--noise", default="default",
                        help="'default', 'none' (every noise source off) or overrides "
                             "'read_noise=4,frames=8,...'")
    parser.add_argument("--ideal", action="store_true",
                        help="point apertures and perfect alignment (no jitter)")
    parser.add_argument("--seed", type=int, default=None, help="random seed (recorded)")
    parser.add_argument("-o", "--output", default=None,
                        help="output .h5 (default datasets/generated/<model>_<plan>_seed<N>.h5)")
    parser.add_argument("--force", action="store_true",
                        help="let -o replace the input file (--table)")
    add_json_flag(parser)
    add_quiet_flag(parser)


def run(args: argparse.Namespace) -> int:
    import warnings

    from .. import measure
    from ..errors import BRDFWarning
    from ..measure import specs

    start = time.perf_counter()
    if args.model is not None:
        from ..materials import model_dict, model_of

        params = {k: specs.parse_value(v) for k, v in
                  specs.parse_pairs(args.param, "--param").items()}
        source = model_of(args.model, what="--model")
        if params and source.name != "sum":  # a lone lobe: --param may set options too
            from pathlib import Path

            from_file = Path(args.model.partition("#")[0]).is_file()  # a fit result
            base = source.to_dict() if from_file else model_dict(args.model, what="--model")
            source = model_of({**base, **params}, what="--param")
        elif params:  # a sum: prefixed parameter values (ggx.alpha=0.2)
            source = source.with_values(**params)
    else:
        if args.param:
            from ..errors import BRDFValueError

            raise BRDFValueError("--param applies to --model, not to --table")
        from ..materials import load

        source = measure.as_source(load(args.table, what="--table"))
        source.description["file"] = str(args.table)
    plan = specs.plan_from_spec(args.plan, specs.parse_pairs(args.plan_param, "--plan-param"))
    noise = specs.noise_from_spec(args.noise)
    wavelengths = specs.wavelengths_from_spec(args.wavelengths, "--wavelengths")
    kw = dict(wavelengths=wavelengths, fwhm=args.fwhm if wavelengths is not None else 0.0,
              light=args.light)
    if args.ideal or args.noise.lower() == "none":
        kw.update(arm_jitter=0.0, sample_jitter=0.0)
    if args.ideal:
        kw.update(source_half_angle=0.0, detector_half_angle=0.0)
    from .._budget import require_memory

    bands = 1 if wavelengths is None else int(wavelengths.size)
    # values, sigma and the noise model's temporaries: about eight float64 per sample and band
    require_memory(64.0 * len(plan) * bands, "--plan-param x --wavelengths",
                   f"{len(plan)} geometries x {bands} bands")
    instrument = measure.Instrument(**kw)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BRDFWarning)
        ds, path = measure.generate(source, plan, instrument, noise, seed=args.seed,
                                    path=args.output, progress=False if args.quiet else None)
    dropped = ds.provenance["plan"]["n_dropped"]
    seconds = time.perf_counter() - start
    wl = ds.wavelengths
    bands = "broadband" if wl is None else f"{wl.size} bands {wl[0]:g}-{wl[-1]:g} nm"
    summary = (f"wrote {path}: {ds.n_samples} samples x {bands} "
               f"(source {ds.provenance['source'].get('type')}, plan {plan.kind}, "
               f"seed {ds.provenance['seed']}"
               + (f", {dropped} unreachable geometries dropped" if dropped else "")
               + f") in {seconds:.2f} s")
    payload = {
        "path": str(path), "n_samples": ds.n_samples,
        "wavelengths": None if wl is None else wl.tolist(),
        "source": ds.provenance["source"], "seed": ds.provenance["seed"],
        "plan": ds.provenance["plan"], "noise": "none" if not noise.enabled else noise.to_dict(),
        "n_dropped": dropped, "quantity": ds.quantity, "seconds": seconds,
        "warnings": [str(w.message) for w in caught],
    }
    emit(args, summary, payload)
    return 0
