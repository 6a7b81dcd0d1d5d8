"""Raw goniometer scans as text files, into a :class:`brdf.measure.Dataset`.

Format (one scan per file: one incident direction, many detector positions)::

    # theta_i 30            incident polar angle          (required)
    # phi_i 0               incident azimuth              (default 0)
    # angle_units deg       deg (default) or rad
    # quantity brdf         brdf (default), brdf_cos or reflectance_factor
    # wavelengths 450 550   band centres in nm: one value column per band
                            (omitted: one broadband value column)
    # sigma 0.002           optional constant standard uncertainty (k = 1)
    # sample paper-12       any other '#key value' line goes to provenance
    theta  phi  value [value ...] [sigma ...]

Data rows are whitespace- or comma-separated: the detector's polar angle θo
and azimuth φo, then one value per band, then optionally one standard
uncertainty per band (a row has either ``2 + L`` or ``2 + 2L`` numbers, the
same for every row).  Lines starting with ``#`` after the data starts and
blank lines are ignored.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from .. import __version__
from .. import geometry as geo
from .._paths import require_file
from ..errors import BRDFFormatError

__all__ = ["read_scan", "read_scans"]

_QUANTITIES = ("brdf", "brdf_cos", "reflectance_factor")
_SPLIT = re.compile(r"[,\s]+")


def _parse(path: Path) -> tuple[dict[str, str], np.ndarray]:
    header: dict[str, str] = {}
    rows: list[list[float]] = []
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise BRDFFormatError(f"scan {path}: not a UTF-8 text file") from exc
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if rows:
                continue  # a comment inside the data
            body = s[1:].strip()
            if not body:
                continue
            key, _, value = body.partition(" ")
            key = key.strip().lower()
            if key in header:
                raise BRDFFormatError(f"scan {path}, line {lineno}: header key {key!r} repeats")
            header[key] = value.strip()
            continue
        try:
            rows.append([float(t) for t in _SPLIT.split(s) if t])
        except ValueError as exc:
            raise BRDFFormatError(
                f"scan {path}, line {lineno}: expected numbers (theta, phi, value...); "
                f"got {s[:60]!r}"
            ) from exc
    if not rows:
        raise BRDFFormatError(f"scan {path}: no data rows after the '#key value' header")
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        raise BRDFFormatError(
            f"scan {path}: rows have different numbers of columns {sorted(widths)}; "
            "every row needs theta, phi and the same number of values"
        )
    return header, np.array(rows, dtype=np.float64)


def _number(header, key, path, default=None):
    if key not in header:
        if default is None:
            raise BRDFFormatError(f"scan {path}: missing header line '# {key} <value>'")
        return default
    try:
        return float(header[key])
    except ValueError as exc:
        raise BRDFFormatError(
            f"scan {path}: header {key!r} must be a number; got {header[key]!r}"
        ) from exc


def read_scan(path: str | os.PathLike) -> dict:
    """Parse one scan file into plain arrays (see the module docstring).

    Returns
    -------
    dict
        ``wi``, ``wo`` (N, 3), ``values``/``sigma`` (N,) or (N, L),
        ``wavelengths`` (L,) or None, ``quantity``, ``header``.

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError
    """
    p = require_file(path)
    header, data = _parse(p)
    units = header.get("angle_units", "deg").lower()
    if units not in ("deg", "degree", "degrees", "rad", "radian", "radians"):
        raise BRDFFormatError(f"scan {p}: angle_units must be 'deg' or 'rad'; got {units!r}")
    to_rad = np.radians if units.startswith("deg") else (lambda a: np.asarray(a, float))
    quantity = header.get("quantity", "brdf")
    if quantity not in _QUANTITIES:
        raise BRDFFormatError(f"scan {p}: quantity must be one of {_QUANTITIES}; got {quantity!r}")
    lam = None
    if "wavelengths" in header:
        try:
            lam = np.array([float(t) for t in _SPLIT.split(header["wavelengths"]) if t])
        except ValueError as exc:
            raise BRDFFormatError(
                f"scan {p}: wavelengths must be numbers (nm); got {header['wavelengths']!r}"
            ) from exc
        if lam.size == 0 or np.any(lam <= 0) or np.any(np.diff(lam) <= 0):
            raise BRDFFormatError(f"scan {p}: wavelengths must be positive and increasing; {lam}")
    n_l = 1 if lam is None else lam.size
    ncol = data.shape[1]
    if ncol not in (2 + n_l, 2 + 2 * n_l):
        raise BRDFFormatError(
            f"scan {p}: rows have {ncol} columns; expected theta, phi and {n_l} value(s) "
            f"({2 + n_l} columns), optionally followed by {n_l} sigma(s) ({2 + 2 * n_l})"
        )
    theta_i = to_rad(_number(header, "theta_i", p))
    phi_i = to_rad(_number(header, "phi_i", p, 0.0))
    theta_o, phi_o = to_rad(data[:, 0]), to_rad(data[:, 1])
    if not (0 <= theta_i < np.pi / 2):
        raise BRDFFormatError(f"scan {p}: theta_i must lie in [0, 90) degrees; got {theta_i} rad")
    bad = (theta_o < 0) | (theta_o >= np.pi / 2)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise BRDFFormatError(
            f"scan {p}: detector theta must lie in [0, 90) degrees; row {k + 1} has "
            f"{data[k, 0]!r} {units}"
        )
    values = data[:, 2 : 2 + n_l]
    if ncol == 2 + 2 * n_l:
        sigma = data[:, 2 + n_l :]
    else:
        sigma = np.full_like(values, _number(header, "sigma", p, 0.0))
    if lam is None:
        values, sigma = values[:, 0], sigma[:, 0]
    n = data.shape[0]
    wi = np.broadcast_to(geo.spherical_to_direction(theta_i, phi_i), (n, 3)).copy()
    wo = geo.spherical_to_direction(theta_o, phi_o)
    return {"wi": wi, "wo": wo, "values": values, "sigma": sigma, "wavelengths": lam,
            "quantity": quantity, "header": header}


def read_scans(paths: str | os.PathLike | Iterable[str | os.PathLike]):
    """Read one or several scan files into one :class:`brdf.measure.Dataset`.

    All files must agree on ``quantity`` and ``wavelengths``.  The header of
    each file is kept in ``provenance["scans"]``.

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError
    """
    from ..measure import Dataset

    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    scans = [read_scan(p) for p in paths]
    if not scans:
        raise BRDFFormatError("read_scans needs at least one file; got none")
    first = scans[0]
    for p, s in zip(paths, scans, strict=True):
        if s["quantity"] != first["quantity"]:
            raise BRDFFormatError(
                f"scan {p}: quantity {s['quantity']!r} differs from {first['quantity']!r}"
            )
        same = (s["wavelengths"] is None and first["wavelengths"] is None) or (
            s["wavelengths"] is not None and first["wavelengths"] is not None
            and np.array_equal(s["wavelengths"], first["wavelengths"])
        )
        if not same:
            raise BRDFFormatError(f"scan {p}: wavelengths differ from the first file's")
    prov = {
        "source": "goniometer text scans",
        "files": [str(p) for p in paths],
        "scans": [s["header"] for s in scans],
        "toolkit_version": __version__,
    }
    return Dataset(
        np.concatenate([s["wi"] for s in scans]),
        np.concatenate([s["wo"] for s in scans]),
        np.concatenate([s["values"] for s in scans]),
        np.concatenate([s["sigma"] for s in scans]),
        wavelengths=first["wavelengths"],
        quantity=first["quantity"],
        provenance=prov,
    )
