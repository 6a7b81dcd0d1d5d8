"""Bayesian estimation (:func:`brdf.fit.sample`) for a chosen subset of texels.

Sampling every texel of a large map is out of reach (one texel's ensembles take
seconds to minutes); :func:`brdf.fit.texels.fit_texels` with ``mcmc=`` samples a
few chosen texels after the least squares and stores, per texel and label,
the posterior mean, sd, 5/50/95 % quantiles, R-hat and ESS, with the
convergence verdict, the steps run, the acceptance fraction and the held-out
coverage, in the maps file's ``mcmc`` group (:mod:`brdf.fit.texels.maps`).  Each texel
is one dask task; the chains stay in the task's memory.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..._checks import describe
from ...errors import BRDFValueError
from . import maps as _maps

__all__ = ["choose_texels", "plan_mcmc", "sample_texel"]


def choose_texels(mcmc: Any, has_data: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The (M, 2) texel indices ``(ix, iy)`` to sample.

    ``mcmc`` is an int (that many texels, evenly spread over the flat index of the
    texels with data) or a sequence of ``(ix, iy)`` pairs.

    Raises
    ------
    BRDFValueError
        A count < 1, pairs outside the grid, texels without data, duplicates.

    Examples
    --------
    >>> choose_texels(3, np.ones(6, bool), (3, 2)).tolist()
    [[0, 0], [1, 0], [2, 1]]
    """
    nx, ny = shape
    have = np.flatnonzero(has_data)
    if isinstance(mcmc, int | np.integer) and not isinstance(mcmc, bool):
        if mcmc < 1:
            raise BRDFValueError(f"mcmc must be a count >= 1 or a list of (ix, iy); got {mcmc}")
        pick = have[np.unique(np.linspace(0, have.size - 1, min(int(mcmc), have.size))
                              .round().astype(int))]
        return np.stack(np.divmod(pick, ny), axis=1)
    try:
        arr = np.asarray(mcmc, dtype=np.int64).reshape(-1, 2)
    except (TypeError, ValueError) as exc:
        raise BRDFValueError(f"mcmc must be a count or a list of (ix, iy) pairs; got "
                             f"{describe(mcmc)}") from exc
    if arr.size == 0:
        raise BRDFValueError("mcmc lists no texel; give (ix, iy) pairs or a count >= 1")
    bad = (arr[:, 0] < 0) | (arr[:, 0] >= nx) | (arr[:, 1] < 0) | (arr[:, 1] >= ny)
    if bad.any():
        raise BRDFValueError(f"mcmc texel {arr[bad][0].tolist()} is outside the grid "
                             f"(nx, ny) = {(nx, ny)}")
    flat = arr[:, 0] * ny + arr[:, 1]
    if not np.all(has_data[flat]):
        raise BRDFValueError(f"mcmc texel {arr[~has_data[flat]][0].tolist()} has no samples")
    if np.unique(flat).size != flat.size:
        raise BRDFValueError("mcmc lists a texel twice")
    return arr


def plan_mcmc(mcmc: Any, src, model, options: dict, fit_options: dict) -> dict:
    """Texels, labels and options of the MCMC phase (recorded in the maps file).

    The labels are the layout's (``spectral`` default ``"shared"``, as in
    :func:`brdf.fit.sample`) plus ``discrepancy`` and ``noise`` when the sampler
    adds them (noise: data without sigma, checked on the first chosen texel).
    """
    from ..data import as_fit_data
    from ..layout import Layout

    try:
        from .. import sample  # noqa: F401  (the Bayesian module must import)
    except (ImportError, AttributeError) as exc:  # pragma: no cover - mcmc.py ships
        raise BRDFValueError(f"mcmc needs brdf.fit.sample, which is not available ({exc})") \
            from exc
    texels = choose_texels(mcmc, src.has_data, src.shape)
    opts = {"progress": False, **options}
    opts.setdefault("fixed", fit_options.get("fixed"))
    for key in ("backend", "start"):
        if key in opts:
            raise BRDFValueError(f"mcmc_options[{key!r}] is not supported per texel (the chains "
                                 "stay in memory and each texel starts from its own fit)")
    wl = src.wavelengths
    lay = Layout(model, None if wl is None else np.asarray(wl, float), fixed=opts.get("fixed"),
                 spectral=opts.get("spectral", "shared"))
    labels = list(lay.labels)
    if opts.get("discrepancy"):
        labels.append("discrepancy")
    ix, iy = (int(v) for v in texels[0])
    t = ix * src.y.size + iy
    first = src.spec(t, t + 1).load()[0][1]
    if as_fit_data(first, nan_policy=opts.get("nan_policy", "raise")).sigma is None:
        labels.append("noise")
    from ..._json import to_jsonable

    record = {"texels": texels.tolist(), "options": to_jsonable(opts)}
    return {"texels": texels, "labels": labels, "options": opts, "record": record}


def sample_texel(spec, model: dict, labels: list[str], options: dict) -> dict:
    """Sample one texel's posterior (the body of a dask task)."""
    from .. import sample

    q = len(labels)
    out = {k: np.full(q if per else (), fill, dtype=dt)
           for k, (dt, fill, per) in _maps.MCMC_FIELDS.items()}
    try:
        (_, data), = spec.load()
        post = sample(model, data, **options)
        if list(post.labels) != list(labels):
            raise BRDFValueError(f"the texel's posterior has labels {post.labels}; the maps "
                                 f"hold {labels}")
    except Exception as exc:  # noqa: BLE001 - one texel's failure is recorded, not fatal
        out["failed"] = np.uint8(1)
        out["error"] = f"{type(exc).__name__}: {exc}"
        return out
    summ = post.summary
    for key in ("mean", "sd", "q05", "q50", "q95"):
        out[key] = np.array([summ[lab][key] for lab in labels])
    out["rhat"] = np.asarray(post.rhat, float)
    out["ess"] = np.asarray(post.ess, float)
    out["converged"] = np.uint8(post.converged)
    out["n_steps"] = np.int32(post.n_steps)
    out["acceptance"] = float(post.acceptance)
    out["coverage"] = float(post.coverage["coverage"]) if post.coverage else float("nan")
    out["wall_seconds"] = float(post.wall_seconds)
    out["reason"] = post.reason
    return out
