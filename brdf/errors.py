"""The toolkit's error and warning classes.

Every user-facing error derives from :class:`BRDFError` *and* from the built-in
exception that fits, so ``except ValueError`` keeps working for callers that do
not know this package.  Messages name the argument, the value received and what
was expected (``../shared/CONVENTIONS.md``).
"""

from __future__ import annotations

__all__ = [
    "BRDFError",
    "BRDFValueError",
    "BRDFTypeError",
    "BRDFKeyError",
    "BRDFFileNotFoundError",
    "BRDFFormatError",
    "BRDFFileLockedError",
    "BRDFWarning",
    "BRDFDomainWarning",
]


class BRDFError(Exception):
    """Base class of every error the toolkit raises on purpose."""


class BRDFValueError(BRDFError, ValueError):
    """An argument has the right type but an invalid value."""


class BRDFTypeError(BRDFError, TypeError):
    """An argument has the wrong type."""


class BRDFKeyError(BRDFError, KeyError):
    """An unknown name (axis, model, parameter, light)."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable
        return str(self.args[0]) if self.args else ""


class BRDFFileNotFoundError(BRDFError, FileNotFoundError):
    """A file the user named does not exist."""


class BRDFFormatError(BRDFError, ValueError):
    """A file exists but is not in the expected format or schema version."""


class BRDFFileLockedError(BRDFError, TimeoutError):
    """Another process holds the lock of a file this one must update."""


class BRDFWarning(UserWarning):
    """Something worked but the user should know (e.g. a zero-energy light)."""


class BRDFDomainWarning(BRDFWarning):
    """Values asked outside the domain a material knows (e.g. wavelengths beyond its
    stored bands): the answer is the held end value, an extrapolation."""
