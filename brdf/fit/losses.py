"""Residuals of the fit losses and the metrics every result reports.

Each loss is a residual vector ``r(f, data)`` whose sum of squares the
optimiser minimises (``f`` the model's f_r, ``y`` the data, ``c = cos θi``):

===========  ==============================================  ==============================
name         residual                                        use
===========  ==============================================  ==============================
``wls``      ``(f - y) / sigma``                             weighted least squares with the
                                                             samples' uncertainties (chi^2);
                                                             the default when sigma is given
``l2``       ``f - y``                                       plain least squares
``cosine``   ``(f - y) c``                                   cosine-weighted L2: the error of
                                                             the reflected radiance per unit
                                                             irradiance (default without sigma)
``log``      ``ln(1 + f c) - ln(1 + y c)``                   compressed metric for HDR data
                                                             (Löw et al. 2012)
``cbrt``     ``(f c)^(1/3) - (y c)^(1/3)``                   cube-root metric (Ngan et al. 2005
                                                             compress with the cube root)
``relative`` ``(f - y) / max(|y|, floor)``                   relative error;
                                                             ``floor = 1e-9 max|y|`` by default
===========  ==============================================  ==============================

Measured values can be slightly negative (noise): the log loss clamps its
argument at ``-1 + 1e-12`` (never reached by physical data), the cube root is odd.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from ..errors import BRDFValueError

if TYPE_CHECKING:  # for the annotations only: brdf fit --help imports this module
    from .data import FitData

__all__ = ["LOSSES", "default_loss", "check_loss", "residuals", "metrics", "relative_floor"]

LOSSES = ("wls", "l2", "cosine", "log", "cbrt", "relative")


def default_loss(data: FitData) -> str:
    """``"wls"`` when the data carry uncertainties, else ``"cosine"``."""
    return "wls" if data.sigma is not None else "cosine"


def check_loss(loss: str | None, data: FitData) -> str:
    """Validate a loss name against the data (``wls`` needs sigma).

    Raises
    ------
    BRDFValueError
        Unknown loss name, ``wls`` on data without sigma, ``relative`` on all-zero data.
    """
    if loss is None:
        return default_loss(data)
    if loss not in LOSSES:
        raise BRDFValueError(f"loss must be one of {LOSSES}; got {loss!r}")
    if loss == "wls" and data.sigma is None:
        raise BRDFValueError(
            "loss='wls' needs the samples' uncertainties but data sigma is None; "
            "use loss='l2' or 'cosine', or give sigma"
        )
    if loss == "relative" and not np.any(data.values[data.mask] != 0):
        raise BRDFValueError(
            "loss='relative' divides by the data and every value is 0; use another loss"
        )
    return loss


def _log1p_safe(x: np.ndarray) -> np.ndarray:
    return np.log1p(np.maximum(x, -1.0 + 1e-12))


def relative_floor(data: FitData) -> float:
    """The smallest |y| a relative residual divides by: 1e-9 of the largest unmasked |y|
    (at least 1e-300), so a zero measurement neither divides by zero nor dominates."""
    ymax = float(np.max(np.abs(data.values[data.mask]))) if data.mask.any() else 0.0
    return max(1e-9 * ymax, 1e-300)


def residual_function(loss: str, data: FitData) -> Callable[[np.ndarray], np.ndarray]:
    """A function ``f (like data.values) -> r (flat, masked entries removed)``.

    Everything that depends only on the data (weights, transformed targets) is
    computed once here, not at every evaluation.
    """
    y, m = data.values, data.mask
    c = data.cos_i
    if loss == "wls":
        w = 1.0 / data.sigma
        return lambda f: ((f - y) * w)[m]
    if loss == "l2":
        return lambda f: (f - y)[m]
    if loss == "cosine":
        return lambda f: ((f - y) * c)[m]
    if loss == "log":
        ty = _log1p_safe(y * c)
        return lambda f: (_log1p_safe(f * c) - ty)[m]
    if loss == "cbrt":
        ty = np.cbrt(y * c)
        return lambda f: (np.cbrt(f * c) - ty)[m]
    if loss == "relative":
        w = 1.0 / np.maximum(np.abs(y), relative_floor(data))
        return lambda f: ((f - y) * w)[m]
    raise BRDFValueError(f"loss must be one of {LOSSES}; got {loss!r}")


def residuals(loss: str, f: np.ndarray, data: FitData) -> np.ndarray:
    """Residual vector of ``loss`` for model values ``f`` (flat, masked entries removed)."""
    return residual_function(loss, data)(f)


def metrics(f: np.ndarray, data: FitData) -> dict[str, float]:
    """Every error metric of model values ``f`` against the data.

    Returns
    -------
    dict
        ``rmse`` (sr^-1), ``max_abs_error`` (sr^-1), ``rmse_cosine``, ``rms_log``,
        ``rms_cbrt`` (the loss residuals' root mean square), ``rel_error_mean``,
        ``rel_error_median``, ``rel_error_rms`` (|f - y| / |y| over entries with
        ``|y| > 1e-9 max|y|``), and with sigma ``chi2``, ``chi2_per_value``.
    """
    m = data.mask
    n = max(int(m.sum()), 1)
    out: dict[str, float] = {}
    d = (f - data.values)[m]
    out["rmse"] = float(np.sqrt(np.sum(d * d) / n))
    out["max_abs_error"] = float(np.max(np.abs(d))) if d.size else 0.0
    for name, key in (("cosine", "rmse_cosine"), ("log", "rms_log"), ("cbrt", "rms_cbrt")):
        r = residuals(name, f, data)
        out[key] = float(np.sqrt(np.sum(r * r) / n))
    y = np.abs(data.values[m])
    keep = y > relative_floor(data)
    rel = np.abs(d[keep]) / y[keep] if keep.any() else np.zeros(1)
    out["rel_error_mean"] = float(np.mean(rel))
    out["rel_error_median"] = float(np.median(rel))
    out["rel_error_rms"] = float(np.sqrt(np.mean(rel * rel)))
    if data.sigma is not None:
        r = residuals("wls", f, data)
        out["chi2"] = float(np.sum(r * r))
        out["chi2_per_value"] = out["chi2"] / n
    return out
