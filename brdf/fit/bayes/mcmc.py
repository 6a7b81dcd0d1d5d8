"""Bayesian parameter estimation with emcee: :func:`sample`.

The least-squares fit (:func:`brdf.fit.fit`) starts the walkers in a small
ball around its optimum, scaled by its standard errors.  Several *independent*
ensembles (default 4) run side by side.  What the sampler walks
(:mod:`.likelihood`): the nonlinear parameters only (linear amplitudes are
integrated out exactly and drawn from their conditional per stored draw),
log-roughness, a conductor's Fresnel as Gulbrandsen's (r, g); with the dataset's
instrument in the forward model.  Moves: differential evolution by default
(``moves="de"``), emcee's stretch move on request.

Every ``check_every`` steps the verdict is taken (Vehtari et al. 2021): the run
has **converged** when the rank-normalised split R-hat across the ensembles is
below ``rhat_target`` (1.01) and the bulk and the tail ESS of every parameter
reach ``ess_target`` (400).  An R-hat that is NaN is named, never hidden in a
maximum (:func:`rhat_verdict`): for a parameter whose draws are constant over
every ensemble (pinned at a bound) it is reported beside the verdict ("converged
(R-hat undefined for X: its chain is constant (at a bound?); ...)"), which is
taken on the finite R-hat values; a NaN R-hat of varying draws fails it.  τ
(emcee's integrated autocorrelation time) sets the burn-in (2 τ_max) and the
thinning (τ_min / 2) and is reported with its change since the last check and
N / τ_max, not judged.  When the budget ``max_steps``
is spent first the result says plainly that it has **not converged** and which
test failed.  The posterior predictive check on held-out samples is part of the
status: a coverage outside its binomial 99 % range reads "model does not fit the
data".

Chains persist in emcee's HDF5 layout (:mod:`.chains`), one group per run and
ensemble.  Calling :func:`sample` again with the same ``backend``, ``run`` and
arguments returns the stored result unchanged (no step is run: the verdict of
the stored chains is the same); ``more_steps=N`` continues the chains for N more
steps per ensemble.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import emcee
import numpy as np
from tqdm.auto import tqdm

from ..._checks import describe
from ..._threads import auto_threads, numba_threads
from ...errors import BRDFValueError
from ..data import FitData, as_fit_data
from ..forward import from_data
from ..least_squares import fit
from . import diagnostics
from .chains import BufferedHDFBackend, run_group, stored_summary
from .likelihood import LogPosterior
from .options import (
    ConvergenceOptions,
    LikelihoodOptions,
    PredictiveOptions,
    SamplerOptions,
    split_options,
)
from .posterior import Posterior, predictive_coverage
from .priors import resolve_priors

__all__ = ["sample", "emcee_moves", "rhat_verdict"]


def _split(fd: FitData, holdout: float, rng: np.random.Generator):
    """(training data, held-out data or None, their indices): a random ``holdout`` share."""
    n_hold = int(round(holdout * fd.n_samples))
    if n_hold < 5 or fd.n_samples - n_hold < 5:
        return fd, None, np.arange(fd.n_samples), None
    order = rng.permutation(fd.n_samples)
    tr, ho = np.sort(order[n_hold:]), np.sort(order[:n_hold])
    return fd.subset(tr), fd.subset(ho), tr, ho


def _initial_ball(post: LogPosterior, start, n_walkers: int, ball: float, rng) -> np.ndarray:
    """Walkers around the least-squares optimum (in sampler coordinates), all in support."""
    n = post.layout.n_free
    theta0 = np.concatenate([start.theta, np.zeros(len(post.extra))])
    err = np.sqrt(np.abs(np.diag(start.covariance)))
    err = np.where(np.isfinite(err), err, 0.0)
    for j, name in enumerate(post.extra):
        rmse = float(start.metrics.get("rmse", 0.0)) or 1e-3
        theta0[n + j] = 0.01 if name == "discrepancy" else rmse
    if post.rg is not None:  # k = 0 is the edge of the (r, g) map (Jacobian 1/k): step inside
        theta0[post.rg[1]] = max(theta0[post.rg[1]], 1e-6 * (1.0 + theta0[post.rg[0]]))
    s0 = post.coordinates(theta0)
    # scale of each sampler coordinate: the fit's error carried through the map
    # (finite differences of coordinates(), so every change of variables is covered)
    scale = np.zeros(s0.size)
    for j in range(n):
        if err[j] <= 0:
            continue
        for sign in (1.0, -1.0):
            th = theta0.copy()
            th[j] += sign * err[j]
            ds = post.coordinates(th) - s0
            scale = np.maximum(scale, np.where(np.isfinite(ds), np.abs(ds), 0.0))
    scale[post.sampled_idx.size:] = 0.3
    bad = ~np.isfinite(scale) | (scale <= 0)
    scale[bad] = 1e-3 * np.maximum(np.abs(np.nan_to_num(s0[bad])), 1.0)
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


def emcee_moves(name: str):
    """emcee's moves for ``name``: ``"de"`` differential evolution (80 %) with its snooker
    variant (20 %); anything else None, emcee's default stretch move."""
    if name == "de":
        return [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
    return None  # emcee's default stretch move


def _instrument(fd, fwd_all, lo, start, train, i_tr, i_ho, held):
    """(forward of the training samples, of the held-out ones, separable-rule error / σ)."""
    if fwd_all is None:
        return None, None, None
    err = None
    if lo.instrument_rule == "auto" and fwd_all.points_per_sample > 1:
        ins = None if lo.instrument in (True, "auto") else lo.instrument
        sep = from_data(fd, ins, "separable").subset(i_tr)
        full = fwd_all.subset(i_tr)
        a = full.values(start.model, train.wavelengths, bands=False)
        b = sep.values(start.model, train.wavelengths, bands=False)
        sig = train.sigma if train.sigma is not None else np.maximum(np.abs(train.values), 1e-12)
        diff = np.abs(np.broadcast_to(a - b if a.ndim == train.values.ndim else
                                      (a - b)[:, None], train.values.shape)) / sig
        err = float(np.max(diff[train.mask])) if np.any(train.mask) else 0.0
        if err <= 0.01:
            fwd_all = from_data(fd, ins, "separable")
    fwd = fwd_all.subset(i_tr)
    return fwd, None if held is None else fwd_all.subset(i_ho), err


def sample(
    model_or_name: Any,
    data: Any,
    *,
    start=None,
    fixed=None,
    spectral: str = "per_band",
    priors: dict | None = None,
    likelihood_options: LikelihoodOptions | None = None,
    sampler: SamplerOptions | None = None,
    convergence: ConvergenceOptions | None = None,
    predictive: PredictiveOptions | None = None,
    backend: str | Path | None = None,
    run: str = "default",
    resume: bool = True,
    more_steps: int = 0,
    nan_policy: str = "raise",
    seed: int = 0,
    progress: bool = True,
    **options: Any,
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
        As for :func:`brdf.fit.fit`, with its default (``spectral="per_band"``: one value per
        band or RGB channel; ``"shared"``: one value per parameter).  (Formerly: one value per
        parameter; ``"per_band"`` samples one value per wavelength).
    priors : dict, optional
        Overrides of the declared priors, ``{name: ("normal", mu, sd)}`` etc.
        (:mod:`brdf.fit.bayes.priors`), stated in the model's own parameters.
    likelihood_options, sampler, convergence, predictive : option groups
        :class:`~brdf.fit.bayes.options.LikelihoodOptions` (likelihood, nu,
        discrepancy, linear, fresnel, instrument),
        :class:`~brdf.fit.bayes.options.SamplerOptions` (n_walkers, n_ensembles,
        max_steps, check_every, ball, moves, threads, flush_seconds),
        :class:`~brdf.fit.bayes.options.ConvergenceOptions` (rhat_target,
        ess_target, tau_factor), :class:`~brdf.fit.bayes.options.PredictiveOptions`
        (holdout, level, light, colour_draws).
    **options
        Any field of those groups by name (``max_steps=2000``, ``light="D65"``).
    backend : path, optional
        HDF5 file of the chains (default: in memory); ``run`` names the group;
        ``resume`` continues a stored run; a finished run is returned unchanged
        unless ``more_steps`` asks for more steps per ensemble.
    seed : int
        Seeds the split, the initial ball, every ensemble's random state and the
        amplitudes' draws.
    progress : bool
        A tqdm progress bar over the steps.

    Returns
    -------
    Posterior
        Summaries (mean, sd, q05, q50, q95), τ, bulk and tail ESS, R-hat,
        acceptance, the verdict, timings, the predictive check and (with
        ``light``) colour.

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
    lo, so, co, po = split_options(
        {LikelihoodOptions: likelihood_options, SamplerOptions: sampler,
         ConvergenceOptions: convergence, PredictiveOptions: predictive}, options)
    if not isinstance(more_steps, int | np.integer) or more_steps < 0:
        raise BRDFValueError(f"more_steps must be an integer >= 0; got {describe(more_steps)}")
    rng = np.random.default_rng(seed)
    fd = as_fit_data(data, nan_policy=nan_policy)
    fwd_all = None
    if lo.instrument is not False and lo.instrument is not None:
        ins = None if lo.instrument in (True, "auto") else lo.instrument
        fwd_all = from_data(fd, ins, "separable" if lo.instrument_rule == "separable"
                            else "full")
    train, held, i_tr, i_ho = _split(fd, po.holdout, rng)
    stored = stored_summary(backend, run) if resume else None
    with numba_threads(auto_threads(so.threads, train.n_values)):
        t_fit = time.perf_counter()
        if start is None:
            start = fit(model_or_name, train, fixed=fixed, spectral=spectral,
                        nan_policy=nan_policy, measure_eval=False, seed=seed)
        fit_seconds = time.perf_counter() - t_fit
        fwd, fwd_held, rule_err = _instrument(fd, fwd_all, lo, start, train, i_tr, i_ho, held)
        layout = start.layout
        pri = resolve_priors(layout.decls, layout.free_names(), priors)
        post = LogPosterior(layout, train, pri, likelihood=lo.likelihood, nu=lo.nu,
                            discrepancy=lo.discrepancy, linear=lo.linear, fresnel=lo.fresnel,
                            forward=fwd, reference=start.model)
        ndim = post.ndim
        n_walkers = max(so.n_walkers, 2 * ndim)
        n_ens = so.n_ensembles
        backends = _backends(None if backend is None else Path(backend), run, n_ens, n_walkers,
                             ndim, resume, so.flush_seconds)
        samplers, todo = [], []
        for k, (b, resumes) in enumerate(backends):
            s = emcee.EnsembleSampler(n_walkers, ndim, post, vectorize=True, backend=b,
                                      moves=emcee_moves(so.moves))
            if resumes:
                todo.append(None)
            else:
                sub = np.random.default_rng([seed, k])
                todo.append(_initial_ball(post, start, n_walkers, so.ball, sub))
                s.random_state = np.random.RandomState(int(sub.integers(2**31))).get_state()
            samplers.append(s)
        done0 = min(s.iteration for s in samplers)
        max_steps = max(so.max_steps, done0 + int(more_steps)) if more_steps else so.max_steps
        t0 = time.perf_counter()
        status, tau_prev = {}, None
        bar = tqdm(total=max_steps * n_ens, initial=done0 * n_ens, disable=not progress,
                   desc="sample", unit="step", leave=False)
        try:
            while True:
                done = min(s.iteration for s in samplers)
                fresh = done > done0 or not more_steps
                status = _verdict(samplers, post, co, tau_prev, seed)
                tau_prev = status["tau"]
                if done >= max_steps or (status["converged"] and fresh):
                    break
                n = min(so.check_every, max_steps - done)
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
        draws = status["draws"].reshape(-1, status["draws"].shape[-1])
        coverage = None
        if held is not None:
            coverage = predictive_coverage(post, draws, held, np.random.default_rng([seed, 3]),
                                           level=po.level, forward=fwd_held)
        acceptance = float(np.mean([np.mean(s.acceptance_fraction) for s in samplers]))
    timings = {"wall_seconds": wall, "fit_seconds": fit_seconds,
               "steps_per_second": steps_run / wall if wall > 0 and steps_run else float("nan")}
    if steps_run == 0 and stored is not None:  # a finished run: its own timings
        timings = {k: stored.get(k, v) for k, v in timings.items()}
        status["tau_report"] = stored.get("tau_report", status["tau_report"])
    result = Posterior(
        labels=post.labels, draws=draws, post=post, start=start, tau=status["tau"],
        ess=status["ess"], ess_tail=status["ess_tail"], rhat=status["rhat"],
        acceptance=acceptance, converged=bool(status["converged"]), reason=status["reason"],
        n_steps=int(min(s.iteration for s in samplers)), burn=int(status["burn"]),
        thin=int(status["thin"]), n_walkers=n_walkers, n_ensembles=n_ens,
        coverage=coverage, n_train=train.n_samples,
        n_heldout=0 if held is None else held.n_samples,
        backend=None if backend is None else str(backend), run=run,
        chains=status["draws"], tau_report=status["tau_report"],
        options={"likelihood": lo.likelihood, "nu": lo.nu, "discrepancy": lo.discrepancy,
                 "linear": post.linear_labels, "sampled": post.sampled_labels,
                 "fresnel": "rg" if post.rg is not None else "eta_k",
                 "instrument": None if fwd is None else fwd.description,
                 "instrument_points_per_sample": 1.0 if fwd is None else fwd.points_per_sample,
                 "instrument_rule_error_sigma": rule_err,
                 "moves": so.moves,
                 "priors": {k: v.to_dict() for k, v in pri.items()}, "max_steps": max_steps,
                 "rhat_target": co.rhat_target, "ess_target": co.ess_target,
                 "ball": so.ball, "holdout": po.holdout, "seed": seed, "spectral": spectral},
        **timings,
    )
    if po.light is not None:
        result.colour = result.colour_under(po.light, draws=po.colour_draws, seed=seed)
    if backend is not None:
        result.save()
    return result


def _verdict(samplers, post: LogPosterior, co: ConvergenceOptions, tau_prev, seed) -> dict:
    """τ, burn-in, thinning, completed draws, R-hat, bulk / tail ESS and the verdict."""
    n = min(s.iteration for s in samplers)
    d_full = len(post.labels)
    if n < 8:  # too short for any diagnostic: the draws as they are
        draws = np.zeros((len(samplers), 0, d_full))
        if n > 0:
            chains = [s.get_chain()[:n] for s in samplers]
            draws = post.complete(diagnostics.pooled_chains(chains, 0, 1),
                                  np.random.default_rng([seed, 5]))
        return {"converged": False, "tau": np.full(d_full, np.inf), "burn": 0, "thin": 1,
                "reason": f"only {n} steps run (8 needed for a verdict)", "draws": draws,
                "rhat": np.full(d_full, np.nan), "ess": np.zeros(d_full),
                "ess_tail": np.zeros(d_full), "tau_report": {}}
    chains = [s.get_chain()[:n] for s in samplers]
    taus = np.array([diagnostics.autocorr_time(c) for c in chains])  # (ensembles, ndim)
    tau_s = np.max(taus, axis=0)
    tau_max = float(np.max(tau_s))
    if np.isfinite(tau_max):
        burn = min(int(np.ceil(2 * tau_max)), n // 2)
        thin = max(1, int(0.5 * np.min(tau_s)))
    else:
        burn, thin = n // 2, 1
    pooled_s = diagnostics.pooled_chains(chains, burn, thin)  # (E, draws, ndim)
    pooled = post.complete(pooled_s, np.random.default_rng([seed, 5]))  # natural, all params
    rhat = diagnostics.rhat(pooled)
    ess_b = diagnostics.ess(pooled)
    ess_t = diagnostics.ess(pooled, "tail")
    # τ of every label: the sampled coordinates' own, the amplitudes' from their draws
    tau = np.full(d_full, np.nan)
    nf = post.layout.n_free
    keep = np.concatenate([post.sampled_idx, np.arange(nf, d_full)]).astype(int)
    tau[keep] = tau_s
    if post.linear:  # ESS = ensembles x (n - burn) x walkers / τ
        tau[post.linear_idx] = (pooled.shape[0] * pooled.shape[1] * thin
                                / np.maximum(ess_b[post.linear_idx], 1e-300))
    reasons, notes = rhat_verdict(rhat, pooled, post.labels, co.rhat_target)
    if np.min(ess_b) < co.ess_target:
        reasons.append(f"bulk ESS min {np.min(ess_b):.0f} < {co.ess_target:g}")
    if np.min(ess_t) < co.ess_target:
        reasons.append(f"tail ESS min {np.min(ess_t):.0f} < {co.ess_target:g}")
    change = None
    if tau_prev is not None and np.all(np.isfinite(tau_prev[keep])) and np.all(tau_s > 0):
        change = float(np.max(np.abs(tau_s - tau_prev[keep]) / tau_s))
    report = {"tau_max": tau_max, "n_over_tau": n / tau_max if tau_max > 0 else None,
              "tau_factor": co.tau_factor, "tau_change": change}
    return {"converged": not reasons, "tau": tau, "burn": burn, "thin": thin,
            "reason": "; ".join(reasons + notes) if reasons
            else "; ".join(["converged"] + notes), "draws": pooled,
            "rhat": rhat, "ess": ess_b, "ess_tail": ess_t, "tau_report": report}


def rhat_verdict(rhat: np.ndarray, pooled: np.ndarray, labels, target: float) -> tuple:
    """``(reasons, notes)`` of the R-hat test: failures, and what is reported only.

    The test is taken on the finite R-hat values (max < ``target``).  An R-hat that
    is NaN is reported as such, by parameter: when that parameter's pooled draws
    are constant over every ensemble (all equal to the first: pinned at a bound,
    or fixed by the likelihood), the chains agree trivially and it is a *note*
    (``"R-hat undefined for X: its chain is constant (at a bound?)"``), not a
    failure; otherwise (draws that vary but give no R-hat) it is a failure.

    Parameters
    ----------
    rhat : ndarray (D,)
        Rank-normalised split R-hat per parameter.
    pooled : ndarray (ensembles, draws, D)
        The diagnosed draws (natural units).
    labels : sequence of str
        The D parameter labels.
    target : float
        R-hat below which the chains count as mixed (1.01).

    Examples
    --------
    >>> import numpy as np
    >>> d = np.random.default_rng(0).normal(size=(4, 100, 2)); d[..., 1] = 0.5
    >>> reasons, notes = rhat_verdict(np.array([1.003, np.nan]), d, ["a", "b"], 1.01)
    >>> reasons, notes[0].split(";")[0]
    ([], 'R-hat undefined for b: its chain is constant (at a bound?)')
    """
    rhat = np.asarray(rhat, dtype=float)
    finite = np.isfinite(rhat)
    reasons, notes = [], []
    if finite.any() and np.max(rhat[finite]) >= target:
        reasons.append(f"R-hat max {np.max(rhat[finite]):.4g} >= {target:g}")
    undefined = np.flatnonzero(~finite)
    if undefined.size:
        flat = pooled.reshape(-1, pooled.shape[-1]) if pooled.size else None
        const = [j for j in undefined
                 if flat is not None and flat.shape[0] > 0 and np.all(flat[:, j] == flat[0, j])]
        other = [j for j in undefined if j not in const]
        if other:
            reasons.append("R-hat undefined for " + ", ".join(str(labels[j]) for j in other)
                           + " (too few draws, or draws that are not finite)")
        if const:
            line = ("R-hat undefined for " + ", ".join(str(labels[j]) for j in const)
                    + ": its chain is constant (at a bound?)")
            if finite.any() and not reasons:
                line += f"; the finite R-hat max {np.max(rhat[finite]):.4g} < {target:g}"
            notes.append(line)
    return reasons, notes
