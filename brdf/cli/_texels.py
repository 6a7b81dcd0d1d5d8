"""``brdf fit DATA --model NAME --per-texel [--scheduler ADDRESS] [--block N] -o MAPS``.

The per-texel options of ``brdf fit`` (not a command of its own: the leading
underscore keeps it out of the command list).  :func:`add_arguments` adds only
the options that ``brdf fit`` does not have; :func:`run` reads the shared ones
(``data``, ``model``, ``output``, ``loss``, ``fix``, ``init``, ``spectral``,
``nan_policy``, ``json``, ``quiet``) when they are there.
"""

from __future__ import annotations

import argparse
import json

from ._output import emit, name_value_pairs

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the per-texel options (those ``parser`` does not already have)."""
    g = parser.add_argument_group("per-texel fitting (spatially varying data)")
    taken = set(getattr(parser, "_option_string_actions", {}))

    def add(flag, **kw):
        if flag not in taken:  # never clash with an option of the host command
            g.add_argument(flag, **kw)

    add("--per-texel", action="store_true",
        help="fit every texel (unique x, y) of DATA on dask; write parameter maps to -o MAPS "
             "(resumes an interrupted run)")
    add("--scheduler", metavar="ADDRESS", default=None,
        help="dask.distributed scheduler address (tcp://host:8786), or processes, threads, "
             "synchronous (default: a local process pool from 64 texels on)")
    add("--block", type=int, default=None, metavar="N",
        help="texels per dask task and per done mark (default: four blocks a worker, "
             "at most 1024 for the models of the compiled block path, else 64; a resumed "
             "run keeps its own)")
    add("--workers", type=int, default=None, metavar="N",
        help="local pool size (default: the CPU count)")
    add("--mcmc", default=None, metavar="N|IX,IY;...",
        help="also sample the posterior of N texels (or of the listed ones)")
    add("--mcmc-steps", type=int, default=2000, metavar="N",
        help="max_steps of each texel's sampler (default 2000)")
    add("--overwrite", action="store_true",
        help="start the maps again instead of resuming them")
    add("--timeout", type=float, default=10.0, metavar="S",
        help="seconds to wait for the scheduler address (default 10)")


def _mcmc_arg(text: str | None):
    from ..errors import BRDFValueError

    if text is None:
        return None
    t = text.strip()
    if t.isdigit():
        return int(t)
    try:
        return [tuple(int(v) for v in p.split(",")) for p in t.split(";") if p.strip()]
    except ValueError as exc:
        raise BRDFValueError(f"--mcmc expects a count N or texels 'IX,IY;IX,IY'; got {text!r}") \
            from exc


def run(args: argparse.Namespace) -> int:
    from ..errors import BRDFValueError
    from ..fit.texels import fit_texels
    from ..fit.texels.maps import load_maps

    models = getattr(args, "model", None) or []
    if isinstance(models, str):
        models = [models]
    if len(models) != 1 or getattr(args, "all", False):
        also = " and --all" if getattr(args, "all", False) else ""
        raise BRDFValueError("--per-texel fits one model: give exactly one --model NAME "
                             f"(got {len(models)}{also})")
    model = models[0].strip()
    model = json.loads(model) if model.startswith("{") else model
    if not getattr(args, "output", None):
        raise BRDFValueError("--per-texel needs -o MAPS: the HDF5 file of the parameter maps")
    options = {}
    if getattr(args, "fix", None):
        options["fixed"] = name_value_pairs(args.fix, "--fix")
    if getattr(args, "init", None):
        options["initial"] = name_value_pairs(args.init, "--init")
    for key in ("spectral", "nan_policy"):
        if getattr(args, key, None) is not None:
            options[key] = getattr(args, key)
    quiet = getattr(args, "quiet", False) or getattr(args, "json", False)
    opt = {k: getattr(args, k, d) for k, d in (
        ("block", None), ("scheduler", None), ("workers", None), ("overwrite", False),
        ("timeout", 10.0), ("mcmc", None), ("mcmc_steps", 2000))}
    res = fit_texels(model, args.data, args.output, loss=getattr(args, "loss", None),
                     block=opt["block"], scheduler=opt["scheduler"], workers=opt["workers"],
                     overwrite=opt["overwrite"], timeout=opt["timeout"], progress=not quiet,
                     mcmc=_mcmc_arg(opt["mcmc"]),
                     mcmc_options={"max_steps": opt["mcmc_steps"]}, **options)
    maps = load_maps(args.output).summary()
    payload = {**res.to_dict(), "maps": maps}
    summary = (f"{maps['fitted']}/{maps['texels_with_data']} texels fitted "
               f"({maps['converged']} converged, {maps['failed']} failed) in "
               f"{res.seconds:.1f} s ({res.texels_per_second:.1f} texels/s, {res.scheduler}; "
               f"{res.blocks_skipped} of {res.n_blocks} blocks already done); maps in "
               f"{args.output}")
    emit(args, summary, payload)
    return 0 if maps["complete"] and maps["failed"] == 0 and \
        maps["converged"] == maps["fitted"] else 3
