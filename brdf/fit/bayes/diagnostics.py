"""Convergence diagnostics of ensemble MCMC.

- integrated autocorrelation time τ per parameter: :func:`emcee.autocorr.integrated_time`
  on each ensemble's chain (walkers averaged, Goodman & Weare / Sokal window);
- rank-normalised split R-hat, bulk and tail ESS (Vehtari et al. 2021,
  doi:10.1214/20-BA1221) from *several independent ensembles*, not from the
  walkers of one ensemble: each ensemble's post-burn-in, thinned draws (walkers
  pooled per step) form one chain (split in halves, so one ensemble still gives
  a split R-hat); computed by arviz-stats.
"""

from __future__ import annotations

import emcee
import numpy as np
from arviz_stats.base import array_stats

__all__ = ["autocorr_time", "rhat", "ess", "pooled_chains"]


def autocorr_time(chain: np.ndarray) -> np.ndarray:
    """τ (in steps) of each parameter of one ensemble's chain (steps, walkers, dims).

    Uses ``tol=0`` (no error on short chains); whether the chain is long enough
    is the caller's test (N > factor · τ).
    """
    if chain.shape[0] < 4:
        return np.full(chain.shape[2], np.inf)
    return np.asarray(emcee.autocorr.integrated_time(chain, c=5, tol=0, quiet=True), dtype=float)


def pooled_chains(chains: list[np.ndarray], burn: int, thin: int) -> np.ndarray:
    """(ensembles, draws, dims): each ensemble's draws after ``burn``, every ``thin`` steps."""
    parts = [c[burn::thin].reshape(-1, c.shape[2]) for c in chains]
    n = min(p.shape[0] for p in parts)
    return np.stack([p[:n] for p in parts])


def rhat(pooled: np.ndarray) -> np.ndarray:
    """Rank-normalised split R-hat per parameter; NaN with fewer than 4 draws a chain."""
    if pooled.shape[1] < 4:
        return np.full(pooled.shape[2], np.nan)
    if pooled.shape[0] == 1:  # one ensemble: its two halves are the chains
        h = pooled.shape[1] // 2
        pooled = np.stack([pooled[0, :h], pooled[0, h:2 * h]])
    return np.array([array_stats.rhat(pooled[:, :, j], chain_axis=0, draw_axis=1, method="rank")
                     for j in range(pooled.shape[2])], dtype=float)


def ess(pooled: np.ndarray, method: str = "bulk") -> np.ndarray:
    """Bulk (or ``method="tail"``) effective sample size per parameter, all ensembles."""
    if pooled.shape[1] < 4:
        return np.zeros(pooled.shape[2])
    kw = {"prob": (0.05, 0.95)} if method == "tail" else {}
    return np.array([array_stats.ess(pooled[:, :, j], chain_axis=0, draw_axis=1, method=method,
                                     **kw)
                     for j in range(pooled.shape[2])], dtype=float)
