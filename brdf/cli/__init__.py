"""The ``brdf`` command.

Each sub-command lives in its own module in this package and defines

- ``HELP``: one line for ``brdf --help``;
- ``add_arguments(parser)``: its options;
- ``run(args) -> int``: parse nothing, call the library, print a one-line
  summary (or one JSON object with ``--json``) and return the exit code.

Modules are discovered by name, so adding a command touches no other file.
:func:`build_parser` gives every command ``--json``, ``-q/--quiet`` and
``--debug`` (:func:`brdf.cli._output.add_common_flags`).

Conventions kept by :func:`main` for every command:

- a user error (:class:`brdf.errors.BRDFError`, argparse's usage errors, an
  ``OSError`` on a path the user named) prints one line ``brdf CMD: error: ...``
  and exits 1; ``--debug`` prints the traceback too;
- any other exception is a bug: its traceback prints (exit 1, Python's own);
- Ctrl-C prints one line and exits 130.

Every command's ``--help`` ends with its exit statuses and one example, from the
one table in :mod:`brdf.cli._help` (docs/cli.md shows the same table).

Startup stays instant: ``brdf --version`` is answered before any parser is
built, and the command modules import the library only inside ``run`` (see
``tests/integration/test_cli_conventions.py``, which checks what a parse imports).
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
import traceback
from collections.abc import Iterator

from ._help import epilog
from ._output import add_common_flags, add_debug_flag

__all__ = ["main", "build_parser", "command_names", "Parser"]


class Parser(argparse.ArgumentParser):
    """argparse with the toolkit's error rule: one line on stderr, exit status 1."""

    def error(self, message: str):  # noqa: D102 - argparse's hook
        self.exit(1, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def command_names() -> list[str]:
    """The sub-commands: every public module of this package, sorted."""
    return sorted(i.name for i in pkgutil.iter_modules(__path__) if not i.name.startswith("_"))


def _version() -> str:
    from .. import __version__

    return f"brdf {__version__}"


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``brdf`` parser, every sub-command with its options.

    With ``command`` (a name, or ``""`` for none) only that sub-command gets its
    options: :func:`main` parses one command, the others' ``add_arguments`` need
    not run.
    """
    parser = Parser(
        prog="brdf", description="Spectral BRDF toolkit: measure, store, fit and render."
    )
    parser.add_argument("--version", action="version", version=_version())
    add_debug_flag(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in command_names():
        module = importlib.import_module(f"{__name__}.{name}")
        p = sub.add_parser(name, help=module.HELP, description=module.HELP, epilog=epilog(name),
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        if command is None or command == name:
            module.add_arguments(p)
            add_common_flags(p)
        p.set_defaults(_run=module.run, _limits=getattr(module, "LIMITS", {}),
                       _outputs=getattr(module, "OUTPUTS", ()),
                       _inputs=getattr(module, "INPUTS", ()))
    parser.set_defaults(_commands=sub.choices)
    return parser


def _argument_paths(args: argparse.Namespace) -> Iterator[str]:
    """Every string the user gave (or a default), absolute: the candidate paths."""
    for value in vars(args).values():
        for v in value if isinstance(value, (list, tuple)) else (value,):
            if isinstance(v, (str, os.PathLike)) and str(v):
                yield os.path.abspath(os.fspath(v))


def _on_user_path(exc: OSError, args: argparse.Namespace) -> str | None:
    """The path the user named that ``exc`` concerns, or None: the path itself, a file in
    a folder the user named, a parent folder of the path, or the temporary sibling
    ``.NAME.*`` of an atomic save (:func:`brdf._atomic.atomic_path`; then the target,
    which is what the user knows, is returned)."""
    names = [os.path.abspath(os.fspath(f)) for f in (exc.filename, exc.filename2)
             if isinstance(f, (str, os.PathLike))]
    for name in names:
        for user in _argument_paths(args):
            head, base = os.path.split(user)
            if (name == user or name.startswith(user + os.sep) or user.startswith(name + os.sep)
                    or (os.path.dirname(name) == head
                        and os.path.basename(name).startswith(f".{base}."))):
                return user if os.path.basename(name).startswith(f".{base}.") else name
    return None


def _fail(args: argparse.Namespace, exc: BaseException) -> int:
    if getattr(args, "debug", False):
        traceback.print_exception(exc)
    message = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if isinstance(exc, OSError) and exc.strerror:  # not a BRDFError: those have none
        target = _on_user_path(exc, args)  # e.g. a save onto /proc: name the target
        if target is not None:
            message = f"path {target!r}: {exc.strerror}"
    print(f"brdf {args.command}: error: {message}", file=sys.stderr)
    return 1


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv == ["--version"]:  # answered before importing the commands
        print(_version())
        return 0
    # the first word that is not an option is the command (brdf's own options take no value)
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(command or "")  # "": brdf --help needs no command's options
    try:
        args, extra = parser.parse_known_args(argv)
        if extra:  # reported by the sub-command's parser: 'brdf CMD: error: ...'
            args._commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    except SystemExit as exc:  # --help, --version, a usage error (already printed)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 1
    from .._budget import job
    from ..errors import BRDFError
    from ._args import check_arguments

    try:
        with job():  # the files the command opens count together against the memory budget
            check_arguments(args, args._commands[args.command])
            return int(args._run(args) or 0)
    except BRDFError as exc:  # a user error: one clear line
        return _fail(args, exc)
    except OSError as exc:
        if _on_user_path(exc, args) is not None:  # e.g. a missing folder, a full disk
            return _fail(args, exc)
        raise  # a bug is a bug: the traceback shows
    except KeyboardInterrupt:
        print(f"brdf {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
