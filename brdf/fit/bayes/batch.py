"""The compiled log-likelihood of a batch of walkers, for the common lobes.

emcee hands the log-posterior all walkers at once.  Evaluating the model walker
by walker costs a kernel launch, parameter validation and an (N, L) temporary
each; :class:`BatchLikelihood` instead prepares the dataset once (the
parameter-free geometry of every sample or aperture point, the inverse
variances, the squared reference values) and evaluates every walker in one call
of :func:`brdf.fit.bayes.kernel.loglike`, with the microfacet and Fresnel
arithmetic of :mod:`brdf.models.kernels`.

Covered: ``lambert``, isotropic ``ggx`` / ``beckmann`` (any Fresnel kind,
either shadowing) and their sum ``lambert + ggx|beckmann``, with the
diffuse albedo shared or one value per band and every other parameter one
scalar shared by all bands, with or without the discrepancy / noise terms and
the instrument's apertures, Gaussian or Student-t.  :func:`analyse` finds the
kernel roles of a model (``None`` when not covered:
:class:`~brdf.fit.bayes.likelihood.LogPosterior` then evaluates the model walker
by walker).  The Gaussian likelihood with amplitudes integrated out is
:class:`brdf.fit.bayes.marginal.GaussianBatch`.
"""

from __future__ import annotations

import math

import numpy as np

from ..._jit import njit
from ...models.kernels import FRESNEL_KINDS, constants
from ...models.primitives import fresnel_term
from . import kernel

__all__ = ["analyse", "BatchLikelihood"]

_OPTS = dict(error_model="numpy", fastmath=False, cache=True)


@njit(**_OPTS)
def _fixed_fresnel(wi, wo, kind, p1, p2, K, out):
    """Fresnel factor of every sample for parameters that no walker changes."""
    for i in range(wi.shape[0]):
        hx = wi[i, 0] + wo[i, 0]
        hy = wi[i, 1] + wo[i, 1]
        hz = wi[i, 2] + wo[i, 2]
        c = K[1] * math.sqrt(hx * hx + hy * hy + hz * hz)  # wi . h, as in _geometry
        out[i] = fresnel_term(kind, c, p1, p2, K)


class BatchLikelihood:
    """ln L of natural parameter rows theta (W, D) in one compiled call.

    Parameters
    ----------
    post : LogPosterior
        Supplies the data, the likelihood (Gaussian or Student-t) and the error-model terms.
    found : tuple
        :func:`analyse` of the model: ``(roles, has_d, has_s, dist, corr, kind)``.
    forward : InstrumentForward, optional
        Aperture points of the samples (default: each sample's own directions).
    """

    #: amplitudes integrated out (none here; :class:`~.marginal.GaussianBatch` sets them)
    m = 0
    lin_kd = lin_f0 = False

    def __init__(self, post, found, forward=None):
        roles, has_d, has_s, dist, corr, kind = found
        d = post.data
        self.post, self.roles = post, roles  # role -> ("col", j) | ("fixed", value) | ...
        self.flags = (has_d, has_s, dist, corr, kind)
        m = d.mask if d.mask.ndim == 2 else d.mask[:, None]
        y = d.values if d.values.ndim == 2 else d.values[:, None]
        self.mask = np.ascontiguousarray(m)
        self.y = np.ascontiguousarray(np.where(m, y, 0.0), dtype=np.float64)
        if d.sigma is None:
            self.sig2 = np.zeros_like(self.y)
        else:
            s = d.sigma if d.sigma.ndim == 2 else d.sigma[:, None]
            self.sig2 = np.ascontiguousarray(np.where(m, s * s, 1.0), dtype=np.float64)
        with np.errstate(divide="ignore"):
            self.iv0 = np.where(self.sig2 > 0, 1.0 / self.sig2, 0.0)
            self.lv0 = np.where(self.sig2 > 0, np.log(self.sig2), -np.inf)
        # Σ ln σ² in the kernel's order (cumsum adds one value at a time, as the loop did)
        lv = self.lv0[self.mask]
        self.slv0 = float(np.cumsum(lv)[-1]) if lv.size else 0.0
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
        self.geo = np.empty((self.pwi.shape[0], kernel.N_GEO))
        kernel.geometry(self.pwi, self.pwo, self.K, self.geo)
        self.student = post.likelihood == "student_t"
        self.lo = self.hi = self.p0 = self.mu0 = np.zeros(0)
        self.log_prior_const = 0.0
        self.fixed_f = np.zeros(0)
        self._cfg = None  # the kernel's configuration, built at the first call
        self._fixed_factors()

    def _fixed_factors(self):
        """Fresnel factors of the points when no walker changes the Fresnel parameters."""
        has_d, has_s, dist, corr, kind = self.flags
        f_roles = {1: ("f0",), 2: ("eta",), 3: ("eta", "k")}.get(kind, ())
        if (has_s and f_roles and not self.lin_f0
                and all(self.roles.get(r, ("fixed",))[0] == "fixed" for r in f_roles)):
            p1, p2 = self._fresnel_params(np.zeros((1, 1)))
            self.fixed_f = np.empty(self.pwi.shape[0])
            _fixed_fresnel(self.pwi, self.pwo, kind, float(p1[0]), float(p2[0]), self.K,
                           self.fixed_f)

    def _column(self, theta, role, default=0.0):
        how = self.roles.get(role)
        if how is None:
            return np.full(theta.shape[0], default)
        if how[0] == "col":
            return np.ascontiguousarray(theta[:, how[1]])
        return np.full(theta.shape[0], float(how[1]))

    def _fresnel_params(self, theta):
        """(p1, p2) per walker in the kernels' convention (brdf.models.primitives.fresnel_term)."""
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

    def _config(self):
        """The kernel's integer and float configuration (:data:`.kernel.ICFG`, ``FCFG``)."""
        has_d, has_s, dist, corr, kind = self.flags
        post = self.post
        n = post.layout.n_free
        cols, vals = {}, {}
        n_cols = {}
        for role, default in (("alpha", 1.0), ("eta", 1.0), ("k", 0.0), ("f0", 0.0)):
            how = self.roles.get(role)
            cols[role] = how[1] if how is not None and how[0] in ("col", "cols") else -1
            n_cols[role] = how[2] if how is not None and how[0] == "cols" else 1
            vals[role] = float(how[1]) if how is not None and how[0] == "fixed" else default
        how = self.roles.get("kd")
        kd_fixed = np.zeros(1)
        if how is None:
            kd_mode, kd_col, kd_n = 0, -1, 1
        elif how[0] == "col":
            kd_mode, kd_col, kd_n = 1, how[1], 1
        elif how[0] == "cols":
            kd_mode, kd_col, kd_n = 2, how[1], how[2]
        else:
            kd_fixed = np.ascontiguousarray(np.atleast_1d(how[1]), dtype=np.float64)
            kd_mode, kd_col, kd_n = 3, -1, kd_fixed.size
        extra = {name: n + j for j, name in enumerate(post.extra)}
        icfg = dict(has_d=has_d, has_s=has_s, dist=dist, corr=corr, kind=kind,
                    lin_kd=self.lin_kd, lin_f0=self.lin_f0, m=self.m, student=self.student,
                    c_alpha=cols["alpha"], c_eta=cols["eta"], c_k=cols["k"], c_f0=cols["f0"],
                    kd_mode=kd_mode, kd_col=kd_col, kd_n=kd_n,
                    c_disc=extra.get("discrepancy", -1), c_noise=extra.get("noise", -1),
                    eta_n=n_cols["eta"], k_n=n_cols["k"])
        fcfg = dict(slv0=self.slv0, nu=post.nu, c_t=post._c_t, v_alpha=vals["alpha"],
                    v_eta=vals["eta"], v_k=vals["k"], v_f0=vals["f0"])
        mw = max(self.m, 1)
        return (np.array([int(icfg[k]) for k in kernel.ICFG], dtype=np.int64),
                np.array([float(fcfg[k]) for k in kernel.FCFG]), kd_fixed,
                np.zeros((1, mw)), np.zeros((1, mw, mw)))

    def _run(self, theta, want):
        if self._cfg is None:
            self._cfg = self._config()
        icfg, fcfg, kd_fixed, mean, linv = self._cfg
        theta = np.ascontiguousarray(theta, dtype=np.float64)
        nw = theta.shape[0]
        out = np.empty(nw)
        if want:
            mw = max(self.m, 1)
            mean, linv = np.zeros((nw, mw)), np.zeros((nw, mw, mw))
        kernel.loglike(self.geo, self.pw, self.seg, self.dbase, self.y, self.sig2, self.iv0,
                       self.lv0, self.post.fref2_2d, self.mask, theta, icfg, fcfg, kd_fixed,
                       self.fixed_f, self.p0, self.mu0, self.lo, self.hi, self.K, want, out,
                       mean, linv)
        if self.log_prior_const:
            out += self.log_prior_const
        return out, mean, linv

    def __call__(self, theta: np.ndarray) -> np.ndarray:
        """ln p(y | θ) of natural rows ``theta`` (W, D) (amplitude columns ignored)."""
        return self._run(theta, False)[0]


_SPEC_ROLES = {"alpha": "alpha", "eta": "eta", "k": "k", "f0": "f0"}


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
                    per_band_ok = role == "kd" or (role in ("eta", "k") and kind in (2, 3))
                    if not per_band_ok or e.size != n_l:
                        return None  # the albedo, eta and k may vary per band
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
