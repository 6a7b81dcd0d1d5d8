"""Atomic file writes and file locks.

:func:`atomic_path` writes a temporary file beside the target, then renames it: a
crash leaves either the old file or the new one, never half of one
(``../shared/CONVENTIONS.md``).  Every writer in the toolkit goes through it.  The
temporary is named ``.<name>.<pid>.<random><suffix>``; the next save to the same
target removes those of processes that no longer run (a ``kill -9`` mid-save).

:func:`file_lock` serialises the processes that update one file in place (fit-result
collections, chain files, texel maps): ``fcntl.flock`` on a sidecar
``.<name>.lock``; a second writer waits up to a bound, then gets one clear line.
A lock file is opened with ``O_NOFOLLOW`` and must be a regular file
(:func:`open_lock_file`): a symbolic link planted at ``.<name>.lock`` would otherwise
make the writer create whatever file it points to.
:func:`flock_wait` is the bounded wait both share with the compiled-kernel cache
(:mod:`brdf._kernel_cache`).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import stat
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from .errors import BRDFFileLockedError, BRDFValueError

__all__ = [
    "atomic_path",
    "file_lock",
    "remove_stale_temporaries",
    "open_lock_file",
    "flock_wait",
    "LOCK_TIMEOUT",
]

#: seconds a writer waits for another process's lock (``BRDF_LOCK_TIMEOUT`` overrides)
LOCK_TIMEOUT = 120.0
_held: dict[str, list] = {}  # lock path -> [fd, depth]: re-entrant within a process
_held_guard = threading.Lock()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale_temporaries(target: str | os.PathLike) -> list[Path]:
    """Remove the temporaries of ``target`` left by processes that no longer run.

    Returns the paths removed.  Temporaries of running processes (another save in
    progress) and files not named by :func:`atomic_path` are left alone.
    """
    target = Path(target)
    folder = target.parent if str(target.parent) else Path(".")
    pattern = re.compile(r"^\." + re.escape(target.name) + r"\.(\d+)\.[A-Za-z0-9_]+\..*$")
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m and int(m.group(1)) != os.getpid() and not _alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def _default_mode() -> int:
    """0o666 less the process umask: the mode ``open()`` would give a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it over ``target`` on success.

    The caller writes (and closes) the file at the yielded path.  On an exception
    the temporary file is removed and ``target`` is untouched.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_path(out) as tmp:
    ...     _ = tmp.write_text("hello")
    >>> out.read_text()
    'hello'
    """
    target = Path(target)
    if target.is_dir():
        raise BRDFValueError(f"path {str(target)!r} is a folder; expected the path of a file")
    folder = target.parent if str(target.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target)
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{target.name}.{os.getpid()}.", suffix=suffix or ".tmp", dir=folder
        )
    except OSError as exc:  # e.g. a target in /proc: name the target, not the temporary
        raise OSError(exc.errno, exc.strerror, str(target)) from None
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp creates the file 0600; give it the mode of the file it replaces, or the
    # mode a plain open() would give a new file
    os.chmod(tmp, (target.stat().st_mode & 0o7777) if target.exists() else _default_mode())
    try:
        yield tmp
        with open(tmp, "rb+") as fh:  # flush the data to disk before the rename
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def _lock_timeout() -> float:
    text = os.environ.get("BRDF_LOCK_TIMEOUT", "")
    try:
        return float(text) if text else LOCK_TIMEOUT
    except ValueError:
        return LOCK_TIMEOUT


@contextlib.contextmanager
def file_lock(target: str | os.PathLike, timeout: float | None = None) -> Iterator[Path]:
    """Hold an exclusive lock on ``target`` (a sidecar ``.<name>.lock``) for the block.

    Re-entrant within one process.  Another process waits for it at most ``timeout``
    seconds (default :data:`LOCK_TIMEOUT` or ``BRDF_LOCK_TIMEOUT``).

    Raises
    ------
    BRDFFileLockedError
        Another process held the lock for the whole ``timeout``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "fits.h5"
    >>> with file_lock(out) as lock:
    ...     lock.name
    '.fits.h5.lock'
    """
    target = Path(target)
    folder = target.parent if str(target.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    lock = folder / f".{target.name}.lock"
    key = os.path.realpath(lock)
    with _held_guard:
        entry = _held.get(key)
        if entry is not None:
            entry[1] += 1
    if entry is None:
        fd = _acquire(lock, target, _lock_timeout() if timeout is None else float(timeout))
        with _held_guard:
            _held[key] = entry = [fd, 1]
    try:
        yield lock
    finally:
        with _held_guard:
            entry[1] -= 1
            last = entry[1] == 0
            if last:
                del _held[key]
        if last:  # remove the sidecar while still holding it, then let go
            with contextlib.suppress(OSError):
                os.unlink(lock)
            fcntl.flock(entry[0], fcntl.LOCK_UN)
            os.close(entry[0])


def open_lock_file(lock: str | os.PathLike) -> int:
    """Open (creating it when absent) the lock file ``lock``; returns the descriptor.

    The last path component is never followed (``O_NOFOLLOW``) and what is opened must
    be a regular file: a symbolic link, a FIFO, a device or a folder named like the
    lock is refused, so a planted ``.<name>.lock -> /elsewhere/x`` cannot make a writer
    create or open ``/elsewhere/x``.  Nothing is ever written to a lock file.

    Raises
    ------
    BRDFValueError
        ``lock`` is a symbolic link or not a regular file.
    """
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
    refuse = (
        f"lock file {str(lock)!r} is a symbolic link or not a regular file; expected "
        "a plain file (or none): remove it if no brdf process is writing there"
    )
    try:
        fd = os.open(lock, flags, 0o666)
    except OSError as exc:
        if exc.errno in (errno.ELOOP, errno.EISDIR, errno.ENXIO, errno.EMLINK):
            raise BRDFValueError(refuse) from None
        raise
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise BRDFValueError(refuse)
    return fd


def flock_wait(fd: int, wait: float, shared: bool = False) -> bool:
    """``fcntl.flock`` ``fd`` (exclusive, or shared), polling for at most ``wait``
    seconds; returns whether the lock is held (False: another process kept it)."""
    deadline = time.monotonic() + wait
    delay = 0.002
    mode = (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB
    while True:
        try:
            fcntl.flock(fd, mode)
            return True
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise
        if time.monotonic() >= deadline:
            return False
        time.sleep(delay)
        delay = min(0.05, delay * 2)


def _acquire(lock: Path, target: Path, wait: float) -> int:
    """flock ``lock`` (created on need); a sidecar removed by its last holder is made anew."""
    deadline = time.monotonic() + wait
    while True:
        fd = open_lock_file(lock)
        if not flock_wait(fd, max(0.0, deadline - time.monotonic())):
            os.close(fd)
            raise BRDFFileLockedError(
                f"path {str(target)!r} is being written by another process (lock "
                f"{lock.name} held for more than {wait:g} s); wait for it to finish "
                "or write to another file"
            )
        try:
            st, now = os.fstat(fd), os.lstat(lock)  # lstat: the entry itself, not a target
            same = (st.st_dev, st.st_ino) == (now.st_dev, now.st_ino)
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # we locked a sidecar its holder had just removed: take the new one


def save_figure(fig, path: str | os.PathLike, **savefig_kwargs) -> Path:
    """Write a matplotlib figure as PNG atomically, then release it.

    Works for pyplot figures and for bare :class:`matplotlib.figure.Figure` objects
    (closing one that pyplot does not manage is a no-op).
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", **savefig_kwargs)
    plt.close(fig)
    return path
