"""The file formats of the toolkit: how each is recognised and what opens it.

One registry, in the manner of xarray's backends (``guess_engine``): each
:class:`Format` declares how a file of it is detected (magic bytes, the root ``format``
attribute of a toolkit HDF5 file, a suffix, a text header), what it opens to (a
material, measurement data, a store table, a fit result, per-texel maps, chains) and its
reader, named by dotted path and imported only when a file of that format is opened.
``brdf.io.load``, ``brdf.materials.load``, the fit data path, ``brdf info``,
``brdf reduce`` and ``brdf convert`` ask it; no other module decides a format.

The registry sits in the bottom layer (``docs/architecture.md``): detection needs only
the first bytes and :mod:`brdf._hdf5`, and the readers are named, not imported, so a
low layer (:mod:`brdf.materials`) opens a file whose reader lives higher up
(:mod:`brdf.io`, :mod:`brdf.fit`) without an upward import.

Adding a format is one :class:`Format` entry in :data:`FORMATS`.

Examples
--------
>>> FORMATS["rgl"].opens_to, FORMATS["rgl"].reader
('material', 'brdf.io.rgl:read_rgl')
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path
from typing import Any

from ._paths import require_file
from .errors import BRDFFormatError

__all__ = [
    "Format",
    "FORMATS",
    "OPENS_TO",
    "HDF5_MAGIC",
    "detect",
    "reader",
    "open_file",
    "describe_known",
]

#: what a format opens to
OPENS_TO = ("material", "data", "table", "fit", "maps", "chains")
#: the first 8 bytes of every HDF5 file
HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_HEAD = 512  # bytes read to detect a format


@dataclass(frozen=True)
class Format:
    """One file format: how it is detected, what it opens to, what reads it.

    Attributes
    ----------
    name : str
        The registry key (``brdf info --json`` reports it as ``format``).
    description : str
        What the file is, for messages (``"RGL .bsdf (tensor_file)"``).
    opens_to : str
        One of :data:`OPENS_TO`.
    reader : str
        ``"module:attribute"`` (the attribute may be dotted, ``Class.method``): called
        with the path (and any further arguments of :func:`open_file`).
    magic : bytes
        The file starts with these bytes (empty: not detected by magic).
    hdf5_kind : str or None
        A toolkit HDF5 file whose root ``format`` attribute names this kind
        (:data:`brdf._hdf5.KINDS`); ``"store"`` also takes an HDF5 file without one.
    suffixes : tuple of str
        Lower-case suffixes that claim a file no content test recognised (its reader
        then says precisely what is wrong with it).
    text_header : str
        A UTF-8 text file whose first non-blank character is this (``"#"``).
    """

    name: str
    description: str
    opens_to: str
    reader: str
    magic: bytes = b""
    hdf5_kind: str | None = None
    suffixes: tuple[str, ...] = ()
    text_header: str = ""

    @property
    def hdf5(self) -> bool:
        """A toolkit HDF5 file (detected by its root ``format`` attribute)."""
        return self.hdf5_kind is not None


#: the MERL header: the table dimensions 90 x 90 x 180 (``brdf.io.merl.MERL_SHAPE``), int32 LE
_MERL_HEADER = b"".join(int(d).to_bytes(4, "little") for d in (90, 90, 180))

#: every format, in detection order (magic bytes first, then suffixes, then text headers)
FORMATS: dict[str, Format] = {
    f.name: f
    for f in (
        Format(
            "rgl",
            "RGL .bsdf (tensor_file)",
            "material",
            "brdf.io.rgl:read_rgl",
            magic=b"tensor_file\0",
            suffixes=(".bsdf",),
        ),  # brdf.io.tensor_file.MAGIC; brdf.io.rgl_writer writes it
        Format(
            "merl",
            "MERL .binary",
            "material",
            "brdf.io.merl:read_merl",
            magic=_MERL_HEADER,
            suffixes=(".binary",),
        ),
        Format(
            "scan",
            "goniometer text scan ('#key value' header)",
            "data",
            "brdf.io.scans:read_scans",
            text_header="#",
        ),
        Format("store", "store table (HDF5)", "table", "brdf.store:open", hdf5_kind="store"),
        Format(
            "measure",
            "measurement dataset (HDF5)",
            "data",
            "brdf.measure:open",
            hdf5_kind="measurement",
        ),
        Format(
            "fit", "fit-results file (HDF5)", "fit", "brdf.fit.result:load_result", hdf5_kind="fit"
        ),
        Format(
            "maps",
            "per-texel maps (HDF5)",
            "maps",
            "brdf.fit.texels.maps:load_maps",
            hdf5_kind="texel-maps",
        ),
        Format(
            "chains",
            "chain file of `brdf sample` (HDF5)",
            "chains",
            "brdf.fit.bayes.chains:read_chains",
            hdf5_kind="chains",
        ),
    )
}


def describe_known() -> str:
    """The known formats, one phrase each, for an error message."""
    return "; ".join(f"{f.name}: {f.description}" for f in FORMATS.values())


def detect(path: str | os.PathLike) -> str:
    """The format of a file from its first bytes: a key of :data:`FORMATS`.

    Raises
    ------
    BRDFTypeError
        ``path`` is not a str or os.PathLike.
    BRDFFileNotFoundError
        No such file.
    BRDFFormatError
        Not a format this toolkit reads (the message lists the known ones), or a corrupt
        HDF5 file (refused by :func:`brdf._hdf5.open_untrusted`).
    """
    p = require_file(path)  # a folder, a FIFO, a link loop: said for what it is
    try:
        with open(p, "rb") as fh:
            head = fh.read(_HEAD)
    except OSError as exc:
        raise BRDFFormatError(f"path {str(p)!r} cannot be read ({exc.strerror})") from None
    if head.startswith(HDF5_MAGIC):
        return _hdf5_format(p)
    for f in FORMATS.values():
        if f.magic and head.startswith(f.magic):
            return f.name
    for f in FORMATS.values():
        if p.suffix.lower() in f.suffixes:
            return f.name
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        text = ""
    for f in FORMATS.values():
        if f.text_header and text.lstrip().startswith(f.text_header):
            return f.name
    raise BRDFFormatError(  # the content is not quoted: the file may hold anything
        f"{p}: unrecognised format; expected one of: {describe_known()}"
    )


def _hdf5_format(p: Path) -> str:
    """The toolkit format of an HDF5 file from its root ``format`` attribute, after
    :func:`brdf._hdf5.open_untrusted` checked the file (a corrupt or hostile file is refused
    there, in one line); a file without a known one is a store table."""
    from . import _hdf5

    with _hdf5.open_untrusted(p) as f:
        kind = _hdf5.kind_of(f.attrs.get("format", ""))
    return next((f.name for f in FORMATS.values() if f.hdf5_kind == kind), "store")


def reader(name: str):
    """The reader of format ``name`` (imported now).

    Raises
    ------
    BRDFFormatError
        ``name`` is not a key of :data:`FORMATS`.
    """
    if name not in FORMATS:
        raise BRDFFormatError(f"format must be one of {tuple(FORMATS)}; got {name!r}")
    module, _, attr = FORMATS[name].reader.partition(":")
    obj: Any = import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def open_file(path: str | os.PathLike, format: str | None = None, *args, **kwargs):
    """Open ``path`` with the reader of its format (detected unless ``format`` is given).

    Returns what the format's ``opens_to`` says: a material (``eval``/``traits``), a
    :class:`brdf.measure.Dataset`, a :class:`brdf.store.Table`, a
    :class:`brdf.fit.FitResult`, texel maps or a :class:`brdf.fit.bayes.Posterior`.
    ``args`` and ``kwargs`` go to the reader (a fit name for a fit-results file).

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError
    """
    return reader(detect(path) if format is None else format)(path, *args, **kwargs)
