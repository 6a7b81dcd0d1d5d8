"""Analytic reflectance models with spectral parameters.

Entry points: :func:`create`, :func:`from_dict`, :func:`available`; every model
has ``params``, ``values``, ``eval``, ``eval_pointwise``, ``albedo``,
``tabulate``, ``to_dict``, ``with_values``, the flat-vector API (``vector``,
``from_vector``, ``eval_with``) and ``+`` for sums of lobes.
See docs/models.md.
"""

from . import abc, ashikhmin, compound, diffuse, lafortune, microfacet, phong, sgd, ward  # noqa: F401
from .base import Model
from .params import Param, SampledSpectrum
from .published_fits import published_names, published_parameters
from .registry import available, create, from_dict, model_class, register

__all__ = ["Model", "Param", "SampledSpectrum", "available", "create", "from_dict", "model_class",
           "published_names", "published_parameters", "register"]
