"""numba's on-disk kernel cache made safe for several processes at once.

Why
---
numba keeps one index file (``<function>-<line>.pyXY.nbi``: key -> data file name) and
numbered data files (``.1.nbc``, ``.2.nbc`` ...) per function, and writes them without
any lock between processes: ``save`` reads the index, picks the first free number,
rewrites the index, then writes the data file.  Two processes compiling two
specialisations of one function at the same time can both pick ``.1.nbc``; when the
index of one and the data of the other land last, the index sends the first key to
the second's machine code.  The four closures of :func:`brdf.models.kernels.
_geometry_rows_kernel` (GGX / Beckmann x correlated / separable) share one qualified
name and so one index (8 keys with float32 and float64): a Beckmann-separable lobe
evaluated on >= 2^18 values returned exactly the GGX height-correlated values after
a pool of processes filled one cache (issue 26).  The upstream reports are open:
numba/numba#4807 (cache generated in parallel: segfaults), numba/numba#10128 (race
in the (GU)function cache; the maintainers' suggestion is a file lock) and
cta-observatory/ctapipe#2837 (segfaults of many parallel jobs sharing a cache).

What this module does (:class:`SafeFunctionCache`, used by :func:`njit`)
-----------------------------------------------------------------------
1. **A lock** (``fcntl.flock`` on ``.brdf-numba-cache.lock`` in the cache folder,
   opened with :func:`brdf._atomic.open_lock_file`): a save (index read-modify-write
   and data write) holds it exclusively, a load (index and data read) shared, so a
   reader never sees an index and a data file from two different writers and two
   writers never pick the same number.  Only the file I/O is under the lock, never a
   compilation; a save that cannot get it within :data:`LOCK_WAIT` seconds is
   skipped, a load goes on without it (the check below makes that safe): slower,
   never wrong.
2. **A check that the loaded specialisation is the one asked for**: each data file
   stores its own index key (signature, target, hashes of the bytecode, of the
   closure's cell values and of the code object's constants) beside the machine
   code (and the stamp of the source file the writer ran); a load whose stored key
   differs from the requested one, or whose rebuilt signature differs, is a miss
   (numba compiles and overwrites the entry).  This holds even against writers that
   do not take the lock (another toolkit version, a file copied in by hand).
3. **Files of their own**: the names carry a ``.brdf1`` tag, so stock numba (an
   older toolkit on the same tree) never reads these files nor we its.

The texel pool additionally compiles once under :func:`brdf._jit.compiling_alone`
(its first worker compiles, the others then load), which saves compile time; the
correctness comes from 1 and 2.

This module imports numba; :mod:`brdf._jit` does not and imports it lazily.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import types
from collections.abc import Iterator

from numba.core import config
from numba.core.caching import CompileResultCacheImpl, FunctionCache

from ._atomic import flock_wait, open_lock_file

__all__ = ["SafeFunctionCache", "LOCK_NAME", "LOCK_WAIT", "TAG"]

#: the lock file in each cache folder
LOCK_NAME = ".brdf-numba-cache.lock"
#: seconds a load or save waits for another process's cache I/O before going without
LOCK_WAIT = 60.0
#: tag in the cache file names (bumped when the stored layout changes)
TAG = "brdf1"
_MAGIC = "brdf-kernel-cache/1"


def _log(msg: str, *args) -> None:
    """A line on stdout under ``NUMBA_DEBUG_CACHE=1``, as numba's own cache does."""
    if config.DEBUG_CACHE:
        print(msg % args)


def _const_digest(value, h) -> None:
    """Feed a code object's constants into ``h`` in a process-independent order (a
    frozenset's iteration order depends on the string hash seed)."""
    if isinstance(value, types.CodeType):
        h.update(value.co_code)
        h.update(repr(value.co_names).encode())
        for c in value.co_consts:
            _const_digest(c, h)
    elif isinstance(value, frozenset):
        h.update(repr(sorted(repr(v) for v in value)).encode())
    elif isinstance(value, tuple):
        h.update(b"(")
        for v in value:
            _const_digest(v, h)
        h.update(b")")
    else:
        h.update(repr(value).encode())


class _TaggedImpl(CompileResultCacheImpl):
    """numba's compile-result cache, with file names of its own (:data:`TAG`)."""

    def get_filename_base(self, fullname, abiflags):
        return f"{super().get_filename_base(fullname, abiflags)}.{TAG}"


@contextlib.contextmanager
def _cache_lock(folder: str, shared: bool) -> Iterator[bool]:
    """Hold the folder's cache lock (shared or exclusive); yields whether it is held."""
    try:
        fd = open_lock_file(os.path.join(folder, LOCK_NAME))
    except (OSError, ValueError) as exc:  # no folder yet, a read-only one, a planted link
        _log("[cache] no lock in %r: %s", folder, exc)
        yield False
        return
    try:
        yield flock_wait(fd, LOCK_WAIT, shared=shared)
    finally:
        os.close(fd)  # releases the flock


class SafeFunctionCache(FunctionCache):
    """numba's :class:`~numba.core.caching.FunctionCache` with an inter-process lock
    around its file I/O and a stored key checked on every load (module docstring)."""

    _impl_class = _TaggedImpl

    def __init__(self, py_func):
        super().__init__(py_func)
        self._stamp = self._impl.locator.get_source_stamp()  # the source this process runs

    def _index_key(self, sig, codegen):
        """numba's key (signature, target, bytecode and closure-cell hashes) plus a
        hash of the code object's constants and names (an edited literal changes no
        bytecode) and the stamp (mtime, size) of the source file this process imported:
        a process still running an older source (whose inlined callees may differ
        while the function's own bytecode does not) never hands its code to a newer one."""
        h = hashlib.sha256()
        _const_digest(self._py_func.__code__, h)
        return (*super()._index_key(sig, codegen), h.hexdigest(), self._stamp)

    def load_overload(self, sig, target_context):
        target_context.refresh()
        if not self._enabled:
            return None
        key = self._index_key(sig, target_context.codegen())
        with _cache_lock(self._cache_path, shared=True):  # without it: the key check holds
            try:
                stored = self._cache_file.load(key)
            except Exception as exc:  # noqa: BLE001 - a corrupt or foreign file is a miss
                _log("[cache] unreadable entry for %r: %s", self._name, exc)
                return None
        if not (
            isinstance(stored, tuple)
            and len(stored) == 3
            and stored[0] == _MAGIC
            and stored[1] == key
        ):
            if stored is not None:
                _log("[cache] entry of another specialisation for %r: ignored", self._name)
            return None
        cres = self._impl.rebuild(target_context, stored[2])
        if tuple(cres.signature.args) != tuple(sig):
            _log("[cache] rebuilt signature differs for %r: ignored", self._name)
            return None
        return cres

    def save_overload(self, sig, data):
        if not self._enabled or not self._impl.check_cachable(data):
            return
        self._impl.locator.ensure_cache_path()
        key = self._index_key(sig, data.codegen)
        payload = (_MAGIC, key, self._impl.reduce(data))
        with _cache_lock(self._cache_path, shared=False) as held:
            if held:
                self._cache_file.save(key, payload)
