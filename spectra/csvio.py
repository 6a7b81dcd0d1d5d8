"""Spectrum tables on disk: read any simple text table, write a 2-column CSV atomically.

Format written: a header line ``wavelength_nm,<name>`` then one ``nm,value`` row per
sample, ``repr``-exact floats.  Read: comma-, semicolon-, tab- or space-separated
columns, an optional header line (non-numeric first line), ``#`` comments; column 0
is the wavelength in nm and the value column is the only other one, or the one named
or indexed by ``column``.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from brdf.atomic import atomic_path
from brdf.errors import BRDFFileNotFoundError, BRDFFormatError, BRDFKeyError

__all__ = ["read_spectrum_table", "write_spectrum_table"]

_SPLIT = re.compile(r"[,;\t ]+")


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_spectrum_table(
    path: str | os.PathLike, column: str | int | None = None
) -> tuple[np.ndarray, np.ndarray, str]:
    """Read ``(wavelengths, values, label)`` from a text table.

    Raises
    ------
    BRDFFileNotFoundError
        ``path`` does not exist.
    BRDFFormatError
        No numeric rows, ragged rows, or several value columns and no ``column``.
    BRDFKeyError
        ``column`` names a column the file does not have.
    """
    path = Path(path)
    if not path.is_file():
        raise BRDFFileNotFoundError(f"path: spectrum file {str(path)!r} does not exist")
    try:
        return _parse(path, column)
    except UnicodeDecodeError:
        raise BRDFFormatError(f"path {str(path)!r} is not a UTF-8 text table "
                              "(expected 'wavelength_nm,value' rows)") from None
    except OSError as exc:
        raise BRDFFormatError(f"path {str(path)!r} cannot be read ({exc.strerror})") from None


def _parse(path: Path, column: str | int | None) -> tuple[np.ndarray, np.ndarray, str]:
    # messages name the line, never its text: the file may be anything the user pointed at
    header: list[str] | None = None
    rows: list[list[float]] = []
    with open(path, encoding="utf-8-sig") as fh:
        for lineno, raw in enumerate(fh, start=1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            fields = [f for f in _SPLIT.split(line) if f]
            if not all(_is_number(f) for f in fields):
                if header is None and not rows:
                    header = [f.strip().strip('"') for f in re.split(r"[,;\t]", line)]
                    if len(header) == 1:
                        header = fields
                    continue
                raise BRDFFormatError(
                    f"{path}: line {lineno} is not numeric (expected 'wavelength_nm,value' "
                    "numbers after an optional header line)"
                )
            if rows and len(fields) != len(rows[0]):
                raise BRDFFormatError(
                    f"{path}: line {lineno} has {len(fields)} columns, expected {len(rows[0])}"
                )
            row = [float(f) for f in fields]
            if not all(np.isfinite(row)):
                raise BRDFFormatError(f"{path}: line {lineno} holds NaN or an infinite number; "
                                      "expected finite numbers")
            rows.append(row)
    if not rows:
        raise BRDFFormatError(f"{path}: no numeric rows (expected 'wavelength_nm,value' rows)")
    table = np.asarray(rows)
    ncol = table.shape[1]
    names = header if header is not None and len(header) == ncol else None
    if ncol < 2:
        raise BRDFFormatError(f"{path}: needs at least 2 columns (nm, value); found {ncol}")
    if column is None:
        if ncol != 2:
            shown = names[1:] if names else list(range(1, ncol))
            raise BRDFFormatError(
                f"{path}: has {ncol - 1} value columns {shown}; pass column= (name or index)"
            )
        index = 1
    elif isinstance(column, int):
        if not 1 <= column < ncol:
            raise BRDFKeyError(
                f"column {column} is out of range; the file has value columns 1..{ncol - 1}"
            )
        index = column
    else:
        if names is None or column not in names[1:]:
            raise BRDFKeyError(
                f"column {column!r} is not in {path.name}; columns are "
                f"{names[1:] if names else 'unnamed (use an index)'}"
            )
        index = names.index(column)
    label = names[index] if names else path.stem
    return table[:, 0], table[:, index], label


def write_spectrum_table(
    path: str | os.PathLike, wavelengths: np.ndarray, values: np.ndarray, name: str
) -> None:
    """Write ``wavelength_nm,<name>`` and the rows to ``path`` atomically."""
    label = re.sub(r"[,\n\r]", "_", name) or "value"
    lines = [f"wavelength_nm,{label}"]
    lines += [f"{float(w)!r},{float(v)!r}" for w, v in zip(wavelengths, values, strict=True)]
    with atomic_path(path, suffix=".csv") as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")
