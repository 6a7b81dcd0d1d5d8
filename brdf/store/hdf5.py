"""The store's HDF5 format (schema version 1): writer and lazy reader.

Layout (documented in ``docs/store_format.md``)::

    /                 attrs format="brdf-toolkit/store", schema_version=1 (int),
                      quantity, axis_set
    /values           the samples (float32/float64), chunked + gzip + shuffle +
                      fletcher32, one dimension scale per axis; attrs quantity, units
    /<name>           float64 (n,), a dimension scale, one per axis (netCDF-4
                      coordinate variables; files of earlier versions keep them in
                      /axes/<name>, which the reader follows too); attrs units, periodic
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

from .. import _hdf5
from .._checks import describe
from ..errors import BRDFFormatError, BRDFTypeError, BRDFValueError
from .axes import Axis
from .table import QUANTITIES, Table

__all__ = ["SCHEMA_VERSION", "FORMAT", "save_table", "open", "chunk_shape"]

SCHEMA_VERSION = 1
FORMAT = _hdf5.format_name("store")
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


def _read_provenance(group: h5py.Group, label: str = "?") -> dict:
    try:
        json_keys = set(json.loads(group.attrs.get("json_keys", "[]")))
        out = {}
        for key, value in group.attrs.items():
            if key == "json_keys":
                continue
            value = value.decode() if isinstance(value, bytes) else str(value)
            out[key] = json.loads(value) if key in json_keys else value
    except (ValueError, TypeError) as exc:  # JSONDecodeError is a ValueError
        raise BRDFFormatError(f"file {label}: provenance holds malformed JSON "
                              f"({type(exc).__name__}); expected the JSON the writer stores"
                              ) from None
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
    with _hdf5.atomic_h5(path, "store", version=SCHEMA_VERSION) as f:
        f.attrs["quantity"] = table.quantity
        f.attrs["axis_set"] = table.axis_set
        ds = _hdf5.create_dataset(
            f,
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
        for k, a in enumerate(table.axes):
            # at the root, named as the dimension: a netCDF-4 coordinate variable
            scale = _hdf5.create_dataset(f, a.name, data=a.values)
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
    if isinstance(path, (str, os.PathLike)):
        label = repr(os.fspath(path))
        f = _hdf5.open_untrusted(path, "store")
    else:  # a file object: h5py reads through it; the same checks, without the probe
        label = describe(path)
        try:
            f = h5py.File(path, "r")
        except (OSError, ValueError, TypeError) as exc:
            raise BRDFFormatError(
                f"path {label} could not be opened as HDF5 ({_hdf5._why(exc)}); "
                "expected a store table") from None
        try:
            _hdf5.check_untrusted(f, "store", label)
        except BaseException:
            f.close()
            raise
    try:
        return _read(f, label)
    except BRDFFormatError:
        f.close()
        raise
    except (OSError, ValueError, RuntimeError, KeyError, TypeError) as exc:
        f.close()
        raise BRDFFormatError(f"file {label}: the store table is corrupt ({_hdf5._why(exc)})"
                              ) from None
    except BaseException:
        f.close()
        raise


def _read(f: h5py.File, label: str) -> Table:
    if not isinstance(f.get("values"), h5py.Dataset):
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
        if not isinstance(scale, h5py.Dataset) or scale.ndim != 1 or scale.dtype.kind not in "fiu":
            raise BRDFFormatError(f"file {label}: the scale of dimension {k} ({name!r}) is not "
                                  "a 1-D numeric dataset")
        try:
            labels = json.loads(scale.attrs["labels"]) if "labels" in scale.attrs else None
            axes.append(
                Axis(
                    name,
                    _hdf5.read(scale, label),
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
    prov = f.get("provenance")
    provenance = _read_provenance(prov, label) if isinstance(prov, h5py.Group) else {}
    table = Table(axes, _hdf5.checked(ds, label), quantity, provenance, symmetry)
    table._file = f
    return table
