"""Model comparison: error against fit time against evaluation time (the Pareto front).

:func:`compare` fits each model to the same dataset with the same loss and
collects, per model, the error (``rmse`` by default, or any metric), AIC/BIC,
the wall time of the fit and the measured evaluation time per sample.  A model
is on the *Pareto front* when no other model is at least as good in all three
of (error, fit seconds, eval ns/sample) and strictly better in one.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._atomic import atomic_path, save_figure
from .._json import to_jsonable
from ..errors import BRDFError, BRDFValueError
from .data import as_fit_data
from .result import FitResult

__all__ = ["Comparison", "compare", "pareto_front"]

_AXES = ("error", "fit_seconds", "eval_ns_per_sample")


def _describe_model(m: Any) -> str:
    if isinstance(m, dict):
        return str(m.get("type", "?"))
    try:
        d = m.to_dict()
    except Exception:  # noqa: BLE001 - only for a label
        return type(m).__name__
    if d.get("type") == "sum":
        return "+".join(str(c.get("type")) for c in d.get("components", []))
    return str(d.get("type", type(m).__name__))


def pareto_front(points: np.ndarray) -> np.ndarray:
    """Boolean mask of the non-dominated rows of ``points`` (all columns minimised).

    NaN rows are never on the front.

    Examples
    --------
    >>> pareto_front(np.array([[1.0, 1.0], [2.0, 2.0], [0.5, 3.0]])).tolist()
    [True, False, True]
    """
    pts = np.asarray(points, dtype=float)
    ok = np.all(np.isfinite(pts), axis=1)
    front = ok.copy()
    for i in np.flatnonzero(ok):
        others = pts[ok]
        dominated = np.any(np.all(others <= pts[i], axis=1) & np.any(others < pts[i], axis=1))
        front[i] = not dominated
    return front


@dataclass
class Comparison:
    """The fits of several models to one dataset, with their Pareto front.

    Attributes
    ----------
    rows : list of dict
        Per model: ``model``, ``n_params``, ``error`` (the chosen metric), ``rmse``,
        ``rel_error``, ``aic``, ``bic``, ``fit_seconds``, ``eval_ns_per_sample``,
        ``converged``, ``pareto`` and ``failed`` (the error message of a fit that failed).
    results : list of FitResult or None
        The fits (None where a fit failed).
    metric : str
        The metric used as ``error``.
    """

    rows: list[dict]
    results: list[FitResult | None] = field(default_factory=list)
    metric: str = "rmse"
    loss: str = ""

    @property
    def front(self) -> list[str]:
        """Names of the models on the Pareto front, by increasing error."""
        on = [r for r in self.rows if r["pareto"]]
        return [r["model"] for r in sorted(on, key=lambda r: r["error"])]

    def best(self, by: str = "bic") -> FitResult:
        """The fitted result with the lowest ``by`` (``bic``, ``aic``, ``error`` ...)."""
        ok = [(r[by], res) for r, res in zip(self.rows, self.results, strict=True)
              if res is not None and r.get(by) is not None and np.isfinite(r[by])]
        if not ok:
            raise BRDFValueError(f"no successful fit has a finite {by!r}")
        return min(ok, key=lambda t: t[0])[1]

    def to_dict(self) -> dict:
        """JSON-ready: ``metric``, ``loss``, ``rows``, ``front`` and the full ``fits``."""
        return to_jsonable({
            "metric": self.metric, "loss": self.loss, "rows": self.rows, "front": self.front,
            "fits": [None if r is None else r.to_dict() for r in self.results],
        })

    def to_json(self, **kw) -> str:
        return json.dumps(self.to_dict(), **kw)

    def report(self) -> str:
        """A fixed-width table, sorted by error, Pareto-front models marked ``*``."""
        head = (f"{'':1s} {'model':<28s} {'k':>4s} {self.metric:>11s} {'rel.err':>9s} "
                f"{'BIC':>12s} {'fit s':>8s} {'eval ns':>9s}  status")
        lines = [head, "-" * len(head)]
        for r in sorted(self.rows, key=lambda r: (r["error"] is None, r["error"] or 0.0)):
            if r.get("failed"):
                lines.append(f"  {r['model']:<28s} failed: {r['failed']}")
                continue
            lines.append(
                f"{'*' if r['pareto'] else ' '} {r['model']:<28s} {r['n_params']:>4d} "
                f"{r['error']:>11.4g} {r['rel_error']:>9.3g} {r['bic']:>12.6g} "
                f"{r['fit_seconds']:>8.3f} {r['eval_ns_per_sample']:>9.1f}  "
                f"{'ok' if r['converged'] else 'NOT CONVERGED'}")
        lines.append(f"* Pareto front of ({self.metric}, fit seconds, eval ns/sample); "
                     f"loss {self.loss}")
        return "\n".join(lines)

    def save(self, path: str | Path) -> Path:
        """Write the comparison, atomically: ``.json`` its :meth:`to_dict`, else HDF5 fits.

        An HDF5 file gets every successful fit as a group ``/fits/<model>`` (each
        reads back with :func:`brdf.fit.load_result` ``(path, name)``).
        """
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix == ".json":
            with atomic_path(path) as tmp:
                tmp.write_text(self.to_json(indent=1))
            return path
        if suffix not in (".h5", ".hdf5"):
            raise BRDFValueError(
                f"path must end in .json (the comparison) or .h5/.hdf5 (its fits); "
                f"got {path.name!r}")
        ok = [res for res in self.results if res is not None]
        if not ok:
            raise BRDFValueError(f"no successful fit to save in {str(path)!r}")
        for res in ok:
            res.save(path)
        return path

    def plot(self, path: str | Path) -> Path:
        """PNG: error against evaluation time, marker area ~ fit time, front joined.

        Written atomically with matplotlib's Agg backend.
        """
        import matplotlib

        matplotlib.use("Agg", force=False)
        from matplotlib.figure import Figure

        rows = [r for r in self.rows if not r.get("failed")]
        fig = Figure(figsize=(7, 4.5), dpi=110)
        ax = fig.add_subplot(1, 1, 1)
        if rows:
            x = np.array([r["eval_ns_per_sample"] for r in rows])
            y = np.array([r["error"] for r in rows])
            t = np.array([r["fit_seconds"] for r in rows])
            size = 30 + 300 * t / max(float(t.max()), 1e-12)
            on = np.array([r["pareto"] for r in rows])
            ax.scatter(x[~on], y[~on], s=size[~on], c="0.6", alpha=0.7, label="dominated")
            ax.scatter(x[on], y[on], s=size[on], c="C3", alpha=0.8,
                       label="Pareto front (error, fit s, eval ns)")
            order = np.argsort(x[on])
            ax.plot(x[on][order], y[on][order], "C3--", lw=1)
            for r, xi, yi in zip(rows, x, y, strict=True):
                ax.annotate(f"{r['model']} ({r['fit_seconds']:.2g} s)", (xi, yi),
                            fontsize=7, xytext=(4, 4), textcoords="offset points")
            ax.set_xscale("log")
            if np.all(y > 0):
                ax.set_yscale("log")
        ax.set_xlabel("evaluation time per sample (ns)")
        ax.set_ylabel(self.metric)
        ax.set_title(f"error vs run time ({self.loss} loss; marker area ~ fit time)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        return save_figure(fig, path)


def compare(
    models: Iterable[Any],
    data: Any,
    loss: str | None = None,
    *,
    metric: str = "rmse",
    progress: bool = True,
    nan_policy: str = "raise",
    **options: Any,
) -> Comparison:
    """Fit every model to ``data`` and tabulate error, fit time and evaluation time.

    Parameters
    ----------
    models : iterable of model, name or dict
        E.g. ``["lambert", "lambert+ggx", "lambert+beckmann"]``.
    data
        Anything :func:`brdf.fit.fit` accepts (read once, shared by all fits).
    loss : str, optional
        The same loss for every fit (default as :func:`brdf.fit.fit`).
    metric : str
        The error axis: a key of ``FitResult.metrics`` (``rmse``, ``rel_error_mean``,
        ``rms_log``, ``chi2_per_value``, ``aic``, ``bic``, ...).
    progress : bool
        Show a tqdm progress bar over the models.
    **options
        Passed to :func:`brdf.fit.fit`.

    Returns
    -------
    Comparison

    Examples
    --------
    >>> import numpy as np, brdf.fit
    >>> rng = np.random.default_rng(0)
    >>> wi = np.tile([0.0, 0.0, 1.0], (40, 1))
    >>> wo = rng.normal(size=(40, 3)); wo[:, 2] = np.abs(wo[:, 2])
    >>> wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    >>> c = brdf.fit.compare(["lambert", "oren_nayar"], {"wi": wi, "wo": wo,
    ...                      "values": np.full(40, 0.1)}, progress=False)
    >>> c.rows[0]["model"]
    'lambert'
    """
    from tqdm.auto import tqdm

    from .least_squares import fit

    models = list(models)
    if not models:
        raise BRDFValueError("compare needs at least one model; got an empty list")
    fd = as_fit_data(data, nan_policy=nan_policy)
    rows, results = [], []
    used_loss = loss or ""
    for m in tqdm(models, desc="fitting models", disable=not progress, unit="model"):
        label = m if isinstance(m, str) else None
        try:
            res = fit(m, fd, loss, nan_policy=nan_policy, **options)
        except BRDFError as exc:
            rows.append({"model": str(label or _describe_model(m)), "failed": str(exc),
                         "pareto": False, "error": None})
            results.append(None)
            continue
        used_loss = res.loss
        name = label if isinstance(label, str) else res.model_name
        if metric in res.metrics:
            err = res.metrics[metric]
        elif metric in res.information:
            err = res.information[metric]
        else:
            raise BRDFValueError(f"metric {metric!r} is not one of {sorted(res.metrics)}")
        rows.append({
            "model": name, "n_params": int(res.theta.size), "error": float(err),
            "rmse": res.metrics["rmse"], "rel_error": res.metrics["rel_error_mean"],
            "aic": res.aic, "bic": res.bic, "fit_seconds": res.fit_seconds,
            "eval_ns_per_sample": res.eval_ns_per_sample, "converged": res.converged,
            "pareto": False, "failed": None,
        })
        results.append(res)
    ok = [i for i, r in enumerate(rows) if not r.get("failed")]
    if ok:
        pts = np.array([[rows[i][a] for a in _AXES] for i in ok])
        for i, on in zip(ok, pareto_front(pts), strict=True):
            rows[i]["pareto"] = bool(on)
    return Comparison(rows, results, metric, used_loss)
