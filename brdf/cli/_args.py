"""Checks of the parsed arguments that every command shares, run by :func:`brdf.cli.main`.

A command module may declare, beside ``HELP``, ``add_arguments`` and ``run``:

- ``LIMITS = {dest: (lo, hi)}``: the inclusive range of a numeric option (``None``:
  unbounded on that side); float options must also be finite (``--timeout nan``,
  ``--exposure 1e308``);
- ``OUTPUTS = (dest, ...)``: options naming a file the command writes.  The folder it
  goes in must exist (the toolkit never creates folders for a file output: a typo in
  ``-o /data/rsults/fit.h5`` would otherwise go unnoticed), and the target must not be
  a folder, a device or a FIFO;
- ``INPUTS = (dest, ...)``: options naming a file the command reads.  An output that is
  the same file as an input is refused unless the command has ``--force`` and it was
  given (``brdf reduce T -o T``).

Nothing here imports numpy or the library (parsing stays instant).
"""

from __future__ import annotations

import argparse
import math
import os
import stat

from ..errors import BRDFFileNotFoundError, BRDFValueError

__all__ = ["check_arguments", "flag_name"]


def flag_name(parser: argparse.ArgumentParser, dest: str) -> str:
    """How the user wrote the option stored in ``dest`` (``-o/--output``, ``FILE``)."""
    for action in parser._actions:
        if action.dest == dest:
            if action.option_strings:
                return max(action.option_strings, key=len)
            return str(action.metavar or dest.upper())
    return dest


def _check_limit(value, flag: str, lo, hi) -> None:
    if value is None or isinstance(value, bool):
        return
    if isinstance(value, float) and not math.isfinite(value):
        raise BRDFValueError(f"{flag} must be a finite number; got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        def num(x) -> str:
            return f"{x:g}" if isinstance(x, float) else (
                str(x) if len(str(x)) <= 24 else f"{x:.4g}")

        if isinstance(value, int) and lo == 1:
            expected = "a positive integer" + ("" if hi is None else f" (at most {num(hi)})")
        else:
            kind = "an integer " if isinstance(value, int) else ""
            if lo is not None and hi is not None:
                expected = f"{kind}in [{num(lo)}, {num(hi)}]"
            else:
                expected = f"{kind}>= {num(lo)}" if lo is not None else f"{kind}<= {num(hi)}"
        raise BRDFValueError(f"{flag} must be {expected}; got {num(value)}")


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def _check_output(path: str, flag: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        what = "is not a folder" if os.path.lexists(folder) else "does not exist"
        raise BRDFFileNotFoundError(
            f"{flag} {path!r}: the folder {folder!r} {what}; create it first (brdf never "
            "creates a folder for an output file)")
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # a new file (or a dangling link, replaced by the atomic rename)
    if stat.S_ISDIR(mode):
        raise BRDFValueError(f"{flag} {path!r} is a folder; expected the path of a file")
    if not stat.S_ISREG(mode):
        raise BRDFValueError(f"{flag} {path!r} is not a regular file (a device, FIFO or "
                             "socket); expected the path of a file")


def check_arguments(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Apply the command's ``LIMITS``, ``OUTPUTS`` and ``INPUTS`` (module docstring).

    Raises
    ------
    BRDFValueError, BRDFFileNotFoundError
        One line naming the option, its value and what was expected.
    """
    for dest, (lo, hi) in getattr(args, "_limits", {}).items():
        _check_limit(getattr(args, dest, None), flag_name(parser, dest), lo, hi)
    inputs = [(d, getattr(args, d, None)) for d in getattr(args, "_inputs", ())]
    for dest in getattr(args, "_outputs", ()):
        out = getattr(args, dest, None)
        if not isinstance(out, (str, os.PathLike)) or not str(out):
            continue
        out = os.fspath(out)
        flag = flag_name(parser, dest)
        _check_output(out, flag)
        for in_dest, value in inputs:
            values = value if isinstance(value, (list, tuple)) else [value]
            for v in values:
                if isinstance(v, (str, os.PathLike)) and _same_file(os.fspath(v), out):
                    if getattr(args, "force", False):
                        continue
                    how = ("pass --force to replace it" if hasattr(args, "force")
                           else "write to another file")
                    raise BRDFValueError(
                        f"{flag} {out!r} is the input {flag_name(parser, in_dest)}: the "
                        f"output would replace the file it is made from; {how}")
