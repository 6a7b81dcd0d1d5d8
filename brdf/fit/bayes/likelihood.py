"""The log-posterior sampled by :func:`brdf.fit.sample`.

Likelihood from the dataset's noise model, per value ``y`` with standard
uncertainty ``σ`` and model value ``f``:

- ``"gaussian"``: ``r = (y - f) / σ_tot``, ``ln L = Σ -r²/2 - ln σ_tot``;
- ``"student_t"`` (outliers): ``ln L = Σ ln Γ((ν+1)/2) - ln Γ(ν/2) - ½ ln(νπ)
  - ln σ_tot - (ν+1)/2 · ln(1 + r²/ν)``;

with ``σ_tot² = σ² + (δ f_ref)² + σ_n²``: ``δ`` is the optional *model-discrepancy*
term (a fractional error of the model itself, sampled, log-uniform on
[1e-4, 1]) scaled by the *reference* model values ``f_ref`` (the least-squares
fit: a variance that does not move with the walker, so a walker cannot buy a
smaller penalty by shrinking ``f``, and the linear amplitudes stay Gaussian), and
``σ_n`` an absolute noise level sampled when the data carry no uncertainties
(log-uniform on [1e-6, 10] · max |y|).

With the instrument (``forward``, :mod:`.forward`) ``f`` is the model averaged
over the apertures as the goniometer measured it.

Linear amplitudes (``linear=True``, Gaussian likelihood, models the compiled
kernel covers): a diffuse albedo and Schlick's ``f0`` are integrated out
exactly (:mod:`.marginal`); the sampler walks only the other parameters and
:meth:`LogPosterior.complete` draws the amplitudes from their conditional.

Coordinates: ``s = ln θ`` for log-declared parameters (roughness, exponents),
``θ`` otherwise; a conductor's free ``(eta, k)`` are sampled as Gulbrandsen's
``(r, g)`` (``fresnel="rg"``, :mod:`.fresnel_rg`).  Priors are stated in the
user's parameters; every change of variables adds its log-Jacobian
(:mod:`brdf.fit.bayes.priors`).  :class:`LogPosterior` evaluates a whole batch of
walkers at once (emcee ``vectorize=True``); outside the prior's support a
walker gets ``-inf`` without a model evaluation.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import gammaln

from ..._jit import njit
from ...errors import BRDFValueError
from ..data import FitData
from ..layout import Layout, with_values
from . import fresnel_rg
from .batch import BatchLikelihood, analyse
from .marginal import GaussianBatch
from .priors import Prior

__all__ = ["LogPosterior", "LIKELIHOODS", "FRESNEL_COORDINATES", "KERNELS"]

LIKELIHOODS = ("gaussian", "student_t")
FRESNEL_COORDINATES = ("rg", "eta_k")
#: how LogPosterior turns coordinates into natural values and the log prior
KERNELS = ("compiled", "numpy")
DISCREPANCY_RANGE = (1e-4, 1.0)
NOISE_RANGE = (1e-6, 10.0)  # times max |y|


@njit(cache=True)
def _prepare(s, sampled_idx, log_coord, n_free, noise_scale, je, jk, ci, box_cols, box_lo,
             box_hi, const, rg_c, rg_box, theta, lp):  # pragma: no cover - compiled
    """:meth:`LogPosterior.natural` and :meth:`LogPosterior.log_prior` of a batch in one
    pass, for box priors (flat in the sampler's coordinates) and uniform priors on a
    conductor's (eta, k) sampled as (r, g) (``je`` < 0: none); ``noise_scale`` > 0
    scales the last (noise) column."""
    n_w = s.shape[0]
    n_s = sampled_idx.shape[0]
    n_full = theta.shape[1]
    for w in range(n_w):
        for j in range(n_free):
            theta[w, j] = math.nan
        for c in range(n_s):
            j = sampled_idx[c]
            theta[w, j] = math.exp(s[w, c]) if log_coord[j] else s[w, c]
        for j in range(n_free, n_full):
            theta[w, j] = math.exp(s[w, n_s + j - n_free])
        if noise_scale > 0.0:
            theta[w, n_full - 1] *= noise_scale
        v = const
        for b in range(box_cols.shape[0]):
            x = s[w, box_cols[b]]
            if not (x >= box_lo[b] and x <= box_hi[b]):
                v = -math.inf
        if je >= 0:
            e, k = fresnel_rg.rg_one(theta[w, je], theta[w, jk])
            theta[w, je] = e
            theta[w, jk] = k
            v = v + fresnel_rg.uniform_one(s[w, ci], e, k, rg_c, rg_box[0], rg_box[1],
                                           rg_box[2], rg_box[3])
        lp[w] = v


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
        Use the compiled kernels (:mod:`.batch`, :mod:`.marginal`) where they cover
        the model (default); ``False`` always evaluates the model walker by walker.
    linear : bool
        Integrate the linear amplitudes out (Gaussian likelihood, compiled models).
    fresnel : {"rg", "eta_k"}
        Coordinates of a conductor's free ``(eta, k)``.
    forward : InstrumentForward, optional
        The instrument's aperture average (:mod:`.forward`).
    reference : model, optional
        ``f_ref`` of the discrepancy term (default: the layout's model).
    kernel : {"compiled", "numpy"}
        How coordinates become natural values and the log prior: in one compiled pass
        where the priors allow it (default), or always with NumPy (the reference path
        the compiled one is tested against).
    """

    def __init__(self, layout: Layout, data: FitData, priors: dict, *, likelihood="gaussian",
                 nu: float = 4.0, discrepancy: bool = False, batched: bool = True,
                 linear: bool = False, fresnel: str = "eta_k", forward=None, reference=None,
                 kernel: str = "compiled"):
        if likelihood not in LIKELIHOODS:
            raise BRDFValueError(f"likelihood must be one of {LIKELIHOODS}; got {likelihood!r}")
        if not (isinstance(nu, int | float) and nu > 0 and math.isfinite(nu)):
            raise BRDFValueError(f"nu (Student-t degrees of freedom) must be > 0; got {nu!r}")
        if fresnel not in FRESNEL_COORDINATES:
            raise BRDFValueError(f"fresnel must be one of {FRESNEL_COORDINATES}; got {fresnel!r}")
        if kernel not in KERNELS:
            raise BRDFValueError(f"kernel must be one of {KERNELS}; got {kernel!r}")
        self.layout, self.data, self.likelihood, self.nu = layout, data, likelihood, float(nu)
        self._args = dict(likelihood=likelihood, nu=nu, discrepancy=discrepancy,
                          batched=batched, fresnel=fresnel, forward=forward,
                          reference=reference, kernel=kernel)
        self.priors: dict[str, Prior] = priors
        self.discrepancy = bool(discrepancy)
        self.forward = forward
        self.reference = layout.model if reference is None else reference
        self.noise = data.sigma is None
        m = data.mask
        self._y = data.values[m]
        self._sigma2 = None if self.noise else data.sigma[m] ** 2
        if not self.noise and np.any(self._sigma2 <= 0):
            raise BRDFValueError("data sigma must be > 0 everywhere for a likelihood; found zeros")
        ymax = float(np.max(np.abs(self._y))) if self._y.size else 1.0
        self._noise_scale = ymax if ymax > 0 else 1.0
        covered = analyse(self)
        found = covered if batched else None
        self._band_free = covered is not None
        fref = self.reference_values(data) if self.discrepancy else np.zeros(data.values.shape)
        f2 = np.where(m, fref, 0.0) ** 2
        self.fref2_2d = np.ascontiguousarray(f2 if f2.ndim == 2 else f2[:, None], dtype=float)
        self._fref2 = f2[m]
        n_free = layout.n_free
        self._free_names = [e.name for e in layout.entries for _ in range(e.size)]
        # coordinates of every free entry
        self.log_coord = np.zeros(n_free, dtype=bool)
        for e in layout.entries:
            self.log_coord[e.slice] = bool(getattr(e.decl, "log", False)) and e.decl.lower > 0
        self.rg = self._rg_pair() if fresnel == "rg" else None
        if self.rg is not None:
            self.log_coord[list(self.rg)] = False
        self.extra: list[str] = []
        if self.discrepancy:
            self.extra.append("discrepancy")
        if self.noise:
            self.extra.append("noise")
        self.labels = list(layout.labels) + self.extra
        self._c_t = (gammaln((self.nu + 1) / 2) - gammaln(self.nu / 2)
                     - 0.5 * math.log(self.nu * math.pi))
        self.n_evals = 0
        self._batch = None
        self.linear_idx = np.zeros(0, dtype=int)
        if found is not None and likelihood == "gaussian":
            roles = self._linear_roles(found) if linear else []
            self._batch = GaussianBatch(self, found, roles, forward)
            self.linear_idx = self._batch.columns
            if self.linear_idx.size == n_free:  # nothing left to walk: sample them all
                self._batch = GaussianBatch(self, found, [], forward)
                self.linear_idx = np.zeros(0, dtype=int)
        elif found is not None:  # Student-t, with or without the instrument
            self._batch = BatchLikelihood(self, found, forward)
        self.sampled_idx = np.setdiff1d(np.arange(n_free), self.linear_idx)
        self.linear_labels = [layout.labels[j] for j in self.linear_idx]
        self.sampled_labels = [layout.labels[j] for j in self.sampled_idx] + self.extra
        self.ndim = self.sampled_idx.size + len(self.extra)
        self._fast = self._fast_plan() if kernel == "compiled" else None

    # ------------------------------------------------------------ set-up
    def free_name_of(self, j: int) -> str:
        """Parameter name of free entry ``j``."""
        return self._free_names[j]

    def _rg_pair(self):
        """(j_eta, j_k) of a conductor lobe whose eta and k are both free scalars."""
        cols = {e.name: e for e in self.layout.entries if e.size == 1}
        for name, e in cols.items():
            if name == "eta" or name.endswith(".eta"):
                k_name = name[:-3] + "k"
                comp = _component(self.layout.model, name)
                if (k_name in cols and comp is not None
                        and comp.options.get("fresnel") == "conductor"):
                    return e.start, cols[k_name].start
        return None

    def _linear_roles(self, found) -> list[str]:
        """Kernel roles that are linear amplitudes with a conjugate prior here."""
        roles, has_d, has_s, dist, corr, kind = found
        out = []
        for role, ok in (("kd", has_d), ("f0", has_s and kind == 1)):
            how = roles.get(role)
            if not ok or how is None or how[0] == "fixed":
                continue
            prior = self.priors[self.free_name_of(how[1])]
            if prior.kind in ("uniform", "normal") and not self.log_coord[how[1]]:
                out.append(role)
        return out

    def joint(self) -> LogPosterior:
        """The same posterior with every parameter walked (no amplitude integrated out):
        its density at a completed draw is the joint log posterior of that draw."""
        if not self.linear:
            return self
        return LogPosterior(self.layout, self.data, self.priors, linear=False, **self._args)

    @property
    def linear(self) -> bool:
        """Whether amplitudes are integrated out."""
        return self.linear_idx.size > 0

    # ------------------------------------------------------------ mapping
    def _full(self, s: np.ndarray) -> np.ndarray:
        """Sampler coordinates (..., ndim) -> full coordinate rows (..., n_free + extras)."""
        s = np.asarray(s, dtype=float)
        n = self.layout.n_free
        out = np.full(s.shape[:-1] + (n + len(self.extra),), np.nan)
        out[..., self.sampled_idx] = s[..., :self.sampled_idx.size]
        out[..., n:] = s[..., self.sampled_idx.size:]
        return out

    def natural(self, s: np.ndarray) -> np.ndarray:
        """Natural values θ (..., n_free + extras) of sampler coordinates ``s``.

        Integrated-out amplitudes are NaN (:meth:`complete` draws them).
        """
        full = self._full(s)
        out = full.copy()
        n = self.layout.n_free
        with np.errstate(over="ignore", invalid="ignore"):
            out[..., :n] = np.where(self.log_coord, np.exp(full[..., :n]), full[..., :n])
            out[..., n:] = np.exp(full[..., n:])
            if self.rg is not None:
                je, jk = self.rg
                if full.ndim == 2:  # the sampler's batch: compiled
                    out[:, je], out[:, jk] = fresnel_rg.rg_to_eta_k_fast(full[:, je],
                                                                         full[:, jk])
                else:
                    out[..., je], out[..., jk] = fresnel_rg.rg_to_eta_k(full[..., je],
                                                                        full[..., jk])
        if self.noise:
            out[..., -1] *= self._noise_scale
        return out

    def coordinates(self, theta: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`natural`: full natural rows -> sampler coordinates (..., ndim)."""
        theta = np.array(theta, dtype=float)
        n = self.layout.n_free
        if self.noise:
            theta[..., -1] /= self._noise_scale
        s = theta.copy()
        with np.errstate(divide="ignore", invalid="ignore"):
            s[..., :n] = np.where(self.log_coord, np.log(theta[..., :n]), theta[..., :n])
            s[..., n:] = np.log(theta[..., n:])
            if self.rg is not None:
                je, jk = self.rg
                s[..., je], s[..., jk] = fresnel_rg.eta_k_to_rg(theta[..., je], theta[..., jk])
        keep = np.concatenate([self.sampled_idx, np.arange(n, n + len(self.extra))])
        return s[..., keep]

    def complete(self, s: np.ndarray, rng: np.random.Generator,
                 chunk: int = 4096) -> np.ndarray:
        """Natural rows of ``s`` (..., ndim) with the amplitudes drawn from their conditional."""
        theta = self.natural(s)
        if not self.linear:
            return theta
        flat = theta.reshape(-1, theta.shape[-1])
        for a in range(0, flat.shape[0], chunk):
            flat[a:a + chunk] = self._batch.draw(flat[a:a + chunk], rng)
        return flat.reshape(theta.shape)

    def values(self, theta: np.ndarray) -> dict:
        """Model values ``{name: value}`` (fixed ones included) of natural θ (D,)."""
        out = dict(self.layout.fixed)
        for e in self.layout.entries:
            v = theta[e.slice]
            out[e.name] = v.copy() if e.name in self.layout.band_names else float(v[0])
        return out

    def model_at(self, theta: np.ndarray):
        return with_values(self.layout.model, self.values(theta))

    def _fast_plan(self):
        """Arguments of :func:`_prepare` when the priors allow it (else ``None``)."""
        if self._batch is None:
            return None
        self._prior_plan()
        if self._general:
            return None
        je = jk = ci = -1
        rg_c, rg_box = 0.0, np.zeros(4)
        if self.rg is not None:
            je, jk = self.rg
            pe, pk = self.priors[self.free_name_of(je)], self.priors[self.free_name_of(jk)]
            if not pe.kind == pk.kind == "uniform":
                return None
            ci = int(np.searchsorted(self.sampled_idx, je))
            (lo_e, hi_e), (lo_k, hi_k) = pe.support, pk.support
            rg_c = -math.log(hi_e - lo_e) - math.log(hi_k - lo_k)
            rg_box = np.array([lo_e, hi_e, lo_k, hi_k], float)
        cols, lo, hi, const = self._box
        return (np.ascontiguousarray(self.sampled_idx, dtype=np.int64), self.log_coord,
                self.layout.n_free, self._noise_scale if self.noise else 0.0, je, jk, ci,
                cols.astype(np.int64), lo, hi, float(const), rg_c, rg_box)

    # ------------------------------------------------------------- prior
    def _prior_plan(self):
        """Split the sampled coordinates into boxes (flat in s) and general densities."""
        box_lo, box_hi, general, const = [], [], [], 0.0
        rg = () if self.rg is None else self.rg
        for col, j in enumerate(self.sampled_idx.tolist()):
            if j in rg:
                continue
            prior = self.priors[self.free_name_of(j)]
            lo, hi = prior.support
            logc = bool(self.log_coord[j])
            if prior.kind == "uniform" and not logc:
                box_lo.append(lo)
                box_hi.append(hi)
                const -= math.log(hi - lo)
            elif prior.kind == "loguniform" and logc:
                box_lo.append(math.log(lo))
                box_hi.append(math.log(hi))
                const -= math.log(math.log(hi / lo))
            else:
                general.append((col, prior, logc))
                continue
            general.append((col, None, None))
        n_s = self.sampled_idx.size
        for j, name in enumerate(self.extra):
            lo, hi = DISCREPANCY_RANGE if name == "discrepancy" else NOISE_RANGE
            general.append((n_s + j, None, None))
            box_lo.append(math.log(lo))
            box_hi.append(math.log(hi))
        cols = np.array([c for c, p, _ in general if p is None], dtype=int)
        self._box = (cols, np.array(box_lo, float), np.array(box_hi, float), const)
        self._general = [(c, p, lc) for c, p, lc in general if p is not None]

    def log_prior(self, s: np.ndarray, theta: np.ndarray | None = None) -> np.ndarray:
        """ln prior density in the sampler coordinates ``s`` (W, ndim) -> (W,).

        Stated in the user's parameters; the Jacobian of every change of variables
        is included, so sampling this density alone reproduces the stated priors.
        ``theta``: :meth:`natural` of ``s`` when already computed.
        """
        s = np.atleast_2d(np.asarray(s, dtype=float))
        if not hasattr(self, "_box"):
            self._prior_plan()
        cols, lo, hi, const = self._box
        x = s[:, cols]
        lp = np.where(np.all((x >= lo) & (x <= hi), axis=1), const, -np.inf)
        for col, prior, logc in self._general:
            lp = lp + prior.logpdf_s(s[:, col], logc)
        if self.rg is not None:
            je, jk = self.rg
            if theta is None:
                theta = self.natural(s)
            eta, k = theta[:, je], theta[:, jk]
            ci = int(np.searchsorted(self.sampled_idx, je))
            pe, pk = self.priors[self.free_name_of(je)], self.priors[self.free_name_of(jk)]
            if pe.kind == pk.kind == "uniform":  # the default priors: compiled
                return lp + fresnel_rg.uniform_log_prior(s[:, ci], eta, k, pe.support,
                                                         pk.support)
            ok = np.isfinite(eta) & np.isfinite(k)
            eta, k = np.where(ok, eta, -1.0), np.where(ok, k, -1.0)
            part = (pe.logpdf(eta) + pk.logpdf(k) + fresnel_rg.log_jacobian(s[:, ci], eta, k))
            lp = lp + np.where(ok, part, -np.inf)
        return lp

    # --------------------------------------------------------- likelihood
    def eval_model(self, model, data: FitData, forward=None) -> np.ndarray:
        """Values of ``model`` at the samples of ``data``, shaped like the data's values.

        ``forward``: the instrument of ``data`` (default: the likelihood's own for its
        own data, none otherwise).  Band averaging is skipped for the models the
        compiled kernels cover (none of their parameters varies within a band).
        """
        fwd = self.forward if (forward is None and data is self.data) else forward
        if fwd is not None:
            f = fwd.values(model, data.wavelengths, bands=not self._band_free)
        else:
            f = np.asarray(model.eval(data.wi, data.wo, wavelength=data.wavelengths), float)
        if f.shape != data.values.shape:
            if f.ndim == 1 and data.values.ndim == 2:
                f = np.broadcast_to(f[:, None], data.values.shape)
            else:
                raise BRDFValueError(
                    f"model returned values of shape {f.shape}; the data have {data.values.shape}"
                )
        return f

    def reference_values(self, data: FitData, forward=None) -> np.ndarray:
        """``f_ref`` of the discrepancy term at the samples of ``data``."""
        return self.eval_model(self.reference, data, forward)

    def model_values(self, theta: np.ndarray, data: FitData | None = None,
                     forward=None) -> np.ndarray:
        """f at the samples of ``data`` (default: the likelihood's), shaped like its values."""
        d = self.data if data is None else data
        self.n_evals += 1
        return self.eval_model(self.model_at(theta), d, forward)

    def extra_variances(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(δ², σ_n²) per natural row of ``theta`` (zeros for absent terms)."""
        n = self.layout.n_free
        d2 = np.zeros(theta.shape[0])
        s2 = np.zeros(theta.shape[0])
        for j, name in enumerate(self.extra):
            if name == "discrepancy":
                d2 = np.ascontiguousarray(theta[:, n + j] ** 2)
            else:
                s2 = np.ascontiguousarray(theta[:, n + j] ** 2)
        return d2, s2

    def total_variance(self, theta: np.ndarray, sigma2: np.ndarray | None = None,
                       fref2: np.ndarray | None = None) -> np.ndarray:
        """σ_tot² of the flat (masked) values for natural θ (with its error-model entries).

        ``sigma2`` and ``fref2`` are the samples' own variance σ² and squared reference
        values (default: the likelihood's data; pass another dataset's to predict it,
        e.g. held-out samples).
        """
        base = self._sigma2 if sigma2 is None else sigma2
        ref2 = self._fref2 if fref2 is None else fref2
        var = np.zeros_like(ref2) if base is None else np.array(base, dtype=float)
        d2, s2 = self.extra_variances(np.atleast_2d(theta))
        return var + d2[0] * ref2 + s2[0]

    def log_likelihood_of(self, f: np.ndarray, theta: np.ndarray) -> float:
        """ln L of flat model values ``f`` (the masked data entries)."""
        var = self.total_variance(theta)
        if not np.all(var > 0):
            return -np.inf
        r2 = (self._y - f) ** 2 / var
        half_log_var = 0.5 * np.log(var)
        if self.likelihood == "gaussian":
            return float(-0.5 * np.sum(r2) - np.sum(half_log_var))
        tail = 0.5 * (self.nu + 1) * np.log1p(r2 / self.nu)
        return float(np.sum(self._c_t - half_log_var - tail))

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """ln posterior of walkers ``s`` (W, ndim) -> (W,) (emcee ``vectorize=True``)."""
        s = np.atleast_2d(np.asarray(s, dtype=float))
        if self._fast is not None:  # natural values and prior in one compiled pass
            theta = np.empty((s.shape[0], self.layout.n_free + len(self.extra)))
            lp = np.empty(s.shape[0])
            _prepare(np.ascontiguousarray(s), *self._fast, theta, lp)
            ok = lp > -np.inf
            if ok.all():
                ll = self._batch(theta)
                self.n_evals += s.shape[0]
                return lp + np.where(np.isfinite(ll), ll, -np.inf)
        else:
            theta = self.natural(s)
            lp = self.log_prior(s, theta)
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


def _component(model, name: str):
    """The component of ``model`` owning parameter ``name`` (``ggx.eta`` or ``eta``)."""
    if getattr(model, "name", "") == "sum":
        prefix = name.split(".")[0]
        for lab, c in zip(model.labels, model.components, strict=True):
            if lab == prefix:
                return c
        return None
    return model
