"""Model registry: build models by name or from a plain dict."""

from __future__ import annotations

from typing import Any

from .._checks import describe, did_you_mean
from ..errors import BRDFKeyError, BRDFTypeError
from .base import Model

__all__ = ["register", "create", "from_dict", "available", "model_class", "TABULATED"]

_REGISTRY: dict[str, type[Model]] = {}
#: models over tables rather than parameters: fitted by ``brdf.fit.tabulated``
#: (``brdf fit DATA --model datadriven``), not built by :func:`create`
TABULATED = {
    "datadriven": "data-driven microfacet model (Dupuy et al. 2015): brdf.materials.datadriven",
    "bivariate": "bivariate (theta_h, theta_d) table (Romeiro et al. 2008): "
                 "brdf.store.bivariate",
}


def register(cls: type[Model]) -> type[Model]:
    """Class decorator: make ``cls`` available under ``cls.name``."""
    _REGISTRY[cls.name] = cls
    return cls


def available() -> tuple[str, ...]:
    """Names accepted by :func:`create`, sorted.

    Examples
    --------
    >>> "ggx" in available()
    True
    """
    return tuple(sorted(_REGISTRY))


def create(name: str, **params: Any) -> Model:
    """Build a model by name, e.g. ``create("ggx", alpha=0.2, eta=1.1, k=3.0)``.

    Parameters
    ----------
    name : str
        One of :func:`available`.
    **params
        Options and parameter values of that model (see its ``params``).

    Raises
    ------
    BRDFKeyError
        Unknown model name (the message lists the known ones) or parameter.
    BRDFValueError
        A value outside its bounds.
    """
    return model_class(name)(**params)


def model_class(name: str) -> type[Model]:
    """The class registered as ``name`` (BRDFKeyError, with "did you mean", otherwise)."""
    if not isinstance(name, str):
        raise BRDFTypeError(f"model name must be a string; got {describe(name)}")
    if name in TABULATED:
        raise BRDFKeyError(
            f"model {name!r} is a tabulated model ({TABULATED[name]}): it has tables, not "
            f"parameters, and is not a lobe of a sum; fit it alone: `brdf fit DATA --model "
            f"{name} -o fit.h5` "
            "(brdf.fit.tabulated.fit_tabulated)")
    try:
        return _REGISTRY[name]
    except KeyError:
        hint = did_you_mean(name, _REGISTRY)
        hint = f"; {hint}" if hint else ""
        raise BRDFKeyError(
            f"unknown model {name!r}{hint}; known models are {', '.join(available())}"
        ) from None


def from_dict(d: dict[str, Any]) -> Model:
    """Inverse of ``Model.to_dict``: ``{"type": name, **options, **params}``.

    Raises
    ------
    BRDFTypeError
        ``d`` is not a dict.
    BRDFKeyError
        The ``"type"`` entry is missing or unknown.
    """
    if not isinstance(d, dict):
        raise BRDFTypeError(f"model description must be a dict; got {describe(d)}")
    if "type" not in d:
        raise BRDFKeyError(
            f"model description is missing its 'type' entry (one of {list(available())}); "
            f"got keys {sorted(d)}"
        )
    rest = {k: v for k, v in d.items() if k != "type"}
    return create(d["type"], **rest)
