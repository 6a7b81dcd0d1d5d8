"""Chains on disk: emcee's HDF5 backend, buffered, one group per run and ensemble.

emcee's :class:`emcee.backends.HDFBackend` opens and closes the file at every
step, which costs about 10 ms here and caps a fast likelihood near 100 steps/s.
:class:`BufferedHDFBackend` keeps emcee's file layout (so ``emcee`` itself can
read the chains back) but writes the buffered steps, the acceptance counts and
the random state in one transaction every ``flush_seconds`` and whenever the
chain is read.  An interrupted run (an exception, Ctrl-C) flushes in the
sampler's ``finally``; a killed process loses at most the last
``flush_seconds`` of steps, and a rerun resumes from the last flushed step with
the random state of that step, so the resumed chain is the one an uninterrupted
run would have produced.

Layout: root attrs ``format = "brdf-toolkit/chains"``, ``schema_version = 1``
(files of earlier versions have none and are read as chain files when the root holds
only ``runs``); ``/runs/<run>/ensemble_<k>`` is one emcee group (datasets ``chain``,
``log_prob``, ``accepted``; attrs ``iteration``, ``random_state_*``); the run
group's attrs hold ``model`` (JSON), ``options`` (JSON), ``labels`` and, once
finished, ``summary`` (the posterior's JSON).

Files: the first open of an existing file goes through
:func:`brdf._hdf5.open_untrusted` (a corrupt or hostile file is one
``BRDFFormatError``; a file of another kind, e.g. a store table, is refused rather
than written into); a writing backend holds :func:`brdf._atomic.file_lock` on the
file until :meth:`BufferedHDFBackend.release` (or its collection), so a second
process writing the same file waits :data:`WRITER_WAIT` seconds, then gets one line.
"""

from __future__ import annotations

import contextlib
import os
import time

import emcee
import numpy as np

from ... import _hdf5
from ..._atomic import file_lock
from ...errors import BRDFFormatError

__all__ = ["BufferedHDFBackend", "run_group", "WRITER_WAIT"]

WRITER_WAIT = 5.0


def _check_kind(f, filename) -> None:
    """A chain file (current format, or the format-less files of earlier versions)."""
    if "format" in f.attrs or set(f) - {"runs"}:
        _hdf5.check_format(f, "chains", repr(str(filename)))


def run_group(run: str, k: int) -> str:
    """The HDF5 group of ensemble ``k`` of run ``run``."""
    return f"runs/{run}/ensemble_{k}"


class BufferedHDFBackend(emcee.backends.HDFBackend):
    """An emcee HDF5 backend that writes steps in batches (see the module docstring)."""

    def __init__(self, filename, name, flush_seconds: float = 1.0, **kw):
        super().__init__(str(filename), name=name, **kw)
        self.flush_seconds = float(flush_seconds)
        self._buf: list = []
        self._last_flush = time.perf_counter()
        self._checked = False
        self._lock = contextlib.ExitStack()
        if not self.read_only:
            self._lock.enter_context(file_lock(self.filename, timeout=WRITER_WAIT))

    def release(self) -> None:
        """Write what is buffered and let other processes write the file."""
        try:
            self.flush()
        finally:
            self._lock.close()

    def __del__(self):
        with contextlib.suppress(Exception):
            self._lock.close()

    def open(self, mode="r"):
        """emcee's file access, through the toolkit's HDF5 layer (see the module docstring)."""
        import h5py

        if self.read_only and mode != "r":
            raise RuntimeError("The backend has been loaded in read-only mode.")
        if not os.path.exists(self.filename) and mode != "r":
            with _hdf5.atomic_h5(self.filename, "chains"):
                pass  # a new, empty chain file of the current format
            self._checked = True
        if not self._checked:
            with _hdf5.open_untrusted(self.filename) as f:
                _check_kind(f, self.filename)
            self._checked = True
        try:
            f = h5py.File(self.filename, mode)
        except OSError as exc:
            raise BRDFFormatError(f"chain file {self.filename!r} cannot be opened "
                                  f"({_hdf5._why(exc)})") from None
        if not self.dtype_set and self.name in f:
            g = f[self.name]
            if "chain" in g:
                self.dtype = g["chain"].dtype
                self.dtype_set = True
        return f

    # emcee calls save_step once a step; buffer it
    def save_step(self, state, accepted):
        self._buf.append((np.array(state.coords), np.array(state.log_prob),
                          np.array(accepted), state.random_state))
        if time.perf_counter() - self._last_flush >= self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        """Write the buffered steps in one transaction."""
        self._last_flush = time.perf_counter()
        if not self._buf:
            return
        buf, self._buf = self._buf, []
        with self.open("a") as f:
            g = f[self.name]
            it = int(g.attrs["iteration"])
            n = len(buf)
            if g["chain"].shape[0] < it + n:  # emcee grows before a run; be safe anyway
                for key in ("chain", "log_prob"):
                    g[key].resize(it + n, axis=0)
            g["chain"][it:it + n] = np.stack([b[0] for b in buf])
            g["log_prob"][it:it + n] = np.stack([b[1] for b in buf])
            g["accepted"][:] = g["accepted"][...] + np.sum([b[2] for b in buf], axis=0)
            for i, v in enumerate(buf[-1][3]):
                g.attrs[f"random_state_{i}"] = v
            g.attrs["iteration"] = it + n

    # every read sees the buffered steps
    def get_value(self, name, flat=False, thin=1, discard=0):
        self.flush()
        return super().get_value(name, flat=flat, thin=thin, discard=discard)

    @property
    def iteration(self):
        self.flush()
        return super().iteration

    @property
    def accepted(self):
        self.flush()
        return super().accepted

    @property
    def random_state(self):
        self.flush()
        return super().random_state
