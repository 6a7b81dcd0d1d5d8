"""Robust starting points: linear amplitudes solved exactly, a coarse grid on the rest.

Most reflectance models are *affine* in their albedos (``kd``, ``ks``,
``albedo``, Schlick's ``f0``): ``f = b0 + sum_j theta_j b_j``.  Which free
parameters enter this way is tested numerically on the data's own directions
(affinity along each parameter and jointly, to 1e-9 relative), so nothing is
assumed about a model's names.  For each point of a coarse grid over the other
parameters (log-spaced over the bounds for log-flagged ones such as roughness
and exponents, 4 points per decade), the amplitudes are then the weighted
linear least-squares solution (per band when they are per band) and the point
is ranked by the fit loss.  This is the "moments of the data" step done
exactly: for a pure Lambertian sample it returns the albedo in one solve.

The best, mutually distant grid points start a short multi-start race; the
winner is refined to convergence (:mod:`brdf.fit.least_squares`).  This is
what lets a fit from the defaults find a Blinn-Phong exponent of 1e4 or a GGX
alpha of 0.01: the local optimiser alone never sees such a narrow lobe from
``alpha = 0.1``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import BRDFError
from .layout import Entry
from .losses import relative_floor
from .objective import Objective

__all__ = ["Start", "starting_points", "fresnel_families", "FRESNEL_FAMILIES"]


@dataclass
class Start:
    """Candidate starting values and their loss (0.5 * sum r^2)."""

    values: dict
    cost: float
    coords: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class InitInfo:
    """What the initialisation did (reported in the result)."""

    linear: list
    grid: dict
    n_points: int
    evaluations: int
    best_cost: float


def _probe_values(e: Entry, start) -> np.ndarray:
    """Three equally spaced values inside the bounds (affinity test)."""
    lo, hi = e.transform.lo, e.transform.hi
    if np.isfinite(lo) and np.isfinite(hi):
        return lo + (hi - lo) * np.array([0.2, 0.5, 0.8])
    s = max(abs(float(np.mean(start))), 0.1)
    if np.isfinite(lo):
        return lo + s * np.array([0.5, 1.0, 1.5])
    if np.isfinite(hi):
        return hi - s * np.array([1.5, 1.0, 0.5])
    return float(np.mean(start)) + s * np.array([-0.5, 0.0, 0.5])


def _close(a: np.ndarray, b: np.ndarray) -> bool:
    scale = max(float(np.max(np.abs(a))), float(np.max(np.abs(b))), 1e-300)
    return bool(np.max(np.abs(a - b)) <= 1e-9 * scale)


def linear_entries(obj: Objective, base: dict) -> list[Entry]:
    """Free, non-log entries on which the model is (jointly) affine."""
    cands = [e for e in obj.layout.entries if not e.transform.log]
    if not cands:
        return []
    probes = {e.name: _probe_values(e, base[e.name]) for e in cands}
    p0 = {k: v[0] for k, v in probes.items()}

    def with_(vals):
        out = dict(base)
        for k, v in vals.items():
            out[k] = np.full_like(np.asarray(base[k], float), v) if np.ndim(base[k]) else float(v)
        return out

    f0 = obj.model_values_at(with_(p0))
    keep, diffs = [], {}
    for e in cands:
        a, b, c = probes[e.name]
        f1 = obj.model_values_at(with_({**p0, e.name: b}))
        f2 = obj.model_values_at(with_({**p0, e.name: c}))
        if _close(f2 - f1, f1 - f0) and not _close(f1, f0):
            keep.append(e)
            diffs[e.name] = f1 - f0
    if len(keep) > 1:  # joint affinity: no products between the amplitudes
        fj = obj.model_values_at(with_({**p0, **{e.name: probes[e.name][1] for e in keep}}))
        if not _close(fj - f0, sum(diffs[e.name] for e in keep)):
            keep = keep[:1]
    return keep


def _linear_weights(obj: Objective) -> np.ndarray:
    """Row weights that make the linear solve approximate the fit loss."""
    d = obj.data
    y, c = d.values, d.cos_i
    loss = obj.loss
    if loss == "wls":
        return 1.0 / d.sigma
    if loss == "cosine":
        return c
    if loss == "relative":
        return 1.0 / np.maximum(np.abs(y), relative_floor(d))
    if loss == "log":
        return c / (1.0 + np.maximum(y * c, 0.0))
    if loss == "cbrt":
        yc = np.maximum(np.abs(y * c), 1e-6 * np.max(np.abs(y * c)) + 1e-300)
        return c / (3.0 * np.cbrt(yc) ** 2)
    return np.ones_like(y)


def solve_linear(obj: Objective, base: dict, lin: list[Entry], probes: dict) -> dict:
    """Weighted linear least squares for the amplitudes ``lin`` at fixed other values."""
    d = obj.data
    layout = obj.layout
    zero = {e.name: probes[e.name][0] for e in lin}

    def with_(vals):
        out = dict(base)
        for k, v in vals.items():
            out[k] = np.full_like(np.asarray(base[k], float), v) if np.ndim(base[k]) else float(v)
        return out

    f0, basis = _basis(obj, with_(zero), with_, zero, lin, probes)
    a0 = np.array([zero[e.name] for e in lin])
    offset = f0 - sum(a0[j] * basis[j] for j in range(len(lin)))  # f at amplitudes 0
    w = _linear_weights(obj) * d.mask
    y = d.values
    B = np.stack(basis, axis=-1)  # (N[, L], K)
    rhs = (y - offset) * w
    A = B * w[..., None]
    out = dict(base)
    per_band = any(e.name in layout.band_names for e in lin) and y.ndim == 2
    lo = np.array([e.transform.lo for e in lin])
    hi = np.array([e.transform.hi for e in lin])
    if per_band:  # one K-column problem per band
        systems = [(A[:, b, :], rhs[:, b]) for b in range(y.shape[1])]
    else:
        systems = [(A.reshape(-1, A.shape[-1]), rhs.reshape(-1))]
    sol = _solve_many(systems, lo, hi)  # (L or 1, K)
    for j, e in enumerate(lin):
        v = sol[:, j]
        if e.name in layout.band_names:
            out[e.name] = np.broadcast_to(v, (e.size,)).copy()
        else:
            out[e.name] = float(np.mean(v))
    return out


def _basis(obj: Objective, at_zero: dict, with_, zero: dict, lin: list[Entry], probes: dict):
    """f at the probe amplitudes and df/d(amplitude) of each linear entry.

    With analytic derivatives this is one evaluation (the model is affine in the
    amplitudes, so the derivative is the basis function exactly); else one more
    evaluation per amplitude (a difference quotient, exact for an affine model).
    """
    if obj.use_analytic:
        got = obj.values_and_derivatives_at(at_zero)
        if got is not None:
            f0, deriv = got
            return f0, [deriv[e.name] for e in lin]
    f0 = obj.model_values_at(at_zero)
    basis = []
    for e in lin:
        a, b = probes[e.name][0], probes[e.name][1]
        fb = obj.model_values_at(with_({**zero, e.name: b}))
        basis.append((fb - f0) / (b - a))
    return f0, basis


def _solve_many(systems: list, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """:func:`_solve_bounded` of every (a, b) system, batched over the systems.

    For up to 3 amplitudes the bounded problem is solved exactly by enumerating
    the faces of the box (each amplitude free, at its lower or at its upper bound):
    the optimum of a convex quadratic over a box is the unconstrained optimum of
    the face it lies on, so the best feasible face solution is the bounded optimum
    (what BVLS finds, without one scipy call per band).  Systems that are rank
    deficient, or have more amplitudes, go to :func:`_solve_bounded`.
    """
    k = lo.size
    if len(systems) < 2 or k > 3:
        return np.array([_solve_bounded(a, r, lo, hi) for a, r in systems])
    a = np.stack([s[0] for s in systems])
    b = np.stack([s[1] for s in systems])
    q, r = np.linalg.qr(a)  # the unconstrained optimum with QR accuracy
    diag = np.abs(np.diagonal(r, axis1=1, axis2=2))
    good = np.all(diag > 1e-10 * np.max(diag, axis=1, keepdims=True), axis=1) & (diag[:, 0] > 0)
    x = np.zeros((len(systems), k))
    qtb = np.einsum("lnk,ln->lk", q, b)
    if np.any(good):
        x[good] = np.linalg.solve(r[good], qtb[good][..., None])[..., 0]
    inside = good & np.all((x >= lo) & (x <= hi), axis=1)
    todo = np.flatnonzero(good & ~inside)
    if todo.size:
        rr = r[todo]
        gram = np.einsum("lik,lij->lkj", rr, rr)  # a^T a = R^T R
        h = np.einsum("lik,li->lk", rr, qtb[todo])  # a^T b = R^T Q^T b
        best = np.full(todo.size, np.inf)
        best_x = np.zeros((todo.size, k))
        for pattern in np.ndindex(*(3,) * k):  # 0 free, 1 at lo, 2 at hi
            pat = np.array(pattern)
            if pat.size == 0 or np.all(pat == 0):
                continue
            fixed_val = np.where(pat == 1, lo, hi)
            fixed = pat > 0
            if not np.all(np.isfinite(fixed_val[fixed])):
                continue
            xc = np.broadcast_to(np.where(fixed, fixed_val, 0.0), (todo.size, k)).copy()
            free = ~fixed
            if free.any():
                g_ff = gram[:, free][:, :, free]
                rhs = h[:, free] - np.einsum("lij,j->li", gram[:, free][:, :, fixed],
                                             fixed_val[fixed])
                xc[:, free] = np.linalg.solve(g_ff, rhs[..., None])[..., 0]
            ok = np.all((xc >= lo) & (xc <= hi), axis=1)
            cost = np.einsum("li,lij,lj->l", xc, gram, xc) - 2.0 * np.einsum("li,li->l", xc, h)
            take = ok & (cost < best)
            best[take] = cost[take]
            best_x[take] = xc[take]
        x[todo] = best_x
        good[todo[~np.isfinite(best)]] = False
    for i in np.flatnonzero(~good):
        x[i] = _solve_bounded(a[i], b[i], lo, hi)
    return x


def _solve_bounded(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Least squares ``a x ~ b`` with ``lo <= x <= hi`` (bounded solver only when needed)."""
    x = np.linalg.lstsq(a, b, rcond=1e-12)[0]
    if np.all(x >= lo) and np.all(x <= hi):
        return x
    from scipy.optimize import lsq_linear

    return lsq_linear(a, b, bounds=(lo, hi), method="bvls").x


def inside(value, e: Entry, margin: float = 1e-3):
    """``value`` moved at least ``margin`` of the interval inside finite bounds.

    The logistic map is flat near a bound (dtheta/du -> 0): a start there would
    stall the optimiser, so starting values keep a small distance from them.
    """
    lo, hi = e.transform.lo, e.transform.hi
    v = np.asarray(value, dtype=float)
    if e.transform.log:
        if lo > 0 and np.isfinite(hi):
            a, b = np.log(lo), np.log(hi)
            return np.exp(np.clip(np.log(v), a + margin * (b - a), b - margin * (b - a)))
        return v
    span = hi - lo
    if np.isfinite(span) and span > 0:
        v = np.clip(v, lo + margin * span, hi - margin * span)
    return v


def _grid_axis(e: Entry, start, per_decade: int, n_plain: int) -> np.ndarray:
    """Grid values of one non-linear parameter."""
    t = e.transform
    s = float(np.mean(start))
    if t.log:
        lo = t.lo if t.lo > 0 else s * 1e-3
        hi = t.hi if np.isfinite(t.hi) else s * 1e3
        lo, hi = max(lo, 1e-300), max(hi, lo)
        decades = np.log10(hi / lo)
        n = max(3, int(np.ceil(decades * per_decade)) + 1)
        g = np.logspace(np.log10(lo), np.log10(hi), n)
        # keep the grid strictly inside the bounds
        return np.clip(g, lo * (1 + 1e-9), hi * (1 - 1e-9))
    if n_plain < 2:
        return np.array([s])
    # a bounded, non-linear, non-log parameter (a refractive index): factors of 2
    # around the start value, kept inside the bounds
    if s > 0:
        g = s * np.logspace(-1, 1, n_plain, base=2.0)
        if np.isfinite(t.lo) and t.lo >= 0:  # also the bottom of the range (k = 0: no absorption)
            g = np.append(g, t.lo)
    elif np.isfinite(t.lo) and np.isfinite(t.hi):
        g = t.lo + (t.hi - t.lo) * (np.arange(n_plain) + 0.5) / n_plain
    else:
        g = s + np.linspace(-1.0, 1.0, n_plain)
    span = t.hi - t.lo if np.isfinite(t.hi - t.lo) else 1.0
    return np.unique(np.clip(g, t.lo + 1e-6 * span, t.hi - 1e-6 * span))


def starting_points(
    obj: Objective,
    start: dict,
    *,
    per_decade: int = 4,
    n_plain: int = 3,
    max_points: int = 400,
    n_best: int = 3,
    polish_nfev: int = 30,
    seed: int = 0,
) -> tuple[list[Start], InitInfo]:
    """Rank a coarse grid of starts; return the ``n_best`` distinct best and a summary.

    Parameters
    ----------
    obj : Objective
        The fit's objective (counts evaluations).
    start : dict
        ``{name: value}`` of every free parameter (model values / user initial values).
    per_decade : int
        Grid points per decade of a log-flagged parameter.
    n_plain : int
        Grid points of a bounded, non-log, non-linear parameter.
    max_points : int
        Cap on the grid; beyond it a scrambled Sobol sample of the same box is used.
    n_best : int
        Number of starts returned (the best, then the next best at least 0.15 of
        the box away from all chosen ones).
    polish_nfev : int
        Budget of the variable-projection polish of each chosen start: a local
        least-squares fit of the shared non-linear parameters in which the
        amplitudes are re-solved exactly at every step (0: no polish).
    seed : int
        Seed of the Sobol sample.
    """
    layout = obj.layout
    n0 = obj.n_evals
    base = {**layout.fixed, **start}
    lin = linear_entries(obj, base)
    lin_names = {e.name for e in lin}
    probes = {e.name: _probe_values(e, base[e.name]) for e in lin}
    nonlin = [e for e in layout.entries if e.name not in lin_names]
    axes = [_grid_axis(e, base[e.name], per_decade, n_plain) for e in nonlin]
    sizes = [a.size for a in axes]
    if not nonlin:
        unit = np.zeros((1, 0))
    elif int(np.prod(sizes)) <= max_points:
        mesh = np.meshgrid(*[np.linspace(0, 1, n) for n in sizes], indexing="ij")
        unit = np.stack([m.ravel() for m in mesh], axis=-1)
    else:
        from scipy.stats import qmc

        m = int(np.floor(np.log2(max_points)))  # Sobol' points balance in powers of 2
        unit = qmc.Sobol(len(nonlin), scramble=True, seed=seed).random_base2(m)
    cands = []
    # the user's / model's own start is always a candidate
    points = [dict(start)]
    coords = [np.full(len(nonlin), -1.0)]
    for row in unit:
        p = dict(start)
        for e, ax, x in zip(nonlin, axes, row, strict=True):
            if ax.size == 1:
                v = ax[0]
            elif e.transform.log:
                lg = np.log(ax)
                v = float(np.exp(lg[0] + x * (lg[-1] - lg[0])))
            else:
                v = float(ax[0] + x * (ax[-1] - ax[0]))
            p[e.name] = np.full(e.size, v) if e.name in layout.band_names else v
        points.append(p)
        coords.append(row)
    clock = getattr(obj, "clock", None)  # the fit's time budget and progress line
    for p, c in zip(points, coords, strict=True):
        if clock is not None:
            clock.tick()
            if cands and clock.over():
                break  # the time budget is spent: the grid points ranked so far
        vals = {**layout.fixed, **p}
        try:
            if lin:
                vals = solve_linear(obj, vals, lin, probes)
            r = obj.residuals_of(obj.model_values_at(vals))
        except BRDFError:  # a grid point the model rejects is skipped
            continue
        cost = 0.5 * float(r @ r)
        if np.isfinite(cost):
            cands.append(Start({k: vals[k] for k in start}, cost, np.asarray(c)))
    cands.sort(key=lambda s: s.cost)
    chosen: list[Start] = []
    for s in cands:
        if len(chosen) >= n_best:
            break
        if all(s.coords.size == 0 or np.max(np.abs(s.coords - c.coords)) > 0.15 for c in chosen):
            chosen.append(s)
    if lin and nonlin and polish_nfev > 0 and not (clock is not None and clock.over()):
        chosen = [_polish(obj, s, lin, probes, nonlin, polish_nfev) for s in chosen]
        chosen.sort(key=lambda s: s.cost)
    for s in chosen:  # keep starts off the flat ends of the logistic maps
        for e in layout.entries:
            s.values[e.name] = (inside(s.values[e.name], e) if np.ndim(s.values[e.name])
                                else float(inside(s.values[e.name], e)))
    info = InitInfo(
        linear=sorted(lin_names),
        grid={e.name: [float(axes[i][0]), float(axes[i][-1]), int(axes[i].size)]
              for i, e in enumerate(nonlin)},
        n_points=len(points),
        evaluations=obj.n_evals - n0,
        best_cost=chosen[0].cost if chosen else float("nan"),
    )
    return chosen, info


def _polish(obj: Objective, s: Start, lin, probes, nonlin, max_nfev: int) -> Start:
    """Variable projection: optimise ``nonlin`` with the amplitudes solved at each step.

    Per-band non-linear parameters are tied across bands (one scalar each) here; the
    full fit frees them.
    """
    from scipy.optimize import least_squares

    layout = obj.layout
    base = {**layout.fixed, **s.values}

    def values_of(u):
        vals = dict(base)
        for e, ui in zip(nonlin, u, strict=True):
            v = float(e.transform.to_natural(ui))
            vals[e.name] = np.full(e.size, v) if e.name in layout.band_names else v
        return solve_linear(obj, vals, lin, probes)

    def fun(u):
        return obj.residuals_of(obj.model_values_at(values_of(u)))

    # per-band non-linear parameters are tied across bands here (one scalar each)
    u0 = np.array([float(e.transform.to_free(float(np.mean(inside(base[e.name], e))), e.name))
                   for e in nonlin])
    try:
        sol = least_squares(fun, u0, method="trf", x_scale="jac", max_nfev=max_nfev,
                            ftol=1e-8, xtol=1e-8)
    except BRDFError:
        return s
    if not 2 * sol.cost < 2 * s.cost:
        return s
    vals = values_of(sol.x)
    return Start({k: vals[k] for k in s.values}, float(sol.cost), s.coords)


#: the Fresnel families tried for the microfacet lobes of a model given by a spec that
#: leaves the Fresnel free (:func:`fresnel_families`), the spec's own family first
FRESNEL_FAMILIES = ("dielectric", "schlick", "conductor")
_FRESNEL_PARAMS = ("eta", "k", "f0")
_MICROFACET = ("ggx", "beckmann")


def fresnel_families(spec, model, fixed=None, initial=None) -> list:
    """The other Fresnel families of ``model``'s microfacet lobes, as models to fit too.

    A spec such as ``"lambert+ggx"`` leaves the Fresnel free: the parser gives a coated
    lobe (dielectric), which cannot reach a strong coloured specular (F0 0.9 in one
    band needs eta ~ 37) and then drains the diffuse albedo to its bound of 0 to pay for
    the colour.  Schlick's F0 per band and a conductor reach it.

    Parameters
    ----------
    spec : any
        What the caller passed as the model; only a spec string of the model grammar
        (not JSON, not a file) without ``fresnel`` in it leaves the Fresnel free.
    model : model
        ``spec`` resolved (:func:`brdf.fit.least_squares.resolve_model`).
    fixed, initial : mapping or iterable, optional
        The fit's fixed and initial values: naming a Fresnel parameter (``eta``, ``k``,
        ``f0``) pins the family.

    Returns
    -------
    list of model
        One model per other family of :data:`FRESNEL_FAMILIES` (the model's one
        microfacet lobe switched, its roughness and shadowing kept), or ``[]`` (also for
        sums of several microfacet lobes).
    """
    from .. import models

    if not isinstance(spec, str) or "fresnel" in spec.lower():
        return []
    text = spec.strip()
    if text.startswith("{") or text.lower().endswith((".json", ".h5", ".hdf5")) or (
            os.path.exists(text)):
        return []  # a JSON dict or a file names its model whole
    named = [str(n) for n in (*(fixed or ()), *(initial or ()))]
    if any(n.rsplit(".", 1)[-1].split("[")[0] in _FRESNEL_PARAMS for n in named):
        return []
    is_sum = getattr(model, "name", "") == "sum"
    comps = list(model.components) if is_sum else [model]
    lobes = [i for i, c in enumerate(comps) if getattr(c, "name", "") in _MICROFACET]
    if len(lobes) != 1:  # one lobe (the compiled solver's fast case); sums of lobes pay
        return []  # a scipy fit per family (18-33 s each on the RGL files)
    own = comps[lobes[0]].options.get("fresnel")
    out = []
    for family in FRESNEL_FAMILIES:
        if family == own:
            continue
        new = list(comps)
        for i in lobes:
            c = comps[i]
            opts = {k: v for k, v in c.options.items() if k != "fresnel"}
            vals = {k: v for k, v in c.values.items() if k not in _FRESNEL_PARAMS}
            new[i] = models.create(c.name, fresnel=family, **opts, **vals)
        alt = new[0]
        for c in new[1:]:
            alt = alt + c
        if is_sum and list(alt.labels) != list(model.labels):
            return []
        out.append(alt)
    return out
