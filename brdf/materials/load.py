"""``brdf.materials.load(spec)``: every kind of material from one argument.

The one grammar of every command (``generate``, ``fit``, ``sample``, ``render``,
``convert``, ``info``, ``plot``) and of the API.  ``spec`` is

- a model spec: text ``lambert:albedo=0.5+ggx:alpha=0.1``, JSON text, a ``.json`` file or
  a dict (:mod:`brdf.materials.spec`);
- a file, recognised by its content (:func:`brdf.formats.detect`): a store table
  (spectral, grey or RGB with a channel axis), a fit-result file (``fit.h5``; a file
  holding several fits names one as ``fit.h5#lambert+ggx``), per-texel maps, an RGL
  ``.bsdf`` (RGB or spectral), a MERL ``.binary``;
- an object that already satisfies the contract (returned as it is), a store table, a
  fit result.

Measurement datasets and goniometer scans are *data*, not materials: they are refused
with the command that turns them into one (fit a model).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .. import formats
from .._paths import require_file
from ..errors import BRDFTypeError, BRDFValueError
from ..traits import Traits

__all__ = ["load", "as_material", "FILE_SUFFIXES"]

#: suffixes that make a spec a file name (so a missing file is reported as such)
FILE_SUFFIXES = (".h5", ".hdf5", ".bsdf", ".binary", ".txt", ".csv", ".json")


def as_material(obj: Any, what: str = "material"):
    """An object satisfying the material contract, from a material-like ``obj``."""
    if isinstance(getattr(obj, "traits", None), Traits) and callable(getattr(obj, "eval", None)):
        if _is_table(obj):
            from .adapters import TableMaterial

            return TableMaterial(obj)
        return obj
    material = getattr(obj, "material", None)  # a FitResult
    if material is not None and isinstance(getattr(material, "traits", None), Traits):
        return material
    if isinstance(obj, (str, os.PathLike, dict)):
        return load(obj, what=what)
    raise BRDFTypeError(
        f"{what} must be a material (a model, a store table, a fit result, a measured "
        f"material) or a spec naming one; got {type(obj).__name__}")


def _is_table(obj) -> bool:
    from ..store import Table

    return isinstance(obj, Table)


def load(spec: Any, *, what: str = "material", colour_space: str | None = None):
    """The material ``spec`` names (see the module docstring).

    Parameters
    ----------
    spec : str, os.PathLike, dict or material
    what : str
        How error messages name the argument (a CLI flag such as ``"--material"``).
    colour_space : str, optional
        The RGB space of ``rgb(...)`` values in a model spec (default sRGB).

    Returns
    -------
    object satisfying the material contract
        ``eval(wi, wo, wavelength=None, x=None, y=None)`` -> f_r (sr^-1, no cosine),
        wavelength (or channel) last, and ``traits`` (:class:`brdf.materials.Traits`).

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError, BRDFValueError, BRDFKeyError

    Examples
    --------
    >>> m = load("lambert:albedo=0.5")
    >>> m.traits.colour, round(float(m.eval([0, 0, 1.0], [0, 0, 1.0])[()]), 6)
    ('grey', 0.159155)
    """
    if not isinstance(spec, (str, os.PathLike, dict)):
        return as_material(spec, what)
    if isinstance(spec, (str, os.PathLike)):
        text = str(spec)
        path, _, group = text.partition("#")
        if os.path.isfile(path) and not path.lower().endswith(".json"):
            return _load_file(Path(path), group or None, what)
        suffix = Path(path).suffix.lower()
        if (suffix in FILE_SUFFIXES and suffix != ".json") or os.path.lexists(path):
            require_file(path, what)  # a folder, a device, a FIFO, a link loop: say which
    from .spec import parse_material

    return parse_material(spec, what, colour_space)


def _load_file(path: Path, group: str | None, what: str):
    kind = formats.detect(path)
    opens_to = formats.FORMATS[kind].opens_to
    if group is not None and opens_to != "fit":
        raise BRDFValueError(
            f"{what}: '#{group}' names a fit in a fit-result file; {path.name} is a {kind} file")
    if opens_to == "material":
        return formats.open_file(path, kind)
    if opens_to == "table":
        from .adapters import TableMaterial

        return TableMaterial(formats.open_file(path, kind), name=path.name)
    if opens_to == "fit":
        return formats.open_file(path, kind, group).material
    if opens_to == "maps":
        from .maps import MapsMaterial

        return MapsMaterial(formats.open_file(path, kind))
    if opens_to == "chains":
        raise BRDFValueError(
            f"{what}: {path.name} is a chain file (posterior samples of `brdf sample`), not a "
            "material: use the fit it started from (fit.h5), or `brdf info` to read it")
    raise BRDFValueError(
        f"{what}: {path.name} is a {'goniometer scan' if kind == 'scan' else 'measurement dataset'}"
        " (data, not a material): fit a model to it first, e.g. "
        f"`brdf fit {path.name} --model lambert+ggx -o fit.h5`, and use fit.h5")
