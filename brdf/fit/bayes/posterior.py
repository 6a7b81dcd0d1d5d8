"""The result of :func:`brdf.fit.sample`: summaries, diagnostics, checks and colour.

- per-parameter mean, sd and the 5 / 50 / 95 % quantiles, correlations;
- τ, bulk ESS, rank-normalised R-hat, acceptance fraction, the convergence
  verdict with its reason ("not converged" is never hidden);
- the posterior predictive check: coverage of the held-out samples by their
  90 % predictive intervals (0.90 expected for a calibrated posterior);
- colour: the posterior's draws rendered under a chosen light give a credible
  interval of the material's sRGB colour and its CIEDE2000 spread
  (:meth:`Posterior.colour_under`);
- ``report()`` text, ``to_dict()`` / JSON, ``save(path)`` / ``Posterior.load(path)``
  (the same object back), a corner plot (PNG), ``to_inference_data()`` (arviz).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..._atomic import save_figure
from ..._json import to_jsonable
from ...errors import BRDFError, BRDFFormatError, BRDFKeyError, BRDFValueError

__all__ = ["Posterior", "predictive_coverage", "COLOUR_GEOMETRY", "ArvizMissingError"]


class ArvizMissingError(BRDFError, ImportError):
    """The optional arviz package is needed (``Posterior.to_inference_data``)."""

#: Illumination / viewing geometry of the colour summary: 45°:0° (CIE 15 45/0).
COLOUR_GEOMETRY = (np.deg2rad(45.0), 0.0)


def _quantiles(draws: np.ndarray) -> np.ndarray:
    return np.quantile(draws, [0.05, 0.5, 0.95], axis=0)


def predictive_coverage(post, draws: np.ndarray, held, rng: np.random.Generator,
                        n_draws: int = 300, level: float = 0.90, forward=None) -> dict:
    """Fraction of held-out values inside their ``level`` posterior predictive interval.

    For each of ``n_draws`` posterior draws the model is evaluated at the held-out
    samples (through their instrument ``forward`` when given) and noise of the
    likelihood's total variance is added; the interval is the central ``level``
    quantile range of those predictions.  ``range`` is the central 99 % binomial
    range of the coverage of a calibrated posterior, counted in held-out *samples*
    (the bands of one sample share its geometry, its pointing jitter and its model
    error, so they are not independent trials); outside it ``fits`` is False: the
    model does not fit the data.
    """
    from scipy import stats

    idx = rng.choice(draws.shape[0], size=min(n_draws, draws.shape[0]), replace=False)
    m = held.mask
    y = held.values[m]
    sig2 = None if held.sigma is None else held.sigma[m] ** 2
    fref2 = (post.reference_values(held, forward)[m] ** 2 if post.discrepancy
             else np.zeros(y.size))
    preds = np.empty((idx.size, y.size))
    for r, i in enumerate(idx):
        f = post.model_values(draws[i], held, forward)[m]
        sd = np.sqrt(post.total_variance(draws[i], sig2 if sig2 is not None
                                         else np.zeros_like(f), fref2))
        if post.likelihood == "student_t":
            noise = rng.standard_t(post.nu, y.size) * sd
        else:
            noise = rng.standard_normal(y.size) * sd
        preds[r] = f + noise
    a = (1.0 - level) / 2
    lo, hi = np.quantile(preds, [a, 1 - a], axis=0)
    inside = (y >= lo) & (y <= hi)
    cov = float(np.mean(inside))
    n_ind = int(held.n_samples)
    k_lo, k_hi = stats.binom.ppf([0.005, 0.995], n_ind, level)
    rng99 = (float(k_lo / n_ind), float(k_hi / n_ind))
    return {"level": level, "coverage": cov, "n_values": int(y.size),
            "n_draws": int(idx.size), "range": rng99,
            "fits": bool(rng99[0] <= cov <= rng99[1])}


@dataclass
class Posterior:
    """Posterior draws of one run and everything measured about them."""

    labels: list[str]
    draws: np.ndarray  # (S, D) natural values
    post: Any
    start: Any
    tau: np.ndarray
    ess: np.ndarray
    ess_tail: np.ndarray
    rhat: np.ndarray
    acceptance: float
    converged: bool
    reason: str
    n_steps: int
    burn: int
    thin: int
    n_walkers: int
    n_ensembles: int
    wall_seconds: float
    fit_seconds: float
    steps_per_second: float
    coverage: dict | None
    n_train: int
    n_heldout: int
    backend: str | None
    run: str
    options: dict = field(default_factory=dict)
    colour: dict | None = None
    chains: np.ndarray | None = None  # (ensembles, draws, D) natural, as diagnosed
    tau_report: dict = field(default_factory=dict)
    #: the chain file this result was read from (:meth:`load`); such a result has no
    #: default save path (``backend`` then is a record from an untrusted file)
    loaded_from: Path | None = field(default=None, compare=False, repr=False)

    # ---------------------------------------------------------- verdict
    @property
    def fits(self) -> bool | None:
        """Held-out coverage inside its binomial 99 % range (None without a check)."""
        return None if not self.coverage else bool(self.coverage.get("fits", True))

    @property
    def status(self) -> str:
        """The headline: convergence, then whether the model fits the held-out data."""
        if self.converged:  # notes beside the verdict (an R-hat undefined at a bound)
            out = ("converged" if self.reason in ("", "converged")
                   else f"converged ({self.reason.removeprefix('converged; ')})")
        else:
            out = f"NOT CONVERGED ({self.reason})"
        if self.fits is False:
            c = self.coverage
            lo, hi = c["range"]
            where = f"[{100 * lo:.1f}, {100 * hi:.1f}] %"
            if c["coverage"] > hi:  # intervals too wide: the spread, not the mean, is off
                out += (f"; model does not fit the data: its noise over-states the scatter "
                        f"(held-out coverage {100 * c['coverage']:.1f} % above {where}; a "
                        "noise that varies over the samples, or sigma in the data, fits)")
            else:
                out += (f"; model does not fit the data (held-out coverage "
                        f"{100 * c['coverage']:.1f} % below {where})")
        return out

    # ------------------------------------------------------------ views
    @property
    def summary(self) -> dict[str, dict[str, float]]:
        """``{label: {mean, sd, q05, q50, q95}}``."""
        q = _quantiles(self.draws)
        mean, sd = self.draws.mean(axis=0), self.draws.std(axis=0, ddof=1)
        return {lab: {"mean": float(mean[j]), "sd": float(sd[j]), "q05": float(q[0, j]),
                      "q50": float(q[1, j]), "q95": float(q[2, j])}
                for j, lab in enumerate(self.labels)}

    @property
    def correlation(self) -> np.ndarray:
        if self.draws.shape[1] == 1:
            return np.ones((1, 1))
        return np.corrcoef(self.draws, rowvar=False)

    def _per_label(self, arr) -> dict[str, float]:
        return {lab: float(arr[j]) for j, lab in enumerate(self.labels)}

    @property
    def model(self):
        """The model at the posterior mean."""
        return self.post.model_at(self.draws.mean(axis=0))

    # ----------------------------------------------------------- colour
    def colour_under(self, light, *, draws: int = 200, seed: int = 0,
                     observer: str = "CIE 1931 2", wavelengths=None) -> dict:
        """Credible interval of the material's colour under ``light``.

        Each of ``draws`` posterior draws is rendered at the 45°:0° geometry
        (light at 45° incidence, viewer along the normal): reflectance factor
        R(λ) = π f_r(λ), light x CMF integrated by :func:`spectra.xyz_weights`
        (Y = 1 for the perfect white diffuser under the same light), then sRGB.

        Returns
        -------
        dict
            ``light``, ``srgb_mean``, ``srgb_q05``, ``srgb_q95`` (encoded sRGB,
            unclipped), ``xyz_mean``, ``dE00_median`` and ``dE00_q95`` of the
            draws against the colour of the posterior mean, ``n_draws``.
        """
        import colour as cs

        import spectra

        lt = spectra.light(light) if isinstance(light, str) else light
        data_wl = self.post.data.wavelengths
        wl = np.asarray(data_wl if data_wl is not None else
                        (wavelengths if wavelengths is not None else np.arange(400.0, 701.0, 10.0)))
        weights = spectra.xyz_weights(lt, wl, observer=observer)
        rng = np.random.default_rng(seed)
        idx = rng.choice(self.draws.shape[0], size=min(draws, self.draws.shape[0]), replace=False)
        ti, to = COLOUR_GEOMETRY
        wi = np.array([[np.sin(ti), 0.0, np.cos(ti)]])
        wo = np.array([[np.sin(to), 0.0, np.cos(to)]])

        def xyz_of(theta):
            f = np.asarray(self.post.model_at(theta).eval(wi, wo, wavelength=wl), float)
            refl = np.pi * np.broadcast_to(f.reshape(-1), wl.shape)
            return refl @ weights

        xyz = np.array([xyz_of(self.draws[i]) for i in idx])
        xyz_mean_model = xyz_of(self.draws.mean(axis=0))
        white = np.ones(wl.size) @ weights
        white_xy = cs.XYZ_to_xy(white)
        srgb = np.asarray(spectra.xyz_to_rgb(xyz, space="sRGB"))
        lab = cs.XYZ_to_Lab(xyz, white_xy)
        lab0 = cs.XYZ_to_Lab(xyz_mean_model, white_xy)
        de = np.asarray(cs.delta_E(lab, np.broadcast_to(lab0, lab.shape), method="CIE 2000"))
        q05, q95 = np.quantile(srgb, [0.05, 0.95], axis=0)
        return {"light": getattr(lt, "name", str(light)), "geometry": "45:0",
                "srgb_mean": srgb.mean(axis=0), "srgb_q05": q05, "srgb_q95": q95,
                "xyz_mean": xyz.mean(axis=0), "dE00_median": float(np.median(de)),
                "dE00_q95": float(np.quantile(de, 0.95)), "n_draws": int(idx.size)}

    # ----------------------------------------------------------- output
    def to_dict(self) -> dict:
        """JSON-ready dict: params, tau, ess, rhat, acceptance, converged, wall_seconds, ..."""
        return to_jsonable({
            "model": self.start.model_name,
            "model_dict": self.model.to_dict(),
            "params": self.summary,
            "tau": self._per_label(self.tau),
            "ess": self._per_label(self.ess),
            "ess_tail": self._per_label(self.ess_tail),
            "rhat": self._per_label(self.rhat),
            "acceptance": self.acceptance,
            "converged": self.converged,
            "reason": self.reason,
            "status": self.status,
            "model_fits": self.fits,
            "tau_report": self.tau_report,
            "correlation": self.correlation,
            "labels": self.labels,
            "n_steps": self.n_steps, "burn": self.burn, "thin": self.thin,
            "n_walkers": self.n_walkers, "n_ensembles": self.n_ensembles,
            "n_draws": int(self.draws.shape[0]),
            "wall_seconds": self.wall_seconds, "fit_seconds": self.fit_seconds,
            "steps_per_second": self.steps_per_second,
            "predictive_check": self.coverage,
            "n_train": self.n_train, "n_heldout": self.n_heldout,
            "backend": self.backend, "run": self.run,
            "least_squares": {"params": self.start.params, "stderr": self.start.stderr},
            "options": self.options,
            **({"colour": self.colour} if self.colour is not None else {}),
        })

    def to_json(self, **kw) -> str:
        return json.dumps(self.to_dict(), **kw)

    def report(self) -> str:
        """A readable text report."""
        lines = [
            f"Posterior of {self.start.model_name}: {self.status}",
            f"  {self.n_ensembles} ensembles x {self.n_walkers} walkers x {self.n_steps} steps "
            f"(burn {self.burn}, thin {self.thin}, {self.draws.shape[0]} draws); "
            f"acceptance {self.acceptance:.2f}; {self.wall_seconds:.2f} s "
            f"({self.steps_per_second:.0f} steps/s)",
            f"  {'parameter':<18}{'mean':>12}{'sd':>11}{'q05':>12}{'q95':>12}"
            f"{'tau':>8}{'ess':>8}{'ess_t':>8}{'rhat':>8}",
        ]
        lin = set(self.options.get("linear", []))
        for j, (lab, s) in enumerate(self.summary.items()):
            lines.append(f"  {lab:<18}{s['mean']:>12.6g}{s['sd']:>11.3g}{s['q05']:>12.6g}"
                         f"{s['q95']:>12.6g}{self.tau[j]:>8.1f}{self.ess[j]:>8.0f}"
                         f"{self.ess_tail[j]:>8.0f}{self.rhat[j]:>8.4f}"
                         + ("  (exact conditional)" if lab in lin else ""))
        tr = self.tau_report or {}
        if tr.get("tau_max") is not None:
            ch = tr.get("tau_change")
            lines.append(f"  tau max {tr['tau_max']:.3g} steps, N / tau "
                         f"{tr.get('n_over_tau') or 0:.0f}"
                         + ("" if ch is None else f", changed {100 * ch:.2g} % since last check"))
        if self.options.get("instrument"):
            lines.append(f"  instrument in the likelihood: {self.options['instrument']} "
                         f"({self.options['instrument_points_per_sample']:.0f} model "
                         "evaluations per sample)")
        if self.coverage:
            c = self.coverage
            lines.append(f"  predictive check: {100 * c['coverage']:.1f} % of {c['n_values']} "
                         f"held-out values inside their {100 * c['level']:.0f} % intervals")
        if self.colour:
            c = self.colour
            lines.append(
                f"  colour under {c['light']} (45:0): sRGB {np.round(c['srgb_mean'], 4).tolist()}"
                f", 90 % [{np.round(c['srgb_q05'], 4).tolist()}, "
                f"{np.round(c['srgb_q95'], 4).tolist()}], dE00 median {c['dE00_median']:.3g}, "
                f"q95 {c['dE00_q95']:.3g}")
        return "\n".join(lines)

    def corner(self, path: str | Path, labels: list[str] | None = None) -> Path:
        """A corner plot of the draws (PNG), written atomically.

        ``labels``: the parameters to plot (default all).

        Titles give the median and the 90 % interval with enough decimals to show
        two significant digits of the sd.  The least-squares point (red) is drawn
        where it lies within 6 sd of the posterior median (the plotted range is
        widened to include it); farther away it is left out and the legend says
        so, with its distance in sd.
        """
        import matplotlib

        matplotlib.use("Agg")
        import corner

        pick = list(range(len(self.labels))) if labels is None else [
            self.labels.index(lab) for lab in labels]
        names = [self.labels[j] for j in pick]
        draws = self.draws[:, pick]
        d = draws.shape[1]
        ls_all = np.full(len(self.labels), np.nan)
        ls_all[:self.start.theta.size] = self.start.theta
        ls = ls_all[pick]
        med = np.median(draws, axis=0)
        sd = draws.std(axis=0)
        lo, hi = np.min(draws, axis=0), np.max(draws, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            dist = np.abs(ls - med) / sd
        shown = np.isfinite(dist) & (dist <= 6.0)
        rng = [(min(lo[j], ls[j]) if shown[j] else lo[j], max(hi[j], ls[j]) if shown[j] else hi[j])
               for j in range(d)]
        rng = [(a, b) if b > a else (a - 0.5, b + 0.5) for a, b in rng]
        truths = [float(ls[j]) if shown[j] else None for j in range(d)]
        fig = corner.corner(draws, labels=names, quantiles=[0.05, 0.5, 0.95],
                            range=rng, show_titles=False,
                            truths=None if d == 1 or not any(shown) else truths,
                            truth_color="tab:red")
        axes = np.array(fig.axes).reshape(d, d)
        q05, q95 = np.quantile(draws, [0.05, 0.95], axis=0)
        for j in range(d):
            dec = int(max(0, 1 - np.floor(np.log10(sd[j])))) if sd[j] > 0 else 3
            axes[j, j].set_title(f"{names[j]} = {med[j]:.{dec}f}\n"
                                 f"90 %: [{q05[j]:.{dec}f}, {q95[j]:.{dec}f}]", fontsize=8)
            if d == 1 and shown[j]:
                axes[j, j].axvline(ls[j], color="tab:red")
        far = [f"{names[j]} ({dist[j]:.0f} sd)" for j in range(d)
               if np.isfinite(ls[j]) and not shown[j]]
        note = "red: least-squares fit" + (f"; outside the plotted range: {', '.join(far)}"
                                           if far else "")
        fig.suptitle(f"posterior ({note})", y=1.02)
        return save_figure(fig, path, dpi=90, bbox_inches="tight")

    def to_inference_data(self):
        """An arviz ``InferenceData``; ``.to_netcdf(path)`` writes it.  Needs ``arviz``.

        Groups: ``posterior`` (the diagnosed draws, ensembles as chains: burn-in
        removed, thinned, amplitudes completed; labels with ``.`` as ``_``),
        ``sample_stats`` (``lp``: the joint log posterior density of each draw, in
        the coordinates of a chain that walks every parameter; ``acceptance``: the
        run's mean acceptance fraction) and ``observed_data`` (the training samples'
        ``values`` and ``sigma``, zeros when the data carry none).
        """
        try:
            import arviz as az
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ArvizMissingError("to_inference_data needs arviz: pip install "
                                    "'brdf-toolkit[arviz]' (or pip install arviz)") from exc
        ch = self.chains if self.chains is not None else self.draws[None]
        names = [lab.replace(".", "_") for lab in self.labels]
        posterior = {n: ch[:, :, j] for j, n in enumerate(names)}
        joint = self.post.joint()
        lp = joint(joint.coordinates(ch.reshape(-1, ch.shape[-1]))).reshape(ch.shape[:2])
        d = self.post.data
        obs = {"values": np.asarray(d.values), "sigma": np.asarray(d.sigma)
               if d.sigma is not None else np.zeros_like(np.asarray(d.values))}
        stats = {"lp": lp, "acceptance": np.full(ch.shape[:2], self.acceptance)}
        return az.from_dict(posterior=posterior, observed_data=obs, sample_stats=stats,
                            attrs={"model": self.start.model_name, "status": self.status,
                                   "labels": ",".join(self.labels)})

    # ------------------------------------------------------------ files
    def save(self, path: str | Path | None = None) -> Path:
        """Store the result in its chain file, group ``/runs/<run>`` (beside the chains).

        Writes the JSON summary (``to_dict()``, the attrs ``summary``, ``labels``,
        ``model``) and, in ``posterior/``, everything :meth:`load` needs to give the
        same object back: the draws, the diagnosed chains, τ, ESS, R-hat, the
        least-squares start and the training samples.

        Parameters
        ----------
        path : str or Path, optional
            A chain file (created when missing); default the run's own ``backend``.
            A posterior read by :meth:`load` has no default: the ``backend`` stored in
            that file is a record, and a file handed over by someone else must not
            decide where this process writes.

        Returns
        -------
        Path
            The file written.

        Raises
        ------
        BRDFValueError
            No path given and none to default to.
        BRDFFormatError
            The target exists and is not a chain file.
        """
        from ... import _hdf5
        from ..._atomic import file_lock
        from .chains import _check_kind

        if path is None and self.loaded_from is not None:
            raise BRDFValueError(
                f"path must be given: this posterior was read from "
                f"{str(self.loaded_from)[:80]!r}, whose stored backend is a record, not a "
                "place to write; expected e.g. save('chains.h5')")
        if path is None and self.backend is None:
            raise BRDFValueError("path must be given: this posterior has no chain file "
                                 "(backend=None); expected e.g. save('chains.h5')")
        path = Path(self.backend if path is None else path)
        with file_lock(path):  # the chain writers of brdf.fit.sample hold the same lock
            if not path.exists():
                path.parent.mkdir(parents=True, exist_ok=True)
                with _hdf5.atomic_h5(path, "chains"):
                    pass  # a new, empty chain file of the current format
            with _hdf5.open_untrusted(path, mode="r+") as f:
                _check_kind(f, path)
                self._write(f)
        return path

    def _write(self, f) -> None:
        """The groups of :meth:`save` into the open chain file ``f``."""
        st = self.start
        d = self.post.data
        g = f.require_group(f"runs/{self.run}")
        g.attrs["summary"] = self.to_json()
        g.attrs["labels"] = json.dumps(self.labels)
        g.attrs["model"] = json.dumps(to_jsonable(st.model.to_dict()))
        if "posterior" in g:
            del g["posterior"]
        p = g.create_group("posterior")
        p.attrs["start"] = st.to_json()
        arrays = {"draws": self.draws, "tau": self.tau, "ess": self.ess,
                  "ess_tail": self.ess_tail, "rhat": self.rhat,
                  "start_theta": st.theta, "start_covariance": st.covariance,
                  "start_correlation": st.correlation,
                  "wi": d.wi, "wo": d.wo, "values": d.values, "mask": d.mask}
        if self.chains is not None:
            arrays["chains"] = self.chains
        if d.sigma is not None:
            arrays["sigma"] = d.sigma
        if d.wavelengths is not None:
            arrays["wavelengths"] = d.wavelengths
        if st.wavelengths is not None:
            arrays["start_wavelengths"] = st.wavelengths
        for k, v in arrays.items():
            p.create_dataset(k, data=np.asarray(v))

    @classmethod
    def load(cls, path: str | Path, run: str = "default") -> Posterior:
        """Read a result written by :meth:`save` back as the :class:`Posterior` it was.

        Summaries, diagnostics, the verdict, ``to_dict()``, ``report()``, the
        corner plot, ``colour_under`` and ``to_inference_data`` work as on the
        saved object (the likelihood is rebuilt from the stored training samples;
        the instrument's aperture model is not stored, so the rebuilt likelihood
        is the ideal-point one: ``options["instrument"]`` says what the run used).

        Raises
        ------
        BRDFFileNotFoundError, BRDFFormatError, BRDFKeyError
        """
        from ... import _hdf5
        from ..data import FitData
        from ..result import _from_dict
        from .chains import _check_kind
        from .likelihood import LogPosterior
        from .priors import Prior

        path = Path(path)
        label = repr(str(path))
        with _hdf5.open_untrusted(path) as f:
            _check_kind(f, path)
            runs = sorted(f["runs"]) if "runs" in f else []
            g = f.get(f"runs/{run}/posterior")
            if g is None:
                stored = [r for r in runs if f"runs/{r}/posterior" in f]
                raise BRDFKeyError(f"{label} holds no saved posterior of run {run!r}; "
                                   f"saved runs: {stored}")
            try:
                summ = json.loads(f[f"runs/{run}"].attrs["summary"])
                start_d = json.loads(g.attrs["start"])
                arr = {k: np.asarray(_hdf5.read(g[k], label)) for k in g}
            except (KeyError, ValueError, TypeError) as exc:
                raise BRDFFormatError(f"file {label}: posterior of run {run!r} is incomplete "
                                      f"or corrupt ({type(exc).__name__}); expected what "
                                      "Posterior.save writes") from None
        start = _from_dict(start_d, arr["start_theta"], arr["start_covariance"],
                           arr["start_correlation"], arr.get("start_wavelengths"), path)
        data = FitData(wi=arr["wi"], wo=arr["wo"], wavelengths=arr.get("wavelengths"),
                       values=arr["values"], sigma=arr.get("sigma"),
                       mask=arr["mask"].astype(bool), path=path)
        o = summ.get("options") or {}
        inf = {"lo": -np.inf, "hi": np.inf}  # JSON stores an infinite bound as null
        pri = {k: Prior(**{f: inf[f] if x is None and f in inf else x for f, x in v.items()})
               for k, v in (o.get("priors") or {}).items()}
        lp = LogPosterior(start.layout, data, pri, likelihood=o.get("likelihood", "gaussian"),
                          nu=o.get("nu", 4.0), discrepancy=bool(o.get("discrepancy")),
                          linear=bool(o.get("linear")), fresnel=o.get("fresnel", "eta_k"),
                          reference=start.model)

        def per_label(key, fill=np.nan):
            if key in arr:
                return arr[key]
            v = summ.get(key) or {}
            return np.array([fill if v.get(lab) is None else v[lab] for lab in summ["labels"]])

        def num(v):
            return float("nan") if v is None else v

        return cls(
            labels=list(summ["labels"]), draws=arr["draws"], post=lp, start=start,
            tau=per_label("tau"), ess=per_label("ess"), ess_tail=per_label("ess_tail"),
            rhat=per_label("rhat"), acceptance=num(summ.get("acceptance")),
            converged=bool(summ["converged"]), reason=str(summ["reason"]),
            n_steps=int(summ["n_steps"]), burn=int(summ["burn"]), thin=int(summ["thin"]),
            n_walkers=int(summ["n_walkers"]), n_ensembles=int(summ["n_ensembles"]),
            wall_seconds=num(summ.get("wall_seconds")),
            fit_seconds=num(summ.get("fit_seconds")),
            steps_per_second=num(summ.get("steps_per_second")),
            coverage=summ.get("predictive_check"), n_train=int(summ["n_train"]),
            n_heldout=int(summ["n_heldout"]), backend=summ.get("backend"), run=run,
            options=o, colour=summ.get("colour"), chains=arr.get("chains"),
            tau_report=summ.get("tau_report") or {}, loaded_from=path)
