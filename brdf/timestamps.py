"""The one timestamp of provenance records: ``created`` of every file the toolkit writes."""

from __future__ import annotations

import datetime as _dt

__all__ = ["utc_now"]


def utc_now() -> str:
    """The current UTC time, ISO 8601 to the second: ``'2026-12-17T10:12:46+00:00'``.

    Examples
    --------
    >>> import datetime
    >>> datetime.datetime.fromisoformat(utc_now()).utcoffset()
    datetime.timedelta(0)
    """
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat()
