"""The one HDF5 layer: safe opening of untrusted files, one format rule, one writer.

Every HDF5 file of the toolkit (store tables, measurement datasets, fit results,
texel maps, chain files) is read through :func:`open_untrusted` and written through
:func:`atomic_h5` (``docs/store_format.md``, section "Files the toolkit reads").

Reading, before libhdf5 parses anything it need not:

1. the signature and the superblock's end-of-file address are checked against the
   real file size with plain Python (:func:`brdf._h5walk.superblock`);
2. a file whose superblock has no checksums (version 0 or 1: written by other
   software, by emcee, or by earlier toolkit versions) is probed first in a child
   process with a time limit (:func:`probe`): libhdf5 can spin forever or crash on a
   corrupt file of that kind, and then only the child dies.  Files the toolkit writes
   now (superblock 2, metadata checksummed by libhdf5) skip the probe;
   ``BRDF_HDF5_PROBE=always`` or ``never`` overrides the rule;
3. every link is listed (never followed): external and soft links, external storage
   and virtual datasets are refused, as is any dataset whose claimed size exceeds the
   memory budget (:func:`brdf._budget.memory_budget`, ``BRDF_MEMORY_BUDGET``) or,
   for data stored without compression, the file size, and any file whose datasets
   claim more than the budget in all (also summed over the files a command opens:
   :func:`brdf._budget.claim_file`);
4. the root attributes ``format`` (``"brdf-toolkit/<kind>"``, or the name an earlier
   version wrote) and ``schema_version`` (an integer scalar, at most the reader's) are
   checked by :func:`check_format`.

Every failure is a :class:`~brdf.errors.BRDFFormatError` (or
:class:`~brdf.errors.BRDFFileNotFoundError`) of one line naming the file and what was
expected; messages never quote the file's bytes.

Writing: :func:`atomic_h5` writes a temporary file (superblock 2, :data:`LIBVER`)
beside the target and renames it (:func:`brdf._atomic.atomic_path`); datasets made by
:func:`create_dataset` carry the fletcher32 checksum filter, which libhdf5 verifies on
every read (a mismatch becomes a ``BRDFFormatError`` in :func:`read`).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import atomic_path
from ._budget import claim_file, memory_budget, require_memory
from ._h5walk import Refusal, superblock, walk
from ._paths import path_kind
from .errors import BRDFError, BRDFFileNotFoundError, BRDFFormatError, BRDFValueError

__all__ = [
    "KINDS", "format_name", "memory_budget", "require_memory", "open_untrusted",
    "check_format", "atomic_h5", "create_dataset", "read", "probe", "PROBE_TIMEOUT",
]

#: kind -> (the newest schema_version this toolkit writes, what a user calls the file)
KINDS = {
    "store": (1, "store table"),
    "measurement": (1, "measurement dataset"),
    "fit": (1, "fit-results file"),
    "texel-maps": (1, "texel-maps file"),
    "chains": (1, "chain file"),
}
#: format names written by earlier versions, read as the kind they stand for
LEGACY = {"brdf-toolkit/store": "store", "brdf-measurement": "measurement",
          "brdf-fit": "fit", "brdf-texel-maps": "texel-maps"}
PROBE_TIMEOUT = 5.0  # a probe of a sound file takes 0.01-0.3 s here
#: superblock 2 and checksummed object headers; not 3, whose "open for write" flag a
#: killed writer would leave set (files updated in place must reopen after kill -9)
LIBVER = ("v108", "latest")
_WALKER = Path(__file__).with_name("_h5walk.py")
_probed: set = set()  # identities of files written or probed by this process
_refused: dict = {}  # identity -> the reason its probe failed


def format_name(kind: str) -> str:
    """The ``format`` attribute of a toolkit file of ``kind``: ``"brdf-toolkit/<kind>"``."""
    if kind not in KINDS:
        raise BRDFValueError(f"kind must be one of {sorted(KINDS)}; got {kind!r}")
    return f"brdf-toolkit/{kind}"


def kind_of(fmt: Any) -> str | None:
    """The kind a ``format`` attribute names (new or legacy spelling), or None."""
    if isinstance(fmt, bytes):
        fmt = fmt.decode("utf-8", "replace")
    if not isinstance(fmt, str):
        return None
    if fmt in LEGACY:
        return LEGACY[fmt]
    if fmt.startswith("brdf-toolkit/") and fmt[13:] in KINDS:
        return fmt[13:]
    return None


def _label(path) -> str:
    return repr(os.fspath(path))


def _probe_mode() -> str:
    mode = os.environ.get("BRDF_HDF5_PROBE", "auto").strip().lower() or "auto"
    if mode not in ("auto", "always", "never"):
        raise BRDFValueError(f"BRDF_HDF5_PROBE must be auto, always or never; got {mode!r}")
    return mode


def probe(path: str | os.PathLike, budget: int | None = None,
          timeout: float = PROBE_TIMEOUT) -> str | None:
    """Open ``path`` in a child process that lists its metadata; None if that succeeded.

    Otherwise a one-line reason: the child refused the file, raised, ran out of
    time (it is killed) or died by a signal.  ``timeout`` counts from the moment the
    child has imported h5py (so a loaded machine does not fail good files).  Costs one
    interpreter start plus h5py's import (see ``docs/store_format.md`` for figures).
    """
    budget = memory_budget() if budget is None else budget
    if hasattr(os, "fork") and threading.active_count() == 1:
        return _probe_fork(os.fspath(path), budget, timeout)
    proc = subprocess.Popen(
        [sys.executable, "-I", str(_WALKER), os.fspath(path), str(budget)],
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        first = _line(proc, 120.0)  # "ready" once h5py is imported
        last = _line(proc, timeout) if first is not None and "ready" in first else first
        if last is None:
            return _timed_out(timeout)
        rc = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    return _verdict(rc, last)


def _timed_out(timeout: float) -> str:
    return f"libhdf5 did not finish reading its metadata within {timeout:g} s (a corrupt file)"


def _verdict(rc: int, last: str) -> str | None:
    if rc < 0:
        return f"libhdf5 crashed reading it (signal {-rc}; a corrupt file)"
    try:
        out = json.loads(last)
    except ValueError:
        return f"the probe process failed (exit {rc})"
    if out.get("ok"):
        return None
    return out.get("refusal") or f"libhdf5 cannot read it ({out.get('error')})"


def _probe_fork(path: str, budget: int, timeout: float) -> str | None:
    """The probe in a forked child: h5py is already imported, so it costs milliseconds."""
    import select

    from . import _h5walk

    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: probe, write one JSON line, leave without cleanup
        code = 0
        try:
            os.close(r)
            import faulthandler

            faulthandler.disable()  # a crash here is the parent's one line, not a dump
            # SIGALRM's default action ends the child even inside libhdf5, also when the
            # parent itself was killed before it could kill a hung child
            signal.alarm(int(timeout) + 2)
            try:
                msg = {"ok": True, **_h5walk.probe(path, budget)}
            except Refusal as exc:
                msg, code = {"ok": False, "refusal": str(exc)}, 3
            except BaseException as exc:  # noqa: BLE001 - told to the parent in one line
                msg, code = {"ok": False, "error": f"{type(exc).__name__}: {_why(exc)}"}, 4
            os.write(w, (json.dumps(msg) + "\n").encode())
        finally:
            os._exit(code)
    os.close(w)
    try:
        ready, _, _ = select.select([r], [], [], timeout)
        if not ready:
            os.kill(pid, 9)
            os.waitpid(pid, 0)
            return _timed_out(timeout)
        chunks = []
        while True:
            part = os.read(r, 65536)
            if not part:
                break
            chunks.append(part)
        _, status = os.waitpid(pid, 0)
    finally:
        os.close(r)
    rc = -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)
    text = b"".join(chunks).decode("utf-8", "replace").strip().splitlines()
    return _verdict(rc, text[-1] if text else "")


def _line(proc, timeout: float) -> str | None:
    """The child's next stdout line, '' at its end, None when none came in ``timeout`` s."""
    import select

    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    return proc.stdout.readline() if ready else None


def _identity(path, budget: int) -> tuple:
    st = os.stat(path)
    return (os.path.realpath(path), st.st_ino, st.st_size, st.st_mtime_ns, budget)


def _expected(kind: str | None) -> str:
    if kind is None:
        return "an HDF5 file"
    return f"a {KINDS[kind][1]} (format {format_name(kind)!r})"


def open_untrusted(path: str | os.PathLike, kind: str | None = None, *, mode: str = "r",
                   budget: int | None = None, probe_mode: str | None = None):
    """Open an HDF5 file someone handed us, after the checks of the module docstring.

    Parameters
    ----------
    path : str or os.PathLike
    kind : str, optional
        A key of :data:`KINDS`: also check ``format`` and ``schema_version``.
    mode : {"r", "r+"}
        ``"r+"`` for files updated in place (texel maps, chain files).
    budget : int, optional
        Bytes one dataset may claim; default :func:`memory_budget`.
    probe_mode : {"auto", "always", "never"}, optional
        When to probe in a child process first; default ``BRDF_HDF5_PROBE`` or "auto".

    Returns
    -------
    h5py.File
        Open; the caller closes it (``with``).

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError
    """

    if not isinstance(path, (str, os.PathLike)):
        raise BRDFValueError(f"path must be a str or os.PathLike; got {type(path).__name__}")
    label, expected = _label(path), _expected(kind)
    what = path_kind(path)
    if what != "a regular file":
        if what.startswith(("missing", "a dangling", "a symbolic-link loop")):
            detail = "no such file" if what == "missing" else what
            raise BRDFFileNotFoundError(f"path {label} does not exist ({detail}; "
                                        f"expected {expected})")
        raise BRDFFormatError(f"path {label} is {what}; expected {expected}")
    budget = memory_budget() if budget is None else int(budget)
    try:
        sb = superblock(path)
    except Refusal as exc:
        raise BRDFFormatError(f"path {label}: {exc}; expected {expected}") from None
    except OSError as exc:
        raise BRDFFormatError(f"path {label} cannot be read ({exc.strerror}); "
                              f"expected {expected}") from None
    pmode = probe_mode or _probe_mode()
    key = _identity(path, budget)
    if key in _refused:  # this unchanged file already failed its probe here
        raise BRDFFormatError(f"path {label}: {_refused[key]}; expected {expected}")
    if pmode == "always" or (pmode == "auto" and key not in _probed):
        reason = probe(path, budget)
        if reason is not None:
            _refused[key] = reason
            raise BRDFFormatError(f"path {label}: {reason}; expected {expected}")
        _probed.add(key)
    try:
        f = _file_class()(path, mode)
        f._brdf_label, f._brdf_expected = label, expected
    except (OSError, ValueError, RuntimeError, KeyError) as exc:
        raise BRDFFormatError(f"path {label} cannot be opened as HDF5 ({_why(exc)}); "
                              f"expected {expected}") from None
    try:
        claimed = check_untrusted(f, kind, label, budget, sb["size"])
        claim_file(key[0], label, claimed)  # the same path counts once a job
    except BaseException:
        f.close()
        raise
    return f


def check_untrusted(f, kind: str | None, label: str, budget: int | None = None,
                    size: int | None = None) -> int:
    """Stages 3 and 4 of the module docstring on an open file (e.g. one read through a
    file object, where the superblock check and the probe do not apply); returns the
    bytes its datasets claim in all."""
    expected = _expected(kind)
    budget = memory_budget() if budget is None else int(budget)
    if size is None:
        size = int(f.id.get_filesize())
    try:
        claimed = walk(f, budget, size)["claimed"]
        if kind is not None:
            check_format(f, kind, label)
        return claimed
    except Refusal as exc:
        raise BRDFFormatError(f"path {label}: {exc}; expected {expected}") from None
    except BRDFFormatError:
        raise
    except (OSError, ValueError, RuntimeError, KeyError, TypeError) as exc:
        raise BRDFFormatError(f"path {label}: its HDF5 metadata is corrupt ({_why(exc)}); "
                              f"expected {expected}") from None


#: what a reader raises on a file whose layout it did not expect
_CORRUPT = (OSError, ValueError, RuntimeError, KeyError, TypeError, IndexError, AttributeError)
_File = None


def _file_class():
    """``h5py.File`` whose ``with`` block turns a reader's error on odd content into one line."""
    global _File
    if _File is None:
        import h5py

        class File(h5py.File):
            _brdf_label = "?"
            _brdf_expected = "a toolkit file"

            def __exit__(self, et, ev, tb):
                super().__exit__(et, ev, tb)
                if et is not None and issubclass(et, _CORRUPT) and not issubclass(et, BRDFError):
                    raise BRDFFormatError(
                        f"file {self._brdf_label} is corrupt or incomplete ({et.__name__}: "
                        f"{_why(ev)}); expected {self._brdf_expected}") from ev
                return False

        _File = File
    return _File


def _why(exc: BaseException) -> str:
    """libhdf5's reason in one short line (h5py puts it first, details in parentheses)."""
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return text[:160]


def check_format(f, kind: str, label: str) -> int:
    """Check the root ``format`` and ``schema_version`` of an open file; return the version.

    ``schema_version`` must be an integer scalar from 1 to the newest this toolkit
    writes (:data:`KINDS`); a newer file is refused with one line.
    """
    newest, what = KINDS[kind]
    fmt = f.attrs.get("format")
    found = kind_of(fmt)
    if found != kind:
        shown = fmt.decode("utf-8", "replace") if isinstance(fmt, bytes) else fmt
        shown = (repr(shown[:60]) if isinstance(shown, str) else
                 "missing" if shown is None else f"not a string ({type(shown).__name__})")
        raise BRDFFormatError(f"file {label} is not a {what}: attribute format is {shown}, "
                              f"expected {format_name(kind)!r}")
    version = f.attrs.get("schema_version")
    arr = np.asarray(version) if version is not None else None
    if arr is None or arr.shape != () or not np.issubdtype(arr.dtype, np.integer):
        shown = "missing" if arr is None else f"{arr.dtype} of shape {arr.shape}"
        raise BRDFFormatError(f"file {label}: schema_version is {shown}; expected an integer "
                              f"scalar from 1 to {newest}")
    v = int(arr)
    if v > newest:
        raise BRDFFormatError(f"file {label} has schema_version {v}, newer than this toolkit "
                              f"reads (1 to {newest}): upgrade the toolkit")
    if v < 1:
        raise BRDFFormatError(f"file {label} has schema_version {v}; expected 1 to {newest}")
    return v


@contextlib.contextmanager
def atomic_h5(path: str | os.PathLike, kind: str, *, update: bool = False,
              version: int | None = None) -> Iterator[Any]:
    """Write a toolkit file atomically: yield an ``h5py.File`` on a temporary file.

    The root gets ``format`` and ``schema_version`` (default: the newest of
    :data:`KINDS`).  With ``update=True`` an existing target (checked to be of the same
    kind) is copied first and changed in the copy, so a reader never sees half an
    update; take :func:`brdf._atomic.file_lock` around it when processes may race.
    """
    import h5py

    path = Path(path)
    newest = KINDS[kind][0] if version is None else version
    with atomic_path(path, suffix=".h5.tmp") as tmp:
        mode = "w"
        if update and path.exists():
            open_untrusted(path, kind).close()
            shutil.copyfile(path, tmp)
            mode = "r+"
        try:
            f = h5py.File(tmp, mode, libver=LIBVER) if mode == "w" else h5py.File(tmp, mode)
        except OSError as exc:
            raise BRDFFormatError(f"cannot write {_label(path)}: {_why(exc)}") from None
        with f:
            f.attrs["format"] = format_name(kind)
            f.attrs["schema_version"] = np.int64(newest)
            yield f
    # written by this process: later opens here need no probe (until it changes)
    _probed.add(_identity(path, memory_budget()))


def create_dataset(group, name: str, data=None, **kw):
    """``group.create_dataset`` with the fletcher32 checksum on every array it can carry.

    Scalars and variable-length (string, object) data cannot be chunked or filtered
    and are written without it.
    """
    import h5py

    dtype = kw.get("dtype", getattr(data, "dtype", None) if data is not None else None)
    shape = kw.get("shape", np.shape(data) if data is not None else None)
    arr_ok = (dtype is not None and np.dtype(dtype).kind in "biufc"
              and h5py.check_vlen_dtype(np.dtype(dtype)) is None
              and shape is not None and len(shape) > 0 and int(np.prod(shape)) > 0)
    if arr_ok and kw.get("fletcher32") is None:
        kw["fletcher32"] = True
    return group.create_dataset(name, data=data, **kw)


_NETCDF_DIM_ONLY = "This is a netCDF dimension but not a netCDF variable."


def name_dimensions(group, dataset, dims: tuple[str, ...], coords: dict | None = None) -> None:
    """Attach netCDF-4 dimension scales so xarray (h5netcdf) sees ``dims`` by name.

    ``coords`` maps a dimension to its coordinate values (a coordinate variable named as
    the dimension); a dimension without one gets netCDF's bare dimension scale (no data
    stored).  Scales already in ``group`` are reused, so datasets share their dimensions.
    """
    coords = coords or {}
    for k, dim in enumerate(dims):
        n = dataset.shape[k]
        if dim in group:
            scale = group[dim]
        elif dim in coords:
            scale = create_dataset(group, dim, data=np.asarray(coords[dim], dtype=float))
            scale.make_scale(dim)
        else:
            scale = group.create_dataset(dim, shape=(n,), dtype="f4")
            scale.make_scale(f"{_NETCDF_DIM_ONLY}{n:10d}")
        dataset.dims[k].attach_scale(scale)


def read(dataset, label: str, selection: Any = ()):
    """``dataset[selection]``, with a checksum mismatch or a corrupt chunk as one line."""
    try:
        return dataset[selection]
    except (OSError, ValueError, RuntimeError, KeyError, TypeError) as exc:
        raise BRDFFormatError(f"file {label}: dataset {dataset.name!r} cannot be read "
                              f"({_why(exc)}; a corrupt file?)") from None


def checked(dataset, label: str):
    """The same dataset, whose reads turn libhdf5 errors (checksum, corrupt chunk) into one line.

    For lazily read data (a store table's values), where reads happen long after
    the open.
    """
    import h5py

    global _Checked
    if _Checked is None:

        class _Checked(h5py.Dataset):
            # keep the h5py module name: the store recognises lazy values by it
            __module__ = h5py.Dataset.__module__
            _label = "?"

            def __getitem__(self, args, new_dtype=None):
                try:
                    return super().__getitem__(args, new_dtype=new_dtype)
                except (OSError, RuntimeError) as exc:
                    raise _corrupt(self, exc) from None

            def read_direct(self, dest, source_sel=None, dest_sel=None):
                try:
                    return super().read_direct(dest, source_sel, dest_sel)
                except (OSError, RuntimeError) as exc:
                    raise _corrupt(self, exc) from None

        globals()["_Checked"] = _Checked
    out = _Checked(dataset.id)
    out._label = label
    return out


_Checked = None


def _corrupt(ds, exc: BaseException) -> BRDFFormatError:
    return BRDFFormatError(f"file {ds._label}: dataset {ds.name!r} cannot be read "
                           f"({_why(exc)}; a corrupt file?)")
