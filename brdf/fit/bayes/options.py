"""Option groups of :func:`brdf.fit.sample` (dataclasses instead of 28 keywords).

``sample(model, data)`` needs none of them; ``sample(..., max_steps=2000)`` still
works: a keyword that names a field of one of the groups sets that field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ..._checks import describe
from ...errors import BRDFTypeError, BRDFValueError

__all__ = ["LikelihoodOptions", "SamplerOptions", "ConvergenceOptions", "PredictiveOptions",
           "MOVES", "split_options"]

#: ``moves=`` names: emcee's stretch move, or differential evolution (80 % DEMove,
#: 20 % DESnookerMove, as emcee's documentation suggests for correlated posteriors).
MOVES = ("stretch", "de")


def _int(value, name, lo):
    if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < lo:
        raise BRDFValueError(f"{name} must be an integer >= {lo}; got {describe(value)}")
    return int(value)


def _positive(value, name, lo=0.0):
    if not (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(value) and value > lo):
        raise BRDFValueError(f"{name} must be a number > {lo:g}; got {describe(value)}")
    return float(value)


@dataclass(frozen=True)
class LikelihoodOptions:
    """What the posterior is.

    likelihood : {"gaussian", "student_t"}; ``nu`` the Student-t degrees of freedom.
    discrepancy : sample a fractional model-discrepancy term.
    linear : integrate linear amplitudes (diffuse albedo, Schlick f0) out exactly.
    fresnel : ``"rg"`` samples a conductor's (eta, k) as Gulbrandsen's (r, g).
    instrument : average the model over the dataset's declared apertures
        (``True``/``"auto"`` where declared, ``False`` never, or an
        :class:`~brdf.measure.Instrument`).
    instrument_rule : ``"auto"`` (the separable rule where it agrees with the
        full one to 1 % of sigma, :mod:`brdf.fit.forward`), ``"full"`` or
        ``"separable"``.
    """

    likelihood: str = "gaussian"
    nu: float = 4.0
    discrepancy: bool = False
    linear: bool = True
    fresnel: str = "rg"
    instrument: Any = True
    instrument_rule: str = "auto"

    def __post_init__(self):
        if self.instrument_rule not in ("auto", "full", "separable"):
            raise BRDFValueError("instrument_rule must be 'auto', 'full' or 'separable'; got "
                                 f"{self.instrument_rule!r}")


@dataclass(frozen=True)
class SamplerOptions:
    """How the chains are run.

    n_walkers, n_ensembles : walkers per ensemble (raised to 2 x dims) and
        independent ensembles.
    max_steps : step budget per ensemble (stored steps of a resumed run count).
    check_every : steps between convergence checks.
    ball : initial spread in units of the least-squares standard errors.
    moves : ``"stretch"`` or ``"de"`` (:data:`MOVES`).
    threads : numba threads (default 1 for small datasets).
    flush_seconds : how often a chain file is written.
    """

    n_walkers: int = 32
    n_ensembles: int = 4
    max_steps: int = 5000
    check_every: int = 200
    ball: float = 0.1
    moves: str = "de"
    threads: int | None = None
    flush_seconds: float = 1.0

    def __post_init__(self):
        _int(self.n_walkers, "n_walkers", 2)
        _int(self.n_ensembles, "n_ensembles", 1)
        _int(self.max_steps, "max_steps", 1)
        _int(self.check_every, "check_every", 1)
        _positive(self.ball, "ball")
        if self.moves not in MOVES:
            raise BRDFValueError(f"moves must be one of {MOVES}; got {self.moves!r}")


@dataclass(frozen=True)
class ConvergenceOptions:
    """The verdict: converged = R-hat < ``rhat_target`` and bulk and tail ESS >= ``ess_target``.

    tau_factor : burn-in is 2 τ_max; the ratio chain length / τ_max is reported
        against ``tau_factor`` (not part of the verdict).
    """

    rhat_target: float = 1.01
    ess_target: float = 400.0
    tau_factor: float = 50.0

    def __post_init__(self):
        _positive(self.rhat_target, "rhat_target", 1.0)
        _positive(self.ess_target, "ess_target")
        _positive(self.tau_factor, "tau_factor")


@dataclass(frozen=True)
class PredictiveOptions:
    """The posterior predictive check and colour.

    holdout : fraction of the samples held out of the likelihood for the check.
    level : predictive interval whose coverage is measured.
    light, colour_draws : carry the posterior to colour under this light.
    """

    holdout: float = 0.1
    level: float = 0.90
    light: Any = None
    colour_draws: int = 200

    def __post_init__(self):
        if not (isinstance(self.holdout, int | float) and 0.0 <= self.holdout < 1.0):
            raise BRDFValueError(f"holdout must be a fraction in [0, 1); got {self.holdout!r}")
        if not (isinstance(self.level, int | float) and 0.0 < self.level < 1.0):
            raise BRDFValueError(f"level must be in (0, 1); got {self.level!r}")
        _int(self.colour_draws, "colour_draws", 1)


GROUPS = (LikelihoodOptions, SamplerOptions, ConvergenceOptions, PredictiveOptions)


def split_options(given: dict, kw: dict) -> list:
    """The four groups from ``given`` ({class: instance or None}) and loose keywords ``kw``."""
    out = []
    left = dict(kw)
    for cls in GROUPS:
        inst = given.get(cls)
        if inst is None:
            inst = cls()
        elif not isinstance(inst, cls):
            raise BRDFTypeError(f"expected a {cls.__name__}; got {describe(inst)}")
        names = {f.name for f in fields(cls)}
        mine = {k: left.pop(k) for k in list(left) if k in names}
        out.append(replace(inst, **mine) if mine else inst)
    if left:
        known = sorted(f.name for cls in GROUPS for f in fields(cls))
        raise BRDFTypeError(f"sample() got unknown option(s) {sorted(left)}; "
                            f"options are {known}")
    return out
