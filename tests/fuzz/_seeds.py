"""Seed files of every format the toolkit reads, made by the code under test.

Run as a script (``python tests/fuzz/_seeds.py OUT_DIR``) with the code under test
first on ``PYTHONPATH``: the fuzz corpus of one version of the toolkit is made of
mutations of the files that version writes.  Only public commands are used, so the
same script makes the seeds of an older checkout (the "before" measurement).
"""

from __future__ import annotations

import contextlib
import io
import shutil
import sys
from pathlib import Path

SCAN = ("# theta_i 30\n# phi_i 90\n# sample white tile\n# sigma 0.002\n"
        "0 0 0.31\n10 45 0.30\n45.5 270 0.25\n80 359 0.12\n")
_DATA = [Path(__file__).resolve().parents[3] / "shared" / "data", Path("/work/shared/data")]
RGL = next((d / "rgl" / "paper_white_rgb.bsdf" for d in _DATA
            if (d / "rgl" / "paper_white_rgb.bsdf").is_file()), _DATA[0] / "rgl" / "missing")


def _cli(*argv: str) -> None:
    from brdf.cli import main

    with contextlib.redirect_stdout(io.StringIO()):
        rc = main(list(argv))
    if rc not in (0, None):
        raise RuntimeError(f"brdf {' '.join(argv)} exited {rc}")


def make_seeds(out: str | Path) -> dict[str, Path]:
    """Write one small file per format into ``out``; returns {format: path}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    seeds: dict[str, Path] = {}
    p = out / "scan.txt"
    p.write_text(SCAN)
    seeds["scan"] = p
    ds = out / "dataset.h5"
    _cli("generate", "--model", "lambert", "--plan", "grid", "--plan-param",
         "theta_i=0:60:30", "--wavelengths", "450,550,650", "--seed", "1", "-o", str(ds), "-q")
    seeds["dataset"] = ds
    spatial = out / "spatial.h5"
    _cli("generate", "--model", "lambert", "--plan", "grid", "--plan-param",
         "theta_i=0:60:30", "--plan-param", "x=0,1", "--plan-param", "y=0,1",
         "--wavelengths", "none", "--seed", "2", "-o", str(spatial), "-q")
    fit = out / "fit.h5"
    _cli("fit", "--model", "lambert", str(ds), "-o", str(fit), "-q")
    seeds["fit"] = fit
    maps = out / "maps.h5"
    _cli("fit", "--model", "lambert", str(spatial), "--per-texel", "-o", str(maps), "-q")
    seeds["maps"] = maps
    chains = out / "chains.h5"
    _cli("sample", "--model", "lambert", str(ds), "--walkers", "8", "--ensembles", "2",
         "--max-steps", "40", "--run", "r", "-o", str(chains), "--seed", "3", "-q")
    seeds["chains"] = chains
    if RGL.is_file():  # the reference data folder beside the checkout
        rgl = out / "material.bsdf"
        shutil.copyfile(RGL, rgl)
        seeds["rgl"] = rgl
    seeds["store"] = _store(out / "store.h5")
    merl = out / "material.binary"
    _merl(merl)
    seeds["merl"] = merl
    exr = out / "image.exr"
    spectral = out / "spectral.exr"
    _cli("render", "--material", "lambert", "--light", "D65", "--size", "16x12",
         "--wavelengths", "400:700:50", "--no-compare", "-o", str(exr),
         "--spectral", str(spectral), "-q")
    seeds["exr"], seeds["spectral_exr"] = exr, spectral
    return seeds


def _store(path: Path) -> Path:
    import numpy as np

    import brdf.store as bs

    axes = [bs.Axis("theta_i", np.linspace(0, 1.5, 5), "rad"),
            bs.Axis("theta_o", np.linspace(0, 1.5, 6), "rad"),
            bs.Axis("phi_d", np.linspace(0, 3.0, 7), "rad"),
            bs.Axis("wavelength", [450.0, 550.0, 650.0], "nm")]
    values = np.random.default_rng(5).uniform(0.05, 0.5, (5, 6, 7, 3))
    bs.Table(axes, values, provenance={"source": "fuzz seed", "seed": 5}).save(path)
    return path


def _merl(path: Path) -> None:
    import numpy as np

    from brdf.io.merl import MERLMaterial, write_merl

    rng = np.random.default_rng(4)
    write_merl(path, MERLMaterial(rng.uniform(0.0, 0.5, (3, 90, 90, 180))))


if __name__ == "__main__":
    for kind, path in make_seeds(sys.argv[1]).items():
        print(kind, path, path.stat().st_size)
