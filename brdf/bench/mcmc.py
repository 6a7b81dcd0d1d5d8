"""Measurement 5: MCMC steps per second and time to a target effective sample size.

``brdf.fit.bayes.sample`` (emcee ensembles started at the least-squares optimum)
on a GGX conductor (alpha, eta, k) data set of 300 noisy samples
(:func:`brdf.fit.synthetic.lobe_plan`, 3 % + 2e-3 sr^-1 noise), 32 walkers per
ensemble, up to 5000 steps per ensemble (1000 with ``quick``).  A step is one
move of one 32-walker ensemble, as in ``Posterior.steps_per_second``.

Peer, same run: emcee's ``EnsembleSampler`` (32 walkers, ``vectorize=False``:
one log-probability call per walker, as a user would write it) with a
plain-numpy Gaussian log-likelihood of the textbook GGX conductor
(:func:`brdf.bench.models.numpy_ggx_conductor`) and flat priors.

Time to the target ESS (min over parameters, pooled, after burn-in and
thinning) is estimated from the run: wall seconds x target / ESS (ESS grows
linearly with the chain length once past burn-in).

Target (issue 10): >= 1000 steps/s.
"""

from __future__ import annotations

import time

import numpy as np

from ._schema import make_entry, series

__all__ = ["measure", "dataset", "numpy_log_prob"]

TARGET_ESS = 1000.0
TRUE = {"alpha": 0.2, "eta": 0.958, "k": 6.69}


def dataset(n: int = 300, seed: int = 1) -> dict:
    """The GGX conductor data set (dict for :func:`brdf.fit.fit`)."""
    from .. import models
    from ..fit.synthetic import lobe_plan, noisy

    true = models.create("ggx", **TRUE)
    wi, wo = lobe_plan(n, TRUE["alpha"], seed=seed)
    y, s = noisy(true.eval(wi, wo), seed + 1, relative=0.03, floor=2e-3)
    return {"wi": wi, "wo": wo, "values": y, "sigma": s}


def numpy_log_prob(theta, data) -> float:
    """Gaussian log-likelihood of the numpy GGX conductor, flat priors (alpha, eta, k > 0)."""
    from .models import numpy_ggx_conductor

    alpha, eta, k = theta
    if not (1e-4 < alpha < 1.0 and 0.0 < eta < 10.0 and 0.0 < k < 20.0):
        return -np.inf
    f = numpy_ggx_conductor(data["wi"], data["wo"], alpha, np.array([eta]), np.array([k]))[:, 0]
    r = (f - data["values"]) / data["sigma"]
    return -0.5 * float(r @ r)


def _peer(data, n_steps: int, seed: int = 0) -> float:
    """Steps/s of plain emcee + numpy, started in a small ball at the truth."""
    import emcee

    rng = np.random.default_rng(seed)
    p0 = np.array(list(TRUE.values())) * (1 + 1e-3 * rng.standard_normal((32, 3)))
    s = emcee.EnsembleSampler(32, 3, numpy_log_prob, args=(data,))
    s.random_state = np.random.RandomState(seed).get_state()
    t0 = time.perf_counter()
    s.run_mcmc(p0, n_steps, progress=False)
    return n_steps / (time.perf_counter() - t0)


def _emcee_overhead(n_steps: int, seed: int = 0) -> float:
    """Steps/s of emcee alone: 32 walkers, a vectorised log-probability that costs nothing."""
    import emcee

    rng = np.random.default_rng(seed)
    s = emcee.EnsembleSampler(32, 3, lambda p: -0.5 * np.sum(p * p, axis=1), vectorize=True)
    s.random_state = np.random.RandomState(seed).get_state()
    t0 = time.perf_counter()
    s.run_mcmc(rng.standard_normal((32, 3)), n_steps, progress=False)
    return n_steps / (time.perf_counter() - t0)


def measure(quick: bool = False, progress: bool = False) -> dict:
    """Run measurement 5 and return its record (:mod:`brdf.bench._schema`)."""
    from ..fit.bayes import sample

    data = dataset()
    max_steps = 1000 if quick else 5000
    n_ens = 2 if quick else 4
    repeat = 2 if quick else 3
    peer_steps = 200 if quick else 1000
    runs, peer = [], []
    for i in range(repeat):  # interleaved: ours, peer, ours, peer ...
        post = sample("ggx", data, n_walkers=32, n_ensembles=n_ens, max_steps=max_steps,
                      progress=False, seed=i)
        ess_min = float(np.nanmin(post.ess))
        runs.append({"steps_per_second": float(post.steps_per_second),
                     "wall_seconds": float(post.wall_seconds),
                     "fit_seconds": float(post.fit_seconds), "n_steps": int(post.n_steps),
                     "ess_min": ess_min, "ess": [float(x) for x in post.ess],
                     "ess_min_parameter": str(post.labels[int(np.nanargmin(post.ess))]),
                     "tau": [float(x) for x in post.tau], "labels": [str(x) for x in post.labels],
                     "converged": bool(post.converged), "reason": post.reason,
                     "acceptance": float(post.acceptance),
                     "seconds_to_target_ess": float(post.wall_seconds * TARGET_ESS / ess_min)
                     if ess_min > 0 else None})
        peer.append(_peer(data, peer_steps, seed=i))
    overhead = float(np.median([_emcee_overhead(500 if quick else 2000, i) for i in range(3)]))
    sps = float(np.median([r["steps_per_second"] for r in runs]))
    peer_sps = float(np.median(peer))
    t_ess = float(np.median([r["seconds_to_target_ess"] for r in runs
                             if r["seconds_to_target_ess"] is not None]))
    ratio = peer_sps / sps  # ours / peer in time per step
    notes = [f"{repeat} runs of {n_ens} ensembles x {max_steps} steps (32 walkers); medians; "
             f"peer: {peer_steps} steps per run",
             f"time to ESS {TARGET_ESS:g} estimated as wall x {TARGET_ESS:g} / ESS_min of each run"]
    if sps < 1000:
        notes.append(f"target missed: {sps:.0f} steps/s is {100 * (1 - sps / 1000):.0f} % short "
                     f"of 1000; emcee alone (a log-probability costing nothing) runs "
                     f"{overhead:.0f} steps/s here, so the sampler's own moves take "
                     f"{100 * sps / overhead:.0f} % of each step")
    slow = [r["ess_min_parameter"] for r in runs]
    worst_tau = max(max(r["tau"]) for r in runs)
    notes.append(f"slowest-mixing parameter: {', '.join(dict.fromkeys(slow))} (tau up to "
                 f"{worst_tau:.0f} steps); chains of {max_steps} steps are "
                 + ("shorter than the 50 tau the stopping rule asks for (tau and ESS of such "
                    "chains are rough, usually optimistic)" if max_steps < 50 * worst_tau else
                    "longer than 50 tau")
                 + "; the time to the target ESS is set by how well the data pin that parameter "
                 "down, not by the step rate")
    conv = sum(r["converged"] for r in runs)
    head = (f"{sps:.0f} steps/s (32 walkers, GGX, {n_ens} x {max_steps} steps) vs plain "
            f"emcee+numpy {peer_sps:.0f} steps/s; ESS {TARGET_ESS:g} in ~{t_ess:.2g} s; "
            f"{conv}/{repeat} runs converged")
    return make_entry(
        "mcmc", "MCMC steps/s (32 walkers, GGX) and time to a target ESS",
        ratio=ratio, ratio_definition="time per step: brdf.fit.bayes.sample / plain emcee with "
        "a numpy log-likelihood (= peer steps/s / our steps/s)",
        peer="emcee EnsembleSampler + numpy GGX likelihood", peer_status="present",
        target=">= 1000 steps/s", met=sps >= 1000, headline=head,
        figures={"steps_per_second": sps, "emcee_overhead_steps_per_second": overhead,
                 "peer_steps_per_second": peer_sps,
                 "seconds_to_target_ess": t_ess, "target_ess": TARGET_ESS, "runs": runs,
                 "peer_runs": peer, "n_samples": len(data["values"])},
        plot={"title": "posterior: seconds per step vs 1/ESS (error of a mean ~ 1/sqrt(ESS))",
              "x_label": "wall seconds of the run", "y_label": "1 / ESS_min",
              "series": [series("brdf.fit.bayes.sample", [r["wall_seconds"] for r in runs],
                                [1.0 / r["ess_min"] if r["ess_min"] > 0 else 0 for r in runs],
                                [f"seed {i}" for i in range(repeat)])]},
        notes=notes)
