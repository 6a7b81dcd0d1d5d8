"""Bayesian estimation (emcee) on top of the least-squares layer: :func:`sample`.

- :mod:`.mcmc`: :func:`sample`, the ensembles and the stopping rule;
- :mod:`.likelihood`: the log-posterior (:class:`LogPosterior`);
- :mod:`.batch`: its compiled batch likelihood for the common lobes;
- :mod:`.priors`: priors declared with the parameters;
- :mod:`.posterior`: the result (:class:`Posterior`);
- :mod:`.chains`: chains on disk (emcee's HDF5 layout, buffered);
- :mod:`.diagnostics`: τ, R-hat, ESS.
"""

from __future__ import annotations

from .mcmc import sample
from .posterior import Posterior
from .priors import Prior

__all__ = ["sample", "Posterior", "Prior"]
