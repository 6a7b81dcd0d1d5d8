"""``brdf info FILE``: what a BRDF file holds, in any format the toolkit reads.

Store tables (axes, sizes, symmetry, provenance), measurement datasets (samples,
bands, ground truth), fit results, per-texel maps, chain files (runs, ensembles, steps,
verdict), RGL ``.bsdf``, MERL ``.binary`` and goniometer text scans;
the format is recognised by :func:`brdf.formats.detect`.
"""

from __future__ import annotations

import argparse
import os

from ._output import add_json_flag, emit

HELP = "describe a BRDF file: store table, measurement dataset, RGL .bsdf, MERL .binary, scan"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a store table, measurement dataset, .bsdf, .binary or scan")
    add_json_flag(parser)


def _store(path: str) -> tuple[str, dict]:
    from .. import store

    with store.open(path) as table:
        info = table.summary()
    dims = " x ".join(f"{a['name']}={a['size']}" for a in info["axes"])
    sym = ", ".join(k for k, v in info["symmetry"].items() if v) or "none"
    return (
        f"{info['quantity']} {info['axis_set']} table {dims} "
        f"({info['dtype']}, {info['nbytes'] / 2**20:.1f} MiB raw); symmetry: {sym}; "
        f"source: {info['provenance'].get('source')}"
    ), info


def _dataset(ds) -> tuple[str, dict]:
    prov = ds.provenance or {}
    source = prov.get("source")
    wl = ds.wavelengths
    info = {"n_samples": int(ds.n_samples), "quantity": ds.quantity,
            "wavelengths": None if wl is None else wl.tolist(),
            "spatial": ds.positions is not None, "source": source,
            "seed": prov.get("seed"), "plan": (prov.get("plan") or {}).get("kind"),
            "toolkit_version": prov.get("toolkit_version"), "created": prov.get("created")}
    bands = "broadband" if wl is None else f"{wl.size} bands {wl[0]:g}-{wl[-1]:g} nm"
    kind = source.get("type") if isinstance(source, dict) else source
    return (f"measurement dataset: {ds.n_samples} samples, {bands}, {ds.quantity}"
            f"{', spatially varying' if info['spatial'] else ''}; source: {kind}; "
            f"seed {info['seed']}"), info


def _rgl(m) -> tuple[str, dict]:
    info = {"description": m.description, "channels": m.channels, "isotropic": m.isotropic,
            "theta_i": m.theta_i.tolist(), "phi_i": getattr(m.phi_i, "tolist", lambda: m.phi_i)(),
            "wavelengths": None if m.wavelengths is None else list(m.wavelengths),
            "has_negative": bool(m.has_negative), "fields": list(m.fields)}
    colour = "RGB" if m.wavelengths is None else f"{len(m.wavelengths)} wavelengths"
    return (f"RGL measured BRDF {m.description!r}: {colour}, "
            f"{'isotropic' if m.isotropic else 'anisotropic'}, {len(m.theta_i)} incident "
            f"elevations; negative values: {'yes' if m.has_negative else 'no'}"), info


def _merl(m) -> tuple[str, dict]:
    info = {"description": m.description, "shape": [90, 90, 180, 3],
            "unmeasured_fraction": float(m.unmeasured_fraction)}
    return (f"MERL BRDF (theta_h 90 x theta_d 90 x phi_d 180, RGB); "
            f"{100 * info['unmeasured_fraction']:.1f} % not measured"), info


def _fits(path: str) -> tuple[str, dict]:
    from ..fit.result import chosen_fit, fit_names, load_result, verdict_text

    names = fit_names(path)
    chosen = chosen_fit(path)
    rows = []
    for n in names:
        r = load_result(path, n)
        rows.append({"name": n, "model": r.model_name, "fresnel": r.fresnel,
                     "channels": list(r.channels), "bands": None if r.wavelengths is None
                     or r.channels else int(r.wavelengths.size), "rmse": r.rmse,
                     "converged": r.converged, "material": r.traits.to_dict(),
                     "verdict": r.verdict, "chosen": n == chosen})
    def kind(r):
        return "RGB" if r["channels"] else f"{r['bands']} bands" if r["bands"] else "grey"

    text = f"fit results: {len(rows)} fit(s): " + "; ".join(
        f"{r['name']}{' [chosen]' if r['chosen'] else ''} ({kind(r)}, rmse {r['rmse']:.4g}, "
        f"{'converged' if r['converged'] else 'NOT CONVERGED'}"
        f"{', ' + verdict_text(r['verdict']) if r['verdict'] else ''})" for r in rows)
    return text, {"fits": rows}


def _maps(m) -> tuple[str, dict]:
    s = m.summary()
    wl = m.meta.get("wavelengths")
    s["wavelengths"] = None if wl is None else [float(v) for v in wl]
    bands = "" if wl is None else f", {len(wl)} bands {wl[0]:g}-{wl[-1]:g} nm"
    return (f"per-texel maps of {m.model.get('type')}: {s['nx']} x {s['ny']} texels{bands}, "
            f"{s['fitted']} fitted, {s['converged']} converged", s)


def _chains(path: str) -> tuple[str, dict]:
    from ..fit.bayes.chains import describe_chains

    runs = describe_chains(path)
    rows = []
    for name, r in runs.items():
        ens, summ = r["ensembles"], r["summary"] or {}
        rows.append({"run": name, "ensembles": len(ens),
                     "walkers": ens[0]["nwalkers"] if ens else None,
                     "dims": ens[0]["ndim"] if ens else None,
                     "steps": min((e["iteration"] for e in ens), default=0),
                     "saved": r["posterior"], "converged": summ.get("converged"),
                     "reason": summ.get("reason")})

    def state(r):
        if r["converged"] is None:
            return "not finished"
        return "converged" if r["converged"] else "NOT CONVERGED"

    text = f"chain file: {len(rows)} run(s): " + "; ".join(
        f"{r['run']} ({r['ensembles']} ensembles x {r['walkers']} walkers, {r['steps']} steps, "
        f"{state(r)})" for r in rows)
    return text, {"runs": rows}


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .. import formats
    from ..errors import BRDFFormatError

    try:
        kind = formats.detect(args.file)
    except BRDFFormatError:
        if Path(args.file).suffix.lower() not in (".h5", ".hdf5"):
            raise
        kind = "store"  # the store reader says precisely what is wrong with the file
    if kind == "store":
        text, info = _store(args.file)
    elif kind == "fit":
        text, info = _fits(args.file)
    elif kind == "chains":
        text, info = _chains(args.file)
    else:
        obj = formats.open_file(args.file, kind)
        text, info = {"rgl": _rgl, "merl": _merl, "maps": _maps}.get(kind, _dataset)(obj)
    info = {"path": args.file, "format": kind, "file_bytes": os.path.getsize(args.file), **info}
    emit(args, f"{args.file}: {text} ({info['file_bytes'] / 2**20:.1f} MiB on disk)", info)
    return 0
