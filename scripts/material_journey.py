"""From a measured RGB file to colour, with every step's error and time: the user's journey.

For each RGL file given (default: the two in ../shared/data/rgl), run what a new user runs
(`brdf fit FILE --model lambert+ggx -o fit.h5`, `brdf render` of the fit and of the file
under D65, A, FL11 and an LED, `brdf convert fit.h5 scene.xml`) through the library and
print a Markdown table: the fit's error per channel on held-out pairs, the CIEDE2000
between the measured and the fitted material rendered in the same scene, the Mitsuba 3
export's error, and the seconds of each step.

    python3 scripts/material_journey.py [FILE.bsdf ...] [--size 96] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

LIGHTS = ("D65", "A", "FL11", "LED-B3")


def journey(path: Path, size: int, out: Path) -> dict:
    from brdf.cli.render import image_delta_e00, parse_light
    from brdf.fit import fit
    from brdf.io.convert import convert
    from brdf.io.resample import random_samples
    from brdf.materials import load
    from brdf.render import default_scene, render

    row: dict = {"file": path.name, "seconds": {}}
    t = time.perf_counter()
    measured = load(path)
    res = fit("lambert+ggx", measured)
    row["seconds"]["fit"] = time.perf_counter() - t
    row["fresnel"] = res.fresnel
    row["params"] = {k: np.round(np.atleast_1d(v), 4).tolist() for k, v in res.params.items()}
    held = random_samples(measured, 4000, seed=1)  # pairs the fit did not see
    got = res.material.eval(held["wi"], held["wo"])
    ref = held["values"]
    rel = np.abs(got - ref) / np.maximum(np.abs(ref), 1e-3 * np.abs(ref).max())
    row["per_channel"] = {c: {"rmse": float(np.sqrt(np.mean((got[:, k] - ref[:, k]) ** 2))),
                              "median_rel": float(np.median(rel[:, k]))}
                          for k, c in enumerate(res.channels)}
    fit_path = out / f"{path.stem}.fit.h5"
    res.save(fit_path)
    row["dE00"] = {}
    for name in LIGHTS:
        light = [parse_light(f"{name}:1:1,1,2")]
        t = time.perf_counter()
        _, a = render(default_scene(load(fit_path), light, width=size, height=size),
                      compare_full=False, progress=False)
        row["seconds"][f"render fit {name}"] = time.perf_counter() - t
        _, b = render(default_scene(measured, light, width=size, height=size),
                      compare_full=False, progress=False)
        row["dE00"][name] = image_delta_e00(a, b)
    t = time.perf_counter()
    rep = convert(fit_path, out / f"{path.stem}.xml")
    row["seconds"]["convert"] = time.perf_counter() - t
    row["mitsuba"] = {"plugin": rep["plugin"], "exact": rep["exact"],
                      "error": rep.get("error_vs_mitsuba")}
    return row


def markdown(rows: list[dict]) -> str:
    lines = ["| file | channel | rmse (sr^-1) | median rel. error |", "|---|---|---:|---:|"]
    for r in rows:
        for c, e in r["per_channel"].items():
            lines.append(f"| {r['file']} | {c} | {e['rmse']:.4g} | {e['median_rel']:.3g} |")
    lines += ["", "| file | light | dE00 median | p95 | max |", "|---|---|---:|---:|---:|"]
    for r in rows:
        for light, d in r["dE00"].items():
            lines.append(f"| {r['file']} | {light} | {d['median']:.3g} | {d['p95']:.3g} | "
                         f"{d['max']:.3g} |")
    lines += ["", "| file | Mitsuba plugin | exact | median rel. vs Mitsuba | max |",
              "|---|---|---|---:|---:|"]
    for r in rows:
        m, e = r["mitsuba"], r["mitsuba"]["error"] or {}
        lines.append(f"| {r['file']} | {m['plugin']} | {m['exact']} | "
                     f"{e.get('median_rel', float('nan')):.2g} | "
                     f"{e.get('max_rel', float('nan')):.2g} |")
    lines += ["", "| file | step | seconds |", "|---|---|---:|"]
    for r in rows:
        for step, s in r["seconds"].items():
            lines.append(f"| {r['file']} | {step} | {s:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    here = Path(__file__).resolve().parents[1]
    default = sorted((here.parent / "shared" / "data" / "rgl").glob("*_rgb.bsdf"))
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="*", type=Path, default=default)
    p.add_argument("--size", type=int, default=96)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if not args.files:
        print("material_journey: no RGL files given and none in ../shared/data/rgl",
              file=sys.stderr)
        return 1
    with tempfile.TemporaryDirectory() as tmp:
        rows = [journey(f, args.size, Path(tmp)) for f in args.files]
    print(json.dumps(rows, indent=1) if args.json else markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
