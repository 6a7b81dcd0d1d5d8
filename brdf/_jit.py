"""Where numba keeps the compiled kernels on disk, so a new process does not recompile them.

Every ``@njit`` of :mod:`brdf` and :mod:`spectra` passes ``cache=True``
(``tests/unit/test_jit_cache.py`` checks each one).  numba then writes the
machine code beside the source (``__pycache__``) or, when the package folder is
read-only, under the user's cache folder (``~/.cache/numba``).  Where neither is
writable (a read-only install in CI with a read-only home) numba would refuse to
import the kernels at all (``RuntimeError: cannot cache function``), so
:func:`configure_cache` points ``NUMBA_CACHE_DIR`` at a folder in the temporary
directory instead.  A ``NUMBA_CACHE_DIR`` set by the user is always kept.

This module does not import numba (``brdf --version`` stays instant).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

__all__ = ["configure_cache", "fallback_cache_dir"]

_PACKAGE_DIR = Path(__file__).resolve().parent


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


def configure_cache() -> str | None:
    """Set ``NUMBA_CACHE_DIR`` (and numba's config when numba is already imported) to
    :func:`fallback_cache_dir` when there is one; returns it."""
    path = fallback_cache_dir()
    if path is None:
        return None
    os.environ["NUMBA_CACHE_DIR"] = path
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None:  # numba read the environment already
        numba_config.CACHE_DIR = path
    return path
