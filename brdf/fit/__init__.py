"""Fitting analytic models to measured BRDFs, with the error reported against the run time.

Public entry points
-------------------
- :func:`fit` (``brdf.fit.fit(model_or_name, data, loss=..., **options)``):
  bounded least squares with a change of variables, robust initialisation and
  standard errors: by default (``solver="auto"``) the compiled Levenberg-Marquardt
  solver of :mod:`brdf.fit.compiled` for Lambert, GGX, Beckmann and Lambert + one of
  them, :func:`scipy.optimize.least_squares` (``trf``) for the other models, options
  and where the compiled run ends on a bound or its budget; returns a
  :class:`FitResult` (``report()``, ``to_dict()``, ``save()``).
- :func:`compare` (module :mod:`brdf.fit.comparison`): fit several models to one
  dataset; error vs fit time vs evaluation time, the Pareto front as text, JSON
  and a PNG plot.
- :func:`load_result`: read a stored fit back.
- :data:`LOSSES`: ``wls``, ``l2``, ``cosine``, ``log``, ``cbrt``, ``relative``.
- :func:`sample`: Bayesian estimation with emcee.

Every name is imported on first use (PEP 562), so ``import brdf.fit.losses``
(the CLI's option list) does not import scipy, numba or emcee.  The layers are
sub-packages: :mod:`brdf.fit.bayes` (``sample``, Bayesian estimation with emcee)
and :mod:`brdf.fit.texels` (per-texel fitting at scale).
"""

from __future__ import annotations

from importlib import import_module

# public name -> the module that defines it
_WHERE = {
    "fit": "least_squares",
    "resolve_model": "least_squares",
    "compare": "comparison",
    "Comparison": "comparison",
    "FitData": "data",
    "as_fit_data": "data",
    "LOSSES": "losses",
    "FitResult": "result",
    "load_result": "result",
    "sample": "bayes",
}

__all__ = ["fit", "compare", "Comparison", "FitResult", "load_result", "LOSSES", "FitData",
           "as_fit_data", "resolve_model", "sample"]


def __getattr__(name: str):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{_WHERE[name]}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
