"""The log-posterior sampled by :func:`brdf.fit.sample`.

Likelihood from the dataset's noise model, per value ``y`` with standard
uncertainty ``σ`` and model value ``f``:

- ``"gaussian"``: ``r = (y - f) / σ_tot``, ``ln L = Σ -r²/2 - ln σ_tot``;
- ``"student_t"`` (outliers): ``ln L = Σ ln Γ((ν+1)/2) - ln Γ(ν/2) - ½ ln(νπ)
  - ln σ_tot - (ν+1)/2 · ln(1 + r²/ν)``;

with ``σ_tot² = σ² + (δ f)² + σ_n²``: ``δ`` is the optional *model-discrepancy*
term (a fractional error of the model itself, sampled, log-uniform on
[1e-4, 1]), and ``σ_n`` an absolute noise level sampled when the data carry no
uncertainties (log-uniform on [1e-6, 10] · max |y|).

Coordinates: ``s = ln θ`` for log-declared parameters, ``θ`` otherwise
(:mod:`brdf.fit.bayes.priors`).  :class:`LogPosterior` evaluates a whole batch of
walkers at once (emcee ``vectorize=True``); outside the prior's support a
walker gets ``-inf`` without a model evaluation.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gammaln

from ...errors import BRDFValueError
from ..data import FitData
from ..layout import Layout, with_values
from .batch import compile_batch
from .priors import Prior

__all__ = ["LogPosterior", "LIKELIHOODS"]

LIKELIHOODS = ("gaussian", "student_t")
DISCREPANCY_RANGE = (1e-4, 1.0)
NOISE_RANGE = (1e-6, 10.0)  # times max |y|


class LogPosterior:
    """ln prior + ln likelihood of a batch of sampler coordinates (W, D).

    Parameters
    ----------
    layout : Layout
        Free parameters of the model (names, per-band sizes, fixed values).
    data : FitData
        The samples entering the likelihood (held-out samples excluded).
    priors : dict
        :class:`Prior` of each free parameter name.
    likelihood : {"gaussian", "student_t"}
    nu : float
        Degrees of freedom of the Student-t likelihood (> 0).
    discrepancy : bool
        Sample a fractional model-discrepancy term δ.
    batched : bool
        Use the compiled batch likelihood of :mod:`brdf.fit.bayes.batch` where it covers
        the model (default); ``False`` always evaluates the model walker by walker.
    """

    def __init__(self, layout: Layout, data: FitData, priors: dict, *, likelihood="gaussian",
                 nu: float = 4.0, discrepancy: bool = False, batched: bool = True):
        if likelihood not in LIKELIHOODS:
            raise BRDFValueError(f"likelihood must be one of {LIKELIHOODS}; got {likelihood!r}")
        if not (isinstance(nu, int | float) and nu > 0 and math.isfinite(nu)):
            raise BRDFValueError(f"nu (Student-t degrees of freedom) must be > 0; got {nu!r}")
        self.layout, self.data, self.likelihood, self.nu = layout, data, likelihood, float(nu)
        self.priors: dict[str, Prior] = priors
        self.discrepancy = bool(discrepancy)
        self.noise = data.sigma is None
        m = data.mask
        self._y = data.values[m]
        self._sigma2 = None if self.noise else data.sigma[m] ** 2
        if not self.noise and np.any(self._sigma2 <= 0):
            raise BRDFValueError("data sigma must be > 0 everywhere for a likelihood; found zeros")
        ymax = float(np.max(np.abs(self._y))) if self._y.size else 1.0
        self._noise_scale = ymax if ymax > 0 else 1.0
        # coordinates
        self.log_coord = np.zeros(layout.n_free, dtype=bool)
        for e in layout.entries:
            self.log_coord[e.slice] = bool(getattr(e.decl, "log", False)) and e.decl.lower > 0
        self.labels = list(layout.labels)
        self.extra: list[str] = []
        if self.discrepancy:
            self.extra.append("discrepancy")
        if self.noise:
            self.extra.append("noise")
        self.labels += self.extra
        self.ndim = layout.n_free + len(self.extra)
        self._c_t = (gammaln((self.nu + 1) / 2) - gammaln(self.nu / 2)
                     - 0.5 * math.log(self.nu * math.pi))
        self.n_evals = 0
        self._batch = compile_batch(self) if batched else None

    # ------------------------------------------------------------ mapping
    def natural(self, s: np.ndarray) -> np.ndarray:
        """Natural values θ of coordinates ``s`` (..., D): exp where log-coordinate."""
        s = np.asarray(s, dtype=float)
        out = s.copy()
        n = self.layout.n_free
        with np.errstate(over="ignore"):
            out[..., :n] = np.where(self.log_coord, np.exp(s[..., :n]), s[..., :n])
            out[..., n:] = np.exp(s[..., n:])
        if self.noise:
            out[..., -1] *= self._noise_scale
        return out

    def coordinates(self, theta: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`natural`."""
        theta = np.array(theta, dtype=float)
        n = self.layout.n_free
        if self.noise:
            theta[..., -1] /= self._noise_scale
        with np.errstate(divide="ignore"):
            theta[..., :n] = np.where(self.log_coord, np.log(theta[..., :n]), theta[..., :n])
            theta[..., n:] = np.log(theta[..., n:])
        return theta

    def values(self, theta: np.ndarray) -> dict:
        """Model values ``{name: value}`` (fixed ones included) of natural θ (D,)."""
        out = dict(self.layout.fixed)
        for e in self.layout.entries:
            v = theta[e.slice]
            out[e.name] = v.copy() if e.name in self.layout.band_names else float(v[0])
        return out

    def model_at(self, theta: np.ndarray):
        return with_values(self.layout.model, self.values(theta))

    # ------------------------------------------------------------- prior
    def log_prior(self, s: np.ndarray) -> np.ndarray:
        """ln prior density in the coordinates ``s`` (W, D) -> (W,)."""
        s = np.atleast_2d(s)
        lp = np.zeros(s.shape[0])
        for e in self.layout.entries:
            prior = self.priors[e.name]
            for j in range(e.start, e.start + e.size):
                lp += prior.logpdf_s(s[:, j], bool(self.log_coord[j]))
        n = self.layout.n_free
        for j, _ in enumerate(self.extra):
            lo, hi = DISCREPANCY_RANGE if self.extra[j] == "discrepancy" else NOISE_RANGE
            x = s[:, n + j]
            lp += np.where((x >= math.log(lo)) & (x <= math.log(hi)), 0.0, -np.inf)
        return lp

    # --------------------------------------------------------- likelihood
    def model_values(self, theta: np.ndarray, data: FitData | None = None) -> np.ndarray:
        """f at the samples of ``data`` (default: the likelihood's), shaped like its values."""
        d = self.data if data is None else data
        f = np.asarray(self.model_at(theta).eval(d.wi, d.wo, wavelength=d.wavelengths), float)
        self.n_evals += 1
        if f.shape != d.values.shape:
            if f.ndim == 1 and d.values.ndim == 2:
                f = np.broadcast_to(f[:, None], d.values.shape)
            else:
                raise BRDFValueError(
                    f"model returned values of shape {f.shape}; the data have {d.values.shape}"
                )
        return f

    def total_variance(self, f: np.ndarray, theta: np.ndarray,
                       sigma2: np.ndarray | None = None) -> np.ndarray:
        """σ_tot² of flat model values ``f`` for natural θ (with its error-model entries).

        ``sigma2`` is the samples' own variance σ² (default: the likelihood's data;
        pass another dataset's to predict it, e.g. held-out samples).
        """
        base = self._sigma2 if sigma2 is None else sigma2
        var = np.zeros_like(f) if base is None else base.copy()
        n = self.layout.n_free
        for j, name in enumerate(self.extra):
            if name == "discrepancy":
                var = var + (theta[n + j] * f) ** 2
            else:
                var = var + theta[n + j] ** 2
        return var

    def log_likelihood_of(self, f: np.ndarray, theta: np.ndarray) -> float:
        """ln L of flat model values ``f`` (the masked data entries)."""
        var = self.total_variance(f, theta)
        if not np.all(var > 0):
            return -np.inf
        r2 = (self._y - f) ** 2 / var
        half_log_var = 0.5 * np.log(var)
        if self.likelihood == "gaussian":
            return float(-0.5 * np.sum(r2) - np.sum(half_log_var))
        tail = 0.5 * (self.nu + 1) * np.log1p(r2 / self.nu)
        return float(np.sum(self._c_t - half_log_var - tail))

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """ln posterior of walkers ``s`` (W, D) -> (W,) (emcee ``vectorize=True``)."""
        s = np.atleast_2d(np.asarray(s, dtype=float))
        lp = self.log_prior(s)
        theta = self.natural(s)
        ok = np.isfinite(lp)
        if self._batch is not None:
            if ok.any():
                ll = self._batch(theta[ok])
                self.n_evals += int(ok.sum())
                lp[ok] += np.where(np.isfinite(ll), ll, -np.inf)
            return lp
        m = self.data.mask
        for w in np.flatnonzero(ok):
            f = self.model_values(theta[w])[m]
            if not np.all(np.isfinite(f)):
                lp[w] = -np.inf
                continue
            lp[w] += self.log_likelihood_of(f, theta[w])
        return lp
