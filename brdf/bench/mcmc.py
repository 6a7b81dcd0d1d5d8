"""Measurement 5: MCMC steps per second and time to a target effective sample size.

``brdf.fit.bayes.sample`` (emcee ensembles started at the least-squares optimum,
differential-evolution moves, a conductor's Fresnel sampled as Gulbrandsen's
(r, g), log-roughness) on a GGX conductor (alpha, eta, k all free) data set of
300 noisy samples (:func:`brdf.measure.truth.lobe_plan`, 3 % + 2e-3 sr^-1 noise),
32 walkers per ensemble, 4 ensembles, one numba thread.

Figures, all from this one run:

- steps/s: one step is one move of one 32-walker ensemble
  (``Posterior.steps_per_second``), over a fixed budget (the convergence checks
  are not counted);
- time to ESS 1000: wall seconds until the verdict holds with
  ``ess_target=1000`` (bulk *and* tail ESS of every parameter >= 1000, R-hat <
  1.01), the convergence checks included;
- peers: plain emcee + a numpy GGX likelihood (``vectorize=False``, flat priors,
  the stretch move, as a user would write it) and the *same posterior* sampled
  as before issue 16 (eta, k coordinates, stretch move); their time to ESS 1000
  is extrapolated from a fixed budget (wall x 1000 / ESS_min);
- the demo-sized posterior (16 per-band albedos + alpha + f0 of lambert + ggx)
  with the linear amplitudes integrated out vs walked by emcee (same posterior,
  without the marginalisation), each on a fixed budget.

Targets (issue 16): >= 1000 steps/s; time to ESS 1000 <= 15 s.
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
    from ..measure.truth import lobe_plan, noisy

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


def _peer(data, max_steps: int, seed: int = 0, chunk: int = 200) -> dict:
    """Plain emcee + numpy from a small ball at the truth, run until emcee's own advice
    holds (N > 50 τ_max) and ESS_min = N x 32 / τ_max >= 1000, or ``max_steps``."""
    import emcee

    from ..fit.bayes import diagnostics

    rng = np.random.default_rng(seed)
    p0 = np.array(list(TRUE.values())) * (1 + 1e-3 * rng.standard_normal((32, 3)))
    s = emcee.EnsembleSampler(32, 3, numpy_log_prob, args=(data,))
    s.random_state = np.random.RandomState(seed).get_state()
    wall, state, reached, ess, tau = 0.0, p0, False, 0.0, np.full(3, np.inf)
    while s.iteration < max_steps and not reached:
        t0 = time.perf_counter()
        state = s.run_mcmc(state, min(chunk, max_steps - s.iteration), progress=False)
        wall += time.perf_counter() - t0
        n = s.iteration
        tau = diagnostics.autocorr_time(s.get_chain()[n // 4:])
        ess = float(np.min(0.75 * n * 32 / tau))
        reached = bool(0.75 * n > 50 * np.max(tau) and ess >= TARGET_ESS)
    return {"steps_per_second": s.iteration / wall, "wall_seconds": wall, "n_steps": s.iteration,
            "ess_min": ess, "tau": tau.tolist(), "reached": reached,
            "seconds_to_target_ess": wall if reached else None}


def _emcee_overhead(n_steps: int, seed: int = 0) -> float:
    """Steps/s of emcee alone: 32 walkers, the sampler's moves (differential evolution),
    a vectorised log-probability that costs nothing."""
    import emcee

    from ..fit.bayes.mcmc import emcee_moves

    rng = np.random.default_rng(seed)
    s = emcee.EnsembleSampler(32, 3, lambda p: -0.5 * np.sum(p * p, axis=1), vectorize=True,
                              moves=emcee_moves("de"))
    s.random_state = np.random.RandomState(seed).get_state()
    t0 = time.perf_counter()
    s.run_mcmc(rng.standard_normal((32, 3)), n_steps, progress=False)
    return n_steps / (time.perf_counter() - t0)


def _log_posterior_cost(post, repeat: int = 200) -> dict:
    """Microseconds of one log-posterior call on 16 walkers (half an ensemble: emcee's
    red-blue moves call it twice a step), whole and its compiled likelihood alone."""
    lp = post.post
    flat = post.chains.reshape(-1, post.chains.shape[-1])
    s = lp.coordinates(flat[np.linspace(0, flat.shape[0] - 1, 16).astype(int)])
    theta = lp.natural(s)

    def best(f):
        f()
        out = np.inf
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(repeat // 5):
                f()
            out = min(out, (time.perf_counter() - t0) / (repeat // 5))
        return 1e6 * out

    return {"log_posterior_us": best(lambda: lp(s)),
            "likelihood_kernel_us": best(lambda: lp._batch(theta)),
            "n_values": int(np.sum(lp.data.mask))}


def _run_record(post, wall=None) -> dict:
    ess = np.minimum(post.ess, post.ess_tail)
    ess_min = float(np.min(ess))
    wall = post.wall_seconds if wall is None else wall
    return {"steps_per_second": float(post.steps_per_second), "wall_seconds": float(wall),
            "fit_seconds": float(post.fit_seconds), "n_steps": int(post.n_steps),
            "ess_min": ess_min, "ess_min_parameter": str(post.labels[int(np.argmin(ess))]),
            "tau": [float(x) for x in post.tau], "labels": [str(x) for x in post.labels],
            "converged": bool(post.converged), "reason": post.reason,
            "acceptance": float(post.acceptance),
            "seconds_to_target_ess": float(wall * TARGET_ESS / ess_min) if ess_min > 0 else None}


def demo_dataset(n: int = 150, seed: int = 8) -> dict:
    """lambert (16 per-band albedos) + ggx (Schlick) data: the demo's posterior, 19 dims."""
    from .. import models
    from ..measure.truth import lobe_plan, noisy

    wl = np.linspace(400.0, 700.0, 16)
    alb = 0.2 + 0.5 * (wl - 400.0) / 300.0
    true = (models.create("lambert", albedo={"wavelengths": wl.tolist(), "values": alb.tolist()})
            + models.create("ggx", alpha=0.12, fresnel="schlick", f0=0.04))
    wi, wo = lobe_plan(n, 0.12, seed=seed)
    y, s = noisy(np.asarray(true.eval(wi, wo, wavelength=wl)), seed + 1, relative=0.02,
                 floor=2e-3)
    return {"wi": wi, "wo": wo, "values": y, "sigma": s, "wavelengths": wl, "model": true}


def measure(quick: bool = False, progress: bool = False) -> dict:
    """Run measurement 5 and return its record (:mod:`brdf.bench._schema`)."""
    from .._threads import numba_threads
    from ..fit.bayes import sample

    data = dataset()
    repeat = 1 if quick else 3
    budget = 300 if quick else 1000
    peer_steps = 600 if quick else 2000
    runs, rate, rate_stretch, peer, old, cost = [], [], [], [], [], []
    with numba_threads(1):
        sample("ggx", data, max_steps=20, n_ensembles=1, progress=False)  # compile, cache
        for i in range(repeat):  # interleaved: ours, peers, ours, peers ...
            t0 = time.perf_counter()
            post = sample("ggx", data, ess_target=TARGET_ESS, max_steps=5000, progress=False,
                          seed=i, threads=1)
            runs.append(_run_record(post, wall=time.perf_counter() - t0 - post.fit_seconds))
            fixed = sample("ggx", data, ess_target=1e12, max_steps=budget, check_every=budget,
                           n_ensembles=1, progress=False, seed=i, threads=1)
            rate.append(float(fixed.steps_per_second))
            cost.append(_log_posterior_cost(fixed))
            st = sample("ggx", data, ess_target=1e12, max_steps=budget, check_every=budget,
                        n_ensembles=1, moves="stretch", progress=False, seed=i, threads=1)
            rate_stretch.append(float(st.steps_per_second))
            peer.append(_peer(data, peer_steps, seed=i))
            was = sample("ggx", data, ess_target=TARGET_ESS, max_steps=peer_steps,
                         fresnel="eta_k", moves="stretch", progress=False, seed=i, threads=1)
            old.append(_run_record(was))
        demo = demo_dataset()
        model = demo.pop("model")
        marg = sample(model, demo, spectral=["lambert.albedo"], ess_target=TARGET_ESS,
                      max_steps=budget * 2, progress=False, threads=1)
        walked = sample(model, demo, spectral=["lambert.albedo"], ess_target=1e12, linear=False,
                        max_steps=budget, check_every=budget, progress=False, threads=1)
    overhead = float(np.median([_emcee_overhead(500 if quick else 2000, i) for i in range(3)]))
    sps = float(np.median(rate))
    t_ess = float(np.median([r["wall_seconds"] if r["converged"] else np.inf for r in runs]))
    peer_sps = float(np.median([p["steps_per_second"] for p in peer]))
    def _t(recs, key):  # median time when reached; else "> wall" (a lower bound)
        got = [r[key] for r in recs]
        if all(g is not None for g in got):
            return float(np.median(got)), "="
        return float(np.median([r["wall_seconds"] for r in recs])), ">"

    peer_t, peer_rel = _t(peer, "seconds_to_target_ess")
    old_t, old_rel = _t([dict(r, t=r["wall_seconds"] if r["converged"] else None) for r in old],
                        "t")
    demo_rec = {"marginalised": _run_record(marg), "walked": _run_record(walked)}
    ratio = t_ess / peer_t if peer_t > 0 else None  # an upper bound when peer_rel is ">"
    notes = [f"{repeat} runs of 4 ensembles x 32 walkers until bulk and tail ESS >= "
             f"{TARGET_ESS:g} and R-hat < 1.01 (at most 5000 steps); steps/s over a fixed "
             f"{budget}-step budget of one ensemble; one numba thread; medians",
             f"emcee alone (its DE moves, a log-probability costing nothing) runs "
             f"{overhead:.0f} steps/s on "
             f"this machine now: the ceiling of any emcee-based sampler here"]
    sps_stretch = float(np.median(rate_stretch))
    notes.append(f"steps/s with the DE moves (the default) {sps:.0f}, with emcee's stretch move "
                 f"{sps_stretch:.0f}: DE costs more per step and mixes better per second")
    lp_us = float(np.median([c["log_posterior_us"] for c in cost]))
    kern_us = float(np.median([c["likelihood_kernel_us"] for c in cost]))
    step_us = 1e6 / sps
    notes.append(f"where a step's {step_us:.0f} us go: emcee's DE moves alone "
                 f"{1e6 / overhead:.0f} us; 2 log-posterior calls of 16 walkers "
                 f"{2 * lp_us:.0f} us (of which the compiled likelihood {2 * kern_us:.0f} us, "
                 f"{32 * cost[0]['n_values']} model values a step); the rest (emcee's "
                 f"bookkeeping around our calls) {step_us - 1e6 / overhead - 2 * lp_us:.0f} us")
    if sps < 1000:
        notes.append(f"steps/s target missed: {sps:.0f} steps/s; emcee's moves alone cap it at "
                     f"{overhead:.0f} here now")
    notes.append(f"same posterior as before issue 16 ((eta, k) coordinates, stretch move), same "
                 f"verdict: time to ESS {TARGET_ESS:g} {old_rel} {old_t:.3g} s "
                 + ("" if old_rel == "=" else f"(not converged within {peer_steps} steps: "
                    f"{old[0]['reason']})"))
    notes.append(f"plain emcee + numpy: time to N > 50 tau and ESS {TARGET_ESS:g} {peer_rel} "
                 f"{peer_t:.3g} s" + ("" if peer_rel == "=" else
                                      f" (not reached within {peer_steps} steps)"))
    notes.append(
        f"demo-sized posterior (19 parameters): amplitudes integrated out "
        f"{'converged' if marg.converged else 'NOT converged'} in "
        f"{demo_rec['marginalised']['wall_seconds']:.3g} s (ESS min "
        f"{demo_rec['marginalised']['ess_min']:.0f}); all walked by emcee: ESS min "
        f"{demo_rec['walked']['ess_min']:.0f} after {budget} steps "
        f"({demo_rec['walked']['wall_seconds']:.3g} s, {demo_rec['walked']['reason']})")
    conv = sum(r["converged"] for r in runs)
    head = (f"time to ESS {TARGET_ESS:g} {t_ess:.3g} s (plain emcee+numpy {peer_rel} "
            f"{peer_t:.3g} s, before {old_rel} {old_t:.3g} s); {sps:.0f} steps/s (32 walkers, "
            f"GGX; emcee alone {overhead:.0f}) vs plain "
            f"emcee+numpy {peer_sps:.0f}; {conv}/{repeat} runs converged")
    return make_entry(
        "mcmc", "MCMC steps/s (32 walkers, GGX) and time to a target ESS",
        ratio=ratio, ratio_definition="time to ESS 1000: brdf.fit.bayes.sample / plain emcee "
        "with a numpy log-likelihood",
        peer="emcee EnsembleSampler + numpy GGX likelihood; the same posterior without "
        "issue 16's coordinates and moves; the demo posterior without the marginalisation",
        peer_status="present",
        target=">= 1000 steps/s and time to ESS 1000 <= 15 s",
        met=bool(sps >= 1000 and t_ess <= 15.0), headline=head,
        figures={"steps_per_second": sps, "steps_per_second_stretch": sps_stretch,
                 "emcee_overhead_steps_per_second": overhead,
                 "log_posterior_us_16_walkers": lp_us, "likelihood_kernel_us_16_walkers": kern_us,
                 "peer_steps_per_second": peer_sps, "peer_seconds_to_target_ess": peer_t,
                 "peer_reached": peer_rel == "=", "before_seconds_to_target_ess": old_t,
                 "before_converged": old_rel == "=",
                 "seconds_to_target_ess": t_ess, "target_ess": TARGET_ESS, "runs": runs,
                 "peer_runs": peer, "before_runs": old, "demo_posterior": demo_rec,
                 "n_samples": len(data["values"])},
        plot={"title": "time to ESS 1000 (s)", "x_label": "run", "y_label": "seconds",
              "series": [series("brdf.fit.bayes.sample", list(range(repeat)),
                                [r["wall_seconds"] for r in runs],
                                [f"seed {i}" for i in range(repeat)]),
                         series("plain emcee + numpy (wall; a lower bound if not reached)",
                                list(range(repeat)), [p["wall_seconds"] for p in peer],
                                [f"seed {i}" for i in range(repeat)])]},
        notes=notes)
