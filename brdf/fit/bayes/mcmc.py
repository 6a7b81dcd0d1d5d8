"""Bayesian parameter estimation with emcee: :func:`sample`.

The least-squares fit (:func:`brdf.fit.fit`) starts the walkers in a small
ball around its optimum, scaled by its standard errors.  Several *independent*
ensembles (default 4) run side by side; every ``check_every`` steps the
integrated autocorrelation time τ of every ensemble is measured, and the run
stops when

- every ensemble's chain is longer than ``tau_factor`` · τ (default 50),
- τ changed by less than ``tau_rtol`` (1 %) since the last check, and
- the rank-normalised R-hat across the ensembles is below ``rhat_target``
  (1.01) for every parameter,

or when the budget ``max_steps`` is spent; then the result says plainly that it
has **not converged** and which test failed.  Burn-in is 2 τ_max and the
thinning τ_min / 2 (emcee's advice).

Chains persist in emcee's HDF5 layout (:mod:`brdf.fit.bayes.chains`), one group per
run and ensemble; calling :func:`sample` again with the same ``backend`` and
``run`` resumes the run where it stopped and continues the same chains.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import emcee
import numpy as np
from tqdm.auto import tqdm

from ..._checks import describe
from ..._threads import numba_threads
from ...errors import BRDFValueError
from ..data import FitData, as_fit_data
from ..least_squares import _auto_threads, fit
from . import diagnostics
from .chains import BufferedHDFBackend, run_group
from .likelihood import LogPosterior
from .posterior import Posterior, predictive_coverage
from .priors import resolve_priors

__all__ = ["sample"]


def _check_int(value, name, lo):
    if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < lo:
        raise BRDFValueError(f"{name} must be an integer >= {lo}; got {describe(value)}")
    return int(value)


def _split(fd: FitData, holdout: float, rng: np.random.Generator):
    """(training data, held-out data or None): a random ``holdout`` fraction of the samples."""
    if not (0.0 <= holdout < 1.0):
        raise BRDFValueError(f"holdout must be a fraction in [0, 1); got {holdout!r}")
    n_hold = int(round(holdout * fd.n_samples))
    if n_hold < 5 or fd.n_samples - n_hold < 5:
        return fd, None
    order = rng.permutation(fd.n_samples)
    return fd.subset(np.sort(order[n_hold:])), fd.subset(np.sort(order[:n_hold]))


def _initial_ball(post: LogPosterior, start, n_walkers: int, ball: float, rng) -> np.ndarray:
    """Walkers around the least-squares optimum (in sampler coordinates), all in support."""
    theta0 = np.concatenate([start.theta, np.zeros(len(post.extra))])
    err = np.concatenate([np.sqrt(np.abs(np.diag(start.covariance))), np.zeros(len(post.extra))])
    n = post.layout.n_free
    for j, name in enumerate(post.extra):
        rmse = float(start.metrics.get("rmse", 0.0)) or 1e-3
        theta0[n + j] = 0.01 if name == "discrepancy" else rmse
    s0 = post.coordinates(theta0)
    scale = np.where(post.log_coord, err[:n] / np.maximum(np.abs(theta0[:n]), 1e-300), err[:n])
    scale = np.concatenate([scale, np.full(len(post.extra), 0.3)])
    bad = ~np.isfinite(scale) | (scale <= 0)
    scale[bad] = 1e-3 * np.maximum(np.abs(s0[bad]), 1.0)
    if not np.isfinite(post.log_prior(s0[None])[0]):
        raise BRDFValueError(
            f"the least-squares start {describe(theta0)} lies outside the prior's support; "
            "widen the priors or give a start inside them"
        )
    p0 = s0 + ball * scale * rng.standard_normal((n_walkers, s0.size))
    for _ in range(100):  # pull walkers that fell outside the support back towards s0
        out = ~np.isfinite(post.log_prior(p0))
        if not out.any():
            break
        p0[out] = s0 + 0.5 * (p0[out] - s0)
    return p0


def _backends(path, run: str, n_ens: int, n_walkers: int, ndim: int, resume: bool, flush):
    """One backend per ensemble and whether each resumes a stored chain."""
    out = []
    for k in range(n_ens):
        if path is None:
            out.append((emcee.backends.Backend(), False))
            continue
        b = BufferedHDFBackend(path, run_group(run, k), flush_seconds=flush)
        resumes = False
        if resume and b.initialized:
            with b.open() as f:
                g = f[b.name]
                stored = (int(g.attrs["nwalkers"]), int(g.attrs["ndim"]))
                resumes = int(g.attrs["iteration"]) > 0
            if resumes and stored != (n_walkers, ndim):
                raise BRDFValueError(
                    f"backend {path} run {run!r} stores chains of {stored} (walkers, dims); "
                    f"this call needs {(n_walkers, ndim)}: use another run name or resume=False"
                )
        if not resumes:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            b.reset(n_walkers, ndim)
        out.append((b, resumes))
    return out


def sample(
    model_or_name: Any,
    data: Any,
    *,
    start=None,
    fixed=None,
    spectral: str = "shared",
    priors: dict | None = None,
    likelihood: str = "gaussian",
    nu: float = 4.0,
    discrepancy: bool = False,
    n_walkers: int = 32,
    n_ensembles: int = 4,
    max_steps: int = 5000,
    check_every: int = 200,
    tau_factor: float = 50.0,
    tau_rtol: float = 0.01,
    rhat_target: float = 1.01,
    ball: float = 0.1,
    holdout: float = 0.1,
    light=None,
    colour_draws: int = 200,
    backend: str | Path | None = None,
    run: str = "default",
    resume: bool = True,
    flush_seconds: float = 1.0,
    nan_policy: str = "raise",
    threads: int | None = None,
    seed: int = 0,
    progress: bool = True,
) -> Posterior:
    """Sample the posterior of a model's parameters given a dataset.

    Parameters
    ----------
    model_or_name : model, str or dict
        As for :func:`brdf.fit.fit`.
    data : Dataset, dict, Table or path
        As for :func:`brdf.fit.fit`; the samples' ``sigma`` define the likelihood.
    start : FitResult, optional
        A least-squares fit to start from (default: fitted here on the training samples).
    fixed, spectral
        As for :func:`brdf.fit.fit` (default ``spectral="shared"``: one value per
        parameter; ``"per_band"`` samples one value per wavelength).
    priors : dict, optional
        Overrides of the declared priors, ``{name: ("normal", mu, sd)}`` etc.
        (:mod:`brdf.fit.bayes.priors`).
    likelihood : {"gaussian", "student_t"}
        Noise model; ``nu`` is the Student-t degrees of freedom.
    discrepancy : bool
        Also sample a fractional model-discrepancy term (:mod:`brdf.fit.bayes.likelihood`).
    n_walkers, n_ensembles : int
        Walkers per ensemble (raised to 2 × dims when smaller) and independent ensembles.
    max_steps : int
        Budget of steps per ensemble (stored steps of a resumed run count).
    check_every, tau_factor, tau_rtol, rhat_target
        The convergence test (module docstring).
    ball : float
        Initial spread of the walkers in units of the fit's standard errors.
    holdout : float
        Fraction of the samples held out of the likelihood for the posterior
        predictive check (coverage of their 90 % predictive intervals).
    light : str or Spectrum, optional
        Carry the posterior to colour under this light
        (:meth:`brdf.fit.bayes.posterior.Posterior.colour_under`).
    backend : path, optional
        HDF5 file of the chains (default: in memory); ``run`` names the group;
        ``resume`` continues a stored run.
    threads : int, optional
        numba threads of the model kernels (default 1 for small datasets).
    seed : int
        Seeds the split, the initial ball and every ensemble's random state.
    progress : bool
        A tqdm progress bar over the steps.

    Returns
    -------
    Posterior
        Summaries (mean, sd, q05, q50, q95), τ, ESS, R-hat, acceptance,
        convergence, timings, the predictive check and (with ``light``) colour.

    Examples
    --------
    >>> import numpy as np, brdf.fit
    >>> rng = np.random.default_rng(1)
    >>> wo = rng.normal(size=(200, 3)); wo[:, 2] = np.abs(wo[:, 2])
    >>> wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    >>> wi = np.tile([0.0, 0.0, 1.0], (200, 1))
    >>> y = 0.5 / np.pi + rng.normal(0, 0.002, 200)
    >>> post = brdf.fit.sample("lambert", {"wi": wi, "wo": wo, "values": y,
    ...                        "sigma": np.full(200, 0.002)}, max_steps=600, progress=False)
    >>> bool(abs(post.summary["albedo"]["mean"] - 0.5) < 0.01)
    True
    """
    n_walkers = _check_int(n_walkers, "n_walkers", 2)
    n_ens = _check_int(n_ensembles, "n_ensembles", 1)
    max_steps = _check_int(max_steps, "max_steps", 1)
    check_every = _check_int(check_every, "check_every", 1)
    colour_draws = _check_int(colour_draws, "colour_draws", 1)
    if not (tau_factor > 0 and tau_rtol > 0 and rhat_target > 1 and ball > 0):
        raise BRDFValueError(
            "tau_factor and tau_rtol must be > 0, rhat_target > 1 and ball > 0; got "
            f"{tau_factor!r}, {tau_rtol!r}, {rhat_target!r}, {ball!r}"
        )
    rng = np.random.default_rng(seed)
    fd = as_fit_data(data, nan_policy=nan_policy)
    train, held = _split(fd, holdout, rng)
    with numba_threads(_auto_threads(threads, train.n_values)):
        t_fit = time.perf_counter()
        if start is None:
            start = fit(model_or_name, train, fixed=fixed, spectral=spectral,
                        nan_policy=nan_policy, measure_eval=False, seed=seed)
        fit_seconds = time.perf_counter() - t_fit
        layout = start.layout
        pri = resolve_priors(layout.decls, layout.free_names(), priors)
        post = LogPosterior(layout, train, pri, likelihood=likelihood, nu=nu,
                            discrepancy=discrepancy)
        ndim = post.ndim
        n_walkers = max(n_walkers, 2 * ndim)
        backends = _backends(None if backend is None else Path(backend), run, n_ens, n_walkers,
                             ndim, resume, flush_seconds)
        samplers, todo = [], []
        for k, (b, resumes) in enumerate(backends):
            s = emcee.EnsembleSampler(n_walkers, ndim, post, vectorize=True, backend=b)
            if resumes:
                todo.append(None)
            else:
                sub = np.random.default_rng([seed, k])
                todo.append(_initial_ball(post, start, n_walkers, ball, sub))
                s.random_state = np.random.RandomState(int(sub.integers(2**31))).get_state()
            samplers.append(s)
        t0 = time.perf_counter()
        done0 = min(s.iteration for s in samplers)
        tau_prev, status = None, {}
        bar = tqdm(total=max_steps * n_ens, initial=done0 * n_ens, disable=not progress,
                   desc="sample", unit="step", leave=False)
        try:
            while True:
                done = min(s.iteration for s in samplers)
                status = _convergence(samplers, tau_prev, tau_factor, tau_rtol, rhat_target)
                tau_prev = status["tau"]
                if status["converged"] or done >= max_steps:
                    break
                n = min(check_every, max_steps - done)
                for k, s in enumerate(samplers):
                    s.run_mcmc(todo[k], n, progress=False, skip_initial_state_check=True)
                    todo[k] = None
                bar.update(n * n_ens)
        finally:
            bar.close()
            for s in samplers:
                if isinstance(s.backend, BufferedHDFBackend):
                    s.backend.flush()
        wall = time.perf_counter() - t0
        steps_run = sum(s.iteration for s in samplers) - done0 * n_ens
        chains = [s.get_chain() for s in samplers]
        burn, thin = status["burn"], status["thin"]
        pooled = diagnostics.pooled_chains(chains, burn, thin)
        flat_s = pooled.reshape(-1, ndim)
        draws = post.natural(flat_s)
        coverage = None if held is None else predictive_coverage(post, draws, held, rng)
        acceptance = float(np.mean([np.mean(s.acceptance_fraction) for s in samplers]))
    result = Posterior(
        labels=post.labels, draws=draws, post=post, start=start, tau=status["tau"],
        ess=diagnostics.ess(pooled), rhat=diagnostics.rhat(pooled), acceptance=acceptance,
        converged=bool(status["converged"]), reason=status["reason"],
        n_steps=int(min(s.iteration for s in samplers)), burn=int(burn), thin=int(thin),
        n_walkers=n_walkers, n_ensembles=n_ens, wall_seconds=wall, fit_seconds=fit_seconds,
        steps_per_second=steps_run / wall if wall > 0 and steps_run else float("nan"),
        coverage=coverage, n_train=train.n_samples,
        n_heldout=0 if held is None else held.n_samples,
        backend=None if backend is None else str(backend), run=run,
        options={"likelihood": likelihood, "nu": nu, "discrepancy": discrepancy,
                 "priors": {k: v.to_dict() for k, v in pri.items()}, "max_steps": max_steps,
                 "tau_factor": tau_factor, "tau_rtol": tau_rtol, "rhat_target": rhat_target,
                 "ball": ball, "holdout": holdout, "seed": seed, "spectral": spectral},
    )
    if light is not None:
        result.colour = result.colour_under(light, draws=colour_draws, seed=seed)
    if backend is not None:
        result.store_summary()
    return result


def _convergence(samplers, tau_prev, tau_factor, tau_rtol, rhat_target) -> dict:
    """τ, burn-in, thinning, R-hat and the verdict of the stopping rule."""
    n = min(s.iteration for s in samplers)
    ndim = samplers[0].ndim
    if n < 4:
        return {"converged": False, "tau": np.full(ndim, np.inf), "burn": 0, "thin": 1,
                "reason": "no steps run yet"}
    chains = [s.get_chain() for s in samplers]
    taus = np.array([diagnostics.autocorr_time(c) for c in chains])  # (ensembles, dims)
    tau = np.max(taus, axis=0)
    tau_max = float(np.max(tau))
    if np.isfinite(tau_max):
        burn = min(int(np.ceil(2 * tau_max)), n // 2)
        thin = max(1, int(0.5 * np.min(tau)))
    else:
        burn, thin = n // 2, 1
    reasons = []
    if not (np.isfinite(tau_max) and n > tau_factor * tau_max):
        reasons.append(f"chain length {n} <= {tau_factor:g} tau (tau_max = {tau_max:.3g})")
    if tau_prev is None or not np.all(np.isfinite(tau_prev)):
        reasons.append("tau not yet measured twice")
    else:
        change = float(np.max(np.abs(tau - tau_prev) / tau))
        if change >= tau_rtol:
            reasons.append(f"tau changed by {100 * change:.2g} % (>= {100 * tau_rtol:g} %)")
    if len(samplers) > 1 and not reasons:
        r = diagnostics.rhat(diagnostics.pooled_chains(chains, burn, thin))
        if not np.all(r < rhat_target):
            reasons.append(f"R-hat max {np.nanmax(r):.4g} >= {rhat_target:g}")
    return {"converged": not reasons, "tau": tau, "burn": burn, "thin": thin,
            "reason": "; ".join(reasons) if reasons else "converged"}
