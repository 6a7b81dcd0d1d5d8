"""Standard errors, correlations and information criteria of a least-squares fit.

Covariance
----------
With ``J_u`` the Jacobian of the residuals in the free variables ``u`` at the
optimum, ``cov_u = s^2 (J_u^T J_u)^-1`` (pseudo-inverse by SVD, singular values
below ``1e-12 * max`` dropped and reported).  The chain rule carries it to the
natural parameters ``theta = T(u)``: ``J_theta = J_u diag(du/dtheta)``, so
``cov_theta = D cov_u D`` with ``D = diag(dtheta/du)``.

``s^2 = 1`` when the residuals are already divided by the true uncertainties
(``wls`` with ``absolute_sigma=True``, the default for ``wls``); otherwise
``s^2 = sum r^2 / (m - p)`` (the residual variance, as lmfit's ``scale_covar``).

Information criteria
--------------------
For ``wls`` (known sigma) ``-2 ln L = chi^2 + sum ln(2 pi sigma^2)`` with ``k`` free
parameters.  For every other loss the residuals are modelled as Gaussian with
an unknown common variance, profiled out:
``-2 ln L = m (ln(2 pi RSS / m) + 1)`` with ``k + 1`` parameters.
``AIC = -2 ln L + 2k``, ``BIC = -2 ln L + k ln m`` (m = number of residuals).
"""

from __future__ import annotations

import numpy as np

__all__ = ["covariance", "correlation", "information_criteria"]


def _spectrum(jac) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Singular values (descending), right singular vectors and the mask of those above
    the numerical-rank cut-off of a dense or sparse Jacobian."""
    if hasattr(jac, "tocsr"):  # sparse: eigen-decomposition of the p x p normal matrix
        jtj = np.asarray((jac.T @ jac).todense())
        w, v = np.linalg.eigh(jtj)
        order = np.argsort(w)[::-1]
        s, vt = np.sqrt(np.maximum(w[order], 0.0)), v[:, order].T
    else:
        _, s, vt = np.linalg.svd(jac, full_matrices=False)
    # (the normal-matrix route squares the condition number: a looser cut-off there)
    cut = 1e-8 if hasattr(jac, "tocsr") else 1e-12
    return s, vt, s > cut * (s[0] if s.size else 0.0)


def numerical_rank(jac) -> int:
    """The numerical rank of a dense or sparse Jacobian (the rule of :func:`covariance`)."""
    return int(_spectrum(jac)[2].sum())


def covariance(jac_u: np.ndarray, dtheta_du: np.ndarray, residuals: np.ndarray,
               *, absolute_sigma: bool) -> tuple[np.ndarray, int]:
    """Covariance of the natural parameters and the numerical rank of ``jac_u``.

    Parameters
    ----------
    jac_u : ndarray (m, p)
        Jacobian of the residuals with respect to the free variables.
    dtheta_du : ndarray (p,)
        Chain-rule factors of the change of variables.
    residuals : ndarray (m,)
        Residuals at the optimum (for the residual variance).
    absolute_sigma : bool
        Residuals are scaled by the true uncertainties (no rescaling by s^2).

    Returns
    -------
    cov : ndarray (p, p)
        NaN on the rows/columns of parameters the data do not determine.
    rank : int
    """
    m, p = jac_u.shape
    s, vt, keep = _spectrum(jac_u)
    rank = int(keep.sum())
    cov_u = (vt[keep].T / s[keep] ** 2) @ vt[keep]
    if not absolute_sigma:
        dof = m - p
        s2 = float(residuals @ residuals) / dof if dof > 0 else np.nan
        cov_u = cov_u * s2
    cov = dtheta_du[:, None] * cov_u * dtheta_du[None, :]
    if rank < p:  # directions without information: mark the parameters they touch
        null = vt[~keep]
        undetermined = np.any(np.abs(null) > 1e-6, axis=0)
        cov[undetermined, :] = np.nan
        cov[:, undetermined] = np.nan
    return cov, rank


def correlation(cov: np.ndarray) -> np.ndarray:
    """Correlation matrix of ``cov`` (NaN where a variance is 0 or NaN)."""
    sd = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, np.where(sd > 0, 1.0, np.nan))
    return np.clip(corr, -1.0, 1.0, where=np.isfinite(corr), out=corr)


def information_criteria(residuals: np.ndarray, n_params: int, *, loss: str,
                         sigma: np.ndarray | None = None) -> dict[str, float]:
    """``log_likelihood``, ``aic``, ``bic`` and ``aicc`` (see the module docstring).

    Parameters
    ----------
    residuals : ndarray (m,)
        Loss residuals at the optimum.
    n_params : int
        Free parameters of the fit.
    loss : str
        The fit loss (``wls`` uses the known sigma).
    sigma : ndarray (m,), optional
        The uncertainties of the residuals' samples (``wls`` only).
    """
    m = residuals.size
    rss = float(residuals @ residuals)
    if loss == "wls" and sigma is not None:
        m2lnl = rss + float(np.sum(np.log(2 * np.pi * sigma**2)))
        k = n_params
    else:
        m2lnl = m * (np.log(2 * np.pi * max(rss, 1e-300) / m) + 1.0)
        k = n_params + 1
    aic = m2lnl + 2 * k
    aicc = aic + (2 * k * (k + 1) / (m - k - 1) if m - k - 1 > 0 else np.inf)
    return {"log_likelihood": -0.5 * m2lnl, "aic": aic, "bic": m2lnl + k * np.log(m),
            "aicc": aicc, "n_params_ic": k}
