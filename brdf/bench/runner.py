"""Run the benchmark's measurements in one process and collect their records.

A measurement is a function ``measure(quick=False, progress=False) -> dict``
returning a record built by :func:`brdf.bench._schema.make_entry`.  The runner
times each one, turns an exception into a ``"failed"`` record (the other
measurements still run), and adds the machine's load before and after.
"""

from __future__ import annotations

import importlib
import sys
import time
import traceback
from collections.abc import Callable, Iterable
from datetime import UTC, datetime
from typing import Any

from ..errors import BRDFValueError
from ._schema import check_entry, make_entry
from ._timing import load_average, machine

__all__ = ["MEASUREMENTS", "SCHEMA_VERSION", "resolve_names", "run", "run_one"]

SCHEMA_VERSION = 1

#: name -> (module of brdf.bench, title); each module defines ``measure(quick, progress)``
MEASUREMENTS: dict[str, str] = {
    "models": "model evaluation, ns per (direction, wavelength), vs Mitsuba 3 and numpy",
    "store": "store lookup throughput vs the machine's random-gather bound",
    "xyz": "spectral -> XYZ vs colour-science msds_to_XYZ",
    "fit": "fit error vs fit time per model and loss (Pareto front)",
    "texels": "per-texel fitting, texels/s on one core and against workers",
    "mcmc": "MCMC steps/s and time to a target ESS",
    "render": "render time vs dE00 for wavelength counts, with and without the plan",
    "tables": "table resolution vs interpolation error and memory",
}


def resolve_names(only: str | Iterable[str] | None) -> list[str]:
    """The measurement names to run: all (None) or a comma-separated / iterable subset.

    Raises
    ------
    BRDFValueError
        A name that is not a measurement.
    """
    if only is None:
        return list(MEASUREMENTS)
    names = [s.strip() for s in (only.split(",") if isinstance(only, str) else only)]
    names = [s for s in names if s]
    bad = [s for s in names if s not in MEASUREMENTS]
    if bad or not names:
        raise BRDFValueError(f"only: unknown measurement(s) {bad or names!r}; expected a "
                             f"comma-separated subset of {', '.join(MEASUREMENTS)}")
    return [n for n in MEASUREMENTS if n in names]


def run_one(name: str, fn: Callable[..., dict], *, quick: bool, progress: bool) -> dict:
    """Run one measurement function; a failure becomes a ``"failed"`` record."""
    t0 = time.perf_counter()
    try:
        entry = check_entry(fn(quick=quick, progress=progress))
    except Exception as exc:  # noqa: BLE001 - one failing measurement must not stop the suite
        tb = traceback.format_exception(type(exc), exc, exc.__traceback__)
        entry = make_entry(name, MEASUREMENTS.get(name, name), status="failed",
                           error=f"{type(exc).__name__}: {exc}",
                           notes=["traceback tail: " + "".join(tb[-3:]).strip()[-800:]])
    entry["seconds"] = round(time.perf_counter() - t0, 3)
    entry["load_average_after"] = load_average()
    return entry


def run(only: str | Iterable[str] | None = None, *, quick: bool = False,
        progress: bool = True,
        measurements: dict[str, Callable[..., dict]] | None = None) -> dict[str, Any]:
    """Run the chosen measurements and return the whole report (a JSON-ready dict).

    Parameters
    ----------
    only : str or iterable of str, optional
        Subset of :data:`MEASUREMENTS` (default all), e.g. ``"models,store"``.
    quick : bool
        The CI smoke configuration (smaller sizes, fewer repeats; < 2 minutes in all).
    progress : bool
        A tqdm bar over the measurements (stderr).
    measurements : dict, optional
        ``name -> function`` to run instead of the built-in ones (tests).

    Returns
    -------
    dict
        ``schema_version``, ``created`` (UTC ISO), ``quick``, ``machine`` (cores,
        load before), ``load_average_after``, ``seconds`` and ``measurements``
        (one record each, :mod:`brdf.bench._schema`).

    Examples
    --------
    >>> from brdf.bench._schema import make_entry
    >>> fake = {"fake": lambda quick, progress: make_entry("fake", "a fake")}
    >>> rep = run(measurements=fake, progress=False)
    >>> [m["name"] for m in rep["measurements"]], rep["measurements"][0]["status"]
    (['fake'], 'ok')
    """
    from tqdm.auto import tqdm

    if measurements is None:
        names = resolve_names(only)
        funcs = {n: _lazy(n) for n in names}
    else:
        funcs = dict(measurements)
        if only is not None:
            wanted = set(only.split(",") if isinstance(only, str) else only)
            funcs = {k: v for k, v in funcs.items() if k in wanted}
    t0 = time.perf_counter()
    info = machine()
    entries = []
    bar = tqdm(funcs.items(), desc="bench", unit="measurement", disable=not progress,
               file=sys.stderr)
    for name, fn in bar:
        bar.set_postfix_str(name)
        entries.append(run_one(name, fn, quick=quick, progress=False))
    return {"schema_version": SCHEMA_VERSION,
            "created": datetime.now(UTC).isoformat(timespec="seconds"),
            "quick": bool(quick), "machine": info, "load_average_after": load_average(),
            "seconds": round(time.perf_counter() - t0, 3), "measurements": entries}


def _lazy(name: str) -> Callable[..., dict]:
    def call(quick: bool, progress: bool) -> dict:
        module = importlib.import_module(f"{__package__}.{name}")
        return module.measure(quick=quick, progress=progress)

    return call
