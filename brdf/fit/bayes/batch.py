"""A compiled log-likelihood over a batch of walkers, for the common lobes.

emcee hands the log-posterior all walkers at once.  Evaluating the model walker
by walker costs a kernel launch, parameter validation and an (N, L) temporary
each; this module instead compiles one numba kernel that loops over
(walker, sample) and accumulates the log-likelihood directly, with the
microfacet geometry and Fresnel factors of :mod:`brdf.models.kernels` (the
same compiled functions the models use, so the two cannot drift apart).

Covered: ``lambert``, isotropic ``ggx`` / ``beckmann`` (any Fresnel kind,
either shadowing) and their sum ``lambert + ggx|beckmann``, with the
diffuse albedo shared or one value per band and every other parameter one
scalar shared by all bands, with or without the discrepancy / noise terms.
:func:`analyse` finds the kernel roles of a model (``None`` when not covered:
:class:`~brdf.fit.bayes.likelihood.LogPosterior` then evaluates the model walker
by walker).  This module's kernel serves the Student-t likelihood; the Gaussian
one (with the amplitudes integrated out and the instrument's apertures) is
:mod:`.marginal`, which shares :class:`BatchLikelihood`'s role columns.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ...models.kernels import FRESNEL_KINDS, _fresnel, _geometry, constants

__all__ = ["compile_batch", "analyse", "BatchLikelihood"]

_OPTS = dict(error_model="numpy", fastmath=False, cache=True)


@njit(**_OPTS)
def _fixed_fresnel(wi, wo, kind, p1, p2, K, out):
    """Fresnel factor of every sample for parameters that no walker changes."""
    for i in range(wi.shape[0]):
        hx = wi[i, 0] + wo[i, 0]
        hy = wi[i, 1] + wo[i, 1]
        hz = wi[i, 2] + wo[i, 2]
        c = K[1] * math.sqrt(hx * hx + hy * hy + hz * hz)  # wi . h, as in _geometry
        out[i] = _fresnel(kind, c, p1, p2, K)


@njit(parallel=True, **_OPTS)
def _loglike(wi, wo, y, inv_var, log_var, fref2, mask, kd, alpha, p1, p2, fixed_f, disc, noise,
             has_d, has_s, dist, corr, kind, student, nu, c_t, K, out):
    """out[w] = ln L of walker w; y, inv_var, log_var, fref2, mask are (N, L).

    ``fref2``: squared reference model values (the discrepancy term's scale).

    ``fixed_f`` (N,) holds the samples' Fresnel factors when no walker changes the
    Fresnel parameters (empty otherwise): it depends on the directions only.
    """
    use_fixed = fixed_f.shape[0] > 0
    n_w = kd.shape[0]
    n = wi.shape[0]
    n_l = y.shape[1]
    per_band = kd.shape[1] > 1
    for w in prange(n_w):
        a = alpha[w]
        a2 = a * a
        ia2 = 1.0 / a2
        norm = K[5] / a2
        d2 = disc[w] * disc[w]
        s2n = noise[w] * noise[w]
        extra = d2 > 0.0 or s2n > 0.0
        total = 0.0
        for i in range(n):
            wiz = wi[i, 2]
            woz = wo[i, 2]
            above = wiz > 0.0 and woz > 0.0
            spec = 0.0
            if above and has_s:
                g, c = _geometry(wi[i, 0], wi[i, 1], wiz, wo[i, 0], wo[i, 1], woz,
                                 a2, a2, ia2, ia2, norm, dist, corr, K)
                fr = fixed_f[i] if use_fixed else _fresnel(kind, c, p1[w], p2[w], K)
                spec = g * fr
            for j in range(n_l):
                if mask[i, j]:
                    f = spec
                    if above and has_d:
                        f += kd[w, j if per_band else 0] * K[5]
                    r = y[i, j] - f
                    if extra:
                        var = 1.0 / inv_var[i, j] if inv_var[i, j] > 0.0 else 0.0
                        var += d2 * fref2[i, j] + s2n
                        iv = 1.0 / var
                        lv = math.log(var)
                    else:
                        iv = inv_var[i, j]
                        lv = log_var[i, j]
                    r2 = r * r * iv
                    if student:
                        total += c_t - 0.5 * lv - 0.5 * (nu + 1.0) * math.log1p(r2 / nu)
                    else:
                        total += -0.5 * r2 - 0.5 * lv
        out[w] = total


class BatchLikelihood:
    """ln L of natural parameter rows theta (W, D) in one compiled call."""

    def __init__(self, post, roles: dict, has_d: bool, has_s: bool, dist: int, corr: bool,
                 kind: int):
        d = post.data
        self.post = post
        self.roles = roles  # role -> ("col", j) | ("fixed", value)
        self.flags = (has_d, has_s, dist, corr, kind)
        self.wi = np.ascontiguousarray(d.wi, dtype=np.float64)
        self.wo = np.ascontiguousarray(d.wo, dtype=np.float64)
        y = d.values if d.values.ndim == 2 else d.values[:, None]
        m = d.mask if d.mask.ndim == 2 else d.mask[:, None]
        self.y = np.ascontiguousarray(np.where(m, y, 0.0), dtype=np.float64)
        self.mask = np.ascontiguousarray(m)
        if d.sigma is None:
            self.inv_var = np.zeros_like(self.y)
            self.log_var = np.zeros_like(self.y)
        else:
            s = d.sigma if d.sigma.ndim == 2 else d.sigma[:, None]
            s = np.where(m, s, 1.0)
            self.inv_var = np.ascontiguousarray(1.0 / (s * s))
            self.log_var = np.ascontiguousarray(np.log(s * s))
        self.K = constants(np.float64)
        self.fixed_f = np.zeros(0)
        f_roles = {1: ("f0",), 2: ("eta",), 3: ("eta", "k")}.get(kind, ())
        if has_s and f_roles and all(roles.get(r, ("fixed",))[0] == "fixed" for r in f_roles):
            one = np.zeros((1, 1))
            p1, p2 = self._fresnel_params(one)
            self.fixed_f = np.empty(self.wi.shape[0])
            _fixed_fresnel(self.wi, self.wo, kind, float(p1[0]), float(p2[0]), self.K,
                           self.fixed_f)

    def _column(self, theta, role, default=0.0):
        how = self.roles.get(role)
        if how is None:
            return np.full(theta.shape[0], default)
        if how[0] == "col":
            return np.ascontiguousarray(theta[:, how[1]])
        return np.full(theta.shape[0], float(how[1]))

    def _diffuse(self, theta):
        """kd per walker: (W, 1) shared or (W, L) per band."""
        how = self.roles.get("kd")
        w = theta.shape[0]
        if how is None:
            return np.zeros((w, 1))
        if how[0] == "col":
            return np.ascontiguousarray(theta[:, how[1]][:, None])
        if how[0] == "cols":
            return np.ascontiguousarray(theta[:, how[1]:how[1] + how[2]])
        return np.ascontiguousarray(np.broadcast_to(np.atleast_1d(how[1]), (w, np.size(how[1]))))

    def _fresnel_params(self, theta):
        """(p1, p2) per walker in the kernels' convention (brdf.models.kernels._fresnel)."""
        kind = self.flags[4]
        if kind == 3:
            eta, k = self._column(theta, "eta", 1.0), self._column(theta, "k")
            p1, p2 = eta * eta - k * k, 4.0 * eta * eta * k * k
        elif kind == 2:
            eta = self._column(theta, "eta", 1.0)
            p1, p2 = eta, 1.0 / (eta * eta)
        elif kind == 1:
            p1, p2 = self._column(theta, "f0"), np.zeros(theta.shape[0])
        else:
            p1 = p2 = np.zeros(theta.shape[0])
        return p1, p2

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        has_d, has_s, dist, corr, kind = self.flags
        kd = self._diffuse(theta)
        alpha = self._column(theta, "alpha", 1.0)
        p1, p2 = self._fresnel_params(theta)
        post = self.post
        n = post.layout.n_free
        disc = np.zeros(theta.shape[0])
        noise = np.zeros(theta.shape[0])
        for j, name in enumerate(post.extra):
            if name == "discrepancy":
                disc = np.ascontiguousarray(theta[:, n + j])
            else:
                noise = np.ascontiguousarray(theta[:, n + j])
        out = np.empty(theta.shape[0])
        _loglike(self.wi, self.wo, self.y, self.inv_var, self.log_var, post.fref2_2d, self.mask,
                 kd, alpha,
                 np.ascontiguousarray(p1), np.ascontiguousarray(p2), self.fixed_f, disc, noise,
                 has_d, has_s,
                 dist, corr, kind, post.likelihood == "student_t", post.nu, post._c_t, self.K,
                 out)
        return out


_SPEC_ROLES = {"alpha": "alpha", "eta": "eta", "k": "k", "f0": "f0"}


def compile_batch(post) -> BatchLikelihood | None:
    """A :class:`BatchLikelihood` for ``post``'s model, or ``None`` when not covered."""
    found = analyse(post)
    return None if found is None else BatchLikelihood(post, *found)


def analyse(post):
    """``(roles, has_d, has_s, dist, corr, kind)`` of ``post``'s model, or ``None``.

    ``roles`` maps a kernel role (``kd``, ``alpha``, ``eta``, ``k``, ``f0``) to
    ``("col", j)`` (free parameter ``j``), ``("cols", j, n)`` (a per-band diffuse
    albedo) or ``("fixed", value)``.
    """
    layout = post.layout
    model = layout.model
    comps = model.components if getattr(model, "name", "") == "sum" else [model]
    prefixes = model.labels if getattr(model, "name", "") == "sum" else [""]
    if not 1 <= len(comps) <= 2:
        return None
    col = {e.name: e for e in layout.entries}
    n_l = 1 if post.data.values.ndim == 1 else post.data.values.shape[1]
    roles: dict = {}
    has_d = has_s = False
    dist, corr, kind = 0, True, 0
    for prefix, c in zip(prefixes, comps, strict=True):
        name = getattr(c, "name", "")
        if name == "lambert" and not has_d:
            has_d, mapping = True, {"albedo": "kd"}
        elif name in ("ggx", "beckmann") and not has_s:
            opts = c.options
            if opts.get("anisotropic"):
                return None
            has_s, mapping = True, dict(_SPEC_ROLES)
            dist = 0 if name == "ggx" else 1
            corr = opts.get("shadowing") == "correlated"
            kind = FRESNEL_KINDS[opts.get("fresnel")]
        else:
            return None
        for p in c.params:
            role = mapping.get(p.name)
            if role is None:
                return None
            full = f"{prefix}.{p.name}" if prefix else p.name
            if full in col:
                e = col[full]
                if full in layout.band_names:
                    if role != "kd" or e.size != n_l:
                        return None  # only the diffuse albedo may vary per band
                    roles[role] = ("cols", e.start, e.size)
                else:
                    roles[role] = ("col", e.start)
            else:
                v = layout.fixed.get(full)
                if np.ndim(v) == 0:
                    roles[role] = ("fixed", float(v))
                elif role == "kd" and np.size(v) == n_l:
                    roles[role] = ("fixed", np.asarray(v, dtype=float))
                else:
                    return None
    return roles, has_d, has_s, dist, corr, kind
