"""HDF5 reading and writing of measurement datasets (``brdf-measurement``, schema 1).

The layout is documented in :meth:`brdf.measure.dataset.Dataset.save` and in
``datasets/generated/README.md``.  Writes go through :func:`brdf._atomic.atomic_path`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .. import __version__
from .._atomic import atomic_path
from ..errors import BRDFFileNotFoundError, BRDFFormatError
from ..timestamps import utc_now as _now
from .dataset import FORMAT, SCHEMA_VERSION, Dataset

__all__ = ["write", "read"]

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
    with atomic_path(path, suffix=".h5.tmp") as tmp, h5py.File(tmp, "w") as f:
        text = json.dumps(prov)
        f.attrs.update(
            format=FORMAT, schema_version=SCHEMA_VERSION, quantity=ds.quantity,
            units=ds.units, n_samples=ds.n_samples,
            toolkit_version=str(prov["toolkit_version"]), created=str(prov["created"]),
            description="Scattered BRDF samples; see datasets/generated/README.md",
        )
        if len(text) < _ATTR_LIMIT:
            f.attrs["provenance"] = text
        else:  # HDF5 attributes are limited to 64 KiB: large records go in a dataset
            f.create_dataset("provenance", data=text, dtype=h5py.string_dtype())

        def put(name, data, units, dim, **kw):
            d = f.create_dataset(name, data=data, **kw)
            d.attrs.update(units=units, dims=dim)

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
                g.create_dataset(k, data=np.asarray(v, float)).attrs["units"] = (
                    "rad" if k.startswith(("theta", "phi")) else "1")
            g.create_dataset("index", data=ds.grid["index"]).attrs["dims"] = "sample,axis"
    ds.provenance = prov
    return path


def _provenance_text(f) -> str:
    if "provenance" in f.attrs:
        return str(f.attrs["provenance"])
    if "provenance" in f:
        raw = f["provenance"][()]
        return raw.decode("utf-8") if isinstance(raw, bytes) else str(raw)
    return "{}"


def read(path: str | os.PathLike) -> Dataset:
    """Read a dataset written by :func:`write` (see :func:`brdf.measure.dataset.open`)."""
    import h5py

    path = Path(path)
    if not path.is_file():
        raise BRDFFileNotFoundError(f"measurement dataset {str(path)!r} does not exist")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise BRDFFormatError(f"{str(path)!r} is not an HDF5 file: {exc}") from exc
    with f:
        fmt = f.attrs.get("format")
        if fmt != FORMAT:
            raise BRDFFormatError(
                f"{str(path)!r} is not a measurement dataset (format attribute {fmt!r}, "
                f"expected {FORMAT!r})"
            )
        version = int(f.attrs.get("schema_version", -1))
        if version < 1 or version > SCHEMA_VERSION:
            raise BRDFFormatError(
                f"{str(path)!r} has schema_version {version}; this toolkit reads 1.."
                f"{SCHEMA_VERSION}"
            )

        def get(k):
            return f[k][()] if k in f else None

        try:
            grid = None
            if "grid" in f:
                g = f["grid"]
                order = str(g.attrs["order"]).split(",")
                grid = {"axes": {k: g[k][()] for k in order}, "index": g["index"][()]}
            arrays = [f[k][()] for k in ("wi", "wo", "values", "sigma")]
            quantity = str(f.attrs["quantity"])
            prov = json.loads(_provenance_text(f))
        except KeyError as exc:
            raise BRDFFormatError(f"{str(path)!r} is incomplete: missing {exc}") from exc
        except json.JSONDecodeError as exc:
            raise BRDFFormatError(f"{str(path)!r}: provenance is not valid JSON ({exc})") from exc
        return Dataset(
            *arrays, wavelengths=get("wavelengths"), positions=get("positions"),
            flags=get("flags"), exposure=get("exposure"), quantity=quantity,
            provenance=prov, grid=grid,
        )
