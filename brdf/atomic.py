"""Atomic file writes and file locks, public: the helpers :mod:`brdf` and its sibling
:mod:`spectra` share.

:func:`atomic_path` writes a temporary beside the target and renames it (a crash leaves
the old file or the new one, never half of one); :func:`file_lock` serialises the
processes that update one file in place.  The implementation lives in ``brdf._atomic``
(imported by brdf's own modules); this module is the supported way in for other
packages, as :mod:`brdf.checks` is for validation.
"""

from __future__ import annotations

from ._atomic import LOCK_TIMEOUT, atomic_path, file_lock, save_figure

__all__ = ["atomic_path", "file_lock", "save_figure", "LOCK_TIMEOUT"]
