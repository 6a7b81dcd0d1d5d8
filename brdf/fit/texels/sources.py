"""Where per-texel fits read their samples: texel grids and lazily read blocks.

:func:`open_texels` turns the input of :func:`brdf.fit.texels.fit_texels` into a
:class:`TexelSource`: the texel grid (``x``, ``y``: the unique sample
positions) and, for a range of flat texel indices ``ix * ny + iy``, a small
picklable :class:`BlockSpec` that a dask task turns into per-texel data with
:meth:`BlockSpec.load`.

- a measurement file (``brdf-measurement``, :mod:`brdf.measure.hdf5`): the
  positions are scanned once in chunks on the client; each task reads only its
  block's rows from the file (one slice when the texel's samples are contiguous,
  as :meth:`brdf.measure.Plan.at_positions` writes them);
- an in-memory dataset (``brdf.measure.Dataset`` or a dict with ``positions``):
  the block's rows are sliced on the client;
- a store table with ``x`` and ``y`` axes (a path, read lazily by the task, or a
  :class:`brdf.store.Table`): each texel becomes the angular (and spectral) table
  at that (x, y) node, sampled at every node by :func:`brdf.fit.data.as_fit_data`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..._checks import describe
from ..._paths import require_file
from ...errors import BRDFFormatError, BRDFTypeError, BRDFValueError

__all__ = ["TexelSource", "BlockSpec", "open_texels"]

_SCAN_ROWS = 1 << 20  # positions read per step while scanning a file
_FIELDS = ("wi", "wo", "values", "sigma", "flags")


@dataclass
class BlockSpec:
    """What one task needs to load the texels ``[lo, hi)`` (picklable, small).

    ``kind`` is ``"rows-file"``, ``"rows-memory"``, ``"table-file"`` or
    ``"table-memory"``; ``rows`` maps a texel's offset in the block to its rows.
    """

    kind: str
    lo: int
    hi: int
    rows: dict  # offset -> (start, stop) or int array; table kinds: offset -> (ix, iy)
    path: str | None = None
    arrays: dict | None = None
    meta: dict | None = None

    def load(self) -> list[tuple[int, Any]]:
        """``[(offset, data)]`` for the texels of the block that have samples."""
        if self.kind.startswith("table"):
            return self._load_table()
        if self.kind == "rows-memory":
            return [(k, self._pick(self.arrays, r, 0)) for k, r in self.rows.items()]
        spans = [r if isinstance(r, tuple) else (int(r.min()), int(r.max()) + 1)
                 for r in self.rows.values()]
        lo = min(s[0] for s in spans)
        hi = max(s[1] for s in spans)
        total = sum(s[1] - s[0] for s in spans)
        with self._open() as f:
            if hi - lo <= 2 * total + 4096:  # one read of the block's span
                arrays = self._read(f, lo, hi)
                return [(k, self._pick(arrays, r, lo)) for k, r in self.rows.items()]
            out = []
            for k, r in self.rows.items():  # scattered texels: one read per texel span
                a, b = r if isinstance(r, tuple) else (int(r.min()), int(r.max()) + 1)
                out.append((k, self._pick(self._read(f, a, b), r, a)))
            return out

    def _open(self):
        """The measurement file, reopened by the task through the safe layer (it may have
        been replaced since the client's scan)."""
        from ... import _hdf5

        return _hdf5.open_untrusted(self.path, "measurement")

    def _read(self, f, lo: int, hi: int) -> dict:
        """Rows ``[lo, hi)`` of every field, each a 1-d-or-more array of ``hi - lo`` rows."""
        from ... import _hdf5

        label = repr(self.path)
        out = {}
        for k in _FIELDS:
            ds = f.get(k)
            if ds is None or not hasattr(ds, "shape") or len(ds.shape) < 1 \
                    or ds.shape[0] < hi:
                shown = "missing" if ds is None else f"shape {getattr(ds, 'shape', None)}"
                raise BRDFFormatError(f"file {label}: dataset {k!r} is {shown}; expected "
                                      f"at least {hi} rows (the rows of its positions)")
            out[k] = _hdf5.read(ds, label, slice(lo, hi))
        return out

    def load_rows(self) -> tuple[np.ndarray, dict, np.ndarray] | None:
        """The block's samples in one piece: ``(offsets, data, counts)``, the texels'
        offsets in the block, one data dict of all their rows (texel after texel) and
        each texel's row count; ``None`` for a table source or a block without data."""
        if self.kind.startswith("table") or not self.rows:
            return None
        offsets = np.fromiter(self.rows, np.int64, len(self.rows))
        spans = [r if isinstance(r, tuple) else None for r in self.rows.values()]
        if all(sp is not None for sp in spans):
            a = np.array(spans, np.int64).reshape(-1, 2)
            counts = a[:, 1] - a[:, 0]
            if np.all(a[1:, 0] == a[:-1, 1]):  # one run of rows, texel after texel
                index = slice(int(a[0, 0]), int(a[-1, 1]))
            else:
                index = np.repeat(a[:, 0] - np.cumsum(np.r_[0, counts[:-1]]), counts) + \
                    np.arange(counts.sum())
        else:
            parts = [r if s is None else np.arange(*s) for r, s in zip(self.rows.values(),
                                                                     spans, strict=True)]
            counts = np.array([p.size for p in parts], np.int64)
            index = np.concatenate(parts)
        if self.kind == "rows-memory":
            arrays, base = self.arrays, 0
        else:
            lo = index.start if isinstance(index, slice) else int(index.min())
            hi = index.stop if isinstance(index, slice) else int(index.max()) + 1
            with self._open() as f:
                arrays, base = self._read(f, lo, hi), lo
        sel = slice(index.start - base, index.stop - base) if isinstance(index, slice) \
            else index - base
        d = {k: arrays[k][sel] for k in _FIELDS}
        d.update(wavelengths=self.meta["wavelengths"], quantity=self.meta["quantity"])
        return offsets, d, counts

    def _pick(self, arrays: dict, rows, base: int) -> dict:
        sel = slice(rows[0] - base, rows[1] - base) if isinstance(rows, tuple) else rows - base
        d = {k: arrays[k][sel] for k in _FIELDS}
        d.update(wavelengths=self.meta["wavelengths"], quantity=self.meta["quantity"])
        return d

    def _load_table(self) -> list[tuple[int, Any]]:
        from ... import store

        meta = self.meta
        xa, ya = meta["x_axis"], meta["y_axis"]
        ix = [v[0] for v in self.rows.values()]
        i0, i1 = min(ix), max(ix) + 1
        if self.kind == "table-file":
            with store.open(self.path) as t:
                index = [slice(None)] * len(t.shape)
                index[xa] = slice(i0, i1)
                slab = np.asarray(t.values[tuple(index)], dtype=float)
        else:
            slab, i0 = self.arrays["slab"], self.arrays["i0"]
        out = []
        for k, (a, b) in self.rows.items():
            index = [slice(None)] * slab.ndim
            index[xa], index[ya] = a - i0, b
            sub = slab[tuple(index)]  # the x and y axes drop out
            t = store.Table(meta["axes"], sub, quantity=meta["quantity"],
                            provenance=meta["provenance"], symmetry=meta["symmetry"])
            out.append((k, t))
        return out


class TexelSource:
    """A texel grid over the input and the block specs of its flat texel ranges."""

    def __init__(self, x, y, has_data, *, wavelengths, quantity, description, kind,
                 path=None, arrays=None, runs=None, table=None, table_meta=None,
                 n_samples=0) -> None:
        self.x, self.y = np.asarray(x, float), np.asarray(y, float)
        self.has_data = np.asarray(has_data, bool)
        self.wavelengths = wavelengths
        self.quantity = quantity
        self.description = description
        self.kind, self.path, self.arrays = kind, path, arrays
        self._runs, self._table, self._table_meta = runs, table, table_meta
        self.n_samples = int(n_samples)

    @property
    def shape(self) -> tuple[int, int]:
        return (self.x.size, self.y.size)

    @property
    def n_texels(self) -> int:
        return self.x.size * self.y.size

    def spec(self, lo: int, hi: int) -> BlockSpec:
        """The :class:`BlockSpec` of the flat texel range ``[lo, hi)``."""
        offs = [t - lo for t in range(lo, hi) if self.has_data[t]]
        ny = self.y.size
        if self.kind.startswith("table"):
            rows = {k: divmod(lo + k, ny) for k in offs}
            arrays = None
            if self.kind == "table-memory" and rows:
                xa = self._table_meta["x_axis"]
                i0 = min(v[0] for v in rows.values())
                i1 = max(v[0] for v in rows.values()) + 1
                index = [slice(None)] * len(self._table.shape)
                index[xa] = slice(i0, i1)  # works on an ndarray and on a lazy h5py dataset
                slab = np.asarray(self._table.values[tuple(index)], dtype=float)
                arrays = {"slab": slab, "i0": i0}
            return BlockSpec(self.kind, lo, hi, rows, self.path, arrays, self._table_meta)
        start, stop, order = self._runs
        if order is None:
            rows = {k: (int(start[lo + k]), int(stop[lo + k])) for k in offs}
        else:
            rows = {k: order[start[lo + k]:stop[lo + k]] for k in offs}
        meta = {"wavelengths": self.wavelengths, "quantity": self.quantity}
        arrays = None
        if self.kind == "rows-memory" and rows:
            spans = [r if isinstance(r, tuple) else (int(r.min()), int(r.max()) + 1)
                     for r in rows.values()]
            a, b = min(s[0] for s in spans), max(s[1] for s in spans)
            arrays = {k: v[a:b] for k, v in self.arrays.items()}
            rows = {k: (r[0] - a, r[1] - a) if isinstance(r, tuple) else r - a
                    for k, r in rows.items()}
        return BlockSpec(self.kind, lo, hi, rows, self.path, arrays, meta)


def _grid_of(read_positions, n: int):
    """Unique x, y of the positions and per-texel row runs (two chunked passes)."""
    xs, ys = [], []
    for a in range(0, n, _SCAN_ROWS):
        p = read_positions(a, min(n, a + _SCAN_ROWS))
        if not np.all(np.isfinite(p)):
            raise BRDFValueError("data positions hold NaN/Inf; every sample needs a finite x, y")
        xs.append(np.unique(p[:, 0]))
        ys.append(np.unique(p[:, 1]))
    ux, uy = np.unique(np.concatenate(xs)), np.unique(np.concatenate(ys))
    ny = uy.size
    def flat_of(a: int, b: int) -> np.ndarray:
        p = read_positions(a, b)
        return np.searchsorted(ux, p[:, 0]) * ny + np.searchsorted(uy, p[:, 1])

    run_t, run_a, run_b = [], [], []
    for a in range(0, n, _SCAN_ROWS):
        flat = flat_of(a, min(n, a + _SCAN_ROWS))
        cut = np.flatnonzero(np.diff(flat)) + 1
        starts = np.concatenate([[0], cut])
        stops = np.concatenate([cut, [flat.size]])
        run_t.append(flat[starts])
        run_a.append(a + starts)
        run_b.append(a + stops)
    rt, ra, rb = (np.concatenate(v) for v in (run_t, run_a, run_b))
    join = np.flatnonzero((rt[1:] == rt[:-1]) & (ra[1:] == rb[:-1])) + 1  # across scan steps
    keep = np.ones(rt.size, bool)
    keep[join] = False
    first = np.flatnonzero(keep)
    rb = rb[np.r_[first[1:] - 1, rt.size - 1]]
    rt, ra = rt[first], ra[first]
    has = np.zeros(ux.size * ny, bool)
    has[rt] = True
    start = np.zeros(has.size, np.int64)
    stop = np.zeros(has.size, np.int64)
    if np.unique(rt).size == rt.size:  # each texel's samples are contiguous: (start, stop)
        start[rt], stop[rt] = ra, rb
        return ux, uy, has, (start, stop, None)
    # scattered samples: a third pass builds an index of every row, grouped by texel
    flat = np.concatenate([flat_of(a, min(n, a + _SCAN_ROWS)) for a in range(0, n, _SCAN_ROWS)])
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=has.size)
    stop[:] = np.cumsum(counts)
    start[:] = stop - counts
    return ux, uy, has, (start, stop, order)


def _from_file(path: Path) -> TexelSource:
    from ... import _hdf5

    with _hdf5.open_untrusted(path) as f:
        fmt = f.attrs.get("format")
        if _hdf5.kind_of(fmt) == "measurement":
            if "positions" not in f:
                raise BRDFValueError(
                    f"data {str(path)!r} has no positions: a per-texel fit needs a spatially "
                    "varying dataset (samples with x, y positions) or a store table with x, y axes")
            pos = f["positions"]
            label = repr(str(path))
            if not hasattr(pos, "shape") or len(pos.shape) != 2 or pos.shape[1] < 2:
                raise BRDFFormatError(f"file {label}: positions has shape "
                                      f"{getattr(pos, 'shape', None)}; expected (n, 2)")
            n = int(pos.shape[0])
            ux, uy, has, runs = _grid_of(lambda a, b: _hdf5.read(pos, label, slice(a, b)), n)
            wl = _hdf5.read(f["wavelengths"], label) if "wavelengths" in f else None
            quantity = str(f.attrs.get("quantity", "brdf"))
            units = str(pos.attrs.get("units", "1"))
            return TexelSource(ux, uy, has, wavelengths=wl, quantity=quantity, kind="rows-file",
                               path=str(path.resolve()), runs=runs, n_samples=n,
                               description={"kind": "measurement", "path": str(path),
                                            "n_samples": n, "position_units": units})
    from ... import store

    try:
        table = store.open(path)
    except Exception as exc:  # noqa: BLE001 - report what the file is not
        raise BRDFFormatError(
            f"data {str(path)!r} is neither a measurement dataset (format 'brdf-measurement') "
            f"nor a store table ({exc})") from exc
    with table:
        return _from_table(table, str(path.resolve()))


def _from_table(table: Any, path: str | None) -> TexelSource:
    names = [a.name for a in table.axes]
    if "x" not in names or "y" not in names:
        raise BRDFValueError(
            f"data table has axes {names}; a per-texel fit needs a table with x and y axes")
    xa, ya = names.index("x"), names.index("y")
    others = [a for a in table.axes if a.name not in ("x", "y")]
    sym = table.symmetry
    meta = {"x_axis": xa, "y_axis": ya, "axes": others,
            "quantity": table.quantity, "provenance": dict(table.provenance),
            "symmetry": {"bilateral": sym["bilateral"], "reciprocal": sym["reciprocal"]}}
    x, y = table.axis("x").values, table.axis("y").values
    has = np.ones(x.size * y.size, bool)
    return TexelSource(x, y, has, wavelengths=table.wavelengths, quantity=table.quantity,
                       kind="table-file" if path else "table-memory", path=path, table=table,
                       table_meta=meta, n_samples=int(np.prod(table.shape)),
                       description={"kind": "table", "path": path, "axes": names,
                                    "position_units": str(table.axis("x").units)})


def _from_memory(data: Any) -> TexelSource:
    def get(k):
        return data.get(k) if isinstance(data, dict) else getattr(data, k, None)

    pos = get("positions")
    if pos is None:
        raise BRDFValueError(
            "data has no positions: a per-texel fit needs a spatially varying dataset "
            "(positions (N, 2)) or a store table with x, y axes")
    pos = np.asarray(pos, dtype=float)
    values = np.asarray(get("values"), dtype=float)
    if pos.ndim != 2 or pos.shape != (values.shape[0], 2):
        raise BRDFValueError(f"data positions must have shape (N, 2) = ({values.shape[0]}, 2); "
                             f"got {pos.shape}")
    n = pos.shape[0]
    ux, uy, has, runs = _grid_of(lambda a, b: pos[a:b], n)
    sigma = get("sigma")
    flags = get("flags")
    arrays = {"wi": np.asarray(get("wi"), float), "wo": np.asarray(get("wo"), float),
              "values": values,
              "sigma": np.zeros_like(values) if sigma is None else np.asarray(sigma, float),
              "flags": np.zeros(values.shape, np.uint8) if flags is None else np.asarray(flags)}
    wl = get("wavelengths")
    return TexelSource(ux, uy, has, wavelengths=None if wl is None else np.asarray(wl, float),
                       quantity=str(get("quantity") or "brdf"), kind="rows-memory",
                       arrays=arrays, runs=runs, n_samples=n,
                       description={"kind": "measurement", "path": None, "n_samples": n})


def open_texels(data: Any) -> TexelSource:
    """The :class:`TexelSource` of a file path, a dataset (or dict) with positions or a table.

    Raises
    ------
    BRDFFileNotFoundError
        A path that does not exist.
    BRDFValueError
        Data without positions, a table without x, y axes, non-finite positions.
    BRDFTypeError, BRDFFormatError
        Anything else.
    """
    if isinstance(data, (str, os.PathLike)):
        path = Path(data)
        require_file(path, "data file")  # a folder, a FIFO, a link loop: said for what it is
        return _from_file(path)
    if hasattr(data, "axes") and hasattr(data, "axis_set") and not hasattr(data, "wi"):
        return _from_table(data, None)
    has = (lambda k: k in data) if isinstance(data, dict) else (lambda k: hasattr(data, k))
    if all(has(k) for k in ("wi", "wo", "values")):
        return _from_memory(data)
    raise BRDFTypeError(
        "data must be a path to a measurement dataset or store table, a brdf.measure.Dataset "
        f"(or dict) with positions, or a brdf.store.Table with x, y axes; got {describe(data)}")
