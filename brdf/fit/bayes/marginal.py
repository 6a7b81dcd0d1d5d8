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

The kernel also carries the instrument (:mod:`.forward`): the model of a sample
is the weighted sum over its aperture points.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ...models.kernels import _fresnel, _geometry, constants
from .batch import BatchLikelihood, _fixed_fresnel

__all__ = ["GaussianBatch"]

_OPTS = dict(error_model="numpy", fastmath=False, cache=True)
_LOG_2PI = math.log(2.0 * math.pi)


@njit(inline="always", **_OPTS)
def _mass(lo, hi, mu, sd):
    """ln P(lo <= x <= hi) for x ~ N(mu, sd²), accurate in both tails."""
    a = (lo - mu) / sd
    b = (hi - mu) / sd
    r2 = math.sqrt(2.0)
    if a > 0.0:
        p = 0.5 * (math.erfc(a / r2) - math.erfc(b / r2))
    else:
        p = 0.5 * (math.erfc(-b / r2) - math.erfc(-a / r2))
    return math.log(p) if p > 0.0 else -math.inf


@njit(parallel=True, **_OPTS)
def _gauss(pwi, pwo, pw, seg, dbase, y, sig2, fref2, mask, alpha, p1, p2, kdv, disc2, noise2,
           fixed_f, has_d, has_s, dist, corr, kind, lin_kd, lin_f0, m, p0, mu0, lo, hi, K,
           want, out, mean_out, linv_out):
    """ln marginal likelihood of every walker (module docstring); with ``want`` also the
    conditional mean (W, m) and the inverse Cholesky factor (W, m, m) of the amplitudes."""
    use_fixed = fixed_f.shape[0] > 0
    n_w = alpha.shape[0]
    n = seg.shape[0] - 1
    n_l = y.shape[1]
    per_band = kdv.shape[1] > 1 or (lin_kd and m - (1 if lin_f0 else 0) > 1)
    c_s = m - 1  # column of f0 when it is linear
    for w in prange(n_w):
        a = alpha[w]
        a2 = a * a
        ia2 = 1.0 / a2
        norm = K[5] / a2
        A = np.zeros((m, m))
        r = np.zeros(m)
        c = 0.0
        slv = 0.0
        for i in range(n):
            s_a = 0.0
            s_b = 0.0
            if has_s:
                for p in range(seg[i], seg[i + 1]):
                    wt = pw[p]
                    if wt != 0.0:
                        g, cc = _geometry(pwi[p, 0], pwi[p, 1], pwi[p, 2], pwo[p, 0], pwo[p, 1],
                                          pwo[p, 2], a2, a2, ia2, ia2, norm, dist, corr, K)
                        if lin_f0:
                            t = K[2] - cc
                            t2 = t * t
                            t = t2 * t2 * t
                            s_a += wt * g * (K[2] - t)
                            s_b += wt * g * t
                        elif use_fixed:
                            s_b += wt * g * fixed_f[p]
                        else:
                            s_b += wt * g * _fresnel(kind, cc, p1[w], p2[w], K)
            dd = dbase[i] * K[5]
            for j in range(n_l):
                if not mask[i, j]:
                    continue
                o = s_b
                if has_d and not lin_kd:
                    o += kdv[w, j if kdv.shape[1] > 1 else 0] * dd
                e = y[i, j] - o
                v = sig2[i, j] + disc2[w] * fref2[i, j] + noise2[w]
                iv = 1.0 / v
                slv += math.log(v)
                c += iv * e * e
                if lin_kd and has_d:
                    cd = j if per_band else 0
                    A[cd, cd] += iv * dd * dd
                    r[cd] += iv * dd * e
                    if lin_f0:
                        A[cd, c_s] += iv * dd * s_a
                        A[c_s, cd] += iv * dd * s_a
                if lin_f0:
                    A[c_s, c_s] += iv * s_a * s_a
                    r[c_s] += iv * s_a * e
        for jj in range(m):
            A[jj, jj] += p0[jj]
            r[jj] += p0[jj] * mu0[jj]
            c += p0[jj] * mu0[jj] * mu0[jj]
        total = -0.5 * c - 0.5 * slv
        if m > 0:
            # Cholesky A = L Lᵀ
            L = np.zeros((m, m))
            ok = True
            for jj in range(m):
                s = A[jj, jj]
                for kk in range(jj):
                    s -= L[jj, kk] * L[jj, kk]
                if not s > 0.0:
                    ok = False
                    break
                L[jj, jj] = math.sqrt(s)
                for ii in range(jj + 1, m):
                    s2 = A[ii, jj]
                    for kk in range(jj):
                        s2 -= L[ii, kk] * L[jj, kk]
                    L[ii, jj] = s2 / L[jj, jj]
            if not ok:
                out[w] = -math.inf
                continue
            # Linv = L⁻¹ (lower triangular)
            Li = np.zeros((m, m))
            for jj in range(m):
                Li[jj, jj] = 1.0 / L[jj, jj]
                for ii in range(jj + 1, m):
                    s3 = 0.0
                    for kk in range(jj, ii):
                        s3 -= L[ii, kk] * Li[kk, jj]
                    Li[ii, jj] = s3 / L[ii, ii]
            z = np.zeros(m)
            logdet = 0.0
            quad = 0.0
            for ii in range(m):
                s4 = 0.0
                for kk in range(ii + 1):
                    s4 += Li[ii, kk] * r[kk]
                z[ii] = s4
                quad += s4 * s4
                logdet += 2.0 * math.log(L[ii, ii])
            total += 0.5 * quad - 0.5 * logdet + 0.5 * m * _LOG_2PI
            for jj in range(m):  # mean = Liᵀ z; var_jj = Σ_k Li[k, jj]²
                mu = 0.0
                var = 0.0
                for kk in range(jj, m):
                    mu += Li[kk, jj] * z[kk]
                    var += Li[kk, jj] * Li[kk, jj]
                total += _mass(lo[jj], hi[jj], mu, math.sqrt(var))
                if want:
                    mean_out[w, jj] = mu
            if want:
                for ii in range(m):
                    for kk in range(m):
                        linv_out[w, ii, kk] = Li[ii, kk]
        out[w] = total


class GaussianBatch(BatchLikelihood):
    """The (marginal) Gaussian log-likelihood of natural parameter rows, compiled.

    Shares the role columns (``_column``, ``_diffuse``, ``_fresnel_params``) of the
    Student-t kernel's :class:`~brdf.fit.bayes.batch.BatchLikelihood`.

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

    def __init__(self, post, found, linear, forward=None):  # noqa: D107 (no super: own arrays)
        roles, has_d, has_s, dist, corr, kind = found
        d = post.data
        self.post, self.roles = post, roles
        self.flags = (has_d, has_s, dist, corr, kind)
        self.lin_kd = "kd" in linear and has_d
        self.lin_f0 = "f0" in linear and kind == 1
        m = d.mask if d.mask.ndim == 2 else d.mask[:, None]
        y = d.values if d.values.ndim == 2 else d.values[:, None]
        self.mask = np.ascontiguousarray(m)
        self.y = np.ascontiguousarray(np.where(m, y, 0.0), dtype=np.float64)
        if d.sigma is None:
            self.sig2 = np.zeros_like(self.y)
        else:
            s = d.sigma if d.sigma.ndim == 2 else d.sigma[:, None]
            self.sig2 = np.ascontiguousarray(np.where(m, s * s, 1.0))
        if forward is None:
            wi, wo = np.asarray(d.wi, float), np.asarray(d.wo, float)
            up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
            self.pwi, self.pwo = np.ascontiguousarray(wi), np.ascontiguousarray(wo)
            self.pw = up.astype(np.float64)
            self.seg = np.arange(wi.shape[0] + 1, dtype=np.int64)
        else:
            self.pwi, self.pwo = forward.wi, forward.wo
            self.pw, self.seg = forward.weight, forward.seg.astype(np.int64)
        self.dbase = np.add.reduceat(self.pw, self.seg[:-1]) if self.pw.size else np.zeros(0)
        self.dbase[np.diff(self.seg) == 0] = 0.0
        self.K = constants(np.float64)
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
        self.fixed_f = np.zeros(0)
        f_roles = {1: ("f0",), 2: ("eta",), 3: ("eta", "k")}.get(kind, ())
        if (has_s and f_roles and not self.lin_f0
                and all(roles.get(r, ("fixed",))[0] == "fixed" for r in f_roles)):
            p1, p2 = self._fresnel_params(np.zeros((1, 1)))
            self.fixed_f = np.empty(self.pwi.shape[0])
            _fixed_fresnel(self.pwi, self.pwo, kind, float(p1[0]), float(p2[0]), self.K,
                           self.fixed_f)

    def _run(self, theta, want):
        has_d, has_s, dist, corr, kind = self.flags
        nw = theta.shape[0]
        kd = np.zeros((nw, 1)) if self.lin_kd else self._diffuse(theta)
        alpha = self._column(theta, "alpha", 1.0)
        p1, p2 = self._fresnel_params(theta)
        disc2, noise2 = self.post.extra_variances(theta)
        out = np.empty(nw)
        mean = np.zeros((nw if want else 1, max(self.m, 1)))
        linv = np.zeros((nw if want else 1, max(self.m, 1), max(self.m, 1)))
        _gauss(self.pwi, self.pwo, self.pw, self.seg, self.dbase, self.y, self.sig2,
               self.post.fref2_2d, self.mask, alpha, np.ascontiguousarray(p1),
               np.ascontiguousarray(p2), np.ascontiguousarray(kd), disc2, noise2, self.fixed_f,
               has_d, has_s, dist, corr, kind, self.lin_kd, self.lin_f0, self.m, self.p0,
               self.mu0, self.lo, self.hi, self.K, want, out, mean, linv)
        return out + self.log_prior_const, mean, linv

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
