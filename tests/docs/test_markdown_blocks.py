"""Every code block of README.md and docs/*.md runs as written.

The rules (also in docs/CONTRIBUTING.md):

- Each Markdown file gets one fresh folder, laid out as a checkout is: the blocks run in
  ``<tmp>/project`` (empty at the start), ``<tmp>/shared`` links to the reference folder
  (``../shared`` beside the checkout, or ``$BRDF_SHARED``) so ``../shared/data/...`` reads
  as the README writes it, and ``project/scripts`` and ``project/datasets`` link to the
  checkout's, the inputs a reader at the checkout root has.
- The blocks of a file run in order, sharing that folder; a block may use what an earlier
  block of the same file wrote, never what another file wrote.
- ```` ```bash ````, ```` ```sh ```` and ```` ```console ```` blocks run with ``bash -e`` (a
  console block runs its ``$ `` lines; the other lines are output, not compared), with
  ``brdf``, ``python3`` and ``python`` on ``PATH`` mapped to this interpreter and the tree
  under test (``python -m brdf``); ```` ```python ```` blocks run in one namespace per
  file, as a script (``__name__ == "__main__"``; matplotlib draws off screen).
- A block preceded by the line ``<!-- illustration -->`` is shown, not run (the quick
  start's install, a cluster address, a full benchmark run); a block preceded by
  ``<!-- slow -->`` is marked ``slow``, and so is every later block of its file. Any other
  info string (``text``, ``xml``, ``json``, ``toml``) is not code; a fence without one
  fails the test (write ```` ```text ```` for output and trees).
- A file whose runnable blocks read ``../shared`` skips, saying why, where that folder is
  absent.

Run: ``python3 -m pytest tests/docs -q`` (``-k io.md`` for one file).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("BRDF_SHARED", ROOT.parent / "shared"))
FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL = {"bash", "sh", "console"}
RUNNABLE = SHELL | {"python"}
ILLUSTRATION = "<!-- illustration -->"
SLOW = "<!-- slow -->"
#: seconds one block may take before it counts as failed
BLOCK_TIMEOUT = 600

_FENCE = re.compile(r"^(\s*)(`{3,})(.*)$")


@dataclass
class Block:
    path: Path
    line: int  # 1-based line of the opening fence
    lang: str
    code: str
    illustration: bool
    slow: bool

    @property
    def id(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def parse_blocks(path: Path) -> list[Block]:
    """The fenced blocks of ``path`` in order (an unclosed fence raises)."""
    lines = path.read_text(encoding="utf-8").splitlines()
    blocks: list[Block] = []
    slow = False
    i = 0
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, info = m.group(1), m.group(2), m.group(3).strip()
        start = i
        prev = next((lines[j].strip() for j in range(i - 1, -1, -1) if lines[j].strip()), "")
        body = []
        i += 1
        while i < len(lines) and not lines[i].strip().startswith(fence):
            text = lines[i]
            body.append(text[len(indent) :] if text.startswith(indent) else text.lstrip())
            i += 1
        if i == len(lines):
            raise ValueError(f"{path}:{start + 1}: unclosed code fence")
        i += 1
        slow = slow or prev == SLOW
        lang = info.split()[0].lower() if info else ""
        blocks.append(
            Block(path, start + 1, lang, "\n".join(body) + "\n", prev == ILLUSTRATION, slow)
        )
    return blocks


def console_commands(code: str) -> str:
    """The ``$ `` lines of a console block (with their ``\\`` continuations)."""
    out, cont = [], False
    for text in code.splitlines():
        if cont or text.startswith("$ "):
            out.append(text[2:] if not cont else text)
            cont = text.rstrip().endswith("\\")
    return "\n".join(out) + "\n"


def _params():
    params = []
    for path in FILES:
        for block in parse_blocks(path):
            marks = [pytest.mark.slow] if block.slow else []
            params.append(pytest.param(block, id=block.id, marks=marks))
    return params


@dataclass
class FileState:
    """The folder and the Python namespace the blocks of one file share."""

    work: Path
    env: dict
    namespace: dict = field(default_factory=lambda: {"__name__": "__main__"})
    failed: list = field(default_factory=list)


_STATES: dict[Path, FileState] = {}


def _state(path: Path, tmp_path_factory) -> FileState:
    if path in _STATES:
        return _STATES[path]
    top = tmp_path_factory.mktemp(path.stem.replace(".", "_"))
    work, binary = top / "project", top / "bin"
    work.mkdir()
    binary.mkdir()
    if SHARED.is_dir():
        (top / "shared").symlink_to(SHARED.resolve(), target_is_directory=True)
    for name in ("scripts", "datasets"):
        (work / name).symlink_to(ROOT / name, target_is_directory=True)
    for name, args in (("brdf", '-m brdf "$@"'), ("python3", '"$@"'), ("python", '"$@"')):
        exe = binary / name
        exe.write_text(f'#!/bin/sh\nexec "{sys.executable}" {args}\n')
        exe.chmod(0o755)
    env = dict(os.environ)
    env["PATH"] = f"{binary}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = os.pathsep.join(
        [str(ROOT)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    env["MPLBACKEND"] = "Agg"
    _STATES[path] = state = FileState(work, env)
    return state


def _needs_shared(path: Path) -> bool:
    return any(
        "../shared" in b.code
        for b in parse_blocks(path)
        if b.lang in RUNNABLE and not b.illustration
    )


@pytest.mark.parametrize("block", _params())
def test_block(block: Block, tmp_path_factory, monkeypatch):
    """The block runs without error in its file's folder (see the module's rules)."""
    if not block.lang:
        pytest.fail(
            f"{block.id}: a fence without a language; write ```text for output "
            "and trees, or give the code its language"
        )
    if block.lang not in RUNNABLE:
        pytest.skip(f"```{block.lang} is not code")
    if block.illustration:
        pytest.skip("marked <!-- illustration -->")
    if _needs_shared(block.path) and not SHARED.is_dir():
        pytest.skip(f"the reference folder {SHARED} is absent (it lives beside the checkout)")
    state = _state(block.path, tmp_path_factory)
    earlier = (
        f" (earlier blocks of this file failed: {', '.join(state.failed)})" if state.failed else ""
    )
    try:
        if block.lang in SHELL:
            code = console_commands(block.code) if block.lang == "console" else block.code
            try:
                run = subprocess.run(
                    ["bash", "-e", "-c", code],
                    cwd=state.work,
                    env=state.env,
                    capture_output=True,
                    text=True,
                    timeout=BLOCK_TIMEOUT,
                )
            except subprocess.TimeoutExpired:
                pytest.fail(f"{block.id}: over {BLOCK_TIMEOUT} s{earlier}")
            if run.returncode != 0:
                pytest.fail(
                    f"{block.id}: exit status {run.returncode}{earlier}\n"
                    f"--- stdout\n{run.stdout[-3000:]}\n--- stderr\n{run.stderr[-3000:]}"
                )
        else:
            monkeypatch.chdir(state.work)
            monkeypatch.setenv("MPLBACKEND", "Agg")
            try:
                exec(compile(block.code, block.id, "exec"), state.namespace)
            except Exception:
                pytest.fail(f"{block.id}: raised{earlier}\n{traceback.format_exc(limit=-6)}")
            finally:
                import matplotlib.pyplot as plt

                plt.close("all")
    except BaseException:
        state.failed.append(str(block.line))
        raise


def test_rules_parse(tmp_path):
    """The parser's rules on a made-up file: languages, markers, console prompts."""
    md = tmp_path / "x.md"
    md.write_text(
        "intro\n\n```bash\necho a\n```\n\n<!-- illustration -->\n```python\n"
        "boom()\n```\n\n<!-- slow -->\n\n```console\n$ echo b \\\n  c\nb c\n```\n"
        "- item\n\n  ```text\n  out\n  ```\n```\nbare\n```\n"
    )
    blocks = parse_blocks(md)
    assert [(b.lang, b.illustration, b.slow) for b in blocks] == [
        ("bash", False, False),
        ("python", True, False),
        ("console", False, True),
        ("text", False, True),
        ("", False, True),
    ]
    assert console_commands(blocks[2].code) == "echo b \\\n  c\n"
    assert blocks[3].code == "out\n"


def test_readme_tree_lists_every_package_and_test_folder():
    """The README's data-flow tree names every package of brdf/ and every tests/ folder."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    tree = readme[readme.index("## The data flow") :].split("```", 2)[1]
    names = {line.split()[0] for line in tree.splitlines()[1:] if line.strip()}
    expected = {
        p.parent.relative_to(p.parents[1]).as_posix() + "/"
        for p in (ROOT / "brdf").rglob("__init__.py")
        if p.parent != ROOT / "brdf"
    }
    expected |= {p.parent.name + "/" for p in (ROOT / "tests").glob("*/__init__.py")}
    missing = sorted(n for n in expected if n.split("/")[-2] + "/" not in names)
    assert not missing, f"README's tree omits {missing}"
