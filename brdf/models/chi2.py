"""Chi-square goodness-of-fit of sampled directions against a pdf.

In the manner of Mitsuba 3's ``mitsuba.chi2.ChiSquareTest`` (an own implementation):
the upper hemisphere is binned in (cos θ, φ), the pdf is integrated over every bin
numerically for the expected counts, bins expecting fewer than ``min_expected``
samples are pooled into one, and Pearson's statistic is compared with the chi-square
distribution (:func:`scipy.stats.chi2.sf`).  A p-value well above the significance
level (0.01 in the tests) says the sampler draws from the pdf; a wrong pdf or a wrong
sampler gives p ~ 0 at 10^5-10^6 samples.

The cos θ edges are uniform in s = sqrt(1 - cos θ) (so that bins are about equally
wide in θ, narrow near the normal where narrow lobes sit); inside a bin the pdf is
integrated by Gauss-Legendre in (s, φ) with dω = 2 s ds dφ; the nodes are doubled
until the expected counts change by less than 0.1 standard deviation of the counting
noise (``quadrature_error``), so narrow grazing lobes are resolved too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from .._checks import as_float_array
from ..errors import BRDFValueError

__all__ = ["Chi2Result", "chi2_test", "bin_integrals"]


@dataclass(frozen=True)
class Chi2Result:
    """Outcome of :func:`chi2_test`.

    Attributes
    ----------
    p_value : float
        Probability of a statistic at least this large if the samples follow the pdf.
    statistic : float
        Pearson's chi-square over the (pooled) bins.
    dof : int
        Degrees of freedom (pooled bins - 1).
    integral : float
        The pdf integrated over the upper hemisphere (sum of the bin integrals).
    valid_fraction : float
        Fraction of the samples above the horizon (the others are invalid samples).
    observed, expected : ndarray, shape (n_theta, n_phi)
        Counts per bin (before pooling).
    quadrature_error : float
        max over bins of |E(q) - E(2q)| / sqrt(max(E, 1)) at the last doubling: the
        change of the expected counts, in units of the counting noise.  The test uses
        E(2q); a value above ``max_quadrature_error`` means 64 nodes did not resolve
        the pdf (raise the bin counts).
    """

    p_value: float
    statistic: float
    dof: int
    integral: float
    valid_fraction: float
    observed: np.ndarray
    expected: np.ndarray
    quadrature_error: float


def _edges(n_theta, n_phi):
    s = np.linspace(0.0, 1.0, n_theta + 1)
    return s, np.linspace(0.0, 2.0 * np.pi, n_phi + 1)


def bin_integrals(pdf, n_theta: int = 40, n_phi: int = 80, n_quad: int = 6) -> np.ndarray:
    """∫ pdf dω over every (cos θ, φ) bin of the upper hemisphere, shape (n_theta, n_phi).

    Parameters
    ----------
    pdf : callable
        ``pdf(w) -> (N,)`` for unit vectors w (N, 3), sr^-1.
    n_theta, n_phi : int
        Bins in s = sqrt(1 - cos θ) (row 0 at the normal) and in φ.
    n_quad : int
        Gauss-Legendre nodes per bin and dimension.

    Returns
    -------
    ndarray, shape (n_theta, n_phi)
        Probabilities (dimensionless); their sum is the hemisphere integral.
    """
    se, pe = _edges(n_theta, n_phi)
    x, wq = np.polynomial.legendre.leggauss(n_quad)
    hs = 0.5 * np.diff(se)
    hp = 0.5 * np.diff(pe)
    s = (0.5 * (se[:-1] + se[1:]))[:, None] + hs[:, None] * x[None, :]  # (T, q)
    p = (0.5 * (pe[:-1] + pe[1:]))[:, None] + hp[:, None] * x[None, :]  # (P, q)
    cp, sp = np.cos(p), np.sin(p)
    weights = wq[:, None] * wq[None, :]
    out = np.empty((n_theta, n_phi))
    for i in range(n_theta):  # one row of bins at a time bounds the memory
        c = 1.0 - s[i] * s[i]  # (q,)
        sin_t = np.sqrt(np.maximum(0.0, 1.0 - c * c))
        w = np.stack(
            np.broadcast_arrays(
                sin_t[None, :, None] * cp[:, None, :],
                sin_t[None, :, None] * sp[:, None, :],
                c[None, :, None],
            ),
            axis=-1,
        )  # (P, q, q, 3)
        vals = np.asarray(pdf(w.reshape(-1, 3)), dtype=float).reshape(w.shape[:-1])
        jac = (2.0 * s[i])[None, :, None]  # dω = 2 s ds dφ
        out[i] = np.sum(vals * jac * weights[None], axis=(1, 2)) * (hs[i] * hp)
    return out


def _histogram(wo, n_theta, n_phi):
    ok = np.all(np.isfinite(wo), axis=-1) & (wo[:, 2] > 0)
    w = wo[ok]
    s = np.sqrt(np.maximum(0.0, 1.0 - np.minimum(w[:, 2], 1.0)))
    phi = np.mod(np.arctan2(w[:, 1], w[:, 0]), 2.0 * np.pi)
    it = np.minimum((s * n_theta).astype(np.int64), n_theta - 1)
    ip = np.minimum((phi * (n_phi / (2.0 * np.pi))).astype(np.int64), n_phi - 1)
    counts = np.bincount(it * n_phi + ip, minlength=n_theta * n_phi)
    return counts.reshape(n_theta, n_phi).astype(float), ok.mean() if ok.size else 0.0


def chi2_test(
    sample,
    pdf,
    n_samples: int = 1_000_000,
    *,
    seed=0,
    n_theta: int = 40,
    n_phi: int = 80,
    n_quad: int = 6,
    min_expected: float = 5.0,
    max_quadrature_error: float = 0.1,
) -> Chi2Result:
    """Chi-square test of ``sample`` against ``pdf`` over the upper hemisphere.

    Parameters
    ----------
    sample : callable
        ``sample(u) -> wo`` for u (N, 2) uniform in [0, 1); wo (N, 3) unit vectors,
        those at or below the horizon (or non-finite) counted as invalid samples.
    pdf : callable
        ``pdf(wo) -> (N,)``, sr^-1, 0 below the horizon; its hemisphere integral is
        the expected fraction of valid samples.
    n_samples : int
        Number of samples drawn.
    seed : int or numpy.random.Generator
    n_theta, n_phi, n_quad, min_expected
        Binning (see :func:`bin_integrals`) and the pooling threshold (bins expecting
        fewer samples are merged into one).
    max_quadrature_error : float
        The nodes per bin and dimension are doubled from ``n_quad`` (up to 64) until
        doubling changes no expected count by more than this many standard
        deviations of the counting noise (reported as ``quadrature_error``).

    Returns
    -------
    Chi2Result
        p_value 0 when a bin of zero expectation received a sample.
    """
    if int(n_samples) < 100:
        raise BRDFValueError(f"n_samples must be >= 100; got {n_samples!r}")
    rng = np.random.default_rng(seed)
    u = rng.random((int(n_samples), 2))
    wo = as_float_array(sample(u), "sample(u)", finite=False).reshape(-1, 3)
    obs, valid = _histogram(wo, n_theta, n_phi)
    coarse = bin_integrals(pdf, n_theta, n_phi, n_quad) * n_samples
    while True:
        n_quad *= 2
        integ = bin_integrals(pdf, n_theta, n_phi, n_quad)
        exp = integ * n_samples
        qerr = float(np.max(np.abs(coarse - exp) / np.sqrt(np.maximum(exp, 1.0))))
        if qerr <= max_quadrature_error or n_quad >= 64:
            break
        coarse = exp
    o, e = obs.ravel(), exp.ravel()
    if np.any((e <= 0) & (o > 0)):
        stat, dof, pv = np.inf, 1, 0.0
    else:
        low = e < min_expected
        o2 = np.concatenate([o[~low], [o[low].sum()]]) if low.any() else o
        e2 = np.concatenate([e[~low], [e[low].sum()]]) if low.any() else e
        keep = e2 > 0
        o2, e2 = o2[keep], e2[keep]
        stat = float(np.sum((o2 - e2) ** 2 / e2))
        dof = max(int(o2.size) - 1, 1)
        pv = float(stats.chi2.sf(stat, dof))
    return Chi2Result(pv, stat, dof, float(integ.sum()), float(valid), obs, exp, qerr)
