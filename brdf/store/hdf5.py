"""The store's HDF5 format (schema version 1): writer and lazy reader.

Layout (documented in ``docs/store_format.md``)::

    /                 attrs format="brdf-toolkit/store", schema_version=1 (int),
                      quantity, axis_set
    /values           the samples (float32/float64), chunked + gzip + shuffle,
                      one dimension scale per axis; attrs quantity, units
    /axes/<name>      float64 (n,), a dimension scale; attrs units, periodic
    /symmetry         attrs isotropic, bilateral, reciprocal, spatially_uniform, grey
    /provenance       attrs creator, version, source, ... (non-strings as JSON,
                      their keys listed in attr ``json_keys``)
"""

from __future__ import annotations

import json
import os
from typing import Any

import h5py
import numpy as np

from .._atomic import atomic_path
from .._checks import describe
from ..errors import BRDFFileNotFoundError, BRDFFormatError, BRDFTypeError, BRDFValueError
from .axes import Axis
from .table import QUANTITIES, Table

__all__ = ["SCHEMA_VERSION", "FORMAT", "save_table", "open", "chunk_shape"]

SCHEMA_VERSION = 1
FORMAT = "brdf-toolkit/store"
_MIN_CHUNK = 10 * 1024
_MAX_CHUNK = 1024 * 1024
_INCIDENT = ("theta_i", "phi_i", "theta_h", "phi_h")
_SINGLE = ("x", "y", "wavelength")  # a channel axis stays whole: a query reads every channel


def chunk_shape(names: tuple[str, ...], shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    """Chunks of one incident direction (θi, φi or θh, φh), one position and one band.

    The remaining (outgoing) axes are whole; a chunk above 1 MiB is halved
    along its largest axis, one below 10 KiB grows along x, y, wavelength, then
    the incident axes (small tables only).
    """
    chunk = [1 if n in _INCIDENT + _SINGLE else s for n, s in zip(names, shape, strict=True)]

    def nbytes() -> int:
        return int(np.prod(chunk, dtype=np.int64)) * itemsize

    while nbytes() > _MAX_CHUNK:
        k = int(np.argmax(chunk))
        chunk[k] = -(-chunk[k] // 2)
    for group in (("x", "y"), ("wavelength",), _INCIDENT):
        for k, name in enumerate(names):
            while name in group and nbytes() < _MIN_CHUNK and chunk[k] < shape[k]:
                chunk[k] = min(shape[k], chunk[k] * 2)
    return tuple(int(c) for c in chunk)


def _write_provenance(group: h5py.Group, provenance: dict) -> None:
    json_keys = []
    for key, value in provenance.items():
        if isinstance(value, str):
            group.attrs[key] = value
        else:
            try:
                group.attrs[key] = json.dumps(value)
            except TypeError as exc:
                raise BRDFTypeError(
                    f"provenance[{key!r}] must be JSON-serialisable; got {describe(value)}"
                ) from exc
            json_keys.append(key)
    group.attrs["json_keys"] = json.dumps(json_keys)


def _read_provenance(group: h5py.Group) -> dict:
    json_keys = set(json.loads(group.attrs.get("json_keys", "[]")))
    out = {}
    for key, value in group.attrs.items():
        if key == "json_keys":
            continue
        value = value.decode() if isinstance(value, bytes) else str(value)
        out[key] = json.loads(value) if key in json_keys else value
    return out


def save_table(
    table: Table,
    path: str | os.PathLike,
    *,
    compression: str | None = "gzip",
    compression_opts: int | None = 4,
) -> None:
    """Write ``table`` to ``path`` atomically (temporary file + rename).

    A lazily opened table is copied slab by slab (one index of its first axis
    at a time), so saving never holds the whole table in memory.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise BRDFTypeError(f"path must be a str or os.PathLike; got {describe(path)}")
    names, shape = table.names, table.shape
    dtype = np.dtype(table.values.dtype)
    with atomic_path(path, suffix=".h5.tmp") as tmp:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["schema_version"] = np.int64(SCHEMA_VERSION)
            f.attrs["quantity"] = table.quantity
            f.attrs["axis_set"] = table.axis_set
            ds = f.create_dataset(
                "values",
                shape=shape,
                dtype=dtype,
                chunks=chunk_shape(names, shape, dtype.itemsize),
                compression=compression,
                compression_opts=compression_opts if compression else None,
                shuffle=compression is not None,
            )
            if table.is_lazy:
                for i in range(shape[0]):
                    ds[i] = table.values[i]
            else:
                ds[...] = table.values
            ds.attrs["quantity"] = table.quantity
            ds.attrs["units"] = QUANTITIES[table.quantity]
            g = f.create_group("axes")
            for k, a in enumerate(table.axes):
                scale = g.create_dataset(a.name, data=a.values)
                scale.attrs["units"] = a.units
                scale.attrs["periodic"] = np.bool_(a.periodic)
                if a.labels:  # a channel axis: its channel names (units: the RGB space)
                    scale.attrs["labels"] = json.dumps(list(a.labels))
                scale.make_scale(a.name)
                ds.dims[k].attach_scale(scale)
                ds.dims[k].label = a.name
            sym = f.create_group("symmetry")
            for key, flag in table.symmetry.items():
                sym.attrs[key] = np.bool_(flag)
            _write_provenance(f.create_group("provenance"), table.provenance)


def _attr_str(obj: Any, key: str, where: str) -> str:
    if key not in obj.attrs:
        raise BRDFFormatError(
            f"{where} lacks the attribute {key!r} required by schema version {SCHEMA_VERSION}"
        )
    value = obj.attrs[key]
    return value.decode() if isinstance(value, bytes) else str(value)


def open(path: Any) -> Table:  # noqa: A001 - the public name the contract fixes
    """Open a store file lazily: only metadata is read until values are needed.

    Parameters
    ----------
    path : str, os.PathLike or a binary file object
        A file written by :meth:`Table.save` (a file object must support
        ``read``, ``seek`` and ``tell``; h5py reads through it).

    Returns
    -------
    Table
        Backed by the file's dataset; ``eval`` and ``sel`` read only the chunks
        they touch; ``load()`` reads everything; ``close()`` (or ``with``)
        releases the file.

    Raises
    ------
    BRDFFileNotFoundError
        No such file.
    BRDFFormatError
        Not an HDF5 file, not a store file, another schema_version, or an
        inconsistent layout.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> import brdf.store as bs
    >>> axes = [bs.Axis("theta_i", [0, 1]), bs.Axis("theta_o", [0, 1]), bs.Axis("phi_d", [0, 3])]
    >>> p = os.path.join(tempfile.mkdtemp(), "t.h5")
    >>> bs.Table(axes, np.ones((2, 2, 2))).save(p)
    >>> with bs.open(p) as t:
    ...     t.is_lazy, t.shape
    (True, (2, 2, 2))
    """
    label = describe(path) if not isinstance(path, (str, os.PathLike)) else repr(os.fspath(path))
    if isinstance(path, (str, os.PathLike)):
        if not os.path.exists(path):
            raise BRDFFileNotFoundError(f"path {label}: no such file")
        if os.path.isdir(path):
            raise BRDFFormatError(f"path {label} is a folder, expected an HDF5 store file")
        if not h5py.is_hdf5(path):
            raise BRDFFormatError(
                f"path {label} is not an HDF5 file (expected a store file written by Table.save)"
            )
    try:
        f = h5py.File(path, "r")
    except (OSError, ValueError, TypeError) as exc:
        raise BRDFFormatError(f"path {label} could not be opened as HDF5: {exc}") from exc
    try:
        return _read(f, label)
    except BaseException:
        f.close()
        raise


def _read(f: h5py.File, label: str) -> Table:
    fmt = f.attrs.get("format")
    fmt = fmt.decode() if isinstance(fmt, bytes) else fmt
    if fmt != FORMAT:
        raise BRDFFormatError(
            f"file {label} is HDF5 but not a store file: attribute format is "
            f"{fmt!r}, expected {FORMAT!r}"
        )
    version = f.attrs.get("schema_version")
    if (
        version is None
        or not np.issubdtype(np.asarray(version).dtype, np.integer)
        or int(version) != SCHEMA_VERSION
    ):
        raise BRDFFormatError(
            f"file {label} has schema_version {version!r}; this toolkit "
            f"reads schema_version {SCHEMA_VERSION}"
        )
    if "values" not in f:
        raise BRDFFormatError(f"file {label} lacks the dataset 'values'")
    ds = f["values"]
    quantity = _attr_str(f, "quantity", f"file {label}")
    axes = []
    for k, dim in enumerate(ds.dims):
        if len(dim) != 1:
            raise BRDFFormatError(
                f"file {label}: dimension {k} of 'values' has {len(dim)} "
                "dimension scales, expected 1"
            )
        scale = dim[0]
        name = dim.label or scale.name.rsplit("/", 1)[-1]
        try:
            labels = json.loads(scale.attrs["labels"]) if "labels" in scale.attrs else None
            axes.append(
                Axis(
                    name,
                    scale[()],
                    _attr_str(scale, "units", f"axis {name!r}"),
                    periodic=bool(scale.attrs.get("periodic", False)),
                    labels=labels,
                )
            )
        except (BRDFValueError, ValueError, TypeError) as exc:
            raise BRDFFormatError(f"file {label}: axis {name!r} is invalid: {exc}") from exc
    sym = f.get("symmetry")
    symmetry = (
        {k: bool(sym.attrs.get(k, False)) for k in ("bilateral", "reciprocal")} if sym else {}
    )
    provenance = _read_provenance(f["provenance"]) if "provenance" in f else {}
    table = Table(axes, ds, quantity, provenance, symmetry)
    table._file = f
    return table
