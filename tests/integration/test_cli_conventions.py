"""The conventions every ``brdf`` command keeps, checked for every command there is.

The commands come from :func:`brdf.cli.command_names` (module discovery), so a
new command is covered without touching this file: it must accept ``-q``,
``--json`` and ``--debug``, answer ``--help``, and turn a usage error into one
line and exit status 1.  Start-up cost is checked as a count of work (which heavy
libraries a parse imports), not as a time.
"""

from __future__ import annotations

import errno
import json
import subprocess
import sys
from pathlib import Path

import pytest

import brdf
from brdf import cli
from brdf.errors import BRDFValueError

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = cli.command_names()
# libraries that take 0.1-3 s to import: none may load while the command line is parsed
HEAVY = ("scipy", "numba", "emcee", "arviz_stats", "h5py", "matplotlib", "dask", "colour",
         "OpenImageIO", "mitsuba", "tqdm", "brdf.fit.least_squares", "brdf.models",
         "brdf.store", "brdf.render", "brdf.measure")


def _one_error_line(err: str, command: str | None) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    prefix = f"brdf {command}: error: " if command else "brdf: error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0]


def _imported_by(code: str) -> dict:
    """Run ``code`` in a fresh interpreter from the checkout; which HEAVY modules loaded."""
    probe = (f"import sys\n{code}\n"
             f"import json; print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_commands_are_discovered():
    assert {"bench", "convert", "demo", "fit", "generate", "info", "reduce", "render",
            "sample"} <= set(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_common_flags_on_every_command(command):
    sub = cli.build_parser()._defaults["_commands"][command]
    for flag in ("-q", "--quiet", "--json", "--debug", "--help"):
        assert flag in sub._option_string_actions, f"brdf {command} lacks {flag}"


@pytest.mark.parametrize("command", COMMANDS)
def test_help_of_every_command(command, capsys):
    assert cli.main([command, "--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: brdf {command}") and "--json" in out and "--debug" in out


@pytest.mark.parametrize("command", COMMANDS)
def test_usage_error_is_one_line_and_exit_1(command, capsys):
    assert cli.main([command, "--no-such-option"]) == 1
    _one_error_line(capsys.readouterr().err, command)  # the option, or a missing argument


def test_usage_errors_of_the_brdf_command(capsys):
    assert cli.main([]) == 1
    assert "COMMAND" in _one_error_line(capsys.readouterr().err, None)
    assert cli.main(["no-such-command"]) == 1
    assert "no-such-command" in _one_error_line(capsys.readouterr().err, None)
    assert cli.main(["fit"]) == 1  # a required argument missing
    assert "DATA" in _one_error_line(capsys.readouterr().err, "fit")


def test_bad_value_is_one_line(capsys):
    assert cli.main(["generate", "--model", "lambert", "--seed", "one"]) == 1
    assert "'one'" in _one_error_line(capsys.readouterr().err, "generate")


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"brdf {brdf.__version__}"
    with pytest.raises(SystemExit):  # the parser knows it too (any position)
        cli.build_parser().parse_args(["--debug", "--version"])
    assert capsys.readouterr().out.strip() == f"brdf {brdf.__version__}"


def _raising(monkeypatch, exc: BaseException, command: str = "info") -> None:
    def run(args):
        raise exc

    monkeypatch.setattr(f"brdf.cli.{command}.run", run)


def test_user_error_one_line_and_debug_traceback(monkeypatch, capsys, tmp_path):
    missing = str(tmp_path / "missing.h5")
    assert cli.main(["info", missing]) == 1
    assert missing in _one_error_line(capsys.readouterr().err, "info")
    for argv in (["info", missing, "--debug"], ["--debug", "info", missing]):
        assert cli.main(argv) == 1
        err = capsys.readouterr().err
        assert err.startswith("Traceback") and "BRDFFileNotFoundError" in err
        assert err.strip().splitlines()[-1].startswith("brdf info: error: ")
    _raising(monkeypatch, BRDFValueError("--tol must be > 0; got -1"))
    assert cli.main(["info", "x", "--json", "-q"]) == 1
    assert _one_error_line(capsys.readouterr().err, "info").endswith("got -1")


def test_oserror_on_a_user_path_is_one_line(monkeypatch, capsys, tmp_path):
    target = tmp_path / "no_such_dir" / "out.h5"
    for name in (target, target.parent, target.parent / ".out.h5.x1y2.tmp"):
        _raising(monkeypatch, FileNotFoundError(errno.ENOENT, "No such file or directory",
                                                str(name)))
        assert cli.main(["info", str(target)]) == 1
        line = _one_error_line(capsys.readouterr().err, "info")
        if name.name.startswith("."):  # an atomic save's temporary: the target is named
            assert str(target) in line and name.name not in line
        else:
            assert str(name) in line
    _raising(monkeypatch, PermissionError(errno.EACCES, "Permission denied",
                                          str(tmp_path / "out" / "bench.json")), "bench")
    assert cli.main(["bench", "--out", str(tmp_path / "out")]) == 1
    _one_error_line(capsys.readouterr().err, "bench")


def test_a_bug_still_shows_its_traceback(monkeypatch, tmp_path):
    _raising(monkeypatch, OSError(errno.EACCES, "Permission denied", "/etc/not-the-users"))
    with pytest.raises(OSError, match="not-the-users"):
        cli.main(["info", str(tmp_path / "a.h5")])
    _raising(monkeypatch, ZeroDivisionError("a bug"))
    with pytest.raises(ZeroDivisionError):
        cli.main(["info", "x"])


def test_interrupt_is_one_line_exit_130(monkeypatch, capsys):
    _raising(monkeypatch, KeyboardInterrupt())
    assert cli.main(["info", "x"]) == 130
    assert capsys.readouterr().err.strip() == "brdf info: interrupted"


def test_version_imports_nothing_heavy():
    loaded = _imported_by("from brdf.cli import main; main(['--version'])")
    assert loaded == []
    assert _imported_by("import brdf, brdf.cli; brdf.__version__") == []


def test_parsing_every_command_imports_nothing_heavy():
    """``brdf --help`` and every ``brdf CMD --help`` build (at most) this parser."""
    assert _imported_by("from brdf.cli import build_parser; build_parser()") == []
