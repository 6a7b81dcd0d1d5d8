"""The declared layers hold: no module of brdf/ or spectra/ imports a package above its own.

The layers are the table of ``docs/architecture.md`` (read here, so the document and the
test cannot drift apart). The import graph is built with an AST walk of every module,
imports inside functions included; nothing of the toolkit is imported to build it.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TOPS = ("brdf", "spectra")
_ROW = re.compile(r"^\|\s*(\d+)\s*\|(.*)\|\s*$")


def read_layers(doc: Path) -> dict[str, int]:
    """``{package: layer}`` from the ``| layer | packages |`` table of ``doc``."""
    layers: dict[str, int] = {}
    for line in doc.read_text(encoding="utf-8").splitlines():
        m = _ROW.match(line.strip())
        if m:
            for name in re.findall(r"`([\w.]+)`", m.group(2)):
                assert name not in layers, f"{doc.name}: {name} is in two layers"
                layers[name] = int(m.group(1))
    return layers


def modules(root: Path, tops=TOPS) -> dict[str, Path]:
    """``{dotted module name: file}`` of every module under ``root/<top>``."""
    out = {}
    for top in tops:
        for p in sorted((root / top).rglob("*.py")):
            parts = list(p.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = p
    return out


def imports(name: str, path: Path, known: set[str]) -> list[tuple[int, str]]:
    """``(line, imported module)`` of every import statement in the module, at any depth."""
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:  # `from brdf import fit` imports the package brdf.fit
                sub = f"{mod}.{a.name}"
                out.append((node.lineno, sub if sub in known else mod))
    return [(line, m) for line, m in out if m.split(".")[0] in TOPS]


def package_of(module: str, layers: dict[str, int]) -> str | None:
    """The longest name of the table that is ``module`` or a package holding it."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        if ".".join(parts[:k]) in layers:
            return ".".join(parts[:k])
    return None


def violations(root: Path, layers: dict[str, int], tops=TOPS) -> list[str]:
    """Every import that runs up or sideways, as ``file:line: a (layer i) imports b (j)``."""
    mods = modules(root, tops)
    known = set(mods)
    bad = []
    for name, path in mods.items():
        own = package_of(name, layers)
        if own is None:
            bad.append(f"{path.relative_to(root)}: module {name} is in no layer of the table")
            continue
        for line, target in imports(name, path, known):
            other = package_of(target, layers)
            if other is None or other == own:
                continue
            if layers[other] >= layers[own]:
                bad.append(
                    f"{path.relative_to(root)}:{line}: {own} (layer {layers[own]}) "
                    f"imports {target} ({other}, layer {layers[other]})"
                )
    return bad


def test_the_table_names_every_package():
    layers = read_layers(ROOT / "docs" / "architecture.md")
    assert layers["brdf"] == 0 and layers["spectra"] == 1
    subpackages = {
        f"brdf.{p.name}" for p in (ROOT / "brdf").iterdir() if (p / "__init__.py").is_file()
    }
    assert subpackages <= set(layers), sorted(subpackages - set(layers))


def test_no_import_runs_up_a_layer():
    bad = violations(ROOT, read_layers(ROOT / "docs" / "architecture.md"))
    assert not bad, "imports against docs/architecture.md:\n" + "\n".join(bad)


def private_imports(root: Path, layers: dict[str, int], tops=TOPS) -> list[str]:
    """Every ``from x import _name`` (or import from a private module ``x._y``) between two
    packages; brdf's own bottom modules (``brdf._checks``, ``brdf._hdf5``) serve all of brdf."""
    bad = []
    for name, path in modules(root, tops).items():
        own = package_of(name, layers)
        is_pkg = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            other = package_of(mod, layers)
            if other is None or other == own or (other == "brdf" and own.startswith("brdf.")):
                continue
            inner = mod[len(other) :].split(".")[1:]
            names = [a.name for a in node.names]
            bad += [
                f"{path.relative_to(root)}:{node.lineno}: {n} from {mod}"
                for n in names
                if any(p.startswith("_") for p in inner)
                or (n.startswith("_") and not n.startswith("__"))
            ]
    return bad


def test_no_private_name_is_imported_across_packages():
    """What two packages share is public, with a docstring."""
    bad = private_imports(ROOT, read_layers(ROOT / "docs" / "architecture.md"))
    assert not bad, "private names across packages:\n" + "\n".join(bad)


# -- the test of the test: a synthetic tree ------------------------------------------------

TABLE = """| layer | packages |
|---|---|
| 2 | `brdf.high` |
| 1 | `brdf.low` |
| 0 | `brdf` |
"""


def _tree(tmp_path: Path, low_body: str) -> tuple[Path, dict[str, int]]:
    files = {
        "brdf/__init__.py": "",
        "brdf/errors.py": "class E(Exception):\n    pass\n",
        "brdf/low/__init__.py": "from ..errors import E\n",
        "brdf/low/core.py": low_body,
        "brdf/high/__init__.py": "from .. import low\nfrom ..low.core import f\n",
        "brdf/high/run.py": "import brdf.low.core\n",
    }
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    doc = tmp_path / "architecture.md"
    doc.write_text(TABLE)
    return tmp_path, read_layers(doc)


def test_a_tree_that_keeps_its_layers_passes(tmp_path):
    root, layers = _tree(tmp_path, "def f():\n    from ..errors import E\n    return E\n")
    assert violations(root, layers, ("brdf",)) == []


@pytest.mark.parametrize(
    "upward",
    [
        "def f():\n    from ..high import run\n    return run\n",  # inside a function
        "from brdf.high import run\n",
        "import brdf.high.run\n",
        "from .. import high\n",
        "from ..high.run import *\n",
    ],
)
def test_an_upward_import_fails(tmp_path, upward):
    root, layers = _tree(tmp_path, upward)
    bad = violations(root, layers, ("brdf",))
    assert len(bad) == 1 and "brdf/low/core.py" in bad[0] and "brdf.high" in bad[0], bad


def test_a_module_outside_the_table_fails(tmp_path):
    root, layers = _tree(tmp_path, "")
    (root / "extra").mkdir()
    (root / "extra" / "__init__.py").write_text("")
    bad = violations(root, layers, ("brdf", "extra"))
    assert len(bad) == 1 and "module extra is in no layer" in bad[0], bad


def test_a_private_name_across_packages_fails(tmp_path):
    root, layers = _tree(tmp_path, "def _f():\n    return 1\n")
    (root / "brdf" / "low" / "_impl.py").write_text("X = 1\n")
    assert private_imports(root, layers, ("brdf",)) == []
    (root / "brdf" / "high" / "run.py").write_text(
        "from ..low.core import _f\nfrom brdf.low._impl import X\nfrom ..errors import E\n"
    )
    bad = private_imports(root, layers, ("brdf",))
    assert len(bad) == 2 and "_f from brdf.low.core" in bad[0] and "brdf.low._impl" in bad[1]


def test_every_public_package_is_an_attribute_of_brdf():
    """``import brdf; brdf.materials`` loads it (PEP 562), for every public module of brdf/."""
    import brdf

    public = {
        p.stem if p.suffix == ".py" else p.name
        for p in (ROOT / "brdf").iterdir()
        if not p.name.startswith("_") and (p.suffix == ".py" or (p / "__init__.py").is_file())
    }
    assert set(brdf._SUBMODULES) == public
    assert brdf.materials.load is not None and "materials" in dir(brdf)
