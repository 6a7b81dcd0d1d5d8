"""Bayesian estimation (emcee) on top of the least-squares layer: :func:`sample`.

- :mod:`.mcmc`: :func:`sample`, the ensembles and the verdict;
- :mod:`.options`: its option groups (likelihood, sampler, convergence, predictive);
- :mod:`.likelihood`: the log-posterior (:class:`LogPosterior`) and its coordinates;
- :mod:`.marginal`: linear amplitudes integrated out (compiled Gaussian marginal);
- :mod:`.kernel`: the compiled pass over samples x walker blocks (geometry once a dataset);
- :mod:`.batch`: the compiled log-likelihood of a batch of walkers for the common lobes;
- :mod:`.fresnel_rg`: conductor Fresnel as reflectance and edge tint (Gulbrandsen 2014);
- :mod:`brdf.fit.forward` (shared with least squares): the instrument's apertures in the
  forward model;
- :mod:`.priors`: priors declared with the parameters;
- :mod:`.posterior`: the result (:class:`Posterior`);
- :mod:`.chains`: chains on disk (emcee's HDF5 layout, buffered);
- :mod:`.diagnostics`: τ, R-hat, ESS.
"""

from __future__ import annotations

from .mcmc import sample
from .options import ConvergenceOptions, LikelihoodOptions, PredictiveOptions, SamplerOptions
from .posterior import Posterior
from .priors import Prior

__all__ = ["sample", "Posterior", "Prior", "LikelihoodOptions", "SamplerOptions",
           "ConvergenceOptions", "PredictiveOptions"]
