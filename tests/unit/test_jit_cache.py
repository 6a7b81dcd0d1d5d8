"""numba kernels are cached on disk: every @njit says cache=True (through brdf._jit.njit:
the concurrent-safe cache), a new process loads them instead of compiling, a cache entry of
another specialisation is never run, and a read-only install still finds a cache folder."""

from __future__ import annotations

import importlib
import json
import os
import pkgutil
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numba
import pytest
from numba.core.caching import NullCache

import brdf
import spectra
from brdf._jit import compiling_alone, fallback_cache_dir
from brdf._kernel_cache import SafeFunctionCache

ROOT = Path(__file__).resolve().parents[2]


def _dispatchers():
    for pkg in (brdf, spectra):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if info.name.endswith("__main__"):
                continue
            module = importlib.import_module(info.name)
            for name, obj in vars(module).items():
                if (isinstance(obj, numba.core.dispatcher.Dispatcher)
                        and obj.py_func.__module__ == module.__name__):
                    yield f"{module.__name__}.{name}", obj


@pytest.mark.slow  # imports every module of brdf and spectra (4-6 s)
def test_every_kernel_is_cached_on_disk():
    found = dict(_dispatchers())
    assert "brdf.models.kernels.mf_spectral" in found and "spectra._matmul._kernel" in found
    uncached = [name for name, d in found.items() if isinstance(d._cache, NullCache)]
    assert uncached == [], f"@njit without cache=True: {uncached}"
    unsafe = [name for name, d in found.items() if not isinstance(d._cache, SafeFunctionCache)]
    assert unsafe == [], f"numba's njit instead of brdf._jit.njit: {unsafe}"


def _yes(path: Path) -> bool:
    return True


def _no(path: Path) -> bool:
    return False


def test_fallback_only_where_numba_has_no_writable_folder(tmp_path):
    pkg = tmp_path / "brdf"
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    assert fallback_cache_dir(pkg, env, _yes) is None  # beside the source
    only_user = lambda p: p == tmp_path / "cache" / "numba"  # noqa: E731
    assert fallback_cache_dir(pkg, env, only_user) is None  # numba's user folder
    path = fallback_cache_dir(pkg, env, _no)  # read-only install, read-only home
    assert path is not None and "brdf-toolkit-numba" in path
    assert fallback_cache_dir(pkg, {**env, "NUMBA_CACHE_DIR": "/x"}, _no) is None  # user's


def test_writable_check_follows_missing_folders_up(tmp_path):
    from brdf._jit import _writable

    assert _writable(tmp_path / "a" / "b" / "__pycache__")  # created on demand by numba
    (tmp_path / "file").write_text("")
    assert not _writable(tmp_path / "file" / "__pycache__")  # a file is no folder


_PROBE = """
import json, numpy as np
from brdf.models import create, kernels
m = create("ggx", alpha=0.3, eta=[0.2, 1.1], k=[3.9, 2.6])
wi = np.array([[0.0, 0.0, 1.0]] * 4); wo = np.array([[0.6, 0.0, 0.8]] * 4)
m.eval(wi, wo, np.array([450.0, 650.0]))
d = kernels.mf_spectral_serial
print(json.dumps([sum(d.stats.cache_hits.values()), sum(d.stats.cache_misses.values())]))
"""


@pytest.mark.slow
def test_a_new_process_loads_the_kernels_instead_of_compiling(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}

    def run():
        out = subprocess.run([sys.executable, "-c", _PROBE], cwd=ROOT, env=env, check=True,
                             capture_output=True, text=True).stdout
        return json.loads(out.strip().splitlines()[-1])

    assert run() == [0, 1]  # first ever run: compiled, and written to the cache
    assert any((tmp_path / "numba").rglob("*.nbi"))
    assert run() == [1, 0]  # a new process: loaded from disk, nothing compiled


def test_stale_kernels_dropped_when_a_kernel_source_changes(tmp_path):
    """numba checks a cached kernel against its own file only: a change in a module it
    calls (or inlines) must drop the cache, a change elsewhere must not."""
    import os

    from brdf._jit import drop_stale_kernels

    pkg = tmp_path / "brdf"
    (pkg / "__pycache__").mkdir(parents=True)
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    callee = pkg / "sub" / "callee.py"
    callee.write_text("from numba import njit\n@njit(cache=True)\ndef f(x):\n    return x\n")
    (pkg / "plain.py").write_text("X = 1\n")

    def cached():
        for d in ("__pycache__", "sub/__pycache__"):
            (pkg / d / "k.caller-1.py311.nbi").write_bytes(b"index")
            (pkg / d / "k.caller-1.py311.1.nbc").write_bytes(b"code")

    cached()
    assert drop_stale_kernels(pkg) == 4  # no stamp yet: whatever is cached is unknown
    cached()
    assert drop_stale_kernels(pkg) == 0  # nothing changed
    (pkg / "plain.py").write_text("X = 2  # not a kernel source\n")
    assert drop_stale_kernels(pkg) == 0
    callee.write_text(callee.read_text() + "# edited\n")
    st = callee.stat()
    os.utime(callee, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert drop_stale_kernels(pkg) == 4
    assert not list(pkg.rglob("*.nb[ic]"))


_TOY = """
from {module} import njit
def make(k):
    @njit(cache=True)
    def scale(x):
        return x * k
    return scale
double, triple = make(2.0), make(3.0)  # two closures: one index file, two entries
"""


def _toy_run(folder: Path, env: dict) -> list[float]:
    code = "import toy; print(toy.double(1.0), toy.triple(1.0))"
    out = subprocess.run([sys.executable, "-c", code], cwd=folder, env=env, check=True,
                         capture_output=True, text=True).stdout
    return [float(v) for v in out.split()]


@pytest.mark.parametrize("module, after", [("numba", [3.0, 2.0]), ("brdf._jit", [2.0, 3.0])])
def test_an_entry_of_another_specialisation_is_refused(tmp_path, module, after):
    """The state numba's unlocked cache writers leave (numba/numba#4807, #10128): the index
    sends one closure's key to the other's data file.  Stock numba runs the wrong code
    (the first case shows the mix-up is real); brdf._jit.njit sees the stored key differ
    and recompiles.  The full kernels: tests/regression/test_kernel_cache_race.py."""
    from tests.regression.test_kernel_cache_race import _mix_up

    (tmp_path / "toy.py").write_text(textwrap.dedent(_TOY.format(module=module)))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), str(ROOT)])}
    assert _toy_run(tmp_path, env) == [2.0, 3.0]  # compiled, saved
    assert _mix_up(tmp_path / "numba") == 2
    assert _toy_run(tmp_path, env) == after


def test_the_first_process_compiles_alone_the_others_wait(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    events = []
    inside = threading.Event()

    def first():
        with compiling_alone() as alone:
            events.append(("first", alone))
            inside.set()
            time.sleep(0.4)
            events.append(("first done", alone))

    t = threading.Thread(target=first)
    t.start()
    inside.wait(10)
    with compiling_alone() as alone:  # a second open file: flock sees another holder
        events.append(("second", alone))
    t.join()
    assert events == [("first", True), ("first done", True), ("second", False)]
    assert (tmp_path / "numba" / ".brdf-compile.lock").is_file()


def test_a_planted_compile_lock_link_is_not_followed(tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    (tmp_path / "numba").mkdir()
    (tmp_path / "numba" / ".brdf-compile.lock").symlink_to(tmp_path / "victim")
    with compiling_alone() as alone:  # runs the block anyway, without the lock
        assert alone is False
    assert not (tmp_path / "victim").exists()
