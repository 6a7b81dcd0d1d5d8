"""``brdf fit DATA --model NAME|--all [--loss ...] [--json] [-o RESULT]``.

Fits one model (or every available one) to a measurement dataset, a store table
or a measured material file read by :mod:`brdf.io` (sampled at ``--samples``
random pairs; RGB data are fitted on every channel at once unless ``--channel``
picks one) and prints one summary line per model,
or JSON (one object; a list with ``--all``).  Exit code 0, 1 for a user error,
3 when a fit did not converge or failed.  ``-o`` stores the results in HDF5 (one
group per model); ``--plot`` writes the error-vs-run-time PNG of a comparison.
"""

from __future__ import annotations

import argparse
import json

from ._output import add_json_flag, add_quiet_flag, emit, name_value_pairs, to_jsonable

HELP = "fit analytic models to a measured BRDF; report error against run time"
#: value ranges, output and input files checked by brdf.cli._args before run
LIMITS = {"samples": (1, None), "block": (1, 2**31 - 1), "workers": (1, 4096),
          "mcmc_steps": (1, None), "timeout": (1e-3, 1e6), "max_seconds": (1e-3, 1e6)}
OUTPUTS = ("output", "plot")
INPUTS = ("data",)

_JSON_KEYS = ("model", "params", "stderr", "metrics", "fit_seconds", "eval_ns_per_sample",
              "converged", "fit_status", "message", "loss", "aic", "bic", "rmse", "rel_error",
              "n_params", "n_evaluations", "fixed", "model_dict", "fresnel", "channels",
              "colour_space", "verdict")


_DIFFUSE = ("lambert", "oren_nayar")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..fit.losses import LOSSES

    parser.add_argument("data", metavar="DATA",
                        help="measurement dataset (.h5 from brdf generate), store table (spectral "
                             "or RGB), RGL .bsdf, MERL .binary or goniometer scan")
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--model", action="append", metavar="SPEC",
                       help="model spec: lambert+ggx, ggx:fresnel=schlick, "
                            "lambert+ggx:alpha=0.1, JSON, a .json file or a fit result "
                            "(its model seeds the fit); a microfacet lobe beside a diffuse "
                            "one is a dielectric coat, alone a conductor (repeatable); "
                            "datadriven or bivariate: a tabulated model (Dupuy 2015 / "
                            "Romeiro 2008, brdf.fit.tabulated), alone; auto: the ladder of "
                            "brdf.verdict.ladder, ranked by the dE00 of its renders")
    which.add_argument("--all", action="store_true",
                       help="fit every model of brdf.models.available() and lambert + each "
                            "glossy one")
    parser.add_argument("--loss", choices=LOSSES, default=None,
                        help="fit loss (default wls when the data carry sigma, else cosine)")
    parser.add_argument("--fix", action="append", metavar="NAME=VALUE",
                        help="hold a parameter fixed (repeatable)")
    parser.add_argument("--init", action="append", metavar="NAME=VALUE",
                        help="starting value of a parameter (repeatable)")
    parser.add_argument("--spectral", choices=("per_band", "shared"), default="per_band",
                        help="spectral parameters per band (default) or shared by all bands")
    parser.add_argument("--nan-policy", choices=("raise", "omit"), default="raise")
    parser.add_argument("--instrument", action="store_true",
                        help="average the model over the dataset's declared apertures, as "
                             "its instrument measured it (slower: the scipy path)")
    parser.add_argument("--channel", choices=("R", "G", "B"), default=None,
                        help="RGB data: fit this channel only (default: all three at once, "
                             "shared lobe shape, per-channel albedo and Fresnel)")
    parser.add_argument("--samples", type=int, default=4000,
                        help="measured material files: random direction pairs drawn from "
                             "the material (uniform, theta <= 80 deg, seed 0; default 4000)")
    parser.add_argument("-o", "--output", metavar="RESULT",
                        help="store the result(s) in this HDF5 file (one group per model)")
    parser.add_argument("--verdict-light", default="FL11", metavar="LIGHT",
                        help="the second light of the colour verdict (dE00 of renders of the "
                             "fit vs the measured material, beside D65; any spectra light: "
                             "FL11 (default), LED-B3, A, ...)")
    parser.add_argument("--max-seconds", type=float, default=None, metavar="S",
                        help="wall-time budget: --model auto, of the whole ladder (models "
                             "not begun when it is spent are listed as skipped); one model, "
                             "of its fit (the best point so far is kept and reported "
                             "NOT CONVERGED (time_budget))")
    parser.add_argument("--plot", metavar="PNG", help="error vs run time plot (PNG)")
    parser.add_argument("--report", action="store_true", help="print the full report() text")
    add_json_flag(parser)
    add_quiet_flag(parser)
    from ._texels import add_arguments as _texel_arguments  # --per-texel (brdf.fit.texels)

    _texel_arguments(parser)


def _model_arg(text: str):
    from ..materials import model_of

    return model_of(text, what="--model")


def _data(args: argparse.Namespace):
    """The DATA argument as fit data (RGB materials: all channels, or ``--channel``)."""
    from ..fit import as_fit_data

    if args.channel is None:
        return as_fit_data(args.data, nan_policy=args.nan_policy, n_samples=args.samples)
    from ..io.resample import random_samples
    from ..materials import load

    material = load(args.data, what="DATA")
    if not material.traits.is_rgb:
        from ..errors import BRDFValueError

        raise BRDFValueError(f"--channel applies to RGB data; {args.data} is "
                             f"{material.traits.colour}")
    return as_fit_data(random_samples(material, args.samples, seed=0, channel=args.channel),
                       nan_policy=args.nan_policy)


def _verdicts(args: argparse.Namespace, results) -> None:
    """Each result's verdict in colour (brdf.verdict.colour), against DATA rendered once."""
    from ..verdict.colour import reference_of, verdict

    if not results:
        return
    ref = reference_of(args.data, light=args.verdict_light)
    for r in results:
        r.verdict = verdict(r, ref)


def _status(r) -> str:
    """``converged``, ``converged, but renders dE00 X from the data`` or NOT CONVERGED (...)."""
    if not r.converged:
        return f"NOT CONVERGED ({r.fit_status})"
    v = r.verdict or {}
    if v.get("available") and not v["looks_like_data"]:
        return (f"converged, but renders dE00 {v['lights']['D65']['median']:.2f} from the "
                f"data (D65 median > {v['threshold']:g})")
    return "converged"


def run(args: argparse.Namespace) -> int:
    if getattr(args, "per_texel", False):  # parameter maps of a spatially varying dataset
        from ._texels import run as _texel_run

        return _texel_run(args)
    from .. import fit as fitmod
    from ..fit.result import verdict_text

    if args.all:
        from .. import models

        single = [n for n in models.available() if n != "sum"]
        # every model alone, and every glossy lobe on a Lambertian base
        names = single + [f"lambert+{n}" for n in single if n not in _DIFFUSE]
    else:
        from ..fit.tabulated import is_tabulated

        if args.model == ["auto"]:
            return _run_auto(args)
        if len(args.model) == 1 and is_tabulated(args.model[0]):
            return _run_tabulated(args)
        names = [_model_arg(m) for m in args.model]
    options = dict(loss=args.loss, fixed=name_value_pairs(args.fix, "--fix") or None,
                   initial=name_value_pairs(args.init, "--init") or None,
                   spectral=args.spectral, nan_policy=args.nan_policy)
    if args.instrument:
        options["instrument"] = True
    many = args.all or len(names) > 1
    if many or args.plot:
        comp = fitmod.compare(names, _data(args), progress=not args.quiet and not args.json,
                              **options)
        results = [r for r in comp.results if r is not None]
        failed = [r for r in comp.rows if r.get("failed")]
        if args.plot:
            comp.plot(args.plot)
    else:
        # the spec's text (validated above) rather than its model: a spec that leaves the
        # Fresnel free lets the fit try the other Fresnel families (fit.initial)
        spec = args.model[0] if isinstance(args.model[0], str) else names[0]
        results = [fitmod.fit(spec, _data(args), max_seconds=args.max_seconds,
                              progress=not args.quiet and not args.json, **options)]
        failed, comp = [], None
    _verdicts(args, results)
    if args.output:
        for r in results:
            r.save(args.output)
    if args.report and not args.json:
        for r in results:
            print(r.report())
    payload_items = []
    for r in results:
        d = r.to_dict()
        payload_items.append({k: d[k] for k in _JSON_KEYS})
    for row in failed:
        payload_items.append({"model": row["model"], "failed": row["failed"], "converged": False})
    if comp is not None:
        summary = comp.report()
        if args.output:
            summary += f"\nresults stored in {args.output}"
        if args.json:
            print(json.dumps(to_jsonable(payload_items)))
        else:
            print(summary)
    else:
        r = results[0]
        fres = ", ".join(f"{k} {v}" for k, v in r.fresnel.items())
        bands = f" ({len(r.channels)} channels)" if r.channels else ""
        summary = (f"{r.model_name}{bands}{' [' + fres + ']' if fres else ''}: "
                   f"rmse {r.rmse:.4g} sr^-1, rel. error "
                   f"{r.metrics['rel_error_mean']:.3g}, BIC {r.bic:.6g}, "
                   f"fit {r.fit_seconds:.3f} s, "
                   f"eval {r.eval_ns_per_sample:.1f} ns/sample, "
                   f"{_status(r)}; {verdict_text(r.verdict)}"
                   + (f"; stored in {args.output}" if args.output else ""))
        emit(args, summary, payload_items[0])
    ok = all(r.converged for r in results) and not failed
    return 0 if ok else 3


def _run_tabulated(args: argparse.Namespace) -> int:
    """``--model datadriven`` / ``--model bivariate``: a tabulated model (brdf.fit.tabulated)."""
    from ..fit.result import verdict_text
    from ..fit.tabulated import fit_tabulated

    r = fit_tabulated(args.model[0], args.data, n_samples=args.samples,
                      nan_policy=args.nan_policy)
    _verdicts(args, [r])
    if args.output:
        r.save(args.output)
    if args.report and not args.json:
        print(r.report())
    d = r.to_dict()
    bands = f" ({len(r.channels)} channels)" if r.channels else ""
    summary = (f"{r.model_name}{bands}: rmse {r.rmse:.4g} sr^-1, rel. error "
               f"{r.metrics['rel_error_mean']:.3g}, {r.size_bytes} bytes, "
               f"fit {r.fit_seconds:.3f} s, eval {r.eval_ns_per_sample:.1f} ns/sample; "
               f"{verdict_text(r.verdict)}"
               + (f"; stored in {args.output}" if args.output else ""))
    emit(args, summary, {k: d.get(k) for k in _JSON_KEYS + ("size_bytes", "info")})
    return 0


def _run_auto(args: argparse.Namespace) -> int:
    """``--model auto``: the ladder of brdf.verdict.ladder, ranked by dE00; every fit saved."""
    from ..verdict.ladder import run_ladder, save_ladder

    ladder = run_ladder(args.data, light=args.verdict_light, max_seconds=args.max_seconds,
                        n_samples=args.samples, nan_policy=args.nan_policy,
                        progress=not args.quiet and not args.json)
    if args.output and ladder.results:
        save_ladder(ladder, args.output)
    if args.report and not args.json:
        for r in ladder.results.values():
            print(r.report())
    text = ladder.table() + (f"\nall fits stored in {args.output} (the chosen one is the "
                             f"file's default: {args.output}#{ladder.chosen})"
                             if args.output and ladder.chosen else "")
    emit(args, text, ladder.to_dict())
    return 0 if ladder.chosen is not None else 3
