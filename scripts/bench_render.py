"""Benchmark: spectral render of 512 x 512 pixels, 3 lights, 31 bands, analytic material.

Target (issue 8): < 2 s on this machine.  Reports the best of ``--repeat`` runs
(the first call compiles the models' numba kernels and is not counted), for the
full render and the planned one, and the plan's dE00 against the full render.

    python3 scripts/bench_render.py            # 512 x 512, 3 repeats
    python3 scripts/bench_render.py --quick    # 512 x 512, 1 repeat (after warm-up)
    python3 scripts/bench_render.py --plan     # + the plan cases of docs/render.md
    python3 scripts/bench_render.py --json
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

import spectra
from brdf import models
from brdf.bench.render import scene_under_test  # the suite's headline scene
from brdf.render import DirectionalLight, default_scene, delta_e00, render


def plan_cases(size: int) -> list[dict]:
    """The docs' table: what the plan leaves out, the time it saves, its dE00."""
    import colour

    red = spectra.Spectrum.from_sd(colour.SDS_COLOURCHECKERS["ColorChecker N Ohta"]["red"].copy())
    mat = models.create("lambert", albedo=red) + models.create("ggx", alpha=0.1)
    key = (0.3, 0.3, 1.0)
    led = spectra.light("led", peak=450.0, width=20.0)
    cases = {
        "LED 450/20": [DirectionalLight(led, 1.0, key)],
        "laser 532 (2 nm)": [DirectionalLight(spectra.light("laser", peak=532.0, width=2.0),
                                              1.0, key)],
        "D65 + A at 1e-4, same direction": [DirectionalLight("D65", 1.0, key),
                                            DirectionalLight("A", 1e-4, key)],
        "D65 + A at 1e-4 from -x": [DirectionalLight("D65", 1.0, key),
                                    DirectionalLight("A", 1e-4, (-1.0, 0.0, 1.0))],
        "FL11 + LED 630 from behind": [
            DirectionalLight("FL11", 1.0, key),
            DirectionalLight(spectra.light("led", peak=630.0, width=20.0), 1.0, (0, 0, -1))],
    }
    rows = []
    for name, lights in cases.items():
        _, rep = render(default_scene(mat, lights, width=size, height=size), compare_full=True)
        rows.append({"case": name, "bands_used": int(rep.wavelengths_used.size),
                     "bands": int(rep.wavelengths.size), "lights_used": len(rep.lights_used),
                     "lights": len(lights), "seconds": round(rep.seconds, 4),
                     "seconds_full": rep.seconds_full, "dE00_vs_full": rep.dE00_vs_full})
    return rows


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one timed repeat")
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--plan", action="store_true",
                    help="also run the plan cases of docs/render.md (41 bands)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else args.repeat
    wl = np.arange(400.0, 701.0, 10.0)  # 31 bands
    scene = scene_under_test(args.size)
    small = scene_under_test(8)
    render(small, wavelengths=wl)  # warm-up: numba compilation
    render(small, wavelengths=wl, plan=False)
    t_full = best_of(lambda: render(scene, wavelengths=wl, plan=False), repeat)
    t_plan = best_of(lambda: render(scene, wavelengths=wl), repeat)
    render(small, wavelengths=wl, precision="float32")
    t_f32 = best_of(lambda: render(scene, wavelengths=wl, precision="float32"), repeat)
    f32, _ = render(scene, wavelengths=wl, space="XYZ", precision="float32")
    full, rf = render(scene, wavelengths=wl, plan=False, space="XYZ")
    planned, rp = render(scene, wavelengths=wl, space="XYZ")
    de = delta_e00(full.reshape(-1, 3), planned.reshape(-1, 3), rf.white_xyz)
    de32 = delta_e00(planned.reshape(-1, 3), f32.reshape(-1, 3), rf.white_xyz)
    result = {
        "size": [args.size, args.size], "lights": 3, "bands": int(wl.size),
        "bands_used": int(rp.wavelengths_used.size),
        "material": "lambert + ggx (dielectric, spectral eta)",
        "seconds_full": round(t_full, 4), "seconds_planned": round(t_plan, 4),
        "seconds_planned_float32": round(t_f32, 4),
        "target_seconds": 2.0, "meets_target_float64": bool(max(t_full, t_plan) < 2.0),
        "dE00_planned_vs_full": {"max": float(de.max()), "mean": float(de.mean())},
        "dE00_float32_vs_float64": {"max": float(de32.max()), "mean": float(de32.mean())},
        "left_out": rp.left_out, "timings_planned": rp.timings,
        "cores": os.cpu_count(), "repeat": repeat,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    if args.plan:
        result["plan_cases"] = plan_cases(args.size)
    if args.json:
        print(json.dumps(result))
    else:
        print(f"render {args.size}x{args.size}, 3 lights, 31 bands: full {t_full:.3f} s, "
              f"planned {t_plan:.3f} s ({rp.wavelengths_used.size} bands), float32 "
              f"{t_f32:.3f} s; target < 2 s (float64): "
              f"{'met' if result['meets_target_float64'] else 'MISSED'}; dE00 planned vs full "
              f"max {de.max():.3g}, float32 vs float64 max {de32.max():.3g} "
              f"(load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
        for row in result.get("plan_cases", []):
            de = row["dE00_vs_full"] or {}
            full = row["seconds_full"]
            print(f"  plan: {row['case']}: {row['bands_used']}/{row['bands']} bands, "
                  f"{row['lights_used']}/{row['lights']} lights, {row['seconds']:.3f} s"
                  + (f" vs full {full:.3f} s, dE00 max {de.get('max', 0):.2g}" if full else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
