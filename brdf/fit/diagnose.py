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
    floor), the losses on a relative scale (``relative``, ``log``, ``cbrt``) are
    *candidates* (``Diagnosis.try_losses``): :func:`brdf.fit.fit` tries them in
    that order and the message names one only when it was tried and helped (it
    frees every entry this fit left at a bound, :func:`loss_hint`); an untried or
    unhelpful loss is never suggested.
``rank_deficient``
    the Jacobian's numerical rank is below the number of free parameters; the
    message names the parameters the data leave undetermined (grouped by name, with
    their bands), and says when an unresolved lobe is the reason.
``unresolved_lobe``
    the model's peak in half-vector angle θh is narrower than the data's sampling
    around it, on any plan (grids, scattered pairs): the fitted lobe is *seen* by
    fewer than :data:`MIN_LEVELS` distinct θh values of the data, so its width and
    height are not separately measured.  The lobe's profile in θh is measured on
    the fitted model at normal incidence by sweeping the half vector from the
    normal (wo = mirror of wi about h) over θh in [0, 0.7]; a sample at θh sees the
    lobe when the profile's height above its floor there exceeds the sample's
    noise: :data:`SEEN_SIGMAS` x its sigma, or without sigma
    :data:`SEEN_FRACTION` of the fitted value there.  A lobe the sweep finds flat
    (a glossy model without a peak at θh = 0 whose f_r varies by less than
    :data:`SEEN_FRACTION` over the whole sweep: its specular amplitude went to ~0,
    as when no sample lies near a 1e6 Blinn-Phong peak) is seen nowhere; a wide lobe
    that rises away from the specular direction is not judged.  Exact recoveries on scattered
    plans are seen on the lobe's flank (GGX alpha 0.01 on 400 uniform pairs: no
    sample within 2 HWHM, the truth recovered to 1e-15) and pass.

Notes that do not fail the verdict (``Diagnosis.notes``, appended to the message):
standard errors the data cannot scale (fewer values than free parameters plus one:
no residual variance; pass sigma with ``absolute_sigma=True``), named.

References: Nocedal & Wright, *Numerical Optimization* (2006), ch. 10 (rank of the
Jacobian at a least-squares solution); the half-vector sampling argument is the
one behind dense-around-the-peak goniometer plans (Ngan et al. 2005).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry import half_vector, polar_angle

__all__ = ["Diagnosis", "diagnose", "bound_limited", "lobe_hwhm", "lobe_profile", "loss_hint",
           "name_labels", "DYNAMIC_RANGE", "MIN_LEVELS", "SEEN_SIGMAS", "SEEN_FRACTION"]

#: max / median of the positive data above which an absolute loss is dominated by a peak
DYNAMIC_RANGE = 1e3
#: distinct half-vector angles that must see the lobe to measure its width and height
MIN_LEVELS = 2
#: with sigma: a sample sees the lobe where its height there exceeds this many sigma
SEEN_SIGMAS = 2.0
#: without sigma: ... where its height there exceeds this fraction of the fitted value
SEEN_FRACTION = 0.01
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
    better_loss: list = field(default_factory=list)  # losses tried here that did better
    lobe_hwhm: float | None = None  # rad, at the fitted parameters
    peak_levels: int | None = None  # distinct data θh that see the fitted lobe
    at_bound: list = field(default_factory=list)  # labels limited by a bound
    try_losses: list = field(default_factory=list)  # candidates for fit() to try
    notes: list = field(default_factory=list)  # reported, not failing the verdict

    @property
    def ok(self) -> bool:
        return self.status == "converged"

    def to_dict(self) -> dict:
        return {"status": self.status, "problems": list(self.problems),
                "better_loss": list(self.better_loss), "lobe_hwhm": self.lobe_hwhm,
                "peak_levels": self.peak_levels, "at_bound": list(self.at_bound),
                "notes": list(self.notes)}


def lobe_profile(model, wavelengths=None, n: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """The model's f_r (sr^-1) along the specular sweep: ``(θh, f)``.

    f is evaluated for wi = +z and wo the mirror of wi about h(θh) (azimuths 0 and
    π/2, averaged; bands averaged) on θh in [0, :data:`SWEEP_END`] (rad; 0 and
    ``n`` points geometric from 1e-7), wo up to 80°.
    """
    th = np.concatenate([[0.0], np.geomspace(1e-7, SWEEP_END, n)])
    vals = []
    for phi in (0.0, 0.5 * np.pi):
        h = np.stack([np.sin(th) * np.cos(phi), np.sin(th) * np.sin(phi), np.cos(th)], axis=-1)
        wo = 2.0 * h[:, 2:3] * h - np.array([0.0, 0.0, 1.0])
        wo /= np.linalg.norm(wo, axis=1, keepdims=True)
        f = np.asarray(model.eval(np.array([0.0, 0.0, 1.0]), wo, wavelengths), dtype=float)
        vals.append(f.reshape(th.size, -1).mean(axis=1))
    return th, np.mean(vals, axis=0)


def _flat(f: np.ndarray) -> bool:
    """No peak at θh = 0: f(0) not above the sweep's floor by more than 1e-9 of f(0)."""
    amp = f[0] - f.min()
    return not np.isfinite(amp) or amp <= 1e-9 * abs(f[0])


def _hwhm(th: np.ndarray, f: np.ndarray) -> float | None:
    if _flat(f):
        return None
    amp = f[0] - f.min()
    tail = f[np.searchsorted(th, 0.8 * th[-1])] - f[-1]
    if tail > 0.01 * amp:  # still falling at the end: wider than the sweep (no floor)
        return float("inf")
    g = f - f.min() - 0.5 * amp  # > 0 above half height
    below = np.flatnonzero(g <= 0)
    if not below.size:
        return float("inf")
    k = int(below[0])  # g[k - 1] > 0 >= g[k]: interpolate the crossing linearly
    return float(th[k - 1] + (th[k] - th[k - 1]) * g[k - 1] / (g[k - 1] - g[k]))


def lobe_hwhm(model, wavelengths=None, n: int = 600) -> float | None:
    """Half width at half maximum (rad, in θh) of the model's peak at normal incidence.

    On the sweep of :func:`lobe_profile`; the floor is the minimum of the sweep.
    Returns None when the model has no peak there (f(0) not above the floor by
    more than 1e-9 of f(0): a diffuse model), inf when the lobe is wider than the
    sweep (still falling by > 1 % of its height over the last 20 % of it).

    Examples
    --------
    >>> from brdf.models import create
    >>> w = lobe_hwhm(create("blinn_phong", kd=0.0, ks=1.0, exponent=1e4))
    >>> bool(abs(w / np.arccos(0.5 ** 1e-4) - 1) < 1e-3)  # cos^n θh = 1/2
    True
    """
    return _hwhm(*lobe_profile(model, wavelengths, n))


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


def _sample_noise(sigma, n: int) -> np.ndarray | None:
    """Per-sample sigma (N,): the mean over the finite bands of ``sigma`` (N,) or (N, L)."""
    if sigma is None:
        return None
    s = np.asarray(sigma, dtype=float).reshape(n, -1)
    ok = np.isfinite(s)
    cnt = ok.sum(axis=1)
    return np.where(cnt > 0, np.where(ok, s, 0.0).sum(axis=1) / np.maximum(cnt, 1), np.inf)


def _seen_levels(model, wi, wo, th_data, th, f, wavelengths, sigma) -> np.ndarray:
    """The distinct θh (rad, sorted) of the samples that see the fitted lobe.

    The lobe's height at a sample is the sweep's profile above its floor at the
    sample's θh (0 beyond the sweep); the noise is :data:`SEEN_SIGMAS` sigma, or
    :data:`SEEN_FRACTION` of the model's band-mean value there without sigma.
    """
    height = np.interp(th_data, th, f - f.min(), right=0.0)
    noise = _sample_noise(sigma, th_data.size)
    if noise is None:
        fit = np.asarray(model.eval(wi, wo, wavelengths), dtype=float).reshape(th_data.size, -1)
        noise = SEEN_FRACTION * np.abs(fit).mean(axis=1)
    else:
        noise = SEEN_SIGMAS * noise
    seen = th_data[height > noise]
    return np.unique(np.round(seen / LEVEL_RESOLUTION)) * LEVEL_RESOLUTION


def _has_lobe(model) -> bool:
    try:
        return any(k != "diffuse" for k in model.traits.lobes)
    except AttributeError:  # a model without traits: judged on its sweep alone
        return False


def diagnose(model, wi, wo, values, *, loss: str, solver_converged: bool,
             at_bounds: list, rank: int, n_free: int, wavelengths=None,
             undetermined: list | None = None, sigma=None) -> Diagnosis:
    """Checks of a least-squares optimum (see the module docstring).

    Parameters
    ----------
    model
        The fitted model.
    wi, wo : ndarray (N, 3)
        The data's direction pairs (those used in the fit).
    values : ndarray
        The data values used in the fit (any shape), sr^-1.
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
        Labels of the free entries whose covariance is not finite: named in the
        ``rank_deficient`` message, or in a note when the rank is full (too few
        values to scale the covariance).
    sigma : ndarray (N,) or (N, L), optional
        The data's standard uncertainties (sr^-1; NaN or inf where a value is not
        used): the noise a sample must exceed to see the lobe.

    Returns
    -------
    Diagnosis
    """
    codes, problems, notes, candidates = [], [], [], []
    wi = np.asarray(wi, dtype=float).reshape(-1, 3)
    wo = np.asarray(wo, dtype=float).reshape(-1, 3)
    if not solver_converged:
        codes.append("not_converged")
        problems.append("the optimiser stopped on its evaluation budget")
    if at_bounds:
        codes.append("at_bound")
        line = (f"at a bound: {', '.join(at_bounds)} (the bounded map is flat there, so "
                "these values and their standard errors are only indicative)")
        if loss in ABSOLUTE_LOSSES and _dynamic_range(values) > DYNAMIC_RANGE:
            candidates = list(RELATIVE_LOSSES)
            line += (f"; the data span {_dynamic_range(values):.2g} x their median and the "
                     f"{loss!r} loss is dominated by the peak")
        problems.append(line)
    th, f = lobe_profile(model, wavelengths)
    width = _hwhm(th, f)
    levels = None
    unresolved = False
    th_data = polar_angle(half_vector(wi, wo)).ravel()
    order = np.sort(th_data)
    # a glossy lobe the fit flattened: no peak at θh = 0 and the whole sweep varies by
    # less than the noise floor without sigma (a wide lobe rising off-specular is not)
    vanished = (width is None and _has_lobe(model)
                and f.max() - f.min() <= SEEN_FRACTION * np.max(np.abs(f)))
    if width is not None or vanished:
        seen = (np.empty(0) if vanished
                else _seen_levels(model, wi, wo, th_data, th, f, wavelengths, sigma))
        levels = int(seen.size)
        unresolved = levels < MIN_LEVELS
    if unresolved:
        codes.append("unresolved_lobe")
        nxt = order[order > (seen[-1] + LEVEL_RESOLUTION if seen.size else -1.0)]
        where = ", ".join(f"{np.degrees(t):.3g}°" for t in nxt[:2])
        gap = f"; the nearest other sample is at θh = {np.degrees(nxt[0]):.3g}°" \
            if nxt.size else ""
        advice = ("its width and height are not separately measured (sample denser around "
                  "the specular peak, or fix the lobe's width)")
        if vanished:
            problems.append(
                "unresolved lobe: the fitted lobe is flat at the specular peak (its height "
                "went to ~0) and no sample sees a peak: the data's half-vector angles "
                f"nearest the peak are {where}, so a lobe whose half width at half maximum "
                f"is below ~{0.5 * np.degrees(nxt[min(1, nxt.size - 1)]):.2g}° fits between "
                f"them unseen; {advice}" if nxt.size else
                f"unresolved lobe: the fitted lobe is flat and no sample sees it; {advice}")
        else:
            noise = (f"{SEEN_SIGMAS:g} sigma" if sigma is not None
                     else f"{100 * SEEN_FRACTION:g} % of the fitted value")
            problems.append(
                f"unresolved lobe: its half width at half maximum is "
                f"{np.degrees(width):.3g}° (θh) at the fitted parameters, but only {levels} "
                f"distinct half-vector angle(s) of the data see it (above {noise}; "
                f"{MIN_LEVELS} needed){gap}: {advice}")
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
    elif undetermined:
        n_val = int(np.size(values))
        why = (f"{n_val} value(s) for {n_free} free parameter(s) leave no residual degrees "
               "of freedom to scale the covariance (give sigma with absolute_sigma=True, or "
               "more samples)" if n_val <= n_free else "the covariance is not finite")
        notes.append(f"standard errors undetermined for {name_labels(undetermined)}: {why}")
    status = ",".join(codes) if codes else "converged"
    return Diagnosis(status, problems, [], width, levels, list(at_bounds), candidates, notes)


def loss_hint(diag: Diagnosis, loss: str, tried: dict) -> str | None:
    """The message naming the first tried loss that helped, or None.

    Parameters
    ----------
    diag : Diagnosis
        The diagnosis of the fit under ``loss``.
    loss : str
        The loss of that fit.
    tried : dict
        ``{candidate loss: Diagnosis of the same fit under it}``, in the order tried.

    A candidate *helped* when none of the entries ``diag`` found at a bound is at
    a bound under it (the relative loss frees the albedo a cosine fit pinned at 1).
    ``diag.better_loss`` is set to that loss.
    """
    for cand, other in tried.items():
        if other is None:
            continue
        if not set(diag.at_bound) & set(other.at_bound):
            diag.better_loss = [cand]
            return (f"loss={cand!r} was tried on these data: it frees "
                    f"{', '.join(diag.at_bound)} (its fit: {other.status}); refit with it")
    return None
