"""What a least-squares optimum is worth: the checks behind an honest ``converged``.

The optimiser stopping on a tolerance says nothing about whether the answer can be
trusted.  :func:`diagnose` runs three checks at the optimum; any failure sets
``FitResult.converged`` to False, names the problem in ``FitResult.fit_status``
(``"converged"`` when all pass, else the failed codes joined by ``","``), the
report, ``to_dict()`` / JSON and the CLI summary line:

``not_converged``
    scipy stopped on its evaluation budget (status <= 0).
``at_bound``
    a free parameter sits at (within 1e-4 of the range of) a finite bound and
    within 3 standard errors of it (:func:`bound_limited`): the bounded map is
    flat there, the value is only indicative and its standard error meaningless.
    When the loss weighs absolute errors (``l2``, ``cosine``, ``wls``) and the
    data span more than :data:`DYNAMIC_RANGE` (a narrow lobe over a diffuse
    floor), the message suggests the losses on a relative scale
    (``relative``, ``log``, ``cbrt``) that recover such cases.
``rank_deficient``
    the Jacobian's numerical rank is below the number of free parameters; the
    message names the parameters the data leave undetermined (grouped by name, with
    their bands), and says when an unresolved lobe is the reason.
``unresolved_lobe``
    the model's peak in half-vector angle θh is narrower than the data's sampling
    around it: fewer than :data:`MIN_LEVELS` distinct θh values of the data lie
    within twice the lobe's half width at half maximum (HWHM) of the peak
    (θh = 0), so the lobe's width and height are not separately measured.  The
    HWHM is measured on the fitted model at normal incidence by sweeping the half
    vector from the normal (wo = mirror of wi about h) over θh in [0, 0.7].

References: Nocedal & Wright, *Numerical Optimization* (2006), ch. 10 (rank of the
Jacobian at a least-squares solution); the half-vector sampling argument is the
one behind dense-around-the-peak goniometer plans (Ngan et al. 2005).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import half_vector, polar_angle

__all__ = ["Diagnosis", "diagnose", "bound_limited", "lobe_hwhm", "name_labels", "DYNAMIC_RANGE",
           "MIN_LEVELS"]

#: max / median of the positive data above which an absolute loss is dominated by a peak
DYNAMIC_RANGE = 1e3
#: distinct half-vector angles needed within 2 HWHM of the peak to measure a width
MIN_LEVELS = 2
#: half-vector angles closer than this (rad) count as one sampling level
LEVEL_RESOLUTION = 1e-6
#: the half-width sweep ends at θh = 0.7 rad (wo at 80°, clear of the horizon)
SWEEP_END = 0.7
ABSOLUTE_LOSSES = ("l2", "cosine", "wls")
RELATIVE_LOSSES = ("relative", "log", "cbrt")


@dataclass
class Diagnosis:
    """The outcome of :func:`diagnose`."""

    status: str = "converged"
    problems: list = field(default_factory=list)  # one line each
    better_loss: list = field(default_factory=list)  # losses known to do better
    lobe_hwhm: float | None = None  # rad, at the fitted parameters
    peak_levels: int | None = None  # distinct data θh within 2 HWHM of the peak

    @property
    def ok(self) -> bool:
        return self.status == "converged"

    def to_dict(self) -> dict:
        return {"status": self.status, "problems": list(self.problems),
                "better_loss": list(self.better_loss), "lobe_hwhm": self.lobe_hwhm,
                "peak_levels": self.peak_levels}


def lobe_hwhm(model, wavelengths=None, n: int = 600) -> float | None:
    """Half width at half maximum (rad, in θh) of the model's peak at normal incidence.

    f is evaluated for wi = +z and wo the mirror of wi about h(θh) (azimuths 0 and
    π/2, averaged; bands averaged) on θh in [0, 0.7] (wo up to 80°); the floor is
    the minimum of the sweep.  Returns None when the model has no peak there (f(0)
    not above the floor by more than 1e-9 of f(0): a diffuse model), inf when the
    lobe is wider than the sweep (still falling by > 1 % of its height over the
    last 20 % of it).

    Examples
    --------
    >>> from brdf.models import create
    >>> w = lobe_hwhm(create("blinn_phong", kd=0.0, ks=1.0, exponent=1e4))
    >>> bool(abs(w / np.arccos(0.5 ** 1e-4) - 1) < 1e-3)  # cos^n θh = 1/2
    True
    """
    th = np.concatenate([[0.0], np.geomspace(1e-7, SWEEP_END, n)])
    vals = []
    for phi in (0.0, 0.5 * np.pi):
        h = np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)], axis=-1)
        wo = 2.0 * h[:, 2:3] * h - np.array([0.0, 0.0, 1.0])
        wo /= np.linalg.norm(wo, axis=1, keepdims=True)
        f = np.asarray(model.eval(np.array([0.0, 0.0, 1.0]), wo, wavelengths), dtype=float)
        vals.append(f.reshape(th.size, -1).mean(axis=1))
    f = np.mean(vals, axis=0)
    amp = f[0] - f.min()
    if not np.isfinite(amp) or amp <= 1e-9 * abs(f[0]):
        return None
    tail = f[np.searchsorted(th, 0.8 * th[-1])] - f[-1]
    if tail > 0.01 * amp:  # still falling at the end: wider than the sweep (no floor)
        return float("inf")
    g = f - f.min() - 0.5 * amp  # > 0 above half height
    below = np.flatnonzero(g <= 0)
    if not below.size:
        return float("inf")
    k = int(below[0])  # g[k - 1] > 0 >= g[k]: interpolate the crossing linearly
    return float(th[k - 1] + (th[k] - th[k - 1]) * g[k - 1] / (g[k - 1] - g[k]))


def name_labels(labels: list, n_show: int = 4) -> str:
    """Parameter labels grouped by name, at most ``n_show`` bands each.

    Examples
    --------
    >>> name_labels(["ggx.alpha", "ggx.k[400nm]", "ggx.k[410nm]", "ggx.k[420nm]"], 2)
    'ggx.alpha, ggx.k[400nm, 410nm +1 more]'
    """
    groups: dict[str, list] = {}
    for lab in labels:
        name, _, band = str(lab).partition("[")
        groups.setdefault(name, []).append(band.rstrip("]"))
    out = []
    for name, bands in groups.items():
        bands = [b for b in bands if b]
        if not bands:
            out.append(name)
        elif len(bands) <= n_show:
            out.append(f"{name}[{', '.join(bands)}]")
        else:
            out.append(f"{name}[{', '.join(bands[:n_show])} +{len(bands) - n_show} more]")
    return ", ".join(out)


def _dynamic_range(values: np.ndarray) -> float:
    v = np.abs(np.asarray(values, dtype=float))
    v = v[np.isfinite(v) & (v > 0)]
    return float(v.max() / np.median(v)) if v.size else 1.0


def bound_limited(layout, u: np.ndarray, covariance: np.ndarray, near: list,
                  n_sigma: float = 3.0) -> list[str]:
    """The labels of ``near`` (entries close to a bound) whose bound matters.

    An entry flagged near a bound is kept when its distance to that bound (natural
    units) is within ``n_sigma`` standard errors, or its standard error is not
    finite: the optimum is then limited by the bound rather than by the data.  A
    small value determined far more precisely than its distance to the bound (an
    albedo of 1e-4 ± 1e-12 above a bound at 0) is an interior optimum.
    """
    theta = layout.natural(u)
    se = np.sqrt(np.abs(np.diag(covariance)))
    labels = layout.labels
    out = []
    for e in layout.entries:
        lo, hi = e.transform.lo, e.transform.hi
        for i in range(e.start, e.start + e.size):
            if labels[i] not in near:
                continue
            dist = min(theta[i] - lo, hi - theta[i])
            if not np.isfinite(se[i]) or dist <= n_sigma * se[i]:
                out.append(labels[i])
    return out


def diagnose(model, wi, wo, values, *, loss: str, solver_converged: bool,
             at_bounds: list, rank: int, n_free: int, wavelengths=None,
             undetermined: list | None = None) -> Diagnosis:
    """Checks of a least-squares optimum (see the module docstring).

    Parameters
    ----------
    model
        The fitted model.
    wi, wo : ndarray (N, 3)
        The data's direction pairs (those used in the fit).
    values : ndarray
        The data values used in the fit (any shape).
    loss : str
        The loss the fit minimised.
    solver_converged : bool
        scipy's verdict (status > 0).
    at_bounds : list of str
        Labels of free entries at a bound.
    rank, n_free : int
        Numerical rank of the Jacobian and number of free parameters.
    wavelengths : ndarray, optional
        The fit's bands (nm), to evaluate a spectral model.
    undetermined : list of str, optional
        Labels of the free entries the Jacobian does not determine (those the
        covariance marks NaN), named in the ``rank_deficient`` message.

    Returns
    -------
    Diagnosis
    """
    codes, problems, better = [], [], []
    if not solver_converged:
        codes.append("not_converged")
        problems.append("the optimiser stopped on its evaluation budget")
    if at_bounds:
        codes.append("at_bound")
        line = (f"at a bound: {', '.join(at_bounds)} (the bounded map is flat there, so "
                "these values and their standard errors are only indicative)")
        if loss in ABSOLUTE_LOSSES and _dynamic_range(values) > DYNAMIC_RANGE:
            better = list(RELATIVE_LOSSES)
            line += (f"; the data span {_dynamic_range(values):.2g} x their median and the "
                     f"{loss!r} loss is dominated by the peak: try loss='relative' "
                     "(or 'log', 'cbrt')")
        problems.append(line)
    width = lobe_hwhm(model, wavelengths)
    levels = None
    unresolved = False
    if width is not None and np.isfinite(width):
        th = np.sort(polar_angle(half_vector(wi, wo)).ravel())
        near = th[th <= 2.0 * width]
        levels = int(np.unique(np.round(near / LEVEL_RESOLUTION)).size)
        unresolved = levels < MIN_LEVELS
        if unresolved:
            codes.append("unresolved_lobe")
            nxt = th[th > 2.0 * width]
            gap = f"; the nearest other sample is at θh = {np.degrees(nxt[0]):.3g}°" \
                if nxt.size else ""
            problems.append(
                f"unresolved lobe: its half width at half maximum is "
                f"{np.degrees(width):.3g}° (θh) at the fitted parameters, but only {levels} "
                f"distinct half-vector angle(s) of the data lie within 2 HWHM of the peak"
                f"{gap}: its width and height are not separately measured (sample "
                "denser around the specular peak, or fix the lobe's width)")
    if rank < n_free:
        codes.insert(len(codes) - int(unresolved), "rank_deficient")
        line = f"Jacobian rank {rank} < {n_free} free parameters: "
        if undetermined:
            line += (f"not determined by the data: {name_labels(undetermined)} (the residuals "
                     "do not change along the directions they span at the optimum")
            line += ("; the lobe is narrower than the sampling, see below)" if unresolved
                     else ")")
        else:
            line += "some are not determined by the data"
        problems.insert(len(problems) - int(unresolved), line)
    status = ",".join(codes) if codes else "converged"
    return Diagnosis(status, problems, better, width, levels)
