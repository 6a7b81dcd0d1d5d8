"""``brdf fit DATA --model auto``: a ladder of models ranked by how their renders look.

:func:`run_ladder` fits each model of :data:`LADDER` to the data (the analytic ones by
:func:`brdf.fit.fit`, the tabulated ones by :func:`brdf.fit.tabulated.fit_tabulated`),
takes each fit's verdict in colour (:mod:`brdf.verdict.colour`: dE00 of renders of the fit vs
the measured material, under D65 and a second light) and ranks them by the D65 dE00
median (rounded to 0.01; BIC breaks ties, a tabulated model having none ranks after an
analytic one of equal dE00).  Data that cannot be rendered (a scattered dataset) have no
verdict: the ladder then ranks by BIC and says so.

The ladder runs cheap models first (the single lobe with each Fresnel family, the tables)
and the two-lobe fit last, so that a ``max_seconds`` budget cuts the slowest rung; a fit
that has begun is not interrupted, the models not begun when the budget is spent are
listed as skipped (the first rung always runs).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from ..errors import BRDFError, BRDFValueError
from .colour import DEFAULT_LIGHT, DEFAULT_SIZE, THRESHOLD, reference_of, verdict

__all__ = ["LADDER", "Ladder", "run_ladder"]

#: (name in the fit file, model spec): the rungs of ``--model auto``, in the order run
LADDER = (
    ("lambert+ggx", "lambert+ggx"),  # the default Fresnel beside a diffuse base: dielectric
    ("lambert+ggx-schlick", "lambert+ggx:fresnel=schlick"),
    ("lambert+ggx-conductor", "lambert+ggx:fresnel=conductor"),
    ("bivariate", "bivariate"),
    ("datadriven", "datadriven"),
    ("lambert+ggx+ggx", "lambert+ggx+ggx"),
)


@dataclass
class Ladder:
    """What :func:`run_ladder` found: one row per model tried, ranked; the fits; the choice."""

    rows: list = field(default_factory=list)  # ranked; see run_ladder
    results: dict = field(default_factory=dict)  # name -> FitResult / TabulatedFit
    skipped: list = field(default_factory=list)  # names not begun (budget spent)
    chosen: str | None = None
    reproduces: bool = False  # the chosen one's D65 dE00 median <= threshold
    threshold: float = THRESHOLD
    light: str = DEFAULT_LIGHT
    verdict_reason: str | None = None  # why there is no verdict (a dataset), else None
    seconds: float = 0.0

    def to_dict(self) -> dict:
        from .._json import to_jsonable

        return to_jsonable({"rows": self.rows, "skipped": self.skipped, "chosen": self.chosen,
                            "reproduces": self.reproduces, "threshold": self.threshold,
                            "light": self.light, "verdict_reason": self.verdict_reason,
                            "seconds": self.seconds})

    def table(self) -> str:
        """The ranked table as text (one line per model), then the conclusion."""
        lights = ["D65"] + ([self.light] if self.light != "D65" else [])
        head = (f"{'':2s}{'model':<24s}{'size':>12s}"
                + "".join(f"{'dE00 ' + n + ' med/p95':>22s}" for n in lights)
                + f"{'rmse':>11s}{'fit s':>8s}{'ns/pair':>9s}")
        lines = [head]
        for r in self.rows:
            mark = "* " if r["model"] == self.chosen else "  "
            if r.get("failed"):
                lines.append(f"{mark}{r['model']:<24s} failed: {r['failed']}")
                continue
            size = (f"{r['n_params']} params" if r["n_params"]
                    else f"{r['size_bytes']} B")
            de = "".join(f"{_pair(r, n):>22s}" for n in lights)
            lines.append(f"{mark}{r['model']:<24s}{size:>12s}{de}{r['rmse']:>11.4g}"
                         f"{r['fit_seconds']:>8.2f}{r['eval_ns_per_sample']:>9.0f}")
        for name in self.skipped:
            lines.append(f"  {name:<24s} skipped (the --max-seconds budget was spent)")
        lines.append(self.conclusion())
        return "\n".join(lines)

    def conclusion(self) -> str:
        if self.chosen is None:
            return "no model of the ladder could be fitted"
        if self.verdict_reason is not None:
            return (f"chosen: {self.chosen} by BIC (no colour verdict: "
                    f"{self.verdict_reason})")
        r = next(r for r in self.rows if r["model"] == self.chosen)
        de = r["dE00"]["D65"]
        if not self.reproduces:
            return (f"no model in the ladder reproduces this material; best: {self.chosen} "
                    f"(dE00 {de['median']:.2f}, p95 {de['p95']:.2f} under D65; threshold "
                    f"{self.threshold:g})")
        return (f"chosen: {self.chosen} (dE00 {de['median']:.2f}, p95 {de['p95']:.2f} under "
                f"D65, <= {self.threshold:g})")


def _pair(row: dict, light: str) -> str:
    s = (row.get("dE00") or {}).get(light)
    return "-" if s is None else f"{s['median']:.2f}/{s['p95']:.2f}"


def _row(name: str, r: Any) -> dict:
    v = r.verdict or {}
    n_params = int(getattr(r, "theta", ()).size) if hasattr(r, "theta") else 0
    return {"model": name, "spec": None, "n_params": n_params,
            "size_bytes": int(getattr(r, "size_bytes", 0) or 0)
            or 8 * n_params, "rmse": float(r.rmse),
            "rel_error": float(r.metrics.get("rel_error_mean", math.nan)),
            "bic": float(r.bic), "converged": bool(r.converged),
            "fit_seconds": float(r.fit_seconds),
            "eval_ns_per_sample": float(r.eval_ns_per_sample),
            "dE00": ({n: {"median": s["median"], "p95": s["p95"]}
                      for n, s in v["lights"].items()} if v.get("available") else None)}


def _rank_key(row: dict):
    if row.get("failed"):
        return (2, math.inf, math.inf)
    de = row["dE00"]
    med = round(de["D65"]["median"], 2) if de else math.inf
    bic = row["bic"] if math.isfinite(row["bic"]) else math.inf
    return (0, med, bic)


def run_ladder(data: Any, *, models=LADDER, light: str = DEFAULT_LIGHT,
               size: int = DEFAULT_SIZE, max_seconds: float | None = None,
               n_samples: int = 4000, threshold: float = THRESHOLD,
               nan_policy: str = "raise", progress: bool = False) -> Ladder:
    """Fit every model of ``models`` to ``data``; rank by the D65 dE00 median of the renders.

    Parameters
    ----------
    data : path, material or dataset
        As ``brdf fit DATA`` takes it.
    models : sequence of (name, spec)
        The rungs (default :data:`LADDER`).
    light : str
        The verdict's second light (any ``spectra.light`` name).
    size : int
        Pixels along each side of the verdict renders.
    max_seconds : float, optional
        Wall-time budget of the whole ladder (s); rungs not begun once it is spent are
        skipped (the first always runs).  None: no budget.
    n_samples : int
        Random pairs drawn from a material source (as ``brdf fit --samples``).
    threshold : float
        D65 dE00 median a fit must reach to "reproduce" the material.
    progress : bool
        One line per rung on stderr.

    Returns
    -------
    Ladder
        ``rows`` ranked (best first), each ``model``, ``n_params``, ``size_bytes``,
        ``rmse`` (sr^-1), ``rel_error``, ``bic``, ``converged``, ``fit_seconds``,
        ``eval_ns_per_sample``, ``dE00`` ({light: {median, p95}} or None), or ``failed``.
    """
    from ..fit import as_fit_data, fit
    from ..fit.tabulated import fit_tabulated, is_tabulated

    if max_seconds is not None and not max_seconds > 0:
        raise BRDFValueError(f"max_seconds must be > 0 s; got {max_seconds!r}")
    t0 = time.perf_counter()
    ref = reference_of(data, light=light, size=size)
    out = Ladder(threshold=float(threshold), light=light,
                 verdict_reason=ref if isinstance(ref, str) else None)
    fd = None
    for name, spec in models:
        spent = max_seconds is not None and time.perf_counter() - t0 >= max_seconds
        if spent and out.rows:  # the first rung always runs: a budget leaves a fit
            out.skipped.append(name)
            continue
        try:
            if is_tabulated(spec):
                r = fit_tabulated(spec, data, n_samples=n_samples, nan_policy=nan_policy)
            else:
                from ..materials import model_of

                if fd is None:
                    fd = as_fit_data(data, nan_policy=nan_policy, n_samples=n_samples)
                r = fit(model_of(spec, what="--model"), fd)
        except BRDFError as exc:
            out.rows.append({"model": name, "failed": str(exc)[:200], "converged": False})
            continue
        r.verdict = verdict(r, ref, threshold=threshold)
        out.results[name] = r
        row = _row(name, r)
        row["spec"] = spec
        out.rows.append(row)
        if progress:
            de = row["dE00"]
            print(f"  {name}: " + (f"dE00 D65 {_pair(row, 'D65')}" if de else
                                   f"BIC {row['bic']:.6g}")
                  + f", rmse {row['rmse']:.4g}, {row['fit_seconds']:.1f} s", file=sys.stderr)
    out.rows.sort(key=_rank_key)
    best = next((r for r in out.rows if not r.get("failed")), None)
    if best is not None:
        out.chosen = best["model"]
        de = best["dE00"]
        out.reproduces = bool(de and de["D65"]["median"] <= threshold)
    out.seconds = time.perf_counter() - t0
    return out


def save_ladder(ladder: Ladder, path) -> None:
    """Every fit of ``ladder`` into the fit file ``path`` (``/fits/<name>``), the choice marked.

    The ``fits`` group's attribute ``chosen`` names the chosen fit: ``load_result(path)``
    and ``fit.h5`` on the command line select it when the file holds several fits.
    """
    from .. import _hdf5
    from .._atomic import file_lock

    for name, r in ladder.results.items():
        r.save(path, name=name)
    if ladder.chosen is not None:
        with file_lock(path), _hdf5.atomic_h5(path, "fit", update=True) as f:
            f.require_group("fits").attrs["chosen"] = ladder.chosen
