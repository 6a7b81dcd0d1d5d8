"""The parameter-map file of a per-texel fit (``brdf-texel-maps``, schema 1).

One HDF5 file, created complete (every dataset allocated, contiguous, filled)
by :func:`create` through :func:`brdf._atomic.atomic_path`, then filled in place
block by block by a single writer (:class:`MapsWriter`).  Because nothing is
allocated after creation, writing a block changes raw data only, never the
file's structure: a crash or a kill in the middle of a block leaves that block
not marked done and every other block intact.

Layout (maps are indexed ``[ix, iy]``: x first, like a store table)::

    /                 attrs: format, schema_version, model (JSON), loss, labels (JSON),
                             names (JSON: parameter name of each label), options (JSON),
                             source (JSON), block, n_blocks, created, toolkit_version
    x (nx,), y (ny,)  texel coordinates (units attribute), strictly increasing
    wavelengths (L,)  nm, the bands of spectral data (absent for broadband data)
    parameter (P,)    the labels (``kd``, ``ks[550nm]`` ...)
    params    (nx, ny, P) float64   fitted values, natural units; NaN where not fitted
    stderr    (nx, ny, P) float64   standard errors
    cost      (nx, ny)  float64     0.5 * sum of squared residuals of the loss
    rmse      (nx, ny)  float64     root-mean-square error of f_r, sr^-1
    status    (nx, ny)  int8        scipy's least_squares status (-1..4) or a code below
    converged (nx, ny)  uint8       1: the optimiser met a tolerance
    rank      (nx, ny)  int16       Jacobian rank (< P: some parameters undetermined)
    nfev      (nx, ny)  int32       residual evaluations
    fit_seconds (nx, ny) float32    wall time of the texel's fit
    has_data  (nx, ny)  uint8       1 where the input holds samples of the texel
    done      (n_blocks,) uint8     1: the block's data are written (set last)
    errors/           group; attribute "<block>" = JSON list of [ix, iy, message]

Blocks are ranges of the flat texel index ``ix * ny + iy``: block ``b`` holds
``[b * block, (b + 1) * block)``.

Reading: every reader (:func:`load_maps`, :func:`read_meta`, :class:`MapsWriter`)
opens the file through :func:`brdf._hdf5.open_untrusted` and checks it against
:data:`MAPS_SCHEMA` (and :data:`MCMC_SCHEMA`) with :func:`brdf._h5schema.check` before
indexing anything: a field of another shape, dtype or value range is one
``BRDFFormatError`` naming the file and the field.
"""

from __future__ import annotations

import contextlib
import json
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from ... import _hdf5
from ..._atomic import file_lock
from ..._h5schema import MAX_BANDS, Array, Attr, Group, J, check
from ...errors import BRDFFormatError, BRDFKeyError, BRDFValueError
from ...timestamps import utc_now as _now

__all__ = ["FORMAT", "SCHEMA_VERSION", "STATUS", "NOT_RUN", "NO_DATA", "FAILED", "create",
           "MapsWriter", "TexelMaps", "load_maps", "read_meta", "run_lock", "MAPS_SCHEMA",
           "MCMC_SCHEMA"]

FORMAT = _hdf5.format_name("texel-maps")  # earlier versions wrote "brdf-texel-maps"
WRITER_WAIT = 5.0  # seconds a second writer waits for the lock before one clear line
SCHEMA_VERSION = 1
NOT_RUN, NO_DATA, FAILED = -12, -10, -11
#: Meaning of the ``status`` codes (scipy.optimize.least_squares's, then ours).
STATUS = {-1: "improper input (scipy)", 0: "evaluation budget spent", 1: "gtol met",
          2: "ftol met", 3: "xtol met", 4: "ftol and xtol met",
          NO_DATA: "no samples at this texel", FAILED: "the fit raised an error (see errors/)",
          NOT_RUN: "not fitted yet"}
# name -> (dtype, fill value, per-parameter?)
FIELDS = {
    "params": ("f8", np.nan, True), "stderr": ("f8", np.nan, True),
    "cost": ("f8", np.nan, False), "rmse": ("f8", np.nan, False),
    "status": ("i1", NOT_RUN, False), "converged": ("u1", 0, False),
    "rank": ("i2", -1, False), "nfev": ("i4", 0, False), "fit_seconds": ("f4", np.nan, False),
}
MCMC_FIELDS = {
    "mean": ("f8", np.nan, True), "sd": ("f8", np.nan, True), "q05": ("f8", np.nan, True),
    "q50": ("f8", np.nan, True), "q95": ("f8", np.nan, True), "rhat": ("f8", np.nan, True),
    "ess": ("f8", np.nan, True), "converged": ("u1", 0, False), "n_steps": ("i4", 0, False),
    "acceptance": ("f8", np.nan, False), "coverage": ("f8", np.nan, False),
    "wall_seconds": ("f8", np.nan, False), "failed": ("u1", 0, False),
}
_INT_KINDS = {"i1": (-128, 127), "u1": (0, 1), "i2": (-1, 32767), "i4": (0, 2**31 - 1)}


def _field(dtype: str, per_param: bool, shape_of_one: tuple) -> Array:
    shape = (*shape_of_one, "P") if per_param else shape_of_one
    if dtype[0] == "f":
        return Array("f", shape, read=True)
    lo_hi = (min(STATUS), max(STATUS)) if dtype == "i1" else _INT_KINDS[dtype]
    return Array("biu", shape, read=True, range=lo_hi)


_LIST_OF_STR = J(list, items=J(str))
#: the root of a maps file: what every reader checks before it indexes an array
MAPS_SCHEMA = Group(
    attrs={"model": Attr("json", json=J(dict, keys={"type": J(str)})),
           "labels": Attr("json", json=J(list, items=J(str), dim="P")),
           "names": Attr("json", json=J(list, items=J(str), dim="P")),
           "options": Attr("json", json=J(dict)), "loss": Attr(str),
           "source": Attr("json", json=J(dict), optional=True),
           "block": Attr(int, range=(1, 2**40)), "n_blocks": Attr(int, dim="n_blocks"),
           "mcmc": Attr("json", json=J(dict), optional=True)},
    datasets={"x": Array("f", ("nx",), read=True, finite=True, increasing=True, min_size=1),
              "y": Array("f", ("ny",), read=True, finite=True, increasing=True, min_size=1),
              "wavelengths": Array("f", ("L",), optional=True, read=True, finite=True,
                                   increasing=True, range=(1.0, 1e6), max_size=MAX_BANDS),
              **{k: _field(d, per, ("nx", "ny")) for k, (d, _, per) in FIELDS.items()},
              "has_data": Array("biu", ("nx", "ny"), read=True, range=(0, 1)),
              "done": Array("biu", ("n_blocks",), read=True, range=(0, 1))},
)
#: the ``mcmc`` group (M sampled texels, Q labels)
MCMC_SCHEMA = Group(
    attrs={"labels": Attr("json", json=J(list, items=J(str), dim="Q"))},
    datasets={"texels": Array("iu", ("M", 2), read=True, range=(0, 2**31)),
              **{k: (Array("f", ("M", "Q") if per else ("M",), read=True) if d[0] == "f" else
                     Array("biu", ("M", "Q") if per else ("M",), read=True,
                           range=_INT_KINDS[d]))
                 for k, (d, _, per) in MCMC_FIELDS.items()},
              "done": Array("biu", ("M",), read=True, range=(0, 1))},
)
#: the same checks without reading the per-texel arrays (what resuming a large run reads)
_MAPS_META = Group(attrs=MAPS_SCHEMA.attrs, datasets={
    k: v if k in ("x", "y", "wavelengths", "done") else
    replace(v, read=False, range=None, finite=False, increasing=False)
    for k, v in MAPS_SCHEMA.datasets.items()})
_UNITS = {"cost": "loss units", "rmse": "sr^-1", "fit_seconds": "s", "params": "natural",
          "stderr": "natural"}


def flat_pieces(lo: int, hi: int, ny: int):
    """Rectangular pieces of the flat range [lo, hi) of an (nx, ny) grid.

    Yields ``(k0, k1, ix0, ix1, iy0, iy1)``: entries ``k0:k1`` of the range are the
    cells ``[ix0:ix1, iy0:iy1]`` (row-major).  At most three pieces.

    Examples
    --------
    >>> list(flat_pieces(2, 11, 4))  # cells 2..10 of a grid with ny = 4
    [(0, 2, 0, 1, 2, 4), (2, 6, 1, 2, 0, 4), (6, 9, 2, 3, 0, 3)]
    """
    a = lo
    while a < hi:
        ix, iy = divmod(a, ny)
        if iy == 0 and hi - a >= ny:
            rows = (hi - a) // ny
            yield a - lo, a - lo + rows * ny, ix, ix + rows, 0, ny
            a += rows * ny
        else:
            stop = min(hi, (ix + 1) * ny)
            yield a - lo, stop - lo, ix, ix + 1, iy, iy + stop - a
            a = stop


def create(path: str | os.PathLike, *, x: np.ndarray, y: np.ndarray, labels: list[str],
           names: list[str], model: dict, loss: str | None, options: dict, source: dict,
           block: int, has_data: np.ndarray, units: str = "1", mcmc: dict | None = None,
           wavelengths: np.ndarray | None = None) -> Path:
    """Write a new, empty maps file atomically (see the module docstring).

    ``wavelengths`` (nm) are the bands of spectral data: recorded, so the maps render
    and evaluate as a spectral material (:class:`brdf.materials.maps.MapsMaterial`).

    Returns
    -------
    pathlib.Path
    """
    import h5py

    from ... import __version__

    path = Path(path)
    nx, ny, p = x.size, y.size, len(labels)
    n_blocks = -(-(nx * ny) // block)
    # the arrays stay contiguous, without checksums: MapsWriter rewrites raw data only
    with file_lock(path, timeout=WRITER_WAIT), \
            _hdf5.atomic_h5(path, "texel-maps", version=SCHEMA_VERSION) as f:
        f.attrs.update(
            model=json.dumps(model),
            loss=str(loss), labels=json.dumps(labels), names=json.dumps(names),
            options=json.dumps(options), source=json.dumps(source), block=int(block),
            n_blocks=int(n_blocks), created=_now(), toolkit_version=__version__,
            status_codes=json.dumps({str(k): v for k, v in STATUS.items()}),
            description="Per-texel fit maps; see brdf/fit/texels/maps.py and docs/texels.md",
        )
        f.create_dataset("x", data=np.asarray(x, float)).attrs["units"] = units
        f.create_dataset("y", data=np.asarray(y, float)).attrs["units"] = units
        f.create_dataset("parameter", data=np.array(labels, dtype=h5py.string_dtype()))
        if wavelengths is not None:
            f.create_dataset("wavelengths", data=np.asarray(wavelengths, float).reshape(-1)
                             ).attrs["units"] = "nm"
        for name, (dtype, fill, per_param) in FIELDS.items():
            shape = (nx, ny, p) if per_param else (nx, ny)
            # data= allocates the contiguous storage now: later writes touch raw data only
            d = f.create_dataset(name, data=np.full(shape, fill, dtype=dtype), track_times=False)
            d.attrs["dims"] = "x,y,parameter" if per_param else "x,y"
            d.attrs["units"] = _UNITS.get(name, "1")
        f.create_dataset("has_data", data=np.asarray(has_data, "u1").reshape(nx, ny),
                         track_times=False).attrs["dims"] = "x,y"
        f.create_dataset("done", data=np.zeros(n_blocks, "u1"), track_times=False)
        f.create_group("errors")
        if mcmc is not None:
            _create_mcmc(f, mcmc)
    return path


def run_lock(path: str | os.PathLike, timeout: float | None = None):
    """The lock one per-texel run holds on its maps file from the first look at it (the
    resume check, the block size) to the last block: a second run into the same file
    waits for the first to finish (as the fit-result and chain writers do: at most
    :data:`brdf._atomic.LOCK_TIMEOUT` s, ``BRDF_LOCK_TIMEOUT`` overrides), then resumes
    it.  Re-entrant, so :func:`create` and :class:`MapsWriter` inside it do not wait.

    Raises
    ------
    BRDFFileLockedError
        The other run held the file for the whole wait.
    """
    return file_lock(path, timeout=timeout)


def _create_mcmc(f, mcmc: dict) -> None:
    texels = np.asarray(mcmc["texels"], np.int64).reshape(-1, 2)
    m, q = texels.shape[0], len(mcmc["labels"])
    f.attrs["mcmc"] = json.dumps(mcmc["record"])
    g = f.create_group("mcmc")
    g.attrs["labels"] = json.dumps(mcmc["labels"])
    g.attrs["options"] = json.dumps(mcmc["record"].get("options", {}))
    g.create_dataset("texels", data=texels).attrs["dims"] = "texel,(ix,iy)"
    for name, (dtype, fill, per_label) in MCMC_FIELDS.items():
        shape = (m, q) if per_label else (m,)
        g.create_dataset(name, data=np.full(shape, fill, dtype=dtype), track_times=False)
    g.create_dataset("done", data=np.zeros(m, "u1"), track_times=False)


def _open(path: Path, mode: str):
    return _hdf5.open_untrusted(path, "texel-maps", mode=mode)


def _checked(f, path: Path, arrays: bool = True):
    """The file checked against :data:`MAPS_SCHEMA` (and :data:`MCMC_SCHEMA`), and the
    block arithmetic: ``n_blocks`` blocks of ``block`` texels cover the grid.  Without
    ``arrays`` the per-texel arrays' shapes and dtypes are checked, not their values."""
    import h5py

    label = repr(str(path))
    c = check(f, MAPS_SCHEMA if arrays else _MAPS_META, label)
    nx, ny = c.dims["nx"], c.dims["ny"]
    block, n_blocks = c.attrs["block"], c.attrs["n_blocks"]
    if n_blocks != -(-(nx * ny) // block):
        raise BRDFFormatError(
            f"file {label}: attribute 'n_blocks' holds {n_blocks}; expected "
            f"{-(-(nx * ny) // block)} (blocks of {block} texels over {nx} x {ny})")
    wl, named = c.arrays.get("wavelengths"), _label_wavelengths(c.attrs["labels"])
    if wl is not None and named is not None and named.size != wl.size:
        raise BRDFFormatError(f"file {label}: dataset '/wavelengths' holds {wl.size} bands; "
                              f"expected the {named.size} the per-band labels name")
    mc = None
    if "mcmc" in f:
        if not isinstance(f["mcmc"], h5py.Group):
            raise BRDFFormatError(f"file {label}: /mcmc is a dataset; expected a group")
        mc = check(f["mcmc"], MCMC_SCHEMA, label)
        t = mc.arrays["texels"]
        if t.size and (t[:, 0].max() >= nx or t[:, 1].max() >= ny):
            raise BRDFFormatError(f"file {label}: dataset '/mcmc/texels' holds a texel outside "
                                  f"the {nx} x {ny} grid; expected indices inside it")
    if "errors" in f and not isinstance(f["errors"], h5py.Group):
        raise BRDFFormatError(f"file {label}: /errors is a dataset; expected a group")
    return c, mc


def _errors(f, label: str) -> dict:
    """``{block: [[ix, iy, message], ...]}`` from the ``errors`` group's attributes."""
    out = {}
    g = f.get("errors")
    for k, v in (g.attrs.items() if g is not None else ()):
        try:
            out[int(k)] = json.loads(v)
        except (ValueError, TypeError, RecursionError):
            raise BRDFFormatError(f"file {label}: attribute {k[:40]!r} of '/errors' holds "
                                  "no JSON list; expected a block number and a JSON list of "
                                  "[ix, iy, message]") from None
    return out


def read_meta(path: str | os.PathLike) -> dict:
    """The root attributes (JSON decoded), ``x``, ``y`` and ``done`` of a maps file.

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError
        No such file; not a maps file, or a field not as :data:`MAPS_SCHEMA` says.
    """
    path = Path(path)
    with _open(path, "r") as f:
        c, _ = _checked(f, path, arrays=False)
        meta = {k: _decode(k, v) for k, v in f.attrs.items()}
        meta.update(c.attrs)
        meta.update(x=c.arrays["x"], y=c.arrays["y"], done=c.arrays["done"].astype(bool))
    return meta


def _decode(key: str, value: Any) -> Any:
    if key in ("model", "labels", "names", "options", "source", "status_codes", "mcmc"):
        try:
            return json.loads(value)
        except (ValueError, TypeError, RecursionError):
            return None  # optional, unchecked metadata (status_codes): not used to read
    return value.item() if isinstance(value, np.generic) else value


class MapsWriter:
    """The single writer of a maps file: block data first, then the done mark.

    Parameters
    ----------
    path : path
        An existing maps file (:func:`create`).
    fsync : bool
        Also ``fsync`` the file after each block's data and after its done mark
        (survives power loss, not only a killed process).
    """

    def __init__(self, path: str | os.PathLike, *, fsync: bool = True) -> None:
        self.path = Path(path)
        self._lock = contextlib.ExitStack()  # held until close(): one writer at a time
        self._lock.enter_context(file_lock(self.path, timeout=WRITER_WAIT))
        try:
            self._f = _open(self.path, "r+")
        except BaseException:
            self._lock.close()
            raise
        try:
            c, _ = _checked(self._f, self.path, arrays=False)
        except BaseException:
            self.close()
            raise
        self._fsync = fsync
        self.ny = c.dims["ny"]
        self.block = c.attrs["block"]
        self.n_blocks = c.attrs["n_blocks"]
        self.n_texels = c.dims["nx"] * self.ny

    def done(self) -> np.ndarray:
        """Boolean (n_blocks,): blocks already written."""
        return self._f["done"][()].astype(bool)

    def has_data(self) -> np.ndarray:
        return self._f["has_data"][()].astype(bool).ravel()

    def block_range(self, b: int) -> tuple[int, int]:
        return b * self.block, min(self.n_texels, (b + 1) * self.block)

    def _sync(self) -> None:
        self._f.flush()
        if self._fsync:
            try:
                os.fsync(self._f.id.get_vfd_handle())
            except (OSError, TypeError, ValueError):  # pragma: no cover - non-POSIX driver
                pass

    def write_block(self, b: int, result: dict) -> None:
        """Write block ``b``'s per-texel arrays, flush, then mark it done and flush."""
        lo, hi = self.block_range(b)
        for name in FIELDS:
            arr = np.asarray(result[name])
            if arr.shape[0] != hi - lo:
                raise BRDFValueError(f"block {b} result {name!r} has {arr.shape[0]} rows; "
                                     f"expected {hi - lo}")
            ds = self._f[name]
            for k0, k1, ix0, ix1, iy0, iy1 in flat_pieces(lo, hi, self.ny):
                ds[ix0:ix1, iy0:iy1] = arr[k0:k1].reshape((ix1 - ix0, iy1 - iy0) + arr.shape[1:])
        if result.get("errors"):
            self._f["errors"].attrs[str(b)] = json.dumps(result["errors"])
        self._sync()  # the data are on disk before the block is called done
        self._f["done"][b] = 1
        self._sync()

    def mark_done(self, b: int) -> None:
        """Mark a block done without data (every texel of it has no samples)."""
        lo, hi = self.block_range(b)
        ds = self._f["status"]
        for _, _, ix0, ix1, iy0, iy1 in flat_pieces(lo, hi, self.ny):
            ds[ix0:ix1, iy0:iy1] = NO_DATA
        self._sync()
        self._f["done"][b] = 1
        self._sync()

    def mcmc_done(self) -> np.ndarray:
        """Boolean (M,): MCMC texels already written (empty without an mcmc group)."""
        return self._f["mcmc/done"][()].astype(bool) if "mcmc" in self._f else np.zeros(0, bool)

    def write_mcmc(self, i: int, result: dict) -> None:
        """Write the posterior summary of MCMC texel ``i``, flush, then mark it done."""
        g = self._f["mcmc"]
        for name in MCMC_FIELDS:
            g[name][i] = result[name]
        if result.get("error"):
            g.attrs[f"error_{i}"] = str(result["error"])
        self._sync()
        g["done"][i] = 1
        self._sync()

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None
        self._lock.close()

    def __enter__(self) -> MapsWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass
class TexelMaps:
    """A maps file read back: arrays indexed ``[ix, iy]`` (``params``: ``[ix, iy, p]``)."""

    path: Path
    x: np.ndarray
    y: np.ndarray
    labels: list[str]
    names: list[str]
    model: dict
    arrays: dict[str, np.ndarray]
    done: np.ndarray
    meta: dict = field(default_factory=dict)

    def __getattr__(self, name: str) -> np.ndarray:
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def complete(self) -> bool:
        """Every block written."""
        return bool(self.done.all())

    def param(self, label: str) -> np.ndarray:
        """The (nx, ny) map of one label (``"kd"``, ``"ks[550nm]"``)."""
        if label not in self.labels:
            raise BRDFKeyError(f"maps have no parameter {label!r}; they hold {self.labels}")
        return self.arrays["params"][..., self.labels.index(label)]

    def values_at(self, ix: int, iy: int) -> dict:
        """``{name: value}`` fitted at texel (ix, iy): floats, or arrays (L,) for per-band
        parameters, plus the parameters the run held fixed at a value."""
        row = self.arrays["params"][ix, iy]
        out: dict = {}
        for name in dict.fromkeys(self.names):
            idx = [j for j, n in enumerate(self.names) if n == name]
            out[name] = float(row[idx[0]]) if len(idx) == 1 and "[" not in self.labels[idx[0]] \
                else row[idx].copy()
        fixed = (self.meta.get("options") or {}).get("fixed")
        if isinstance(fixed, dict):
            out.update(fixed)
        return out

    def model_at(self, ix: int, iy: int):
        """The fitted model of texel (ix, iy) (``brdf.models`` object).

        Raises
        ------
        BRDFValueError
            The texel was not fitted (no samples, failed, or not run yet).
        """
        st = int(self.arrays["status"][ix, iy])
        if st < -1:
            raise BRDFValueError(f"texel ({ix}, {iy}) has no fit: status {st} "
                                 f"({STATUS.get(st, '?')})")
        from ..least_squares import resolve_model

        return resolve_model(self.model).with_values(**self.values_at(ix, iy))

    def summary(self) -> dict:
        """Counts of texels by outcome and the median rmse."""
        st, has = self.arrays["status"], self.arrays["has_data"].astype(bool)
        fitted = has & (st > NOT_RUN) & (st != FAILED) & (st != NO_DATA)
        rmse = self.arrays["rmse"][fitted]
        return {"path": str(self.path), "nx": int(self.x.size), "ny": int(self.y.size),
                "texels_with_data": int(has.sum()), "fitted": int(fitted.sum()),
                "converged": int(self.arrays["converged"].astype(bool)[fitted].sum()),
                "failed": int(np.sum(st == FAILED)), "not_run": int(np.sum(has & (st == NOT_RUN))),
                "blocks_done": int(self.done.sum()), "n_blocks": int(self.done.size),
                "complete": self.complete,
                "rmse_median": float(np.median(rmse)) if rmse.size else float("nan")}


def load_maps(path: str | os.PathLike) -> TexelMaps:
    """Read a maps file written by :func:`brdf.fit.texels.fit_texels`.

    Parameters
    ----------
    path : path
        A ``brdf-texel-maps`` file (complete or not: ``done`` says which blocks are).

    Returns
    -------
    TexelMaps
        Arrays indexed ``[ix, iy]``; ``meta`` holds the root attributes, ``errors``
        and, when sampled, ``mcmc``.

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError

    Examples
    --------
    See :func:`brdf.fit.texels.fit_texels`.
    """
    path = Path(path)
    label = repr(str(path))
    with _open(path, "r") as f:
        c, mc = _checked(f, path)
        meta = {k: _decode(k, v) for k, v in f.attrs.items()}
        meta.update(c.attrs)
        arrays = {k: c.arrays[k] for k in (*FIELDS, "has_data")}
        errors = _errors(f, label)
        wl = c.arrays.get("wavelengths")
        if wl is None:
            wl = _label_wavelengths(c.attrs["labels"])
        meta["wavelengths"] = wl
        out = TexelMaps(path, c.arrays["x"], c.arrays["y"], c.attrs["labels"],
                        c.attrs["names"], c.attrs["model"], arrays,
                        c.arrays["done"].astype(bool), meta)
        if mc is not None:
            out.meta["mcmc"] = {k: v for k, v in mc.arrays.items()}
            out.meta["mcmc"]["labels"] = mc.attrs["labels"]
            out.meta["mcmc"]["errors"] = {}
            for k, v in f["mcmc"].attrs.items():
                if k.startswith("error_") and k[6:].isdigit():
                    out.meta["mcmc"]["errors"][int(k[6:])] = str(v)[:2000]
    out.meta["errors"] = errors
    return out


def _label_wavelengths(labels: list[str]) -> np.ndarray | None:
    """The bands named by per-band labels (``albedo[550nm]``) of files written before the
    ``wavelengths`` dataset; None when no label names a wavelength."""
    import re

    found = []
    for lab in labels:
        m = re.fullmatch(r"[^\[]+\[([0-9.eE+-]+)nm\]", lab)
        if m:
            try:
                found.append(float(m.group(1)))
            except ValueError:
                return None
    wl = np.unique(np.asarray(found, float))
    return wl if wl.size and np.all(np.isfinite(wl)) and wl[0] > 0 else None
