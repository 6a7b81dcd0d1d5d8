"""What a path the user named is, said in one line before anything opens it.

Readers call :func:`require_file` instead of ``Path.is_file()`` so that a folder,
``/dev/null``, a FIFO (which would block a reader forever), a socket, a dangling
symbolic link or a symbolic-link loop is named for what it is rather than reported
as "no such file".  :func:`path_kind` gives the words alone (also for outputs).
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from .errors import BRDFFileNotFoundError, BRDFFormatError, BRDFTypeError

__all__ = ["path_kind", "require_file"]

_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISSOCK, "a socket"))


def path_kind(path: str | os.PathLike) -> str:
    """``"a regular file"``, ``"missing"``, ``"a folder"``, ``"a FIFO (named pipe)"``,
    ``"a symbolic-link loop"``, ``"a dangling symbolic link"``, ... for ``path``.

    Examples
    --------
    >>> path_kind("/dev/null")
    'a character device'
    """
    try:
        st = os.stat(path)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "a symbolic-link loop"
        if os.path.islink(path):
            return "a dangling symbolic link"
        if exc.errno == errno.ENOENT:
            return "missing"
        if exc.errno == errno.ENOTDIR:
            return "missing (a parent is not a folder)"
        return f"unreadable ({exc.strerror})"
    for test, words in _KINDS:
        if test(st.st_mode):
            return words
    return "a regular file" if stat.S_ISREG(st.st_mode) else "not a regular file"


def require_file(path: str | os.PathLike, what: str = "path") -> Path:
    """``Path(path)`` when it names a regular file (after symbolic links); else one line.

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        How the message names the argument (``"--table"``, ``"plan goniometer file"``).

    Raises
    ------
    BRDFTypeError
        ``path`` is not a str or path.
    BRDFFileNotFoundError
        Nothing is there, a dangling symbolic link or a symbolic-link loop.
    BRDFFormatError
        A folder, a device, a FIFO or a socket: not a file to read.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise BRDFTypeError(f"{what} must be a str or os.PathLike; got {type(path).__name__}")
    kind = path_kind(path)
    if kind == "a regular file":
        return Path(path)
    shown = repr(os.fspath(path))
    if kind.startswith(("missing", "a dangling", "a symbolic-link loop")):
        detail = "no such file" if kind == "missing" else kind
        raise BRDFFileNotFoundError(f"{what} {shown} does not exist ({detail})")
    raise BRDFFormatError(f"{what} {shown} is {kind}, not a regular file")
