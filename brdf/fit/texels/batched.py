"""A block of texels fitted in one compiled call (:mod:`brdf.fit.compiled`).

:func:`fit_block_compiled` is what :func:`brdf.fit.texels.fit.fit_block` runs first:
when the model, layout, loss and options are covered by the compiled solver and
every texel of the block has the same wavelengths and loss, the block's samples are
packed into padded arrays and every texel is fitted by one numba call that releases
the GIL (the same initialisation, race and refinement as :func:`brdf.fit.fit` with
``solver="compiled"``, which is the default there for these models: the maps equal
the per-texel fits').  Otherwise it returns ``None`` and the block is fitted texel by
texel.

Standard errors come from the normal matrix J^T J at the optimum (eigen-decomposition,
directions below 1e-8 of the largest singular value dropped, as
:func:`brdf.fit.uncertainty.covariance` does for sparse Jacobians).
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from ... import _threads
from ..data import as_fit_data
from ..layout import Layout
from ..losses import check_loss
from . import maps as _maps

__all__ = ["fit_block_compiled", "COVERED_OPTIONS"]

#: fit options the block path honours (any other sends the block texel by texel)
COVERED_OPTIONS = {"loss", "spectral", "fixed", "initial", "n_starts", "nan_policy",
                   "grid_per_decade", "measure_eval", "threads", "absolute_sigma",
                   "max_nfev", "seed", "jac", "solver", "init", "sparse", "ftol", "xtol",
                   "gtol"}


def _covered(options: dict) -> bool:
    return (not set(options) - COVERED_OPTIONS
            and options.get("solver", "auto") in ("auto", "compiled")
            and options.get("jac", "auto") in ("auto", "analytic")
            and options.get("init", "auto") == "auto")


def _stderr(A: np.ndarray, dth: np.ndarray, s2: float) -> tuple[np.ndarray, int]:
    w, v = np.linalg.eigh(A)
    order = np.argsort(w)[::-1]
    sv, vt = np.sqrt(np.maximum(w[order], 0.0)), v[:, order].T
    keep = sv > 1e-8 * (sv[0] if sv.size else 0.0)
    cov_u = (vt[keep].T / sv[keep] ** 2) @ vt[keep] * s2
    se = np.abs(dth) * np.sqrt(np.abs(np.diag(cov_u)))
    if not keep.all():
        se[np.any(np.abs(vt[~keep]) > 1e-6, axis=0)] = np.nan
    return se, int(keep.sum())


def _block_data(items: list, nan_policy: str) -> list | None:
    """``[(offset, FitData)]`` of the block's texels, checked in one
    :func:`brdf.fit.data.as_fit_data` call over the block's rows (``None`` when the
    texels differ in form, or a texel's data are invalid: the per-texel path then
    reports that texel's error)."""
    dicts = [d for _, d in items]
    if not all(isinstance(d, Mapping) for d in dicts):  # store tables: texel by texel
        return None
    first = dicts[0]
    keys = [k for k in ("wi", "wo", "values", "sigma", "flags") if first.get(k) is not None]
    try:
        if any(set(k for k in keys if d.get(k) is not None) != set(keys) for d in dicts):
            return None
        counts = [len(d["wi"]) for d in dicts]
        joined = {k: np.concatenate([np.asarray(d[k]) for d in dicts]) for k in keys}
        joined.update({k: first[k] for k in first if k not in keys and k != "positions"})
        fd = as_fit_data(joined, nan_policy=nan_policy)
    except Exception:  # noqa: BLE001 - the per-texel path reports the texel's error
        return None
    if fd.n_samples != sum(counts):
        return None
    edges = np.concatenate([[0], np.cumsum(counts)])
    return [(k, fd.subset(np.arange(edges[t], edges[t + 1])))
            for t, (k, _) in enumerate(items)]


def fit_block_compiled(spec, model, labels: list[str], options: dict) -> dict | None:
    """The block's maps from one compiled call, or ``None`` when it does not cover them.

    Returns the same dict as :func:`brdf.fit.texels.fit.fit_block`.
    """
    from .. import compiled
    from ..least_squares import resolve_model

    if not _covered(options):
        return None
    mdl = resolve_model(model)
    parts = mdl.components if getattr(mdl, "name", "") == "sum" else [mdl]
    if not all(getattr(c, "name", "") in compiled.MODELS for c in parts):
        return None  # not worth reading the block twice
    items = spec.load()
    if not items:
        return None
    t0 = time.perf_counter()
    fds = _block_data(items, options.get("nan_policy", "raise"))
    if fds is None:
        return None
    fd0 = fds[0][1]
    loss = check_loss(options.get("loss"), fd0)
    wl = fd0.wavelengths
    for _, fd in fds:
        same_wl = (wl is None and fd.wavelengths is None) or (
            wl is not None and fd.wavelengths is not None and np.array_equal(wl, fd.wavelengths))
        if not same_wl or check_loss(options.get("loss"), fd) != loss or fd.n_samples < 1:
            return None
    layout = Layout(mdl, wl, fixed=options.get("fixed"),
                    spectral=options.get("spectral", "per_band"), initial=options.get("initial"))
    if list(layout.labels) != list(labels):
        return None
    pl = compiled.plan(layout, loss, per_decade=options.get("grid_per_decade", 4))
    if pl is None:
        return None
    n_t = len(fds)
    n_max = max(fd.n_samples for _, fd in fds)
    lw = 1 if wl is None else wl.size
    wi = np.zeros((n_t, n_max, 3))
    wo = np.zeros((n_t, n_max, 3))
    y = np.zeros((n_t, n_max, lw))
    w = np.zeros((n_t, n_max, lw))
    counts = np.zeros(n_t, np.int64)
    n_used = np.zeros(n_t, np.int64)
    for t, (_, fd) in enumerate(fds):
        n = fd.n_samples
        wi[t, :n], wo[t, :n] = fd.wi, fd.wo
        y[t, :n], w[t, :n] = compiled.weights(loss, fd)
        counts[t], n_used[t] = n, int(fd.mask.sum())
    p = layout.n_free
    budget = options.get("max_nfev") or 100 * (p + 1)
    with _threads.numba_threads(options.get("threads")):
        u, cost, nit, status, A, ss = compiled.solve_many(
            pl, wi, wo, y, w, counts, n_starts=options.get("n_starts", 3), max_it=budget)
    absolute = options.get("absolute_sigma")
    absolute = (loss == "wls") if absolute is None else bool(absolute)
    elapsed = time.perf_counter() - t0
    n_rows = spec.hi - spec.lo
    out = {k: np.full((n_rows, p) if per else n_rows, fill, dtype=dt)
           for k, (dt, fill, per) in _maps.FIELDS.items()}
    out["status"][:] = _maps.NO_DATA
    for t, (k, _) in enumerate(fds):
        dof = n_used[t] - p
        s2 = 1.0 if absolute else (2.0 * cost[t] / dof if dof > 0 else np.nan)
        se, rank = _stderr(A[t], layout.derivative(u[t]), s2)
        out["params"][k] = layout.natural(u[t])
        out["stderr"][k] = se
        out["cost"][k] = cost[t]
        out["rmse"][k] = np.sqrt(ss[t] / max(n_used[t], 1))
        out["status"][k] = status[t]
        out["converged"][k] = status[t] > 0
        out["rank"][k] = rank
        out["nfev"][k] = nit[t]
        out["fit_seconds"][k] = elapsed / n_t
    out["errors"] = []
    return out
