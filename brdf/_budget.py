"""The one memory budget: how many bytes a job may allocate before it is refused.

Every large allocation whose size comes from outside (a file's claimed shapes, a
grid or wavelength step on the command line, a block size, an image size) is checked
here *before* it happens, so that a hostile or mistyped input gives one line instead
of an out-of-memory kill or a ``MemoryError`` traceback:

- :func:`require_memory` before an allocation whose size an argument implies; the
  message names the argument, its value and the size it implies;
- :func:`claim_file` when a file is opened (:func:`brdf._hdf5.open_untrusted`): the
  bytes all its datasets claim, summed over the file, and, inside a :func:`job` (every
  ``brdf`` command runs in one), summed over the files the job opened.

The budget (:func:`memory_budget`) is ``BRDF_MEMORY_BUDGET`` (bytes, or a number
with KiB/MiB/GiB/TiB), else a quarter of the memory available when the process
first asks (``MemAvailable`` of ``/proc/meminfo``, or less when a cgroup limit is
lower), at least 256 MiB; 2 GiB where neither can be read.  See ``docs/cli.md``
("Memory budget").
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import os
from collections.abc import Iterator
from typing import Any

from .errors import BRDFValueError

__all__ = ["memory_budget", "require_memory", "claim_file", "job", "format_bytes",
           "DEFAULT_FRACTION"]

#: share of the available memory the default budget allows
DEFAULT_FRACTION = 0.25
_FLOOR = 256 << 20
_FALLBACK = 2 << 30
_UNITS = {"kib": 1 << 10, "mib": 1 << 20, "gib": 1 << 30, "tib": 1 << 40,
          "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12}
#: the current job's ledger: {file identity: claimed bytes}; None outside a job
_ledger: contextvars.ContextVar[dict | None] = contextvars.ContextVar("brdf_job", default=None)


def _available() -> int | None:
    """Bytes of memory available now: /proc/meminfo's MemAvailable, capped by cgroup v2."""
    avail = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        avail = None
    try:
        with open("/sys/fs/cgroup/memory.max") as fh:
            limit = fh.read().strip()
        if limit != "max":
            with open("/sys/fs/cgroup/memory.current") as fh:
                free = int(limit) - int(fh.read().strip())
            avail = free if avail is None else min(avail, free)
    except (OSError, ValueError):
        pass
    return avail


@functools.lru_cache(maxsize=1)
def _default_budget() -> int:
    avail = _available()
    if avail is None or avail <= 0:
        return _FALLBACK
    return max(_FLOOR, int(DEFAULT_FRACTION * avail))


def memory_budget() -> int:
    """Bytes a job may allocate: ``BRDF_MEMORY_BUDGET``, else a quarter of available memory.

    Returns
    -------
    int
        The budget in bytes.

    Raises
    ------
    BRDFValueError
        ``BRDF_MEMORY_BUDGET`` is not a positive size.

    Examples
    --------
    >>> memory_budget() >= 1 << 20
    True
    """
    text = os.environ.get("BRDF_MEMORY_BUDGET", "").strip()
    if not text:
        return _default_budget()
    low = text.lower().replace(" ", "")
    unit = next((k for k in sorted(_UNITS, key=len, reverse=True) if low.endswith(k)), None)
    number = low[: -len(unit)] if unit else low.removesuffix("b")
    try:
        value = float(number) * (_UNITS[unit] if unit else 1)
    except ValueError:
        value = float("nan")
    if not abs(value) < float("inf"):  # NaN or inf
        raise BRDFValueError(
            f"BRDF_MEMORY_BUDGET must be a size in bytes (e.g. 4GiB); got {text!r}")
    if value < 1:
        raise BRDFValueError(f"BRDF_MEMORY_BUDGET must be positive; got {text!r}")
    return int(value)


def format_bytes(n: float) -> str:
    """``"3.58 GiB"``: a byte count for a message.

    Examples
    --------
    >>> format_bytes(3 << 29), format_bytes(4096), format_bytes(float("nan"))
    ('1.5 GiB', '4 KiB', 'an unbounded amount')
    """
    if not n == n or n in (float("inf"), float("-inf")):
        return "an unbounded amount"
    for unit, scale in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if abs(n) >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def _held() -> int:
    ledger = _ledger.get()
    return 0 if ledger is None else int(sum(ledger.values()))


def require_memory(nbytes: float, argument: str, value: Any) -> None:
    """Refuse, before allocating, work whose arrays would need more than the budget.

    The files the current :func:`job` holds count against the budget too.

    Parameters
    ----------
    nbytes : float
        Bytes the work would allocate (a float: products of hostile sizes overflow no
        integer; NaN and inf are refused).
    argument : str
        What decided the size, as the user wrote it (``"--wavelengths"``, ``"size"``).
    value : object
        Its value, quoted in the message (shortened to 80 characters).

    Raises
    ------
    BRDFValueError
        ``nbytes`` (plus the job's files) exceeds :func:`memory_budget`; one line naming
        the argument, its value, the size it implies and the budget.
    """
    budget = memory_budget()
    held = _held()
    nbytes = float(nbytes)
    if not nbytes == nbytes or nbytes + held > budget:
        shown = repr(value)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        also = f" beside the {format_bytes(held)} its files hold" if held else ""
        raise BRDFValueError(
            f"{argument} {shown} needs about {format_bytes(nbytes)} of memory{also}, more than "
            f"the budget of {format_bytes(budget)} (set BRDF_MEMORY_BUDGET to allow more)")


def claim_file(identity: Any, label: str, nbytes: int) -> None:
    """Count the bytes a file's datasets claim (summed over the file) against the job.

    Outside a :func:`job` only the file itself must fit; inside one, every distinct file
    the job opened (``identity``: path, inode, size, mtime) adds up.

    Raises
    ------
    BRDFValueError
        The claims exceed :func:`memory_budget`; one line naming the file.
    """
    from .errors import BRDFFormatError

    budget = memory_budget()
    ledger = _ledger.get()
    others = 0 if ledger is None else sum(v for k, v in ledger.items() if k != identity)
    if nbytes + others > budget:
        also = (f" (with the {format_bytes(others)} of the other files this command opened)"
                if others else "")
        raise BRDFFormatError(
            f"path {label}: its datasets claim {format_bytes(nbytes)} in all{also}, more than "
            f"the memory budget of {format_bytes(budget)} (set BRDF_MEMORY_BUDGET to allow "
            "more)")
    if ledger is not None:
        ledger[identity] = int(nbytes)


@contextlib.contextmanager
def job() -> Iterator[None]:
    """One job (a ``brdf`` command): files opened inside count together against the budget."""
    token = _ledger.set({})
    try:
        yield
    finally:
        _ledger.reset(token)
