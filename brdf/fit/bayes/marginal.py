"""Linear amplitudes integrated out of a Gaussian likelihood, in one compiled call.

A diffuse albedo (shared, or one value per band) and Schlick's ``f0`` enter f_r
linearly: ``f = o(θ) + G(θ) a`` with ``θ`` the nonlinear parameters (roughness,
Fresnel index, ...).  Under a Gaussian likelihood with variances ``v`` that do
not depend on ``a`` (the discrepancy term scales with the *reference* model
values, :mod:`.likelihood`), and a uniform or (truncated) normal prior on each
amplitude, the conditional posterior of ``a`` is Gaussian:

    A = Gᵀ V⁻¹ G + P₀,   b = Gᵀ V⁻¹ (y - o) + P₀ μ₀,   c = (y - o)ᵀ V⁻¹ (y - o) + μ₀ᵀ P₀ μ₀
    a | θ, y  ~  N(A⁻¹ b, A⁻¹)  restricted to the amplitudes' bounds

(``P₀ = diag(1/sd²)`` for normal priors, 0 for uniform ones), and the marginal
likelihood of ``θ`` is, exactly up to the truncation term,

    ln p(y | θ) = -½ Σ ln v - ½ (c - bᵀ A⁻¹ b) - ½ ln |A| + (m/2) ln 2π + ln C₀ + ln P(box)

with ``ln C₀`` the uniform priors' ``-Σ ln (hi - lo)`` and ``P(box)`` the
conditional mass inside the bounds, taken as the product of the amplitudes'
marginal masses (exact for an uncorrelated conditional; ~1 whenever the
conditional sits inside the bounds, as it does for any amplitude the data
determine).  The sampler walks ``θ`` only; each stored draw of ``θ`` is completed
with one exact draw of ``a`` from its conditional (rejection to the bounds).

The kernel (:func:`brdf.fit.bayes.kernel.loglike`, shared with the Student-t
likelihood) accumulates ``A``, ``b`` and ``c`` of every walker in one pass over
the samples and carries the instrument (:mod:`.forward`): the model of a sample
is the weighted sum over its aperture points.
"""

from __future__ import annotations

import math

import numpy as np

from .batch import BatchLikelihood

__all__ = ["GaussianBatch"]


class GaussianBatch(BatchLikelihood):
    """The (marginal) Gaussian log-likelihood of natural parameter rows, compiled.

    The data preparation, the role columns and the kernel call are those of
    :class:`~brdf.fit.bayes.batch.BatchLikelihood`; this class adds the amplitudes
    integrated out and their conditional draws.

    Parameters
    ----------
    post : LogPosterior
        Supplies the data, the error-model terms and the priors.
    found : tuple
        :func:`brdf.fit.bayes.batch.analyse` of the model.
    linear : list of str
        Roles integrated out: ``"kd"`` and/or ``"f0"``.
    forward : InstrumentForward, optional
        Aperture points of the samples.
    """

    def __init__(self, post, found, linear, forward=None):
        roles, has_d, has_s, dist, corr, kind = found
        self.lin_kd = "kd" in linear and has_d
        self.lin_f0 = "f0" in linear and kind == 1
        super().__init__(post, found, forward)
        # linear columns: kd (1 shared or L per band), then f0
        cols, lo, hi, p0, mu0, const = [], [], [], [], [], 0.0
        if self.lin_kd:
            how = roles["kd"]
            cols += list(range(how[1], how[1] + (how[2] if how[0] == "cols" else 1)))
        if self.lin_f0:
            cols.append(roles["f0"][1])
        self.columns = np.array(cols, dtype=int)
        for j in cols:
            prior = post.priors[post.free_name_of(j)]
            a, b = prior.support
            lo.append(a)
            hi.append(b)
            if prior.kind == "normal":
                p0.append(1.0 / prior.b ** 2)
                mu0.append(prior.a)
            else:  # uniform
                p0.append(0.0)
                mu0.append(0.0)
                const -= math.log(b - a)
        self.m = len(cols)
        self.lo, self.hi = np.array(lo, float), np.array(hi, float)
        self.p0, self.mu0 = np.array(p0, float), np.array(mu0, float)
        self.log_prior_const = const

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        """ln p(y | θ) of natural rows ``theta`` (W, D) (amplitude columns ignored)."""
        return self._run(theta, False)[0]

    def conditional(self, theta: np.ndarray):
        """``(mean (W, m), L⁻¹ (W, m, m))`` of the amplitudes' conditional posterior."""
        _, mean, linv = self._run(theta, True)
        return mean[:, :self.m], linv[:, :self.m, :self.m]

    def draw(self, theta: np.ndarray, rng: np.random.Generator, tries: int = 200) -> np.ndarray:
        """``theta`` with its amplitude columns drawn from their conditional (bounded)."""
        theta = np.array(theta, dtype=float)
        out = theta.copy()
        if self.m == 0 or theta.shape[0] == 0:
            return out
        mean, linv = self.conditional(theta)
        todo = np.arange(theta.shape[0])
        a = np.empty((theta.shape[0], self.m))
        for _ in range(tries):
            z = rng.standard_normal((todo.size, self.m))
            x = mean[todo] + np.einsum("wkj,wk->wj", linv[todo], z)  # Liᵀ z
            good = np.all((x >= self.lo) & (x <= self.hi), axis=1)
            a[todo[good]] = x[good]
            todo = todo[~good]
            if todo.size == 0:
                break
        if todo.size:  # a conditional almost entirely outside the bounds: its nearest point
            a[todo] = np.clip(mean[todo], self.lo, self.hi)
        out[:, self.columns] = a
        return out
