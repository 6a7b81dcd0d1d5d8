"""Shared pieces of every ``brdf`` command: the common flags, one-line summaries and JSON.

:func:`add_common_flags` gives a parser ``--json``, ``-q/--quiet`` and ``--debug``
(those it does not have yet); :func:`brdf.cli.build_parser` calls it on every
sub-command, so a new command gets them without asking.  Nothing here imports
numpy or the library (``brdf CMD --help`` stays instant).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

__all__ = ["add_common_flags", "add_debug_flag", "add_json_flag", "add_quiet_flag", "emit",
           "to_jsonable", "name_value_pairs"]


def _has(parser: argparse.ArgumentParser, flag: str) -> bool:
    return flag in parser._option_string_actions


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    if not _has(parser, "--json"):
        parser.add_argument("--json", action="store_true",
                            help="print one JSON object instead of the summary line")


def add_quiet_flag(parser: argparse.ArgumentParser) -> None:
    if not _has(parser, "--quiet"):
        parser.add_argument("-q", "--quiet", action="store_true",
                            help="no progress bars (the summary line or JSON still prints)")


def add_debug_flag(parser: argparse.ArgumentParser, *, default: Any = False) -> None:
    """``--debug``: a user error prints its traceback too.  A sub-command passes
    ``default=argparse.SUPPRESS`` so that it does not reset ``brdf --debug CMD``."""
    if not _has(parser, "--debug"):
        parser.add_argument("--debug", action="store_true", default=default,
                            help="show the traceback of an error")


def add_common_flags(parser: argparse.ArgumentParser) -> None:
    """``--json``, ``-q/--quiet`` and ``--debug`` on a sub-command (those not there yet)."""
    group = parser.add_argument_group("common options")
    add_json_flag(group)  # type: ignore[arg-type]  (a group has add_argument too)
    add_quiet_flag(group)  # type: ignore[arg-type]
    add_debug_flag(group, default=argparse.SUPPRESS)  # type: ignore[arg-type]


def to_jsonable(obj: Any) -> Any:
    """Plain JSON types from numpy scalars/arrays, paths and dataclasses
    (:func:`brdf._json.to_jsonable`, imported on first use)."""
    from .._json import to_jsonable as convert

    return convert(obj)


def emit(args: argparse.Namespace, summary: str, payload: dict[str, Any]) -> None:
    """Print ``payload`` as JSON when ``--json`` was given, else the summary line."""
    if getattr(args, "json", False):
        print(json.dumps(to_jsonable(payload), indent=None, sort_keys=False))
    else:
        print(summary)


def name_value_pairs(items, flag: str) -> dict:
    """``["NAME=VALUE", ...]`` (a repeatable flag such as ``--fix``) -> ``{NAME: value}``:
    the one NAME=VALUE parser of the commands.  A value is read as JSON (``0.3``,
    ``[0.1, 0.2]``, ``true``), else kept as text; a missing ``=`` is one clear error."""
    from ..errors import BRDFValueError

    out = {}
    for item in items or ():
        if "=" not in item:
            raise BRDFValueError(f"{flag} expects NAME=VALUE; got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = json.loads(v)
        except json.JSONDecodeError:
            out[k.strip()] = v
    return out
