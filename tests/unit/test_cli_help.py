"""Every ``brdf`` command's --help documents its exit statuses and gives an example, and
the documented statuses are the ones its code can return (read from the source).

The codes a command returns come from its ``run`` function's ``return`` statements,
followed into the functions of brdf/cli it returns the value of; a return this reader
cannot resolve to literal codes fails the test, so a new code path must be documented in
:mod:`brdf.cli._help` (which also makes the docs/cli.md table) before it passes.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import shlex
from pathlib import Path

import pytest

from brdf import cli
from brdf.cli import _help

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = cli.command_names()


def _function(module, name: str) -> ast.FunctionDef:
    tree = ast.parse(inspect.getsource(module))
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return node
    raise AssertionError(f"{module.__name__} has no function {name}()")


def _returns(func: ast.FunctionDef):
    """The ``return`` statements of ``func`` itself (not of functions nested in it)."""
    todo = list(func.body)
    while todo:
        node = todo.pop()
        if isinstance(node, ast.Return):
            yield node
        elif not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda,
                                   ast.ClassDef)):
            todo.extend(ast.iter_child_nodes(node))


def _local_imports(module, func: ast.FunctionDef) -> dict[str, tuple[str, str]]:
    """name -> (module, function) of the relative imports in ``func`` and at module level."""
    out = {}
    for tree in (ast.parse(inspect.getsource(module)), func):
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module:
                for alias in node.names:
                    out[alias.asname or alias.name] = (f"brdf.cli.{node.module}", alias.name)
    return out


def _codes(module_name: str, func_name: str = "run") -> set[int]:
    module = importlib.import_module(module_name)
    func = _function(module, func_name)
    imports = _local_imports(module, func)

    def of(expr) -> set[int]:
        if isinstance(expr, ast.Constant) and isinstance(expr.value, int):
            return {expr.value}
        if isinstance(expr, ast.IfExp):
            return of(expr.body) | of(expr.orelse)
        if isinstance(expr, ast.Call) and isinstance(expr.func, ast.Name):
            name = expr.func.id
            if name in imports:
                return _codes(*imports[name])
            if any(isinstance(n, ast.FunctionDef) and n.name == name
                   for n in ast.parse(inspect.getsource(module)).body):
                return _codes(module_name, name)
        raise AssertionError(
            f"{module_name}.{func_name}: cannot tell which exit codes `return "
            f"{ast.unparse(expr) if expr is not None else ''}` gives; return a literal code "
            "(brdf.cli._help) or the value of another brdf.cli function")

    codes = set()
    for ret in _returns(func):
        codes |= of(ret.value)
    return codes


def test_every_command_has_a_row_and_an_example():
    assert set(_help.EXITS) == set(COMMANDS)
    assert set(_help.EXAMPLES) == set(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_documented_statuses_are_the_returned_ones(command):
    returned = _codes(f"brdf.cli.{command}")
    # brdf.cli.main adds 1 (an error) and 130 (Ctrl-C) to whatever run() returns
    assert returned | {_help.USER_ERROR, _help.INTERRUPTED} == set(_help.exit_statuses(command))


def test_main_gives_the_common_statuses():
    main = _function(cli, "main")
    literal = {r.value.value for r in _returns(main) if isinstance(r.value, ast.Constant)}
    assert literal == {_help.OK, _help.INTERRUPTED}  # --version, Ctrl-C
    assert _codes("brdf.cli", "_fail") == {_help.USER_ERROR}
    assert set(_help.COMMON_EXITS) == {0, 1, 130}


@pytest.mark.parametrize("command", COMMANDS)
def test_help_ends_with_statuses_and_an_example(command, capsys):
    assert cli.main([command, "--help"]) == 0
    out = capsys.readouterr().out
    tail = out[out.index("exit status:"):]
    for code in _help.exit_statuses(command):
        assert f"\n  {code:<4} " in tail, (command, code)
    example = tail.split("example:\n", 1)[1].strip()
    assert example == _help.EXAMPLES[command]


@pytest.mark.parametrize("command", COMMANDS)
def test_the_example_parses(command):
    """Every ``brdf ...`` of the example is a valid command line of today's parser."""
    words = shlex.split(_help.EXAMPLES[command])
    runs, cur = [], []
    for w in words + ["&&"]:
        if w == "&&":
            runs.append(cur)
            cur = []
        else:
            cur.append(w)
    brdf_runs = [r[1:] for r in runs if r[0] == "brdf"]
    assert any(r[0] == command for r in brdf_runs), "the example runs another command"
    for argv in brdf_runs:
        args = cli.build_parser(argv[0]).parse_args(argv)
        assert args.command == argv[0]


def test_docs_cli_md_holds_the_table():
    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    assert _help.exit_status_markdown() in text, (
        "docs/cli.md's exit-status table differs from brdf.cli._help.exit_status_markdown()")
