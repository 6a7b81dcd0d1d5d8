"""``brdf.fit.fit``: bounded, robustly initialised least squares for any model.

The optimiser (``solver="auto"``, the default) is the compiled Levenberg-Marquardt
solver of :mod:`brdf.fit.compiled` for the models it covers (Lambert, isotropic GGX
and Beckmann, Lambert + one of them, with any loss of :mod:`brdf.fit.losses`, the
default initialisation, an analytic Jacobian and no
instrument), else :func:`scipy.optimize.least_squares` (``method="trf"``), which also
runs where the compiled fit ends on a bound or its iteration budget (the lower cost
is kept).  Both work on the free variables of :mod:`brdf.fit.transforms` (bounds by
a change of variables, never by clipping); scipy uses the Jacobian of
:mod:`brdf.fit.objective` (analytic for the built-in lobes, grouped finite
differences for other models); the starting points come from :mod:`brdf.fit.initial`.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from .._checks import describe
from .._threads import auto_threads, numba_threads
from ..errors import BRDFTypeError, BRDFValueError, BRDFWarning
from . import compiled
from ._lm import lm_refine
from .data import as_fit_data
from .diagnose import Diagnosis, bound_limited, diagnose, loss_hint
from .initial import InitInfo, Start, fresnel_families, inside, starting_points
from .layout import Layout, current_values
from .losses import check_loss, metrics
from .objective import Objective
from .perband import release_bands
from .result import FitResult
from .uncertainty import correlation, covariance, information_criteria, numerical_rank

__all__ = ["fit", "resolve_model", "time_eval"]

INIT_METHODS = ("auto", "model")
JAC_METHODS = ("auto", "analytic", "2-point", "3-point")
SOLVERS = ("auto", "compiled", "scipy")
SPARSE_ABOVE = 4_000_000  # Jacobian entries (32 MB dense) beyond which it is sparse
SPARSE_BANDS = 6  # per-band fits with at least this many bands use the sparse Jacobian
FALLBACK_SPARSE = 200_000  # Jacobian entries from which the compiled path's fallback is sparse
#: rounds of band-by-band search + joint refinement of a per-band fit (brdf.fit.perband)
RELEASE_ROUNDS = 3
#: ... and another round only when the refinement moved a shared (free) variable by more
#: than this, relative to 1 + |u|
RELEASE_MOVE = 1e-3


def resolve_model(model_or_name: Any):
    """A model object from a spec (``"ggx"``, ``"lambert+ggx:alpha=0.1"``, JSON), a dict or
    a model: :func:`brdf.materials.parse_model`, the grammar every command shares (a
    microfacet lobe beside a diffuse one defaults to a dielectric coat).

    Raises
    ------
    BRDFTypeError
        Anything that is neither a name, a ``{"type": ...}`` dict nor a model.
    """
    if isinstance(model_or_name, str | os.PathLike | Mapping) or hasattr(model_or_name, "layout"):
        from ..materials import model_of

        return model_of(dict(model_or_name) if isinstance(model_or_name, Mapping)
                        else model_or_name)
    if hasattr(model_or_name, "eval") and hasattr(model_or_name, "params"):
        return model_or_name
    raise BRDFTypeError(
        "model_or_name must be a model, a name such as 'ggx' or 'lambert+ggx', or a dict "
        f"{{'type': ...}}; got {describe(model_or_name)}"
    )


EVAL_BATCH = 65_536  # direction pairs of the evaluation-time measurement


def time_eval(model, data, *, batch: int = EVAL_BATCH, min_seconds: float = 0.05,
              max_repeats: int = 50) -> float:
    """Measured time of ``model.eval`` per direction pair (all bands), seconds.

    The data's direction pairs are tiled to at least ``batch`` pairs, so that the
    figure is the kernel's cost rather than the fixed per-call overhead of a small
    dataset, and timed single-threaded (comparable between models and machines
    with other load).  One warm-up call, then repeats until ``min_seconds`` have
    passed (at least 3, at most ``max_repeats``); the best is returned.
    """
    reps = max(1, -(-batch // data.n_samples))
    wi = np.ascontiguousarray(np.tile(data.wi, (reps, 1)))
    wo = np.ascontiguousarray(np.tile(data.wo, (reps, 1)))
    with numba_threads(1):
        model.eval(wi, wo, wavelength=data.wavelengths)
        best, total, n = np.inf, 0.0, 0
        while n < 3 or (total < min_seconds and n < max_repeats):
            t0 = time.perf_counter()
            model.eval(wi, wo, wavelength=data.wavelengths)
            dt = time.perf_counter() - t0
            best, total, n = min(best, dt), total + dt, n + 1
    return best / wi.shape[0]


class _OutOfTime(Exception):
    """The fit's time budget is spent (raised from a residual evaluation)."""


class _Clock:
    """A fit's time budget and progress line: the lowest-cost point evaluated so far."""

    def __init__(self, deadline: float | None, progress: bool, name: str):
        self.deadline = deadline
        self.spent = False
        self.best_u, self.best_cost = None, math.inf
        self._bar = None
        if progress:
            from tqdm.auto import tqdm

            self._bar = tqdm(desc=f"fit {name}", unit=" evals", leave=False)

    def record(self, u, r) -> None:
        """Note one evaluation; raise :class:`_OutOfTime` once the budget is spent."""
        cost = 0.5 * float(r @ r)
        if cost < self.best_cost:
            self.best_u, self.best_cost = np.array(u, copy=True), cost
        if self._bar is not None:
            self._bar.update(1)
            self._bar.set_postfix_str(f"cost {self.best_cost:.6g}", refresh=False)
        if self.over():
            raise _OutOfTime

    def tick(self) -> None:
        """Note one evaluation outside scipy (the initialisation's grid)."""
        if self._bar is not None:
            self._bar.update(1)

    def over(self) -> bool:
        """Whether the budget is spent (and note it)."""
        if self.deadline is not None and time.perf_counter() >= self.deadline:
            self.spent = True
        return self.spent

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class _Problem:
    """Residual / Jacobian callables for scipy with a one-entry cache."""

    def __init__(self, obj: Objective, central: bool):
        self.obj, self.central = obj, central
        self._x, self._r = None, None
        self.njev = 0
        self.clock = getattr(obj, "clock", None)

    def fun(self, u):
        r = self.obj.residuals(u)
        self._x, self._r = np.array(u, copy=True), r
        if self.clock is not None:
            self.clock.record(u, r)
        return r

    def jac(self, u):
        self.njev += 1
        r0 = self._r if self._x is not None and np.array_equal(self._x, u) else None
        return self.obj.jacobian(u, r0, central=self.central)


def _run(problem: _Problem, u0, **kw):
    """scipy's trf; once the time budget is spent, the lowest-cost point evaluated so far
    (status 0, as an exhausted evaluation budget)."""
    clock = problem.clock
    if clock is not None and clock.spent:
        u0 = clock.best_u if clock.best_u is not None else u0
        r = problem.obj.residuals(u0)
        return _Stopped(np.array(u0, copy=True), 0.5 * float(r @ r), 1)
    try:
        return least_squares(problem.fun, u0, jac=problem.jac, method="trf", x_scale="jac",
                             **kw)
    except _OutOfTime:
        return _Stopped(clock.best_u, clock.best_cost, 1)


class _Stopped:
    """What :func:`_run` returns when the time budget stopped scipy (its result's fields)."""

    def __init__(self, x, cost, nfev):
        self.x, self.cost, self.nfev = x, cost, nfev
        self.status, self.message = 0, "the time budget was spent"


def fit(
    model_or_name: Any,
    data: Any,
    loss: str | None = None,
    *,
    fixed: Mapping[str, Any] | Iterable[str] | None = None,
    initial: Mapping[str, Any] | None = None,
    spectral: str | Iterable[str] = "per_band",
    init: str = "auto",
    n_starts: int = 3,
    nan_policy: str = "raise",
    absolute_sigma: bool | None = None,
    jac: str = "auto",
    ftol: float = 1e-10,
    xtol: float = 1e-10,
    gtol: float = 1e-10,
    max_nfev: int | None = None,
    grid_per_decade: int = 4,
    measure_eval: bool = True,
    threads: int | None = None,
    sparse: bool | None = None,
    seed: int = 0,
    solver: str = "auto",
    instrument: bool = False,
    max_seconds: float | None = None,
    progress: bool = False,
) -> FitResult:
    """Fit a model (or a sum of lobes) to a measurement dataset, table or file.

    Parameters
    ----------
    model_or_name : model, str or dict
        A model object (its values are the starting point), a name known to
        :func:`brdf.models.create` (``"ggx"``, sums as ``"lambert+ggx"``) or a dict.
        A spec string that leaves one microfacet lobe's Fresnel free and whose fit
        ends on a bound or unconverged is fitted with every Fresnel family, the
        lowest BIC kept (:func:`brdf.fit.initial.fresnel_families`).
    data : Dataset, dict, Table, str or PathLike
        See :func:`brdf.fit.data.as_fit_data` (duck-typed: ``wi``, ``wo``, ``values``
        and optionally ``wavelengths``, ``sigma``).
    loss : {"wls", "l2", "cosine", "log", "cbrt", "relative"}, optional
        See :mod:`brdf.fit.losses`; default ``"wls"`` when the data carry sigma,
        else ``"cosine"``.
    fixed : dict or list of str, optional
        Parameters held fixed (``{name: value}``, or names held at the model's value).
    initial : dict, optional
        Starting values (they join the grid's candidates).
    spectral : {"per_band", "shared"} or list of str
        Spectral parameters fitted per band or shared by all bands (see
        :mod:`brdf.fit.layout`).
    init : {"auto", "model"}
        ``"auto"``: linear amplitudes solved exactly + coarse grid + multi-start;
        ``"model"``: start from the model's / ``initial`` values only.
    n_starts : int
        Starts raced for a few iterations before the best is refined.
    nan_policy : {"raise", "omit"}
        NaN/Inf values in the data: an error (default) or left out.
    absolute_sigma : bool, optional
        Standard errors from the data's sigma as absolute (default for ``wls``) or
        rescaled by the residual variance (default for the other losses).
    jac : {"auto", "analytic", "2-point", "3-point"}
        Jacobian of the iterations and of the final covariance.  ``"auto"``: analytic
        (:mod:`brdf.models.derivatives`) when every lobe of the model has derivatives,
        else forward differences; ``"analytic"`` requires them; ``"2-point"`` /
        ``"3-point"``: finite differences (the final covariance then uses central
        differences).
    ftol, xtol, gtol : float
        Termination tolerances of :func:`scipy.optimize.least_squares`.
    max_nfev : int, optional
        Budget of residual evaluations of the final refinement (default 100 * (p + 1)).
    grid_per_decade : int
        Grid density of log-flagged parameters in the initialisation.
    measure_eval : bool
        Measure the model's evaluation time per sample (a few extra evaluations).
    threads : int, optional
        numba threads of the model kernels during the fit (default: 1 below 2e5
        data values, where thread start-up dominates each small evaluation; the
        machine's setting above).  The evaluation timing uses the same setting.
    sparse : bool, optional
        Sparse Jacobian + LSMR steps (default: for per-band fits with >= 6 bands or
        more than 4e6 Jacobian entries); dense Jacobian + exact SVD steps otherwise.
    seed : int
        Seed of the quasi-random grid used when the full grid is too large.
    solver : {"auto", "compiled", "scipy"}
        ``"auto"``: the compiled Levenberg-Marquardt solver of :mod:`brdf.fit.compiled`
        (initialisation included) where it covers the model, layout and loss (lambert,
        isotropic ggx / beckmann and lambert + one of them; any loss;
        ``init="auto"``; an analytic ``jac``), else scipy's
        ``trf``; ``"compiled"`` requires it; ``"scipy"`` never uses it.
    instrument : bool
        Average the model over the dataset's declared apertures as the instrument
        measured it (:func:`_instrument_forward`); the scipy path.  Default False.
    max_seconds : float, optional
        Wall-time budget of the optimisation (s, > 0).  Checked at every model
        evaluation of the scipy path (the compiled solver's fits take well under a
        second): when it is spent the lowest-cost point evaluated so far is kept and
        the result is unfinished (``converged`` False, ``fit_status`` beginning
        ``time_budget``).  Default None: no budget.
    progress : bool
        A tqdm progress line over the scipy path's model evaluations with the lowest
        cost so far.  Default False.

    Returns
    -------
    FitResult
        Parameters, standard errors, correlations, metrics, AIC/BIC, timings.

    Raises
    ------
    BRDFValueError
        Empty data, NaN values (``nan_policy="raise"``), a model/dataset wavelength
        mismatch, fixed or initial values outside their bounds, an unknown loss.
    BRDFKeyError
        Unknown parameter names in ``fixed``/``initial``/``spectral``.

    Examples
    --------
    >>> import numpy as np, brdf.fit
    >>> rng = np.random.default_rng(0)
    >>> wi = np.tile([0.0, 0.0, 1.0], (50, 1))
    >>> wo = rng.normal(size=(50, 3)); wo[:, 2] = np.abs(wo[:, 2])
    >>> wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    >>> res = brdf.fit.fit("lambert", {"wi": wi, "wo": wo, "values": np.full(50, 0.5 / np.pi)})
    >>> round(res.params["albedo"], 9)
    0.5
    """
    if init not in INIT_METHODS:
        raise BRDFValueError(f"init must be one of {INIT_METHODS}; got {init!r}")
    if jac not in JAC_METHODS:
        raise BRDFValueError(f"jac must be one of {JAC_METHODS}; got {jac!r}")
    if solver not in SOLVERS:
        raise BRDFValueError(f"solver must be one of {SOLVERS}; got {solver!r}")
    if not isinstance(n_starts, int | np.integer) or n_starts < 1:
        raise BRDFValueError(f"n_starts must be an integer >= 1; got {n_starts!r}")
    if max_seconds is not None and (isinstance(max_seconds, bool) or not (
            isinstance(max_seconds, int | float | np.number)
            and math.isfinite(max_seconds) and max_seconds > 0)):
        raise BRDFValueError(f"max_seconds must be a finite number of seconds > 0 or None; "
                             f"got {max_seconds!r}")
    fd = as_fit_data(data, nan_policy=nan_policy)
    with numba_threads(auto_threads(threads, fd.n_values)):
        return _fit(model_or_name, fd, loss, fixed=fixed, initial=initial, spectral=spectral,
                    init=init, n_starts=n_starts, nan_policy=nan_policy,
                    absolute_sigma=absolute_sigma, jac=jac, ftol=ftol, xtol=xtol, gtol=gtol,
                    max_nfev=max_nfev, grid_per_decade=grid_per_decade,
                    measure_eval=measure_eval, sparse=sparse, seed=seed, solver=solver,
                    instrument=instrument,
                    deadline=None if max_seconds is None
                    else time.perf_counter() + float(max_seconds), progress=progress)


def _fit(model_or_name, fd, loss, **kw) -> FitResult:
    """One fit, or where the spec leaves the Fresnel free and that fit ends on a bound or
    unconverged, one per Fresnel family (:func:`brdf.fit.initial.fresnel_families`), the
    lowest BIC kept; ``options["fresnel_families"]`` then holds each family's BIC."""
    model = resolve_model(model_or_name)
    res = _fit_one(model, fd, loss, **kw)
    if res.converged and not res.at_bounds:
        return res
    alts = fresnel_families(model_or_name, model, kw.get("fixed"), kw.get("initial"))
    if not alts:
        return res
    tried = {_family(res.model): res}
    for alt in alts:
        if kw.get("deadline") is not None and time.perf_counter() >= kw["deadline"]:
            break  # the time budget is spent: the families not begun are not fitted
        tried[_family(alt)] = _fit_one(alt, fd, loss, **kw)
    if len(tried) == 1:
        return res
    best = min(tried.values(), key=lambda r: r.bic if math.isfinite(r.bic) else math.inf)
    best.options["fresnel_families"] = {k: float(r.bic) for k, r in tried.items()}
    return best


def _family(model) -> str:
    comps = model.components if getattr(model, "name", "") == "sum" else [model]
    return ",".join(str(c.options.get("fresnel")) for c in comps if "fresnel" in c.options)


def _fit_one(model, fd, loss, *, fixed, initial, spectral, init, n_starts, nan_policy,
             absolute_sigma, jac, ftol, xtol, gtol, max_nfev, grid_per_decade, measure_eval,
             sparse, seed, solver, instrument, deadline, progress) -> FitResult:
    loss = check_loss(loss, fd)
    layout = Layout(model, fd.wavelengths, fixed=fixed, spectral=spectral, initial=initial,
                    band_labels=fd.channels)
    obj = Objective(layout, fd, loss)
    if instrument:
        obj.forward = _instrument_forward(fd)
    # per-band problems: a dense (M, P) Jacobian costs M * P * 8 bytes and an SVD per
    # iteration; the sparse form holds ~M entries per parameter *name* and scipy's trf
    # solves its trust-region steps with LSMR.  Measured on a 526 x 16-band campaign:
    # ward 11.5 s -> 1.7 s, lambert+ggx 8.7 s -> 1.4 s, same optimum to 1e-8.
    if sparse is None:
        n_bands = fd.n_bands or 1
        sparse = bool(layout.band_names) and (
            n_bands >= SPARSE_BANDS or fd.n_values * layout.n_free > SPARSE_ABOVE)
    obj.use_sparse = bool(sparse)
    if jac == "analytic" and not obj.analytic_available:
        raise BRDFValueError(
            f"jac='analytic' needs analytic derivatives in every lobe; {describe(model)} has "
            "none (use jac='auto' or '2-point')")
    obj.use_analytic = obj.analytic_available and jac in ("auto", "analytic")
    if absolute_sigma is None:
        absolute_sigma = loss == "wls"
    plan = None
    if (solver in ("auto", "compiled") and init == "auto" and jac in ("auto", "analytic")
            and obj.forward is None):
        plan = compiled.plan(layout, loss, per_decade=grid_per_decade)
    if solver == "compiled" and plan is None:
        raise BRDFValueError(
            f"solver='compiled' covers lambert, ggx, beckmann and lambert + one of them "
            f"(isotropic) with init='auto', an analytic jac and a loss in {compiled.LOSSES}; "
            f"got {describe(model)} with loss {loss!r}")

    # one-time JIT compilation of the model's kernels is not part of the fit's cost:
    # warm them up on two samples before the clock starts
    layout.model_at(layout.to_free(layout.start_values)).eval(
        fd.wi[:2], fd.wo[:2], wavelength=fd.wavelengths)
    if plan is not None:
        compiled.solve(plan, fd.subset(np.arange(min(2, fd.n_samples))), loss, n_starts=1,
                       max_it=1)
    t_start = time.perf_counter()
    obj.clock = _Clock(deadline, progress, "+".join(
        getattr(c, "name", "model") for c in getattr(model, "components", [model])))
    if plan is not None:
        sparse_choice, obj.use_sparse = obj.use_sparse, False  # the covariance: dense SVD
        run = _optimise_compiled(plan, fd, loss, n_starts, max_nfev)
        run = _release(obj, plan, fd, loss, run, central=False, ftol=ftol, xtol=xtol,
                       gtol=gtol)
        if (solver == "auto" and (run["status"] == 0 or _at_bounds(layout, run["u"]))
                and _full_rank(obj, run["u"])):
            # the compiled loop ran out of iterations (a lobe on alpha's lower bound under
            # the relative loss) or stopped on a bound (a 0.0024-wide Beckmann lobe of the
            # MERL set: albedo 0 in two bands, the truth 0.05): the scipy path runs too, from
            # its own starts, and the lower cost wins, so "converged" keeps its meaning
            # sparse (LSMR) steps pay on large problems (16 bands x 400 samples x 49
            # parameters: 48 s of dense SVDs under load); on small ones exact dense steps
            # are faster (31 bands x 15 samples x 94 parameters: 110 s sparse)
            obj.use_sparse = sparse_choice and fd.n_values * layout.n_free > FALLBACK_SPARSE
            try:
                other = _optimise_scipy(obj, init, n_starts, jac, ftol, xtol, gtol, max_nfev,
                                        grid_per_decade, seed)
            except BRDFValueError:  # trf stepped to NaN parameters (exact steps on a
                other = None  # rank-deficient problem, svbrdf-spots): the compiled run stands
            obj.use_sparse = False
            if other is not None and _cost(obj, other["u"]) <= _cost(obj, run["u"]):
                plan = None  # reported as the scipy path
                run = {**other, "released": 0}
    else:
        run = _optimise_scipy(obj, init, n_starts, jac, ftol, xtol, gtol, max_nfev,
                              grid_per_decade, seed)
        if init == "auto":
            run = _release(obj, None, fd, loss, run, central=(jac == "3-point"), ftol=ftol,
                           xtol=xtol, gtol=gtol)
    fit_seconds = time.perf_counter() - t_start
    obj.clock.close()
    if obj.clock.spent:
        run = {**run, "status": 0, "time_budget": True,
               "message": f"the time budget was spent after {fit_seconds:.3g} s: the lowest "
                          "cost evaluated so far is kept, unfinished"}
    res = _result(obj, model, run, fit_seconds, absolute_sigma=absolute_sigma,
                   measure_eval=measure_eval, options={
                       "spectral": spectral if isinstance(spectral, str) else list(spectral),
                       "fixed": sorted(layout.fixed), "nan_policy": nan_policy, "jac": jac,
                       "ftol": ftol, "xtol": xtol, "gtol": gtol, "n_starts": n_starts,
                       "max_nfev": run["budget"], "seed": seed,
                       "sparse_jacobian": obj.use_sparse and plan is None,
                       "analytic_jacobian": obj.use_analytic or plan is not None,
                       "solver": "compiled" if plan is not None else "scipy",
                       "instrument": None if obj.forward is None else obj.forward.description})
    candidates = res.diagnosis.pop("try_losses", [])
    if candidates:  # a hint names a loss only when it was tried here and helped
        kw = dict(fixed=fixed, initial=initial, spectral=spectral, init=init, n_starts=n_starts,
                  nan_policy=nan_policy, absolute_sigma=None, jac=jac, ftol=ftol, xtol=xtol,
                  gtol=gtol, max_nfev=max_nfev, grid_per_decade=grid_per_decade,
                  measure_eval=False, sparse=sparse, seed=seed, solver=solver,
                  instrument=instrument, deadline=deadline, progress=False)
        diag = Diagnosis(res.fit_status, list(res.diagnosis["problems"]),
                         at_bound=list(res.diagnosis["at_bound"]))
        tried = {}
        for cand in candidates:
            try:
                d = _fit_one(model, fd, cand, **kw).diagnosis
            except BRDFValueError:  # the loss does not apply to these data (zeros for log)
                tried[cand] = None
                continue
            tried[cand] = Diagnosis(d["status"], at_bound=list(d.get("at_bound", [])))
            hint = loss_hint(diag, loss, tried)
            if hint:
                res.message += f"; {hint}"
                break
        res.diagnosis["better_loss"] = list(diag.better_loss)
        res.diagnosis["tried_losses"] = {k: (None if v is None else v.status)
                                         for k, v in tried.items()}
    return res


_STATUS = {0: "The maximum number of iterations is exceeded.",
           1: "The scaled gradient vanished.",
           2: "The cost changed by less than 1e-12 relative.",
           3: "The step was below 1e-12 of |x|.",
           4: "The cost fell by less than 1e-8 relative an iteration over the last 10."}


def _instrument_forward(fd):
    """The dataset's declared instrument as the fit's forward model (``instrument=True``).

    The model is averaged over the source and detector apertures with the simulator's own
    rule (:func:`brdf.fit.forward.from_data`, ``rule="full"``), as :func:`brdf.fit.sample`
    does: the finite apertures no longer bias the fitted lobe (the demo's alpha: 2.5 % low
    without).  It costs the points per sample in model evaluations (64 for the default
    8 x 8 cones) and the scipy path (the compiled solver evaluates ideal points only).
    """
    from .forward import from_data

    fwd = from_data(fd, rule="full")
    if fwd is None:
        raise BRDFValueError(
            "instrument=True (--instrument) needs a dataset that declares its instrument (a "
            "synthetic goniometer dataset's provenance does); these data declare none")
    return fwd


def _full_rank(obj, u: np.ndarray) -> bool:
    """The data determine every free parameter at ``u`` (the Jacobian's numerical rank).

    The scipy fallback is skipped where they do not: trf then creeps along the
    undetermined directions to its budget (svbrdf-spots, a per-band conductor on a
    Lambertian texel: ~9500 evaluations, 436 s) and ends no lower; the compiled result
    stands and its diagnosis says ``rank_deficient``, naming the parameters.
    """
    # in the natural parameters: a parameter on a bound (where the bounded map is flat,
    # the MERL case the fallback exists for) is still determined by the data
    d = obj.layout.derivative(u)
    jac = obj.jacobian(u, central=True)
    jac = np.asarray(jac.todense() if hasattr(jac, "todense") else jac)
    return numerical_rank(jac / np.where(d != 0.0, d, 1.0)) == obj.layout.n_free


def _optimise_compiled(plan, fd, loss, n_starts, max_nfev) -> dict:
    """Initialisation, race and refinement in :mod:`brdf.fit.compiled`."""
    p = plan.n_free
    budget = max_nfev or 100 * (p + 1)
    u, _, nit, status, _, nev = compiled.solve(plan, fd, loss, n_starts=n_starts,
                                               max_it=budget)
    info = InitInfo(sorted(n for r, n in plan.roles.items()
                           if plan.ri[r, 0] and (r == compiled.KD or (
                               r == compiled.PA and plan.meta[4] == 1))),
                    {plan.roles[r]: [float(plan.gvals[r, 0]),
                                     float(plan.gvals[r, plan.gsize[r] - 1]),
                                     int(plan.gsize[r])]
                     for r in range(4) if plan.gsize[r] > 0},
                    int(np.prod([g for g in plan.gsize if g > 0])) + 1, 0, float("nan"))
    return {"u": u, "nfev": nit, "njev": nit, "status": status, "message": _STATUS[status],
            "info": info, "starts": n_starts, "budget": budget, "method": "auto",
            "evaluations": nev}


def _optimise_scipy(obj, init, n_starts, jac, ftol, xtol, gtol, max_nfev, grid_per_decade,
                    seed) -> dict:
    """Initialisation (:mod:`brdf.fit.initial`), race and refinement with scipy's trf."""
    layout = obj.layout
    problem = _Problem(obj, central=(jac == "3-point"))
    start = dict(layout.start_values)
    if init == "auto":
        starts, info = starting_points(obj, start, per_decade=grid_per_decade,
                                       n_best=n_starts, seed=seed)
        if not starts:
            starts = [Start(start, np.inf)]
    else:  # the model's own values, kept off the flat ends of the bounded maps
        inner = {e.name: (inside(start[e.name], e) if np.ndim(start[e.name])
                          else float(inside(start[e.name], e))) for e in layout.entries}
        starts = [Start(inner, np.inf)]
        info = InitInfo([], {}, 1, 0, float("nan"))
    p = layout.n_free
    budget = max_nfev or 100 * (p + 1)
    tol = {"ftol": ftol, "xtol": xtol, "gtol": gtol}
    if len(starts) > 1:
        race = [_run(problem, layout.to_free(s.values), max_nfev=15, **tol) for s in starts]
        best = min(race, key=lambda r: r.cost)
        u0 = best.x
        nfev = sum(r.nfev for r in race)
    else:
        u0, nfev = layout.to_free(starts[0].values), 0
    sol = _run(problem, u0, max_nfev=budget, **tol)
    return {"u": sol.x, "nfev": nfev + sol.nfev, "njev": problem.njev,
            "status": int(sol.status), "message": str(sol.message), "info": info,
            "starts": len(starts), "budget": budget, "method": init}


def _release(obj, plan, fd, loss, run, *, central, ftol, xtol, gtol) -> dict:
    """Per-band fits: the band-by-band search of :func:`brdf.fit.perband.release_bands`
    at the shared values of ``run``, refined jointly (by the compiled loop when ``plan``
    is set, else scipy's trf); kept when the cost drops, repeated up to
    :data:`RELEASE_ROUNDS` times while it does and the shared values move."""
    best = _cost(obj, run["u"])
    rounds = 0
    layout = obj.layout
    shared = np.array([i for e in layout.entries if e.name not in layout.band_names
                       for i in range(e.start, e.start + e.size)], dtype=np.int64)
    clock = getattr(obj, "clock", None)
    for _ in range(RELEASE_ROUNDS):
        if clock is not None and clock.over():
            break  # the time budget is spent
        u1 = release_bands(obj, run["u"])
        if u1 is None:
            break
        if plan is not None:
            y, w = compiled.weights(loss, fd)
            u, _, it, status, ev = lm_refine(
                u1, run["budget"], np.ascontiguousarray(fd.wi, dtype=float),
                np.ascontiguousarray(fd.wo, dtype=float), y, w, plan.meta, plan.ri, plan.rf,
                plan.fixed)
            new = {"u": u, "nfev": run["nfev"] + it, "njev": run["njev"] + it,
                   "status": status, "message": _STATUS[status],
                   "evaluations": run.get("evaluations", 0) + ev}
        else:
            problem = _Problem(obj, central=central)
            sol = _run(problem, u1, max_nfev=run["budget"], ftol=ftol, xtol=xtol, gtol=gtol)
            new = {"u": sol.x, "nfev": run["nfev"] + sol.nfev,
                   "njev": run["njev"] + problem.njev, "status": int(sol.status),
                   "message": str(sol.message)}
        cost = _cost(obj, new["u"])
        if not cost < best * (1.0 - 1e-12):
            break
        best, rounds = cost, rounds + 1
        moved = np.abs(new["u"] - run["u"])[shared] / (1.0 + np.abs(run["u"][shared]))
        run = {**run, **new}
        if not np.any(moved > RELEASE_MOVE):  # the same shape: the search would repeat
            break
    return {**run, "released": rounds}


def _result(obj, model, run, fit_seconds, *, absolute_sigma, measure_eval,
            options) -> FitResult:
    """The :class:`FitResult` at the optimum ``run["u"]``: covariance, metrics, report."""
    layout, fd, loss = obj.layout, obj.data, obj.loss
    p = layout.n_free
    info = run["info"]
    u = run["u"]
    f = obj.model_values(u)
    r = obj.residuals_of(f)
    jac_u = obj.jacobian(u, central=True)
    cov, rank = covariance(jac_u, layout.derivative(u), r, absolute_sigma=absolute_sigma)
    sig = None if fd.sigma is None else fd.sigma[fd.mask]
    ic = information_criteria(r, p, loss=loss, sigma=sig)
    met = metrics(f, fd)
    met["cost"] = 0.5 * float(r @ r)
    met.update(aic=ic["aic"], bic=ic["bic"])
    fitted = layout.model_at(u)
    eval_s = time_eval(fitted, fd) if measure_eval else float("nan")
    converged = bool(run["status"] > 0)
    message = run["message"]
    at_bounds = _at_bounds(layout, u)
    # the one place where "converged" gets its meaning (brdf.fit.diagnose)
    diag = diagnose(fitted, fd.wi, fd.wo, fd.values[fd.mask], loss=loss,
                    solver_converged=converged, rank=rank, n_free=p,
                    at_bounds=bound_limited(layout, u, cov, at_bounds),
                    wavelengths=fd.wavelengths,
                    undetermined=[lab for lab, v in zip(layout.labels, np.diag(cov),
                                                        strict=True) if not np.isfinite(v)],
                    sigma=None if fd.sigma is None else np.where(fd.mask, fd.sigma, np.nan))
    converged = converged and diag.ok
    message += "".join(f"; {line}" for line in diag.problems + diag.notes)
    for line in diag.notes:
        warnings.warn(line, BRDFWarning, stacklevel=4)
    return FitResult(
        model=fitted,
        layout=layout,
        theta=layout.natural(u),
        covariance=cov,
        correlation=correlation(cov),
        loss=loss,
        metrics=met,
        information=ic,
        n_values=fd.n_values,
        n_samples=fd.n_samples,
        wavelengths=fd.wavelengths,
        channels=fd.channels,
        colour_space=fd.colour_space,
        fit_seconds=fit_seconds,
        eval_seconds=eval_s,
        n_evaluations=obj.n_evals + run.get("evaluations", 0),
        nfev=run["nfev"],
        njev=run["njev"],
        converged=converged,
        status=int(run["status"]),
        message=message,
        rank=rank,
        init={"method": run["method"], "linear": info.linear, "grid": info.grid,
              "grid_points": info.n_points, "evaluations": info.evaluations,
              "starts": run["starts"], "best_grid_cost": info.best_cost,
              "band_release_rounds": int(run.get("released", 0)),
              "start_values": _plain(current_values(model))},
        absolute_sigma=bool(absolute_sigma),
        at_bounds=at_bounds,
        fit_status=(",".join(["time_budget"] + [c for c in diag.status.split(",") if c not in (
            "converged", "not_converged")]) if run.get("time_budget") else diag.status),
        diagnosis={**diag.to_dict(), "try_losses": list(diag.try_losses)},
        data_path=fd.path,
        data_provenance=fd.provenance,
        options=options,
    )


def _cost(obj, u: np.ndarray) -> float:
    r = obj.residuals_of(obj.model_values(u))
    return 0.5 * float(r @ r)


def _at_bounds(layout: Layout, u: np.ndarray, tol: float = 1e-4) -> list[str]:
    """Labels of free entries within ``tol`` of the range (fitted space) of a finite bound."""
    labels = layout.labels
    out = []
    for e in layout.entries:
        t = e.transform
        lo, hi = t._vbounds
        v = t._v_of_u(u[e.slice])
        if np.isfinite(hi - lo):
            span = hi - lo
        else:
            span = max(1.0, abs(lo) if np.isfinite(lo) else abs(hi))
        near = np.zeros(v.shape, dtype=bool)
        if np.isfinite(lo):
            near |= (v - lo) < tol * span
        if np.isfinite(hi):
            near |= (hi - v) < tol * span
        out += [labels[e.start + i] for i in np.flatnonzero(near)]
    return out


def _plain(d: Mapping) -> dict:
    out = {}
    for k, v in d.items():
        if isinstance(v, np.ndarray):
            out[k] = v.tolist()
        elif isinstance(v, int | float | str | bool) or v is None:
            out[k] = v
        else:
            out[k] = repr(v)
    return out
