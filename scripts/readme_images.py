"""The README's pictures, remade from the toolkit's own commands (docs/images/).

- ``contact_sheet.png``: materials under D65, A, FL11 and a 450 nm LED
  (``scripts/render_spectral.py``);
- ``lobes.png`` and ``lobes_spheres.png``: the shared RGL satin file against three fits of
  the model ladder (``brdf fit --model auto`` then ``brdf plot``: Lambert + GGX, the
  data-driven microfacet model and the bivariate table; in-plane and polar lobes, and each
  fit beside the file on a sphere under D65 with the CIEDE2000 map).

    python3 scripts/readme_images.py                  # needs ../shared/data beside the checkout
    python3 scripts/readme_images.py --out /tmp/img --rgl ../shared/data/rgl/satin_rosaline_rgb.bsdf

Each PNG is checked to stay under 300 KB (the README is read on slow links too).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RGL = ROOT.parent / "shared" / "data" / "rgl" / "satin_rosaline_rgb.bsdf"
MAX_BYTES = 300 * 1024


def _run(*args: str) -> None:
    print("+", " ".join(args), flush=True)
    subprocess.run(args, check=True, cwd=ROOT)


def _shrink(png: Path, width: int = 900) -> None:
    """Resample a wide figure to ``width`` pixels and store it with a 256-colour palette
    (Pillow, matplotlib's own dependency), so the README's picture stays small."""
    from PIL import Image

    with Image.open(png) as im:
        im = im.convert("RGB")
        if im.width > width:
            im = im.resize((width, round(im.height * width / im.width)), Image.LANCZOS)
        im.quantize(colors=256, dither=Image.Dither.NONE).save(png, optimize=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "images"), help="output folder")
    ap.add_argument("--rgl", default=str(RGL), help="the measured file of the lobe plot")
    ap.add_argument("--cell", type=int, default=96, help="contact-sheet cell size (pixels)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if not Path(args.rgl).is_file():
        ap.error(f"--rgl: no such file {args.rgl!r} (../shared/data lives beside the checkout)")
    py = sys.executable
    _run(
        py,
        "scripts/render_spectral.py",
        "--size",
        str(args.cell),
        "-o",
        str(out / "contact_sheet.png"),
    )
    with tempfile.TemporaryDirectory() as tmp:
        fit = str(Path(tmp) / "fit.h5")
        # the model ladder: every fit is stored in fit.h5, each plotted beside the file
        _run(py, "-m", "brdf", "fit", args.rgl, "--model", "auto", "-o", fit, "-q")
        _run(
            py,
            "-m",
            "brdf",
            "plot",
            args.rgl,
            f"{fit}#lambert+ggx",
            f"{fit}#datadriven",
            f"{fit}#bivariate",
            "-o",
            str(out / "lobes.png"),
            "--light",
            "D65:1:1,1,2",
            "--size",
            "96x96",
            "--theta-i",
            "0,30,60",
        )
    _shrink(out / "lobes_spheres.png")
    too_big = []
    for png in sorted(out.glob("*.png")):
        size = png.stat().st_size
        print(f"{png}: {size / 1024:.0f} KB")
        if size > MAX_BYTES:
            too_big.append(png.name)
    if too_big:
        print(f"readme_images: over {MAX_BYTES // 1024} KB: {', '.join(too_big)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
