"""Priors of the Bayesian estimation, declared with the parameters.

The default prior of a parameter follows its declaration
(:class:`brdf.models.params.Param`):

- declared ``log`` (roughness, exponents): log-uniform on its bounds,
  ``p(θ) ∝ 1/θ`` on ``[lo, hi]`` (needs ``lo > 0``; a zero lower bound falls
  back to uniform);
- otherwise uniform on its bounds (albedos: uniform on [0, 1]).

Every model parameter has finite bounds, so every default prior is proper.
The user overrides any of them with ``priors={name: spec}`` where ``spec`` is a
:class:`Prior` or a tuple ``("uniform", lo, hi)``, ``("loguniform", lo, hi)``,
``("normal", mu, sd)`` or ``("lognormal", mu_of_log, sd_of_log)``.  A per-band
parameter takes the same prior in every band.

The sampler works in coordinates ``s``: ``s = ln θ`` for log-declared
parameters, ``s = θ`` otherwise.  :meth:`Prior.logpdf_s` returns the log
density *in s*, Jacobian included, so a log-uniform prior is flat in ``s``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._checks import describe
from ...errors import BRDFKeyError, BRDFValueError

__all__ = ["Prior", "default_prior", "make_prior", "PRIOR_KINDS"]

PRIOR_KINDS = ("uniform", "loguniform", "normal", "lognormal")


@dataclass(frozen=True)
class Prior:
    """A one-dimensional prior on a parameter's natural value θ.

    Parameters
    ----------
    kind : {"uniform", "loguniform", "normal", "lognormal"}
    a, b : float
        ``(lo, hi)`` for the uniform kinds; ``(mu, sd)`` for the normal kinds
        (of ``ln θ`` for ``lognormal``).
    lo, hi : float
        Support (the parameter's bounds); a normal prior is truncated to it.
    """

    kind: str
    a: float
    b: float
    lo: float
    hi: float

    def __post_init__(self):
        if self.kind not in PRIOR_KINDS:
            raise BRDFValueError(f"prior kind must be one of {PRIOR_KINDS}; got {self.kind!r}")
        if not (self.lo < self.hi):
            raise BRDFValueError(f"prior support must have lo < hi; got [{self.lo}, {self.hi}]")
        if self.kind in ("uniform", "loguniform") and not (self.a < self.b):
            raise BRDFValueError(f"{self.kind} prior needs lo < hi; got ({self.a}, {self.b})")
        if self.kind == "loguniform" and self.a <= 0:
            raise BRDFValueError(f"loguniform prior needs lo > 0; got {self.a}")
        if self.kind in ("normal", "lognormal") and not self.b > 0:
            raise BRDFValueError(f"{self.kind} prior needs sd > 0; got {self.b}")
        if self.kind == "lognormal" and self.lo < 0:
            raise BRDFValueError("lognormal prior needs a parameter with non-negative support")

    # ------------------------------------------------------------ support
    @property
    def support(self) -> tuple[float, float]:
        """Interval of θ with non-zero density."""
        if self.kind in ("uniform", "loguniform"):
            return max(self.a, self.lo), min(self.b, self.hi)
        return self.lo, self.hi

    def logpdf(self, theta: np.ndarray) -> np.ndarray:
        """Log density in θ (unnormalised for the truncated normal kinds); -inf outside."""
        theta = np.asarray(theta, dtype=float)
        lo, hi = self.support
        inside = (theta >= lo) & (theta <= hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.kind == "uniform":
                out = np.full(theta.shape, -math.log(hi - lo))
            elif self.kind == "loguniform":
                out = -np.log(theta) - math.log(math.log(hi / lo))
            elif self.kind == "normal":
                out = -0.5 * ((theta - self.a) / self.b) ** 2
            else:
                lt = np.log(theta)
                out = -0.5 * ((lt - self.a) / self.b) ** 2 - lt
        return np.where(inside, out, -np.inf)

    def logpdf_s(self, s: np.ndarray, log_coordinate: bool) -> np.ndarray:
        """Log density of the sampler coordinate ``s`` (θ = e^s when ``log_coordinate``)."""
        if not log_coordinate:
            return self.logpdf(s)
        with np.errstate(over="ignore"):
            theta = np.exp(s)
        return self.logpdf(theta) + s  # + ln |dθ/ds|

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws of θ (rejection for truncated normal kinds)."""
        lo, hi = self.support
        if self.kind == "uniform":
            return rng.uniform(lo, hi, n)
        if self.kind == "loguniform":
            return np.exp(rng.uniform(math.log(lo), math.log(hi), n))
        out = np.empty(0)
        for _ in range(1000):
            x = rng.normal(self.a, self.b, 4 * n)
            if self.kind == "lognormal":
                x = np.exp(x)
            out = np.concatenate([out, x[(x >= lo) & (x <= hi)]])
            if out.size >= n:
                return out[:n]
        raise BRDFValueError(f"prior {self} puts (almost) no mass inside its support [{lo}, {hi}]")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "a": self.a, "b": self.b, "lo": self.lo, "hi": self.hi}


def default_prior(decl) -> Prior:
    """The prior declared with a parameter: log-uniform for log parameters, else uniform."""
    lo, hi = float(decl.lower), float(decl.upper)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise BRDFValueError(
            f"parameter {decl.name!r} has unbounded support [{lo}, {hi}]: give it a proper "
            "prior, e.g. priors={'%s': ('normal', mu, sd)}" % decl.name
        )
    if getattr(decl, "log", False) and lo > 0:
        return Prior("loguniform", lo, hi, lo, hi)
    return Prior("uniform", lo, hi, lo, hi)


def make_prior(spec, decl) -> Prior:
    """A :class:`Prior` from a user spec (a Prior or a ``(kind, a, b)`` tuple)."""
    lo, hi = float(decl.lower), float(decl.upper)
    if isinstance(spec, Prior):
        return Prior(spec.kind, spec.a, spec.b, max(lo, spec.lo), min(hi, spec.hi))
    if isinstance(spec, dict):
        spec = (spec.get("kind"), spec.get("a"), spec.get("b"))
    if not (isinstance(spec, (tuple, list)) and len(spec) == 3):
        raise BRDFValueError(
            f"prior of {decl.name!r} must be a Prior or a tuple (kind, a, b) with kind in "
            f"{PRIOR_KINDS}; got {describe(spec)}"
        )
    kind, a, b = spec
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError) as exc:
        raise BRDFValueError(
            f"prior of {decl.name!r}: a and b must be numbers; got {spec!r}"
        ) from exc
    return Prior(str(kind).lower(), a, b, lo, hi)


def resolve_priors(decls: dict, names: list[str], overrides: dict | None) -> dict[str, Prior]:
    """Prior of every sampled parameter name; overrides checked against ``names``."""
    overrides = dict(overrides or {})
    for k in overrides:
        if k not in names:
            raise BRDFKeyError(
                f"priors names {k!r}, which is not a sampled parameter; they are {names}"
            )
    return {n: make_prior(overrides[n], decls[n]) if n in overrides else default_prior(decls[n])
            for n in names}
