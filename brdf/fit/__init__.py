"""Fitting analytic models to measured BRDFs, with the error reported against the run time.

Public entry points
-------------------
- :func:`fit` (``brdf.fit.fit(model_or_name, data, loss=..., **options)``):
  bounded least squares (:func:`scipy.optimize.least_squares`, ``trf``) with a
  change of variables, robust initialisation and standard errors; returns a
  :class:`FitResult` (``report()``, ``to_dict()``, ``save()``).
- :func:`compare`: fit several models to one dataset; error vs fit time vs
  evaluation time, the Pareto front as text, JSON and a PNG plot.
- :func:`load_result`: read a stored fit back.
- :data:`LOSSES`: ``wls``, ``l2``, ``cosine``, ``log``, ``cbrt``, ``relative``.

``brdf.fit.sample`` (Bayesian estimation with emcee) lives in the sub-package
:mod:`brdf.fit.bayes`, imported on first use.
"""

from __future__ import annotations

from .compare import Comparison, compare
from .data import FitData, as_fit_data
from .least_squares import fit, resolve_model
from .losses import LOSSES
from .result import FitResult, load_result

__all__ = ["fit", "compare", "Comparison", "FitResult", "load_result", "LOSSES", "FitData",
           "as_fit_data", "resolve_model", "sample"]


def __getattr__(name: str):
    """``brdf.fit.sample``: the Bayesian layer (:mod:`brdf.fit.bayes`), imported on first use."""
    if name == "sample":
        from .bayes import sample

        return sample
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
