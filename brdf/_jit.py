"""Where numba keeps the compiled kernels on disk, so a new process does not recompile them.

Every ``@njit`` of :mod:`brdf` and :mod:`spectra` passes ``cache=True``
(``tests/unit/test_jit_cache.py`` checks each one).  numba then writes the
machine code beside the source (``__pycache__``) or, when the package folder is
read-only, under the user's cache folder (``~/.cache/numba``).  Where neither is
writable (a read-only install in CI with a read-only home) numba would refuse to
import the kernels at all (``RuntimeError: cannot cache function``), so
:func:`configure_cache` points ``NUMBA_CACHE_DIR`` at a folder in the temporary
directory instead.  A ``NUMBA_CACHE_DIR`` set by the user is always kept.

numba checks a cached kernel against its own source file only: a kernel that calls
or inlines a kernel of another module (``brdf.fit.compiled`` inlines ``brdf.fit._lm``)
keeps running the old callee after that module changes.  Where the cache lies beside
the source (a working tree), :func:`drop_stale_kernels` therefore removes every cached
kernel of the package when any source file that defines kernels changed since the cache
was written (their sizes and modification times: one ``stat`` a file at import).

Several processes share one cache (a process pool, dask workers, a test run beside a
CLI run, several users of one install), and numba's own cache is not safe for that: two
processes saving specialisations of one function at once can leave its index pointing
one specialisation at another's machine code (numba/numba#4807, numba/numba#10128,
cta-observatory/ctapipe#2837; issue 26 saw a Beckmann lobe return GGX values).  Every
kernel is therefore made with :func:`njit`, numba's ``njit`` with
:class:`brdf._kernel_cache.SafeFunctionCache`: an inter-process file lock around the
cache's loads and saves, and a check on every load that the stored entry is the
specialisation asked for (its own key is stored with it), so a mixed-up entry is
recompiled, never run.  A per-version folder would not help (the processes racing are
of one version), nor would warming once (a new dtype or size compiles later, in any
process).  :func:`compiling_alone` lets the first of a pool's workers compile while the
others wait, then load (saves compile time; the safety is the cache's).

This module does not import numba (``brdf --version`` stays instant).
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path

__all__ = [
    "configure_cache",
    "fallback_cache_dir",
    "drop_stale_kernels",
    "njit",
    "cache_folder",
    "compiling_alone",
]

_PACKAGE_DIR = Path(__file__).resolve().parent
_STAMP = "numba-sources.stamp"


def _writable(path: Path) -> bool:
    """Whether ``path`` (or, when it does not exist yet, its nearest existing parent) is
    a writable folder."""
    p = path
    while not p.exists():
        if p.parent == p:
            return False
        p = p.parent
    return p.is_dir() and os.access(p, os.W_OK | os.X_OK)


def _numba_user_cache(environ: Mapping[str, str]) -> Path:
    """numba's user-wide cache folder (``appdirs.user_cache_dir('numba')`` on Linux/macOS)."""
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / "numba"
    base = environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "numba"


def fallback_cache_dir(
    package_dir: Path = _PACKAGE_DIR,
    environ: Mapping[str, str] = os.environ,
    writable: Callable[[Path], bool] = _writable,
) -> str | None:
    """The ``NUMBA_CACHE_DIR`` to set, or ``None`` when numba's own choice works.

    ``None`` when the user set ``NUMBA_CACHE_DIR``, when ``package_dir/__pycache__``
    is writable (numba caches beside the source) or when numba's user cache folder
    is; otherwise ``<tempdir>/brdf-toolkit-numba-<uid>``.
    """
    if environ.get("NUMBA_CACHE_DIR"):
        return None
    if writable(package_dir / "__pycache__") or writable(_numba_user_cache(environ)):
        return None
    import tempfile

    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return os.path.join(tempfile.gettempdir(), f"brdf-toolkit-numba-{uid}")


def _stats(roots: list[Path]) -> dict[str, str]:
    """``{path: "size mtime_ns"}`` of every source file under ``roots``."""
    out = {}
    for root in roots:
        for py in root.rglob("*.py"):
            try:
                st = py.stat()
            except OSError:
                continue
            out[str(py.relative_to(root.parent))] = f"{st.st_size} {st.st_mtime_ns}"
    return out


def _read_stamp(stamp: Path) -> dict[str, tuple[str, bool]]:
    try:
        lines = stamp.read_text().splitlines()
    except OSError:
        return {}
    out = {}
    for line in lines:
        parts = line.rsplit(" ", 3)
        if len(parts) == 4:
            out[parts[0]] = (f"{parts[1]} {parts[2]}", parts[3] == "1")
    return out


def drop_stale_kernels(package_dir: Path = _PACKAGE_DIR) -> int:
    """Remove the cached kernels beside the sources of ``brdf`` and ``spectra`` when a
    kernel-defining source changed since they were written; returns how many files.

    Only changed files are read (to learn whether they define kernels); an unchanged
    tree costs one ``stat`` a file.  Does nothing where the package's ``__pycache__`` is
    not writable (an installed package: an upgrade rewrites every file, so numba's own
    check holds there).
    """
    cache = package_dir / "__pycache__"
    if not _writable(cache):
        return 0
    roots = [r for r in (package_dir, package_dir.parent / "spectra") if r.is_dir()]
    stamp = cache / _STAMP
    old, now = _read_stamp(stamp), _stats(roots)
    if old and all(old.get(k, ("",))[0] == v for k, v in now.items()) and old.keys() == now.keys():
        return 0
    flags, stale = {}, not old  # no stamp: whatever is cached is of unknown sources
    for name, st in now.items():
        if name in old and old[name][0] == st:
            flags[name] = old[name][1]
            continue
        try:
            flags[name] = b"njit" in (package_dir.parent / name).read_bytes()
        except OSError:
            flags[name] = False
        stale |= flags[name] or (name in old and old[name][1])
    stale |= any(old[name][1] for name in old.keys() - now.keys())
    dropped = 0
    if stale:
        for root in roots:
            for f in [*root.rglob("__pycache__/*.nbi"), *root.rglob("__pycache__/*.nbc")]:
                try:
                    f.unlink()
                    dropped += 1
                except OSError:
                    continue
    try:
        cache.mkdir(exist_ok=True)
        tmp = cache / f"{_STAMP}.{os.getpid()}"
        tmp.write_text("".join(f"{k} {v} {int(flags[k])}\n" for k, v in sorted(now.items())))
        os.replace(tmp, stamp)
    except OSError:
        pass
    return dropped


def configure_cache() -> str | None:
    """Set ``NUMBA_CACHE_DIR`` (and numba's config when numba is already imported) to
    :func:`fallback_cache_dir` when there is one; returns it.  Where the cache lies
    beside the source, drop its kernels if they are stale (:func:`drop_stale_kernels`)."""
    path = fallback_cache_dir()
    if path is None:
        if not os.environ.get("NUMBA_CACHE_DIR"):
            drop_stale_kernels()
        return None
    os.environ["NUMBA_CACHE_DIR"] = path
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None:  # numba read the environment already
        numba_config.CACHE_DIR = path
    return path


def njit(*args, **kwargs):
    """numba's ``njit`` whose ``cache=True`` is the concurrent-safe cache
    (:class:`brdf._kernel_cache.SafeFunctionCache`); the same arguments, used the same
    ways (``@njit``, ``@njit(cache=True, ...)``).

    Examples
    --------
    >>> from brdf._jit import njit
    >>> @njit  # a kernel in a module file takes cache=True; a doctest has no file to cache for
    ... def twice(x):
    ...     return 2 * x
    >>> twice(3)
    6
    """
    import numba

    from ._kernel_cache import SafeFunctionCache

    if len(args) == 1 and callable(args[0]) and not kwargs:
        return njit()(args[0])
    cache = bool(kwargs.pop("cache", False))

    def decorate(fn):
        disp = numba.njit(*args, **kwargs)(fn)
        if cache:
            disp._cache = SafeFunctionCache(disp.py_func)  # what enable_caching() sets
        return disp

    return decorate


def cache_folder(environ: Mapping[str, str] = os.environ) -> Path:
    """The folder that holds (the root of) the toolkit's cached kernels:
    ``NUMBA_CACHE_DIR``, else ``brdf/__pycache__`` when writable, else numba's user
    cache folder (see :func:`fallback_cache_dir`)."""
    if environ.get("NUMBA_CACHE_DIR"):
        return Path(environ["NUMBA_CACHE_DIR"])
    if _writable(_PACKAGE_DIR / "__pycache__"):
        return _PACKAGE_DIR / "__pycache__"
    return _numba_user_cache(environ)


@contextlib.contextmanager
def compiling_alone(wait: float = 600.0) -> Iterator[bool]:
    """Run the block (which compiles or loads kernels) in the first process to come,
    while later ones wait for it to finish; then they run it together (their kernels
    load from the cache the first one filled).  Yields whether this process went first.

    An exclusive, then shared ``flock`` on ``.brdf-compile.lock`` in
    :func:`cache_folder`; without a usable lock (read-only folder, a planted link,
    ``wait`` seconds passed) the block runs anyway: the lock saves compile time, the
    cache's own checks keep the kernels right.
    """
    from ._atomic import flock_wait, open_lock_file

    folder = cache_folder()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = open_lock_file(folder / ".brdf-compile.lock")
    except (OSError, ValueError):
        yield False
        return
    try:
        first = flock_wait(fd, 0.0)  # nobody compiling: this process compiles
        if not first and flock_wait(fd, wait, shared=True):  # wait for the one that is
            import fcntl

            fcntl.flock(fd, fcntl.LOCK_UN)
        yield first
    finally:
        os.close(fd)
