"""A measured or fitted material in a spectral Cornell box, path traced by Mitsuba 3.

1. The hand-off check: a sphere of the material alone under one directional light, rendered
   by Mitsuba with direct light only (max_depth 2, two seeds) and by this toolkit's
   renderer (brdf.render); the per-pixel relative difference of XYZ over the sphere
   against Mitsuba's own Monte Carlo noise (brdf.render.mitsuba_scene.compare_direct).
2. The Cornell box (Mitsuba's geometry, the measured wall reflectances and light spectrum
   of ../shared/data/spectra, the material on a sphere): direct light only and full path
   tracing, EXR (linear Rec.709) + PNG each, a side-by-side PNG, and the colour bleeding
   measured on the sphere (mean RGB of its red-wall and green-wall halves).

Any material `brdf.materials.load` reads that Mitsuba 3 has: analytic models, fit results
(fit.h5, through brdf.io.mitsuba_export), RGL .bsdf files (Mitsuba's `measured` plugin;
RGB files need Mitsuba's RGB variant, scalar_rgb).  Mitsuba is optional: without it this
script says how to get it (`pip install mitsuba`).

    python scripts/cornell_box.py -o cornell/                          # analytic default
    python scripts/cornell_box.py --material ../shared/data/rgl/satin_rosaline_rgb.bsdf -o c/
    python scripts/cornell_box.py --material fit.h5 --size 128 --spp 256 -o c/ --json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPECTRA = ROOT.parent / "shared" / "data" / "spectra"


def parse_args(argv=None):
    from brdf.render.mitsuba_scene import DEFAULT_VALIDATION_MATERIAL

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--material", default=DEFAULT_VALIDATION_MATERIAL, metavar="SPEC",
                   help="any material spec Mitsuba 3 has (default: %(default)s)")
    p.add_argument("-o", "--out-dir", default="cornell", help="output folder (cornell)")
    p.add_argument("--spectra", default=str(SPECTRA), help="folder of the Cornell box spectra")
    p.add_argument("--size", type=int, default=128, help="box image side in pixels (128)")
    p.add_argument("--spp", type=int, default=128, help="box samples per pixel (128)")
    p.add_argument("--max-depth", type=int, default=8, help="path length of the GI render (8)")
    p.add_argument("--light", type=float, default=15.0,
                   help="ceiling light luminance, relative units (15)")
    p.add_argument("--check-size", type=int, default=64, help="hand-off check image side (64)")
    p.add_argument("--check-spp", type=int, default=64, help="hand-off check spp per seed (64)")
    p.add_argument("--check-light", default="0.5,0.4,1",
                   help="direction x,y,z towards the check's directional light (0.5,0.4,1)")
    p.add_argument("--variant", help="Mitsuba variant (default scalar_spectral; scalar_rgb "
                                     "for RGB measured files)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p.parse_args(argv)


def side_by_side(direct, full, bleed_direct, bleed_full, path):
    from matplotlib.figure import Figure

    from brdf._atomic import save_figure
    from brdf.render import to_display

    fig = Figure(figsize=(8.4, 5.0), layout="constrained")
    for k, (img, title, b) in enumerate(((direct, "direct light only (max_depth 2)",
                                          bleed_direct),
                                         (full, "global illumination (path traced)",
                                          bleed_full))):
        ax = fig.add_subplot(1, 2, k + 1)
        ax.imshow(to_display(img))
        ax.set_title(f"{title}\nsphere R/G on the red side {b['red_side_r_over_g']:.3f}, "
                     f"G/R on the green side {b['green_side_g_over_r']:.3f}", fontsize=9)
        ax.set_axis_off()
    save_figure(fig, path, dpi=110)


def main(argv=None) -> int:
    args = parse_args(argv)
    from brdf.errors import BRDFError

    try:
        return run(args)
    except BRDFError as exc:
        print(f"cornell_box: error: {exc}", file=sys.stderr)
        return 1


def run(args) -> int:
    import numpy as np

    from brdf.render import DirectionalLight, write_exr, write_png
    from brdf.render.mitsuba_cornell import cornell_box_scene, cornell_spectra, side_colours
    from brdf.render.mitsuba_scene import compare_direct, material_bsdf, render_xyz

    t_start = time.perf_counter()
    bsdf, needs_rgb, notes = material_bsdf(args.material, args.variant or "scalar_spectral")
    variant = args.variant or ("scalar_rgb" if needs_rgb else "scalar_spectral")
    spectra_ = cornell_spectra(args.spectra)
    # the check's light: the box light's spectrum in a spectral variant; D65 in RGB (where
    # RGB data under D65 are their own colour, whatever the upsampling)
    check_spd = "D65" if "rgb" in variant else spectra_["light"]
    direction = [float(v) for v in args.check_light.split(",")]
    light = DirectionalLight(check_spd, 1.0, direction)
    check = compare_direct(args.material, light, width=args.check_size,
                           height=args.check_size, spp=args.check_spp, variant=variant)
    exchanged = None
    if bsdf.get("type") == "measured":  # Mitsuba looks the table up with the view as wi
        exchanged = compare_direct(args.material, light, width=args.check_size,
                                   height=args.check_size, spp=args.check_spp,
                                   variant=variant, view_as_incident=True)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    images, timings, bleed = {}, {}, {}
    for name, depth in (("direct", 2), ("full", args.max_depth)):
        scene = cornell_box_scene(bsdf, args.spectra, variant=variant, width=args.size,
                                  height=args.size, spp=args.spp, max_depth=depth,
                                  light_intensity=args.light)
        img, timings[name] = render_xyz(scene, variant, seed=7)
        images[name] = img[..., :3]
        bleed[name] = side_colours(images[name])
        stem = "cornell_box" if name == "full" else "cornell_box_direct"
        meta = {"material": str(args.material), "variant": variant, "spp": args.spp,
                "max_depth": depth, "renderer": "mitsuba3 path", "seed": 7}
        write_exr(out / f"{stem}.exr", images[name], meta)
        write_png(out / f"{stem}.png", images[name])
    side_by_side(images["direct"], images["full"], bleed["direct"], bleed["full"],
                 out / "cornell_box_compare.png")
    y = check["stats"]["Y"]

    def public(c):
        return None if c is None else {k: v for k, v in c.items()
                                       if k not in ("mitsuba_xyz", "ours_xyz", "mask")}

    payload = {"material": str(args.material), "variant": variant, "notes": notes,
               "check": public(check), "check_view_as_incident": public(exchanged),
               "box": {"size": args.size, "spp": args.spp, "max_depth": args.max_depth,
                       "seconds": timings, "bleeding": bleed,
                       "paths": sorted(str(p) for p in out.glob("cornell_box*"))},
               "seconds": time.perf_counter() - t_start,
               "light_spectrum": getattr(light.spectrum, "name", "light")}
    if args.json:
        from brdf._json import to_jsonable

        print(json.dumps(to_jsonable(payload)))
    else:
        print(f"hand-off ({variant}, {check['pixels']} px, {args.check_spp} spp x 2): Mitsuba "
              f"direct vs brdf.render Y mean rel. diff {y['mean_rel_diff']:+.2e} +/- "
              f"{y['stderr']:.1e}, rms {y['rms_rel_diff']:.2e} (Mitsuba noise "
              f"{y['mc_noise_rms']:.2e}); box {args.size}px {args.spp} spp: red-side R/G "
              f"{bleed['direct']['red_side_r_over_g']:.3f} -> "
              f"{bleed['full']['red_side_r_over_g']:.3f}, green-side G/R "
              f"{bleed['direct']['green_side_g_over_r']:.3f} -> "
              f"{bleed['full']['green_side_g_over_r']:.3f} (direct -> GI) -> {out}/, "
              f"{payload['seconds']:.1f} s")
        if exchanged is not None:
            ye = exchanged["stats"]["Y"]
            print(f"  with the table looked up as Mitsuba's renderer does (view direction as "
                  f"wi): mean {ye['mean_rel_diff']:+.2e} +/- {ye['stderr']:.1e}, rms "
                  f"{ye['rms_rel_diff']:.2e}: the rest is the measured table's non-reciprocity")
        for n in notes:
            print(f"  note: {n}")
    return 0 if np.isfinite(y["mean_rel_diff"]) else 1


if __name__ == "__main__":
    sys.exit(main())
