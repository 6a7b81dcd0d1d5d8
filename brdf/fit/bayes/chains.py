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
than written into) and :func:`check_chain_file`, which checks every run group against
:data:`RUN_SCHEMA`, every ensemble against :data:`ENSEMBLE_SCHEMA` (shapes agreeing with
``nwalkers`` and ``ndim``, ``iteration`` within the stored length, emcee's random state
complete and of the right types, no blobs, a finite last state to resume from) and every
saved posterior against :data:`POSTERIOR_SCHEMA`, so emcee is never handed a file it would
fail on with its own traceback (or, for a random state it cannot set, silently ignore).
:func:`read_chains` reads a saved run back as the :class:`~.posterior.Posterior`;
:func:`describe_chains` lists the runs.  A writing backend holds
:func:`brdf._atomic.file_lock` on the file until :meth:`BufferedHDFBackend.release`
(or its collection), so a second process writing the same file waits
:data:`WRITER_WAIT` seconds, then gets one line.
"""

from __future__ import annotations

import contextlib
import os
import re
import time
from pathlib import Path

import emcee
import numpy as np

from ... import _hdf5
from ..._atomic import file_lock
from ..._h5schema import MAX_BANDS, Array, Attr, Group, J, check
from ...errors import BRDFFormatError, BRDFKeyError
from ..result import FIT_DICT, rebuild

__all__ = ["BufferedHDFBackend", "run_group", "WRITER_WAIT", "ENSEMBLE_SCHEMA", "RUN_SCHEMA",
           "POSTERIOR_SCHEMA", "check_chain_file", "read_chains", "describe_chains",
           "stored_summary"]

WRITER_WAIT = 5.0
_MT_KEYS = 624  # numpy's MT19937 state: 624 words and a position

#: one emcee ensemble group (``runs/<run>/ensemble_<k>``)
ENSEMBLE_SCHEMA = Group(
    attrs={"nwalkers": Attr(int, dim="nwalkers", range=(1, 1 << 20)),
           "ndim": Attr(int, dim="ndim", range=(1, 1 << 16)),
           "iteration": Attr(int, range=(0, "steps")),
           "has_blobs": Attr(bool, choices=(False,)),  # the toolkit's chains carry no blobs
           "version": Attr(str, optional=True),
           "random_state_0": Attr(str, optional=True, choices=("MT19937",)),
           "random_state_1": Attr("array", optional=True, kinds="iu", shape=(_MT_KEYS,),
                                  range=(0, 2**32 - 1)),
           "random_state_2": Attr(int, optional=True, range=(0, _MT_KEYS)),
           "random_state_3": Attr(int, optional=True, range=(0, 1)),
           "random_state_4": Attr(float, optional=True)},
    datasets={"chain": Array("f", ("steps", "nwalkers", "ndim"), resizable=True),
              "log_prob": Array("f", ("steps", "nwalkers"), resizable=True),
              "accepted": Array("fiu", ("nwalkers",), finite=True, range=(0, "steps"))},
)
_INT = J(int)
_OPT_NUM = J((float, type(None)), optional=True)
_OPT_OBJ = J((dict, type(None)), optional=True)
#: the JSON summary of a finished run (:meth:`Posterior.to_dict`), d labels
SUMMARY = J(dict, keys={
    "labels": J(list, items=J(str), dim="d"), "converged": J(bool), "reason": J(str),
    **{k: _INT for k in ("n_steps", "burn", "thin", "n_walkers", "n_ensembles", "n_train",
                         "n_heldout")},
    **{k: _OPT_NUM for k in ("acceptance", "wall_seconds", "fit_seconds", "steps_per_second")},
    **{k: _OPT_OBJ for k in ("options", "tau", "ess", "ess_tail", "rhat", "tau_report",
                             "predictive_check")},
    "backend": J((str, type(None)), optional=True),
})
#: a run group (``runs/<run>``): attributes written by :meth:`Posterior.save`
RUN_SCHEMA = Group(attrs={"summary": Attr("json", optional=True, json=SUMMARY),
                          "labels": Attr("json", optional=True,
                                         json=J(list, items=J(str), dim="d")),
                          "model": Attr("json", optional=True, json=J(dict))})
#: a saved posterior (``runs/<run>/posterior``): D draws of d labels, N training samples
POSTERIOR_SCHEMA = Group(
    attrs={"start": Attr("json", json=FIT_DICT)},
    datasets={"draws": Array("f", ("D", "d")),
              **{k: Array("f", ("d",), optional=True) for k in ("tau", "ess", "ess_tail",
                                                                "rhat")},
              "start_theta": Array("f", ("P",), read=True),
              "start_covariance": Array("f", ("P", "P"), read=True),
              "start_correlation": Array("f", ("P", "P"), read=True),
              "start_wavelengths": Array("f", ("L",), optional=True, read=True, finite=True,
                                         increasing=True, range=(1.0, 1e6),
                                         max_size=MAX_BANDS),
              "wi": Array("f", ("N", 3), finite=True), "wo": Array("f", ("N", 3), finite=True),
              "values": Array("f", [("N",), ("N", "L")]),
              "mask": Array("biu", [("N",), ("N", "L")], like="values"),
              "sigma": Array("f", [("N",), ("N", "L")], like="values", optional=True),
              "wavelengths": Array("f", ("L",), optional=True, finite=True, increasing=True,
                                   range=(1.0, 1e6), max_size=MAX_BANDS),
              "chains": Array("f", ("E", "n", "d"), optional=True)},
)
_ENSEMBLE = re.compile(r"ensemble_[0-9]+")


def _check_kind(f, filename) -> None:
    """A chain file (current format, or the format-less files of earlier versions)."""
    if "format" in f.attrs or set(f) - {"runs"}:
        _hdf5.check_format(f, "chains", repr(str(filename)))


def _group(f, name: str, label: str):
    import h5py

    g = f.get(name)
    if g is not None and not isinstance(g, h5py.Group):
        raise BRDFFormatError(f"file {label}: {'/' + name!r} is a dataset; expected a group")
    return g


def _check_ensemble(g, label: str) -> dict:
    c = check(g, ENSEMBLE_SCHEMA, label)
    where = f"group {g.name!r}"
    rs = [k for k in g.attrs if k.startswith("random_state_")]
    known = {f"random_state_{i}" for i in range(5)}
    if set(rs) - known:
        extra = sorted(set(rs) - known)[0]
        raise BRDFFormatError(f"file {label}: {where} holds attribute {extra[:40]!r}; expected "
                              "only random_state_0 to random_state_4 (numpy's MT19937 state)")
    it = c.attrs["iteration"]
    if rs and set(rs) != known or (it > 0 and not rs):
        raise BRDFFormatError(f"file {label}: {where} holds {len(rs)} of the 5 random_state_* "
                              f"attributes at iteration {it}; expected all 5 (emcee's random "
                              "state after the last stored step)")
    if it > 0:  # the state a resumed run starts from
        coords = _hdf5.read(g["chain"], label, it - 1)
        logp = _hdf5.read(g["log_prob"], label, it - 1)
        if not np.all(np.isfinite(coords)) or np.any(np.isnan(logp) | (logp == np.inf)):
            raise BRDFFormatError(f"file {label}: the last stored step ({it - 1}) of {where} "
                                  "holds non-finite walker positions or log-probabilities; "
                                  "expected finite ones to resume from")
    return {"iteration": it, "nwalkers": c.attrs["nwalkers"], "ndim": c.attrs["ndim"],
            "steps": c.dims["steps"]}


def check_chain_file(f, label: str) -> dict:
    """Check an open chain file (every run, ensemble and saved posterior); describe it.

    Parameters
    ----------
    f : h5py.File
        Opened by :func:`brdf._hdf5.open_untrusted`.
    label : str
        The file's name as messages show it.

    Returns
    -------
    dict
        ``{run: {"ensembles": [{"iteration", "nwalkers", "ndim", "steps"}, ...],
        "summary": dict or None, "posterior": bool}}``.

    Raises
    ------
    BRDFFormatError
        Naming the file, the field, what it holds and what was expected.
    """
    _check_kind(f, label.strip("'\""))
    runs = _group(f, "runs", label)
    out: dict = {}
    for run in sorted(runs) if runs is not None else ():
        g = _group(runs, run, label)
        dims: dict = {}
        c = check(g, RUN_SCHEMA, label, dims)
        ens, posterior = {}, False
        for member in g:
            sub = _group(g, member, label)
            if member == "posterior":
                check(sub, POSTERIOR_SCHEMA, label, dict(dims))
                posterior = True
            elif _ENSEMBLE.fullmatch(member):
                ens[int(member[9:])] = _check_ensemble(sub, label)
            else:
                raise BRDFFormatError(f"file {label}: group {g.name!r} holds {member[:40]!r}; "
                                      "expected only ensemble_<k> groups and posterior")
        shapes = {(e["nwalkers"], e["ndim"]) for e in ens.values()}
        if len(shapes) > 1:
            raise BRDFFormatError(f"file {label}: the ensembles of run {run[:40]!r} hold "
                                  f"different (walkers, dims) {sorted(shapes)}; expected one")
        out[run] = {"ensembles": [ens[k] for k in sorted(ens)],
                    "summary": c.attrs["summary"], "posterior": posterior}
    return out


def _open_checked(path) -> tuple:
    label = repr(str(path))
    with _hdf5.open_untrusted(Path(path)) as f:
        return check_chain_file(f, label), label


def describe_chains(path: str | os.PathLike) -> dict:
    """The runs of a chain file, checked (see :func:`check_chain_file`).

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError
    """
    return _open_checked(path)[0]


def stored_summary(path: str | os.PathLike | None, run: str) -> dict | None:
    """The JSON summary of a finished run, or None (no file, no such run, not finished).

    The whole file is checked first (:func:`check_chain_file`).
    """
    if path is None or not Path(path).exists():
        return None
    runs, _ = _open_checked(path)
    return (runs.get(run) or {}).get("summary")


def read_chains(path: str | os.PathLike, run: str | None = None):
    """Read a saved run of a chain file back as the :class:`~.posterior.Posterior`.

    Parameters
    ----------
    path : path
        A chain file written by :func:`brdf.fit.sample` (``backend=``, ``brdf sample -o``).
    run : str, optional
        The run; default the only run with a saved posterior.

    Returns
    -------
    Posterior

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError, BRDFKeyError
        No such file; a field not as the schemas say; no such (saved) run.
    """
    from .posterior import Posterior

    runs, label = _open_checked(path)
    saved = [r for r, v in runs.items() if v["posterior"] and v["summary"] is not None]
    if run is None:
        if len(saved) != 1:
            raise BRDFKeyError(f"{label} holds saved runs {saved}; choose one (run=...)")
        run = saved[0]
    if run not in saved:
        raise BRDFKeyError(f"{label} holds no saved posterior of run {run!r}; saved runs: "
                           f"{saved}")
    what = f"file {label}: run {run!r}"
    with _hdf5.open_untrusted(Path(path)) as f:
        g = f[f"runs/{run}/posterior"]
        c = check(g, POSTERIOR_SCHEMA, label)
    start = c.arrays
    rebuild(c.attrs["start"], np.asarray(start["start_theta"], float),
            np.asarray(start["start_covariance"], float),
            np.asarray(start["start_correlation"], float), start.get("start_wavelengths"),
            Path(path), f"{what}: the least-squares start")
    try:
        return Posterior.load(path, run)
    except (BRDFFormatError, BRDFKeyError):
        raise
    except (KeyError, ValueError, TypeError, AttributeError, IndexError) as exc:
        msg = str(exc).splitlines()[0][:80] if str(exc) else ""
        raise BRDFFormatError(f"{what} cannot be rebuilt ({type(exc).__name__}: {msg}); "
                              "expected what Posterior.save writes") from None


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
            _open_checked(self.filename)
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

    @property
    def initialized(self) -> bool:
        """The file exists and holds this backend's group (after the checks of open())."""
        if not os.path.exists(self.filename):
            return False
        with self.open() as f:
            return self.name in f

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
