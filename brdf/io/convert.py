"""``convert(src, dst)``: every conversion ``brdf convert`` offers, as one library call.

=======================================  ==================================================
IN (any :func:`brdf.materials.load` spec)  OUT
=======================================  ==================================================
a model spec, model JSON, a fit result   ``.xml`` Mitsuba 3 scene that renders as it is
(``fit.h5[#name]``), an RGL ``.bsdf``    (the BSDF on a sphere, a light, a camera;
                                         ``bsdf_only``: the BSDF alone), ``.json`` Mitsuba
                                         dict: exact where Mitsuba has the model;
                                         otherwise the nearest plugin, flagged, with its
                                         error measured against Mitsuba itself
RGL ``.bsdf``                            ``.h5`` store table resampled on a regular grid
                                         (RGB: one table with a channel axis); ``.binary``
MERL ``.binary``                         ``.h5`` store table on the MERL grid; ``.binary``
text scans                               ``.h5`` measurement dataset
any isotropic material                   ``.bsdf`` RGL file (Dupuy & Jakob 2018) that
(model spec, fit, store table, RGL,      Mitsuba 3's ``measured`` renders
MERL)                                    (:mod:`brdf.io.rgl_writer`)
=======================================  ==================================================
"""

from __future__ import annotations

import json
import os
import time
import warnings
from pathlib import Path

import numpy as np

from ..errors import BRDFValueError, BRDFWarning

__all__ = ["convert", "OUT_SUFFIXES"]

OUT_SUFFIXES = (".xml", ".json", ".h5", ".hdf5", ".binary", ".bsdf")
#: what ``channels`` takes for a ``.bsdf`` output
BSDF_CHANNELS = ("rgb", "spectral")


def convert(src: str | os.PathLike, dst: str | os.PathLike, *, strict: bool = False,
            grid: str = "half_diff", n_theta: int = 45, n_phi: int = 90,
            theta_max_deg: float = 88.0, unmeasured: str = "keep",
            progress: bool | None = None, measure_error: bool = True,
            variant: str | None = None, bsdf_only: bool = False,
            channels: str = "rgb") -> dict:
    """Convert ``src`` into ``dst`` (format chosen by ``dst``'s suffix); returns a report.

    ``variant`` (Mitsuba outputs) is the Mitsuba 3 variant the file is for: a spectral one
    (``scalar_spectral``, ...) gets RGB-fitted eta/k as spectra, and the export's error is
    measured in ``scalar_spectral``; default: RGB values (exact in the RGB variants).
    A ``.xml`` is a scene Mitsuba renders as it is (the material on a sphere under a light,
    a camera: :func:`brdf.io.mitsuba_export.to_mitsuba_xml` ``render=True``; the report's
    ``"scene"`` is ``"render"``); ``bsdf_only`` writes the ``<bsdf>`` alone in its
    ``<scene>`` (``"scene": "bsdf"``).  A ``.json`` is the BSDF's ``load_dict`` dict.
    A ``.bsdf`` is an RGL file of ``channels`` (``"rgb"`` or ``"spectral"``) built from
    any isotropic material (:func:`brdf.io.rgl_writer.write_rgl`); the report's ``resampling_error``
    is measured at 10^4 random pairs against the source (``measure_error``).

    Raises
    ------
    BRDFValueError
        An output suffix that does not fit the input, or (``strict``) an export that
        Mitsuba can only approximate.
    """
    dst = Path(dst)
    suffix = dst.suffix.lower()
    if suffix not in OUT_SUFFIXES:
        raise BRDFValueError(f"OUT must end in {', '.join(OUT_SUFFIXES)}; got {dst.name!r}")
    start = time.perf_counter()
    report: dict = {"input": str(src), "output": str(dst)}
    if suffix == ".bsdf":
        report.update(_to_rgl(src, dst, channels, measure_error))
    elif suffix in (".xml", ".json"):
        report.update(_to_mitsuba(src, dst, suffix, strict, measure_error, variant, bsdf_only))
    else:
        report.update(_to_data(Path(src), dst, suffix, grid, n_theta, n_phi, theta_max_deg,
                               unmeasured, progress))
    report["seconds"] = time.perf_counter() - start
    return report


def _to_mitsuba(src, dst: Path, suffix: str, strict: bool, measure_error: bool,
                variant: str | None, bsdf_only: bool = False) -> dict:
    from .._atomic import atomic_path
    from ..materials import load
    from .mitsuba_check import export_error
    from .mitsuba_export import (
        export_notes,
        is_spectral_variant,
        to_mitsuba_dict,
        write_mitsuba_xml,
    )

    spectral = variant is not None and is_spectral_variant(variant)  # checks the name first
    material = load(src, what="IN")
    notes = export_notes(material, variant=variant)
    if notes and strict:
        raise BRDFValueError(
            f"IN: no exact Mitsuba 3 equivalent ({'; '.join(notes)}); drop --strict to "
            "export the nearest plugin with its measured error")
    with warnings.catch_warnings():  # the approximations are reported, not warned twice
        warnings.simplefilter("ignore", BRDFWarning)
        d = to_mitsuba_dict(material, strict=False, variant=variant)
        if suffix == ".xml":
            write_mitsuba_xml(dst, material, strict=False, variant=variant,
                              render=not bsdf_only)
        else:
            with atomic_path(dst) as tmp:
                tmp.write_text(json.dumps(d, indent=2), encoding="utf-8")
    check = "scalar_spectral" if spectral else "scalar_rgb"
    out = {"kind": "mitsuba", "plugin": d.get("type"), "exact": not notes,
           "approximations": notes, "variant": variant or "RGB variants",
           "checked_in": check,
           "scene": "dict" if suffix == ".json" else "bsdf" if bsdf_only else "render"}
    if measure_error:
        out["error_vs_mitsuba"] = export_error(material, d, variant=check)
    return out


def _to_rgl(src, dst: Path, channels: str, measure_error: bool) -> dict:
    from ..materials import load
    from .rgl import read_rgl
    from .rgl_writer import resampling_error, write_rgl

    if channels not in BSDF_CHANNELS:
        raise BRDFValueError(
            f"channels must be one of {BSDF_CHANNELS} for a .bsdf output; got {channels!r}")
    material = load(src, what="IN")
    fields = write_rgl(dst, material, channels=channels)
    out: dict = {"kind": "rgl", "channels": channels, "written": [str(dst)],
                 "fields": {k: list(v.shape) for k, v in fields.items()},
                 "bytes": int(dst.stat().st_size)}
    if measure_error:
        out["resampling_error"] = resampling_error(material, read_rgl(dst))
    return out


def _to_data(src: Path, dst: Path, suffix, grid, n_theta, n_phi, theta_max_deg, unmeasured,
             progress) -> dict:
    from .. import formats
    from .merl import MERLMaterial, merl_from_material, write_merl

    kind = formats.detect(src)
    if formats.FORMATS[kind].hdf5:
        raise BRDFValueError(
            f"IN {src.name} is already a toolkit HDF5 file ({kind}); convert reads RGL, "
            "MERL and scan files (use `brdf reduce` to rewrite a store table, "
            "OUT .xml to export a fit to Mitsuba)")
    obj = formats.open_file(src, kind)
    out: dict = {"kind": type(obj).__name__}
    if suffix == ".binary":
        if not isinstance(obj, MERLMaterial):
            if not getattr(getattr(obj, "traits", None), "is_rgb", False):
                raise BRDFValueError(f"a MERL file holds RGB data; {src.name} is not RGB")
            obj = merl_from_material(obj, progress=progress)
        write_merl(dst, obj)
        out["written"] = [str(dst)]
        return out
    if kind == "scan":
        obj.save(dst)
        out["written"] = [str(dst)]
        return out
    if isinstance(obj, MERLMaterial):
        table = obj.to_table(unmeasured=unmeasured)
    else:
        table = obj.to_table(grid=grid, n_theta=n_theta, n_phi=n_phi,
                             theta_max=float(np.radians(theta_max_deg)), progress=progress)
    err = table.provenance.get("resampling_error")
    if err is not None:
        out["resampling_error"] = err
    table.save(dst)
    out["written"] = [str(dst)]
    return out
