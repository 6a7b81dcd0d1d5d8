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
from ...errors import BRDFError
from ..data import as_fit_data
from ..layout import Layout
from ..losses import check_loss
from . import maps as _maps

__all__ = ["fit_block_compiled", "covers", "COVERED_OPTIONS"]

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


def covers(model, options: dict) -> bool:
    """Whether the block path may cover ``model`` with these fit options (the layout
    and loss, known once the data are read, may still send a block texel by texel)."""
    from .. import compiled

    parts = model.components if getattr(model, "name", "") == "sum" else [model]
    return _covered(options) and all(getattr(c, "name", "") in compiled.MODELS for c in parts)


def _stderr(A: np.ndarray, dth: np.ndarray, s2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors (T, P) and ranks (T,) of a block: ``A`` (T, P, P) the normal
    matrices J^T J in the free variables, ``dth`` (T, P) dtheta/du, ``s2`` (T,) the
    residual variances (one batched eigen-decomposition)."""
    bad = ~np.isfinite(A).all(axis=(1, 2))  # a failed texel must not fail the block
    w, v = np.linalg.eigh(np.where(bad[:, None, None], 0.0, A))  # ascending; columns of v
    w, v = w[:, ::-1], v[:, :, ::-1]
    sv = np.sqrt(np.maximum(w, 0.0))
    keep = sv > 1e-8 * sv[:, :1]
    inv = np.where(keep, 1.0 / np.where(keep, sv, 1.0) ** 2, 0.0)
    var_u = np.einsum("tpk,tk->tp", v * v, inv) * s2[:, None]
    se = np.abs(dth) * np.sqrt(np.abs(var_u))
    lost = np.einsum("tpk,tk->tp", (np.abs(v) > 1e-6).astype(float), (~keep).astype(float))
    se[(lost > 0) | bad[:, None]] = np.nan
    return se, np.where(bad, 0, keep.sum(axis=1))


def _block_data(items: list, nan_policy: str):
    """The block's texels checked in one :func:`brdf.fit.data.as_fit_data` call over
    their rows: ``(offsets, FitData of all rows, row counts)``, or ``None`` when the
    texels differ in form or their data are invalid (the per-texel path then reports
    that texel's error)."""
    dicts = [d for _, d in items]
    if not all(isinstance(d, Mapping) for d in dicts):  # store tables: texel by texel
        return None
    first = dicts[0]
    keys = [k for k in ("wi", "wo", "values", "sigma", "flags") if first.get(k) is not None]
    rest = [k for k in first if k not in keys and k != "positions"]
    try:
        for d in dicts:
            if {k for k in keys if d.get(k) is not None} != set(keys) or any(
                    d.get(k) is not first[k] and not np.array_equal(d.get(k), first[k])
                    for k in rest):
                return None
        counts = np.array([len(d["wi"]) for d in dicts], np.int64)
        joined = {k: np.concatenate([np.asarray(d[k]) for d in dicts]) for k in keys}
        joined.update({k: first[k] for k in rest})
        fd = as_fit_data(joined, nan_policy=nan_policy)
    except Exception:  # noqa: BLE001 - the per-texel path reports the texel's error
        return None
    if fd.n_samples != counts.sum() or counts.min() < 1:
        return None
    return np.array([k for k, _ in items], np.int64), fd, counts


def _load(spec, nan_policy: str):
    """The block's samples as ``(offsets, FitData of all rows, row counts)`` (one read
    and one check for a measurement source), or ``None`` (see :func:`_block_data`)."""
    rows = spec.load_rows()
    if rows is None:
        items = spec.load()
        return _block_data(items, nan_policy) if items else None
    offsets, joined, counts = rows
    try:
        fd = as_fit_data(joined, nan_policy=nan_policy)
    except Exception:  # noqa: BLE001 - the per-texel path reports the texel's error
        return None
    if fd.n_samples != counts.sum() or counts.min() < 1:
        return None
    return offsets, fd, counts


def _pack(loss: str, fd, counts: np.ndarray) -> tuple | None:
    """Padded (T, N_max, ...) arrays wi, wo, y, w of the block's rows (the residual
    weights of :func:`brdf.fit.compiled.weights`, per texel for the ``relative`` loss,
    whose floor follows each texel's largest value), and the values used per texel."""
    from .. import compiled

    y, w = compiled.weights(loss, fd)
    used = fd.mask if fd.mask.ndim == 2 else fd.mask[:, None]
    edges = np.concatenate([[0], np.cumsum(counts)])
    if loss == "relative":  # the floor of brdf.fit.losses, from each texel's own data
        amax = np.maximum.reduceat(np.abs(y).max(axis=1), edges[:-1])
        if not np.all(amax > 0.0):
            return None  # a texel of zeros: the per-texel path reports it
        floor = np.repeat(np.maximum(1e-9 * amax, 1e-300), counts)[:, None]
        w = np.where(used, 1.0 / np.maximum(np.abs(y), floor), 0.0)
    n_t, n_max, lw = counts.size, int(counts.max()), y.shape[1]
    texel = np.repeat(np.arange(n_t), counts)
    row = np.arange(fd.n_samples) - np.repeat(edges[:-1], counts)
    out = []
    for a, width in ((fd.wi, 3), (fd.wo, 3), (y, lw), (w, lw)):
        if np.all(counts == n_max):
            out.append(np.ascontiguousarray(a, dtype=float).reshape(n_t, n_max, width))
            continue
        pad = np.zeros((n_t, n_max, width))
        pad[texel, row] = a
        out.append(pad)
    return out, np.add.reduceat(used.sum(axis=1), edges[:-1])


def fit_block_compiled(spec, model, labels: list[str], options: dict) -> dict | None:
    """The block's maps from one compiled call, or ``None`` when it does not cover them.

    Returns the same dict as :func:`brdf.fit.texels.fit.fit_block`.
    """
    from .. import compiled
    from ..least_squares import resolve_model

    mdl = resolve_model(model)
    if not covers(mdl, options):
        return None  # not worth reading the block twice
    t0 = time.perf_counter()
    block = _load(spec, options.get("nan_policy", "raise"))
    if block is None:
        return None
    offsets, fd, counts = block
    try:
        loss = check_loss(options.get("loss"), fd)
    except BRDFError:
        return None  # the per-texel path reports it
    wl = fd.wavelengths
    layout = Layout(mdl, wl, fixed=options.get("fixed"),
                    spectral=options.get("spectral", "per_band"), initial=options.get("initial"))
    if list(layout.labels) != list(labels):
        return None
    pl = compiled.plan(layout, loss, per_decade=options.get("grid_per_decade", 4))
    if pl is None:
        return None
    packed = _pack(loss, fd, counts)
    if packed is None:
        return None
    (wi, wo, y, w), n_used = packed
    p = layout.n_free
    budget = options.get("max_nfev") or 100 * (p + 1)
    with _threads.numba_threads(options.get("threads")):
        u, cost, nit, status, A, ss = compiled.solve_many(
            pl, wi, wo, y, w, counts, n_starts=options.get("n_starts", 3), max_it=budget)
    return _maps_of(spec.hi - spec.lo, offsets, layout, loss, options, u, cost, nit, status,
                    A, ss, n_used, time.perf_counter() - t0)


def _maps_of(n_rows, offsets, layout, loss, options, u, cost, nit, status, A, ss, n_used,
             elapsed) -> dict:
    """The per-texel map arrays of a solved block (rows ``offsets`` of ``n_rows``)."""
    p = layout.n_free
    absolute = options.get("absolute_sigma")
    absolute = (loss == "wls") if absolute is None else bool(absolute)
    dof = n_used - p
    with np.errstate(divide="ignore", invalid="ignore"):
        s2 = np.ones(u.shape[0]) if absolute else np.where(dof > 0, 2.0 * cost / dof, np.nan)
    theta = np.empty_like(u)
    dth = np.empty_like(u)
    for e in layout.entries:  # the change of variables, vectorised over the texels
        theta[:, e.slice] = e.transform.to_natural(u[:, e.slice])
        dth[:, e.slice] = e.transform.derivative(u[:, e.slice])
    se, rank = _stderr(A, dth, s2)
    out = {k: np.full((n_rows, p) if per else n_rows, fill, dtype=dt)
           for k, (dt, fill, per) in _maps.FIELDS.items()}
    out["status"][:] = _maps.NO_DATA
    k = offsets
    out["params"][k] = theta
    out["stderr"][k] = se
    out["cost"][k] = cost
    out["rmse"][k] = np.sqrt(ss / np.maximum(n_used, 1))
    out["status"][k] = status
    out["converged"][k] = status > 0
    out["rank"][k] = rank
    out["nfev"][k] = nit
    out["fit_seconds"][k] = elapsed / u.shape[0]
    out["errors"] = []
    return out
