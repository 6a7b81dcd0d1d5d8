"""Foreign formats: RGL ``.bsdf``, MERL ``.binary``, goniometer text scans, Mitsuba 3 export.

Entry points
------------
- :func:`load` recognises a file by its content and returns an object with
  ``eval(wi, wo, wavelength=None)`` (f_r in sr^-1; RGB data put R, G, B on the
  last axis) and ``to_table(...)``;
- :func:`brdf.io.rgl.read_rgl`, :func:`brdf.io.merl.read_merl` /
  :func:`~brdf.io.merl.write_merl`, :func:`brdf.io.scans.read_scans`,
  :func:`brdf.io.tensor_file.read_tensor_file` / ``write_tensor_file``;
- :func:`brdf.io.resample.to_table` (via ``material.to_table``),
  :func:`~brdf.io.resample.resampling_error`, :func:`~brdf.io.resample.random_samples`
  (input for :func:`brdf.fit.fit`);
- :func:`brdf.io.mitsuba_export.to_mitsuba_dict` / ``to_mitsuba_xml``.

See ``docs/io.md``.
"""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import BRDFFileNotFoundError, BRDFFormatError, BRDFTypeError

__all__ = ["load", "detect_format", "FORMATS"]

FORMATS = ("rgl", "merl", "scan", "store", "measure", "fit", "maps", "chains")
#: the ``format`` attribute of each toolkit HDF5 kind (a file without one is a store table)
_HDF5_KINDS = {"measurement": "measure", "fit": "fit", "texel-maps": "maps", "chains": "chains"}


def detect_format(path: str | os.PathLike) -> str:
    """The format of a file from its first bytes: one of :data:`FORMATS`.

    Raises
    ------
    BRDFFileNotFoundError
        No such file.
    BRDFFormatError
        Not a format this toolkit reads.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise BRDFTypeError(f"path must be a str or os.PathLike; got {type(path).__name__}")
    p = Path(path)
    if not p.is_file():
        raise BRDFFileNotFoundError(f"path: no such file {str(p)!r}")
    try:
        with open(p, "rb") as fh:
            head = fh.read(512)
    except OSError as exc:
        raise BRDFFormatError(f"path {str(p)!r} cannot be read ({exc.strerror})") from None
    from .merl import MERL_SHAPE
    from .tensor_file import MAGIC

    if head.startswith(MAGIC):
        return "rgl"
    if head.startswith(b"\x89HDF\r\n\x1a\n"):
        return _hdf5_kind(p)
    if len(head) >= 12 and head[:12] == b"".join(
        int(d).to_bytes(4, "little") for d in MERL_SHAPE
    ):
        return "merl"
    if p.suffix.lower() == ".binary":
        return "merl"  # read_merl says precisely what is wrong with it
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        text = ""
    if text.lstrip().startswith("#"):
        return "scan"
    raise BRDFFormatError(
        f"{p}: unrecognised format; expected an RGL .bsdf "
        "(tensor_file), a MERL .binary, a goniometer text scan ('#key value' header) "
        "or a toolkit HDF5 file"
    )


def _hdf5_kind(p: Path) -> str:
    """``measure`` or ``store`` from the root ``format``, after :func:`brdf._hdf5.open_untrusted`
    checked the file (a corrupt or hostile file is refused here, in one line)."""
    from .. import _hdf5

    with _hdf5.open_untrusted(p) as f:
        fmt = f.attrs.get("format", "")
    return _HDF5_KINDS.get(_hdf5.kind_of(fmt), "store")


def load(path: str | os.PathLike, format: str | None = None):
    """Open a measured BRDF in any supported format.

    Parameters
    ----------
    path : str or os.PathLike
    format : str, optional
        Force one of :data:`FORMATS` instead of detecting it.

    Returns
    -------
    object
        :class:`~brdf.io.rgl.RGLMaterial`, :class:`~brdf.io.merl.MERLMaterial`,
        a :class:`brdf.measure.Dataset` (scans, measurement HDF5), a
        :class:`brdf.store.Table` (store HDF5), a :class:`brdf.fit.FitResult` (fit
        results), :class:`brdf.fit.texels.maps.TexelMaps` (per-texel maps) or a
        :class:`brdf.fit.bayes.Posterior` (chain file: its only saved run,
        :func:`brdf.fit.bayes.chains.read_chains`).

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError

    Examples
    --------
    >>> mat = load("paper_white_rgb.bsdf")  # doctest: +SKIP
    >>> mat.eval([0, 0, 1], [0.6, 0, 0.8]).shape  # doctest: +SKIP
    (1, 3)
    """
    kind = detect_format(path) if format is None else format
    if kind == "rgl":
        from .rgl import read_rgl

        return read_rgl(path)
    if kind == "merl":
        from .merl import read_merl

        return read_merl(path)
    if kind == "scan":
        from .scans import read_scans

        return read_scans(path)
    if kind == "measure":
        from ..measure import open as open_dataset

        return open_dataset(path)
    if kind == "store":
        from ..store import open as open_table

        return open_table(path)
    if kind == "fit":
        from ..fit.result import load_result

        return load_result(path)
    if kind == "maps":
        from ..fit.texels.maps import load_maps

        return load_maps(path)
    if kind == "chains":
        from ..fit.bayes.chains import read_chains

        return read_chains(path)
    raise BRDFFormatError(f"format must be one of {FORMATS}; got {kind!r}")
