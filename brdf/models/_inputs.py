"""Validation of the inputs of ``Model.eval``: directions, wavelengths, ``out``."""

from __future__ import annotations

import numpy as np

from .._checks import (
    as_directions,
    as_float_array,
    check_in_range,
    check_nanometres,
    fast_directions,
)
from ..errors import BRDFTypeError, BRDFValueError

__all__ = ["prepare", "prepare_unchecked", "wavelengths", "out_buffer"]


def prepare(wi, wo, dtype):
    """Validated, broadcast (N, 3) C-contiguous directions, their lead shape and dtype."""
    if dtype is None:
        both32 = all(isinstance(a, np.ndarray) and a.dtype == np.float32 for a in (wi, wo))
        dtype = np.float32 if both32 else np.float64
    dtype = np.dtype(dtype)
    if dtype not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise BRDFTypeError(f"dtype must be float32 or float64; got {dtype}")
    wi = as_directions(wi, "wi", dtype=dtype)
    wo = as_directions(wo, "wo", dtype=dtype)
    try:
        wi, wo = np.broadcast_arrays(wi, wo)
    except ValueError as exc:
        raise BRDFValueError(
            f"wi and wo must broadcast together; got shapes {wi.shape} and {wo.shape}"
        ) from exc
    lead = wi.shape[:-1]
    wi = np.ascontiguousarray(wi.reshape(-1, 3))
    wo = np.ascontiguousarray(wo.reshape(-1, 3))
    return wi, wo, lead, dtype


def prepare_unchecked(wi, wo, dtype):
    """:func:`prepare`, but large same-shape C-contiguous arrays of the working dtype are
    passed on with their unit-length check left to the caller's kernel (which computes
    |w|² anyway and counts the rows that fail :func:`brdf._checks._all_unit`'s test;
    on a count > 0 the caller runs :func:`brdf._checks.as_directions` for the message).
    Saves one pass over the directions.  Returns (wi, wo, lead, dtype, unchecked)."""
    dt = np.dtype(dtype) if dtype is not None else (
        np.dtype(np.float32) if all(isinstance(a, np.ndarray) and a.dtype == np.float32
                                    for a in (wi, wo)) else np.dtype(np.float64))
    if (dt in (np.dtype(np.float32), np.dtype(np.float64)) and fast_directions(wi, dt)
            and fast_directions(wo, dt) and wi.shape == wo.shape):
        return wi.reshape(-1, 3), wo.reshape(-1, 3), wi.shape[:-1], dt, True
    return (*prepare(wi, wo, dtype), False)


def check_directions(wi, wo, dtype) -> None:
    """Raise the error of :func:`prepare` for non-unit (or non-finite) directions."""
    as_directions(wi, "wi", dtype=dtype)
    as_directions(wo, "wo", dtype=dtype)


def out_buffer(out, shape, flat_shape, dt) -> np.ndarray:
    """Check a user ``out`` array; return its (N,) or (N, L) view."""
    if not isinstance(out, np.ndarray) or out.shape != shape or out.dtype != dt or not (
            out.flags.c_contiguous and out.flags.writeable):
        got = (f"shape {out.shape}, dtype {out.dtype}" if isinstance(out, np.ndarray)
               else type(out).__name__)
        raise BRDFValueError(
            f"out must be a writeable C-contiguous array of shape {shape} and dtype {dt}; "
            f"got {got}"
        )
    return out.reshape(flat_shape)


def wavelengths(wavelength, name="wavelength") -> np.ndarray:
    wl = np.atleast_1d(as_float_array(wavelength, name))
    if wl.ndim != 1:
        raise BRDFValueError(f"{name} must be 1-D (nm, shape (L,)); got shape {wl.shape}")
    check_in_range(wl, name, 0.0, None, lo_open=True)
    check_nanometres(wl, name)
    return wl
