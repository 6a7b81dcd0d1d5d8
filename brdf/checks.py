"""Input validation, public: the helpers :mod:`brdf` and its sibling :mod:`spectra` share.

Each helper raises a :mod:`brdf.errors` exception whose message names the
argument, shows (a summary of) the value received and says what was expected.
The implementation lives in ``brdf._checks`` (imported by brdf's own modules);
this module is the supported way in for other packages.

Examples
--------
>>> from brdf.checks import as_float_array
>>> as_float_array([1, 2], "albedo").dtype
dtype('float64')
"""

from __future__ import annotations

from ._checks import (
    as_directions,
    as_float_array,
    check_finite,
    check_in_range,
    check_nanometres,
    check_strictly_increasing,
    describe,
    did_you_mean,
)

__all__ = [
    "describe",
    "did_you_mean",
    "as_float_array",
    "as_directions",
    "check_finite",
    "check_nanometres",
    "check_in_range",
    "check_strictly_increasing",
]
