"""HDF5 reading and writing of measurement datasets (``brdf-toolkit/measurement``, schema 1).

The layout is documented in :meth:`brdf.measure.dataset.Dataset.save` and in
``datasets/generated/README.md``.  Files are written by :func:`brdf._hdf5.atomic_h5`
(atomic, fletcher32 checksums) and read by :func:`brdf._hdf5.open_untrusted`, which
also reads the format name ``brdf-measurement`` of earlier versions.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .. import __version__, _hdf5
from .._h5schema import MAX_BANDS, Array, Group, check
from ..errors import BRDFFormatError
from ..timestamps import utc_now as _now
from .dataset import SCHEMA_VERSION, Dataset

__all__ = ["write", "read"]

#: what :func:`read` checks before it reads anything (N samples, L bands): shapes that
#: agree, and every array together within the memory budget (a gzip bomb is one line)
SCHEMA = Group(datasets={
    "wi": Array("f", ("N", 3), read=True), "wo": Array("f", ("N", 3), read=True),
    "values": Array("f", [("N",), ("N", "L")], read=True),
    "sigma": Array("f", [("N",), ("N", "L")], like="values", read=True),
    "flags": Array("biu", [("N",), ("N", "L")], like="values", optional=True, read=True),
    "wavelengths": Array("f", ("L",), optional=True, read=True, max_size=MAX_BANDS),
    "positions": Array("f", ("N", 2), optional=True, read=True),
    "exposure": Array("f", ("N",), optional=True, read=True)})
_ATTR_LIMIT = 60_000  # bytes of JSON kept as an attribute (HDF5 compact attributes: 64 KiB)


def write(ds: Dataset, path: str | os.PathLike) -> Path:
    """Write ``ds`` to ``path`` atomically; returns the path (see ``Dataset.save``)."""
    import h5py

    path = Path(path)
    dims = "sample" if ds.values.ndim == 1 else "sample,wavelength"
    rows = max(1, min(ds.n_samples, (256 * 1024) // (8 * max(1, ds.values[0].size))))
    prov = dict(ds.provenance)
    prov.setdefault("toolkit_version", __version__)
    prov.setdefault("created", _now())
    with _hdf5.atomic_h5(path, "measurement", version=SCHEMA_VERSION) as f:
        text = json.dumps(prov)
        f.attrs.update(
            quantity=ds.quantity,
            units=ds.units, n_samples=ds.n_samples,
            toolkit_version=str(prov["toolkit_version"]), created=str(prov["created"]),
            description="Scattered BRDF samples; see datasets/generated/README.md",
        )
        if len(text) < _ATTR_LIMIT:
            f.attrs["provenance"] = text
        else:  # HDF5 attributes are limited to 64 KiB: large records go in a dataset
            f.create_dataset("provenance", data=text, dtype=h5py.string_dtype())

        coords = {} if ds.wavelengths is None else {"wavelength": ds.wavelengths}

        def put(name, data, units, dim, **kw):
            d = _hdf5.create_dataset(f, name, data=data, **kw)
            d.attrs.update(units=units, dims=dim)
            _hdf5.name_dimensions(f, d, tuple(dim.split(",")), coords)  # xarray by name

        frame = "unit vector x,y,z in the local frame (+z normal)"
        put("wi", ds.wi, frame, "sample,xyz")
        put("wo", ds.wo, frame, "sample,xyz")
        chunks = (rows,) + ds.values.shape[1:]
        for name, arr, units in (("values", ds.values, ds.units),
                                 ("sigma", ds.sigma, ds.units)):
            put(name, arr, units, dims, chunks=chunks, compression="gzip",
                compression_opts=4, shuffle=True)
        put("flags", ds.flags, "bit mask: 1 saturated, 2 aperture below horizon", dims,
            chunks=chunks, compression="gzip")
        if ds.wavelengths is not None:
            put("wavelengths", ds.wavelengths, "nm", "wavelength")
        if ds.positions is not None:
            put("positions", ds.positions, str(prov.get("position_units", "1")),
                "sample,xy")
        if ds.exposure is not None:
            put("exposure", ds.exposure, "s", "sample")
        if ds.grid is not None:
            g = f.create_group("grid")
            g.attrs["order"] = ",".join(ds.grid["axes"])
            for k, v in ds.grid["axes"].items():
                _hdf5.create_dataset(g, k, data=np.asarray(v, float)).attrs["units"] = (
                    "rad" if k.startswith(("theta", "phi")) else "1")
            _hdf5.create_dataset(g, "index", data=ds.grid["index"]).attrs["dims"] = "sample,axis"
    ds.provenance = prov
    return path


def _provenance_text(f, label: str) -> str:
    if "provenance" in f.attrs:
        raw = f.attrs["provenance"]
    elif "provenance" in f:
        raw = _hdf5.read(f["provenance"], label)
    else:
        return "{}"
    if isinstance(raw, bytes):
        return raw.decode("utf-8", "replace")
    if not isinstance(raw, str):
        raise BRDFFormatError(f"file {label}: provenance is not a JSON string")
    return raw


def read(path: str | os.PathLike) -> Dataset:
    """Read a dataset written by :func:`write` (see :func:`brdf.measure.dataset.open`)."""
    import h5py

    label = repr(os.fspath(path))
    with _hdf5.open_untrusted(path, "measurement") as f:
        checked = check(f, SCHEMA, label).arrays

        def get(k, required=False):
            if k in checked:
                return checked[k]
            if k not in f:
                if required:
                    raise BRDFFormatError(f"file {label} is incomplete: missing dataset {k!r}")
                return None
            if not isinstance(f[k], h5py.Dataset):
                raise BRDFFormatError(f"file {label}: {k!r} is not a dataset")
            return _hdf5.read(f[k], label)

        try:
            grid = None
            if "grid" in f:
                g = f["grid"]
                order = _text(g.attrs["order"]).split(",")
                grid = {"axes": {k: _hdf5.read(g[k], label) for k in order},
                        "index": _hdf5.read(g["index"], label)}
            arrays = [get(k, required=True) for k in ("wi", "wo", "values", "sigma")]
            quantity = _text(f.attrs["quantity"])
            prov = json.loads(_provenance_text(f, label))
            if not isinstance(prov, dict):
                raise BRDFFormatError(f"file {label}: provenance is not a JSON object")
            optional = {k: get(k) for k in ("wavelengths", "positions", "flags", "exposure")}
        except KeyError as exc:
            raise BRDFFormatError(f"file {label} is incomplete: missing {exc}") from None
        except json.JSONDecodeError as exc:
            raise BRDFFormatError(f"file {label}: provenance is not valid JSON ({exc.msg} at "
                                  f"character {exc.pos})") from None
        except (OSError, ValueError, TypeError, RuntimeError) as exc:
            if isinstance(exc, BRDFFormatError):
                raise
            raise BRDFFormatError(f"file {label}: the measurement dataset is corrupt "
                                  f"({_hdf5._why(exc)})") from None
    try:
        return Dataset(*arrays, **optional, quantity=quantity, provenance=prov, grid=grid)
    except (ValueError, TypeError, KeyError, IndexError) as exc:
        if isinstance(exc, BRDFFormatError):
            raise
        raise BRDFFormatError(f"file {label} holds an invalid measurement dataset: "
                              f"{_hdf5._why(exc)}") from None


def _text(value) -> str:
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if not isinstance(value, str):
        raise BRDFFormatError(f"expected a string attribute; got {type(value).__name__}")
    return value
