"""Compiled kernels, public: the ``njit`` that :mod:`brdf` and its sibling :mod:`spectra`
compile with.

:func:`njit` is numba's decorator with the toolkit's on-disk cache, which is safe when
several processes share one install (an inter-process lock around the cache's reads and
writes, and a check that a loaded entry is the specialisation asked for: see
``brdf._kernel_cache`` and docs/numerics.md). The implementation lives in ``brdf._jit``
(imported by brdf's own modules); this module is the supported way in for other
packages, as :mod:`brdf.atomic` is for atomic writes.
"""

from __future__ import annotations

from ._jit import njit

__all__ = ["njit"]
