"""The result of a fit: values, uncertainties, metrics, timings; text, JSON and HDF5.

HDF5 layout (``schema_version`` 1), stored *beside the data* by default
(``<data stem>.fit.h5`` in the data's folder), one group per fit::

    /                       attrs: format = "brdf-fit", schema_version
    /fits/<name>/           attrs: json (the whole to_dict() as JSON), model (JSON),
                                   loss, converged, message, fit_seconds,
                                   eval_ns_per_sample, created, toolkit_version
        theta       (P,)    free parameters, natural units; attrs labels, units
        stderr      (P,)
        covariance  (P, P)
        correlation (P, P)
        wavelengths (L,)    nm (spectral data only)

``<name>`` defaults to the model's type (``lambert+ggx``); saving again under the
same name replaces that group and keeps the others.  The write is atomic: the
file is copied beside itself, changed, and renamed over the original.
"""

from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _hdf5
from .._atomic import file_lock
from .._h5schema import MAX_BANDS, Array, Attr, Group, J, check
from .._json import to_jsonable
from ..errors import BRDFFormatError, BRDFKeyError, BRDFValueError

__all__ = ["FitResult", "load_result", "fit_names", "chosen_fit", "rebuild", "verdict_text",
           "FORMAT", "SCHEMA_VERSION", "FIT_DICT", "FIT_GROUP"]

FORMAT = _hdf5.format_name("fit")  # earlier versions wrote "brdf-fit"
SCHEMA_VERSION = 1

_NUM = J((float, type(None)))  # JSON writes NaN and infinity as null
_INT = J((int, type(None)))
_OBJ = J((dict, type(None)))
#: the JSON of :meth:`FitResult.to_dict` as :func:`load_result` reads it back
FIT_DICT = J(dict, keys={
    "model_dict": J(dict, keys={"type": J(str)}), "loss": J(str),
    "n_values": J(int), "n_samples": J(int), "labels": J(list, items=J(str), dim="P"),
    "wavelengths": J((list, type(None)), items=J(float), dim="L", optional=True),
    "metrics": J(dict, keys={k: _NUM for k in (
        "rmse", "rel_error_mean", "rel_error_median", "max_abs_error", "rms_log", "rms_cbrt",
        "rmse_cosine")}),
    "params": _OBJ, "options": _OBJ, "init": _OBJ, "diagnosis": _OBJ, "data": J(
        (dict, type(None)), keys={"path": J((str, type(None)), optional=True)}),
    "fixed": J((list, type(None)), items=J(str)), "at_bounds": J((list, type(None))),
    "channels": J((list, type(None)), items=J(str)),
    "aic": _NUM, "bic": _NUM, "log_likelihood": J((float, type(None)), optional=True),
    "fit_seconds": _NUM, "eval_ns_per_sample": _NUM,
    "n_evaluations": _INT, "nfev": _INT, "njev": _INT, "jacobian_rank": _INT,
    "status": J((int, type(None))), "converged": J((bool, type(None))),
    "message": J(str), "absolute_sigma": J(bool),
    "colour_space": J((str, type(None))), "fit_status": J((str, type(None)), optional=True),
})
#: one group ``/fits/<name>`` of a fit-results file (P free parameters, L bands)
FIT_GROUP = Group(
    attrs={"json": Attr("json", json=FIT_DICT)},
    datasets={"theta": Array("f", ("P",), read=True),
              "covariance": Array("f", ("P", "P"), read=True),
              "correlation": Array("f", ("P", "P"), read=True),
              "stderr": Array("f", ("P",), optional=True),
              "wavelengths": Array("f", ("L",), optional=True, read=True, finite=True,
                                   range=(1.0, 1e6), increasing=True, max_size=MAX_BANDS)},
)


@dataclass
class FitResult:
    """Everything a fit found and what it cost.

    The main attributes are ``model`` (the fitted model), :attr:`params`,
    :attr:`stderr`, ``correlation`` (with :attr:`labels`), ``metrics``, ``aic``,
    ``bic``, ``fit_seconds``, :attr:`eval_ns_per_sample`, ``n_evaluations``,
    ``converged``, ``status`` and ``message``.
    """

    model: Any
    layout: Any
    theta: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    loss: str
    metrics: dict
    information: dict
    n_values: int
    n_samples: int
    wavelengths: np.ndarray | None
    fit_seconds: float
    eval_seconds: float  # per sample (direction pair), measured by time_eval
    n_evaluations: int
    nfev: int
    njev: int
    converged: bool
    status: int
    message: str
    rank: int
    init: dict = field(default_factory=dict)
    absolute_sigma: bool = True
    at_bounds: list = field(default_factory=list)
    #: "converged", or the failed checks of brdf.fit.diagnose joined by ","
    fit_status: str = "converged"
    diagnosis: dict = field(default_factory=dict)
    #: dE00 of renders of the fit vs the measured material (brdf.verdict.colour.verdict)
    verdict: dict = field(default_factory=dict)
    data_path: Path | None = None
    data_provenance: dict = field(default_factory=dict)
    options: dict = field(default_factory=dict)
    channels: tuple = ()
    colour_space: str | None = None
    #: the file this result was read from (:func:`load_result`); ``None`` for a new fit
    loaded_from: Path | None = field(default=None, compare=False, repr=False)

    # --------------------------------------------------------- as a material
    @property
    def material(self):
        """The fitted material (:class:`brdf.materials.adapters.FittedMaterial`): render
        it, export it, plot it; RGB fits upsample their channels to spectra."""
        from ..materials.adapters import FittedMaterial

        return FittedMaterial(self.model, None if self.channels else self.wavelengths,
                              self.channels, self.colour_space, name=self.model_name,
                              source=self)

    @property
    def traits(self):
        return self.material.traits

    def eval(self, wi, wo, wavelength=None, x=None, y=None):
        """The fitted material's f_r (see :attr:`material`)."""
        return self.material.eval(wi, wo, wavelength, x, y)

    @property
    def fresnel(self) -> dict:
        """The Fresnel term of each microfacet lobe: ``{"ggx": "dielectric"}``."""
        d = self.model.to_dict()
        comps = d["components"] if d.get("type") == "sum" else [d]
        out = {}
        for c in comps:
            if "fresnel" in c:
                name, k = c["type"], 2
                while name in out:
                    name, k = f"{c['type']}_{k}", k + 1
                out[name] = c["fresnel"]
        return out

    # ------------------------------------------------------------- views
    @property
    def labels(self) -> list[str]:
        """One label per free entry (``alpha``, ``albedo[550nm]``)."""
        return self.layout.labels

    @property
    def model_name(self) -> str:
        """The model's type; a sum of lobes as ``lambert+ggx``."""
        d = self.model.to_dict()
        if d.get("type") == "sum" and isinstance(d.get("components"), list):
            return "+".join(str(c.get("type", "?")) for c in d["components"])
        return str(d.get("type", type(self.model).__name__))

    def _by_name(self, flat: np.ndarray) -> dict[str, Any]:
        out = {}
        for e in self.layout.entries:
            v = flat[e.slice]
            out[e.name] = v.copy() if e.name in self.layout.band_names else float(v[0])
        return out

    @property
    def params(self) -> dict[str, Any]:
        """``{name: value}`` of every parameter (per-band ones as arrays (L,))."""
        out = {}
        free = self._by_name(self.theta)
        for name in self.layout.decls:
            if name in free:
                out[name] = free[name]
            elif name in self.layout.fixed:
                v = self.layout.fixed[name]
                out[name] = np.asarray(v, float).copy() if np.ndim(v) else float(v)
        return out

    @property
    def stderr(self) -> dict[str, Any]:
        """``{name: standard error}`` of the free parameters (NaN: not determined)."""
        return self._by_name(np.sqrt(np.abs(np.diag(self.covariance))))

    @property
    def fixed(self) -> list[str]:
        return sorted(self.layout.fixed)

    @property
    def aic(self) -> float:
        return float(self.information["aic"])

    @property
    def bic(self) -> float:
        return float(self.information["bic"])

    @property
    def rmse(self) -> float:
        return float(self.metrics["rmse"])

    @property
    def eval_ns_per_sample(self) -> float:
        """Measured time of ``model.eval`` per sample (one (wi, wo) with all bands), ns.

        Single-threaded, on the data's pairs tiled to >= 65536 (see
        :func:`brdf.fit.least_squares.time_eval`).
        """
        return 1e9 * self.eval_seconds

    @property
    def eval_ns_per_value(self) -> float:
        """Measured time per (sample, wavelength), ns."""
        nb = 1 if self.wavelengths is None else int(self.wavelengths.size)
        return self.eval_ns_per_sample / nb

    # ------------------------------------------------------------- output
    def to_dict(self) -> dict:
        """A JSON-ready dict (NaN/Inf become ``None``)."""
        return to_jsonable({
            "model": self.model_name,
            "model_dict": self.model.to_dict(),
            "params": self.params,
            "stderr": self.stderr,
            "fixed": self.fixed,
            "units": {k: v for k, v in self.layout.units().items()},
            "labels": self.labels,
            "correlation": self.correlation,
            "loss": self.loss,
            "metrics": self.metrics,
            "rmse": self.metrics.get("rmse"),
            "rel_error": self.metrics.get("rel_error_mean"),
            "aic": self.aic,
            "bic": self.bic,
            "log_likelihood": self.information.get("log_likelihood"),
            "n_params": int(self.theta.size),
            "n_values": self.n_values,
            "n_samples": self.n_samples,
            "wavelengths": None if self.channels else self.wavelengths,
            "channels": list(self.channels),
            "colour_space": self.colour_space,
            "fresnel": self.fresnel,
            "fit_seconds": self.fit_seconds,
            "eval_ns_per_sample": self.eval_ns_per_sample,
            "eval_ns_per_value": self.eval_ns_per_value,
            "n_evaluations": self.n_evaluations,
            "nfev": self.nfev,
            "njev": self.njev,
            "converged": self.converged,
            "status": self.status,
            "fit_status": self.fit_status,
            "diagnosis": self.diagnosis,
            "message": self.message,
            "jacobian_rank": self.rank,
            "absolute_sigma": self.absolute_sigma,
            "at_bounds": self.at_bounds,
            "init": self.init,
            "options": self.options,
            "verdict": self.verdict,
            "data": {"path": self.data_path, "source": self.data_provenance.get("source")},
        })

    def to_json(self, **kw) -> str:
        """:meth:`to_dict` as a JSON string."""
        return json.dumps(self.to_dict(), **kw)

    def report(self) -> str:
        """A readable multi-line summary (parameters ± stderr, metrics, timings)."""
        lines = [f"Fit of {self.model_name} ({self.loss} loss): "
                 f"{'converged' if self.converged else 'NOT CONVERGED'} "
                 f"[{self.fit_status}] - {self.message}"]
        nb = "" if self.wavelengths is None else f" x {self.wavelengths.size} bands"
        if self.channels:
            nb = f" x {len(self.channels)} channels ({', '.join(self.channels)}, " \
                 f"{self.colour_space})"
        lines.append(f"  data: {self.n_samples} samples{nb}, {self.n_values} values used; "
                     f"{self.theta.size} free parameters, Jacobian rank {self.rank}")
        if self.fresnel:
            lines.append("  Fresnel: " + ", ".join(f"{k} {v}" for k, v in self.fresnel.items()))
        units = self.layout.units()
        se = np.sqrt(np.abs(np.diag(self.covariance)))
        lines.append("  parameters (natural units, ± 1 standard error):")
        for lab, v, s in zip(self.labels, self.theta, se, strict=True):
            base = lab.split("[")[0]
            rel = f"({100 * s / abs(v):.2g} %)" if v != 0 and np.isfinite(s) else ""
            unit = units.get(base, "")
            lines.append(f"    {lab:<22s} = {v:<14.8g} ± {s:<10.3g} {rel:<10s} {unit}")
        for name in self.fixed:
            lines.append(f"    {name:<22s} = {self.params[name]!s:<14.8s} (fixed)")
        corr = self.correlation
        strong = [(self.labels[i], self.labels[j], corr[i, j])
                  for i in range(corr.shape[0]) for j in range(i + 1, corr.shape[0])
                  if np.isfinite(corr[i, j]) and abs(corr[i, j]) > 0.9]
        if strong:
            lines.append("  strong correlations (|r| > 0.9): " + ", ".join(
                f"{a}/{b} {c:+.3f}" for a, b, c in strong[:8]))
        m = self.metrics
        lines.append(f"  rmse {m['rmse']:.4g} sr^-1, relative error mean {m['rel_error_mean']:.3g} "
                     f"median {m['rel_error_median']:.3g}, max |error| {m['max_abs_error']:.3g}")
        lines.append(f"  rms log {m['rms_log']:.3g}, rms cbrt {m['rms_cbrt']:.3g}, "
                     f"rmse cosine {m['rmse_cosine']:.3g}"
                     + (f", chi2/value {m['chi2_per_value']:.4g}" if "chi2" in m else ""))
        lines.append(f"  AIC {self.aic:.6g}, BIC {self.bic:.6g}")
        if self.verdict:
            lines.append(f"  renders vs the data: {verdict_text(self.verdict)}")
        lines.append(f"  fit {self.fit_seconds:.3f} s, {self.n_evaluations} model evaluations "
                     f"({self.nfev} residual, {self.njev} Jacobian); eval "
                     f"{self.eval_ns_per_sample:.1f} ns/sample "
                     f"({self.eval_ns_per_value:.2f} ns/value)")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"<FitResult {self.model_name} loss={self.loss} rmse={self.rmse:.3g} "
                f"converged={self.converged}>")

    # ------------------------------------------------------------- storage
    def default_path(self) -> Path:
        """``<data stem>.fit.h5`` beside the data file, for a fit made in this process.

        A result read back from a file (:func:`load_result`) has no default: the data
        path stored in that file is a record of where its data came from, and a file
        handed over by someone else must not decide where this process writes.

        Raises
        ------
        BRDFValueError
            The data did not come from a file, or the result was read from a file.
        """
        if self.loaded_from is not None:
            raise BRDFValueError(
                f"this fit was read from {str(self.loaded_from)[:80]!r}; the data path "
                "stored in it is a record, not a place to write: give save() a path"
            )
        if self.data_path is None:
            raise BRDFValueError(
                "this fit's data did not come from a file; give save() a path"
            )
        p = Path(self.data_path)
        return p.with_name(p.stem + ".fit.h5")

    def save(self, path: str | Path | None = None, name: str | None = None) -> Path:
        """Store the result in HDF5 (group ``/fits/<name>``), atomically.

        Parameters
        ----------
        path : str or Path, optional
            Target file; default :meth:`default_path` (beside the data; required for a
            result read from a file).
        name : str, optional
            Group name; default the model type.

        Returns
        -------
        Path
            The file written.
        """

        from .. import __version__

        path = Path(path) if path is not None else self.default_path()
        name = name or self.model_name
        if "/" in name or not name:
            raise BRDFValueError(
                f"name must be a non-empty HDF5 group name without '/'; got {name!r}"
            )
        # one writer at a time (a lock), each changing a copy (atomic): no fit is lost
        with file_lock(path), _hdf5.atomic_h5(path, "fit", update=True) as f:
            fits = f.require_group("fits")
            if name in fits:
                del fits[name]
            g = fits.create_group(name)
            d = self.to_dict()
            g.attrs.update(
                json=json.dumps(d), model=json.dumps(d["model_dict"]), loss=self.loss,
                converged=self.converged, message=self.message,
                fit_seconds=self.fit_seconds, eval_ns_per_sample=self.eval_ns_per_sample,
                toolkit_version=__version__,
                created=_dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat(),
            )
            units = self.layout.units()
            t = _hdf5.create_dataset(g, "theta", data=self.theta)
            t.attrs["labels"] = json.dumps(self.labels)
            t.attrs["units"] = json.dumps(
                [units.get(lab.split("[")[0], "") for lab in self.labels])
            _hdf5.create_dataset(g, "stderr",
                                 data=np.sqrt(np.abs(np.diag(self.covariance))))
            _hdf5.create_dataset(g, "covariance", data=self.covariance)
            _hdf5.create_dataset(g, "correlation", data=self.correlation)
            if self.wavelengths is not None and not self.channels:
                _hdf5.create_dataset(g, "wavelengths",
                                     data=self.wavelengths).attrs["units"] = "nm"
        return path


def fit_names(path: str | Path) -> list[str]:
    """The names of the fits a fit-results file holds (the groups of ``/fits``), sorted.

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError
    """
    import h5py

    label = repr(str(path))
    with _hdf5.open_untrusted(Path(path), "fit") as f:
        fits = f.get("fits")
        if fits is not None and not isinstance(fits, h5py.Group):
            raise BRDFFormatError(f"file {label}: /fits is a dataset; expected a group")
        return sorted(fits) if fits is not None else []


def chosen_fit(path: str | Path) -> str | None:
    """The fit the ``fits`` group's ``chosen`` attribute names (``brdf fit --model auto``),
    or None when it names none of the file's fits."""
    import h5py

    with _hdf5.open_untrusted(Path(path), "fit") as f:
        fits = f.get("fits")
        if not isinstance(fits, h5py.Group):
            return None
        chosen = fits.attrs.get("chosen")
        return chosen if isinstance(chosen, str) and chosen in fits else None


def load_result(path: str | Path, name: str | None = None):
    """Read a stored fit back as the :class:`FitResult` that was saved.

    Parameters
    ----------
    path : str or Path
        A file written by :meth:`FitResult.save`.
    name : str, optional
        The group; default the only one, or the one the ``fits`` group's ``chosen``
        attribute names (``brdf fit --model auto``); an error when there are several
        and none is chosen.

    Returns
    -------
    FitResult or brdf.fit.tabulated.TabulatedFit
        Equal to the saved result in every stored field (parameters, covariance,
        metrics, timings, options); ``to_dict()`` gives back the saved dict.

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError, BRDFKeyError
    """
    path = Path(path)
    label = repr(str(path))
    with _hdf5.open_untrusted(path, "fit") as f:
        import h5py

        fits = f.get("fits")
        if fits is not None and not isinstance(fits, h5py.Group):
            raise BRDFFormatError(f"file {label}: /fits is a dataset; expected a group")
        names = sorted(fits) if fits is not None else []
        chosen = fits.attrs.get("chosen") if fits is not None else None
        if name is None and isinstance(chosen, str) and chosen in names:
            name = chosen  # the fit `brdf fit --model auto` chose (brdf.verdict.ladder)
        if name is None:
            if len(names) != 1:
                raise BRDFKeyError(f"{str(path)!r} holds fits {names}; choose one (name=..., "
                                   "or FILE#NAME on the command line)")
            name = names[0]
        if name not in names:
            raise BRDFKeyError(f"{str(path)!r} has no fit {name!r}; it holds {names}")
        g = fits[name]
        if not isinstance(g, h5py.Group):
            raise BRDFFormatError(f"file {label}: /fits/{name} is a dataset; expected a group")
        if "kind" in g.attrs:  # a tabulated model (brdf.fit.tabulated): its own tables
            from .tabulated import load_tabulated

            return load_tabulated(g, label)
        c = check(g, FIT_GROUP, label)
        d = c.attrs["json"]
        theta, cov, corr = (np.asarray(c.arrays[k], dtype=float)
                            for k in ("theta", "covariance", "correlation"))
        wl = c.arrays.get("wavelengths")
    return rebuild(d, theta, cov, corr, wl, path, f"file {label}: fit {name!r}")


def rebuild(d: dict, theta, cov, corr, wl, path: Path, what: str) -> FitResult:
    """:class:`FitResult` from a stored dict (checked against :data:`FIT_DICT`) and arrays.

    Anything the schema cannot say (a model dict the toolkit does not know, a layout
    whose size differs from ``theta``) is one :class:`BRDFFormatError` starting with
    ``what`` (e.g. ``"file 'f.h5': fit 'ggx'"``).
    """
    try:
        res = _from_dict(d, theta, cov, corr, wl, path)
    except BRDFFormatError:
        raise
    except (KeyError, ValueError, TypeError, AttributeError, IndexError) as exc:
        msg = str(exc).splitlines()[0][:80] if str(exc) else ""
        raise BRDFFormatError(f"{what} cannot be rebuilt ({type(exc).__name__}: {msg})") \
            from None
    n = len(res.layout.labels)
    if n != theta.size:
        raise BRDFFormatError(f"{what}: its model has {n} free parameters but theta holds "
                              f"{theta.size} values; expected as many")
    return res


def _from_dict(d: dict, theta, cov, corr, wl, path: Path) -> FitResult:
    """Rebuild the result object from its stored dict and arrays."""
    from ..materials import parse_model
    from .layout import Layout

    channels = tuple(d.get("channels") or ())
    if channels:
        from ..materials.rgb import CHANNEL_WAVELENGTHS

        wl = np.asarray(CHANNEL_WAVELENGTHS, dtype=float)
    model = parse_model(d["model_dict"])
    opts = d.get("options") or {}
    params = d.get("params") or {}
    fixed = {k: params[k] for k in d.get("fixed") or () if k in params}
    layout = Layout(model, wl, fixed=fixed, spectral=opts.get("spectral", "per_band"),
                    band_labels=channels)
    nan = float("nan")

    def num(v):
        return nan if v is None else v

    metrics = {k: num(v) for k, v in (d.get("metrics") or {}).items()}
    info = {"aic": num(d.get("aic")), "bic": num(d.get("bic")),
            "log_likelihood": num(d.get("log_likelihood"))}
    data = d.get("data") or {}
    return FitResult(
        model=model, layout=layout, theta=theta, covariance=cov, correlation=corr,
        loss=d["loss"], metrics=metrics, information=info, n_values=int(d["n_values"]),
        n_samples=int(d["n_samples"]), wavelengths=wl,
        fit_seconds=num(d.get("fit_seconds")),
        eval_seconds=num(d.get("eval_ns_per_sample")) * 1e-9,
        n_evaluations=int(d.get("n_evaluations") or 0), nfev=int(d.get("nfev") or 0),
        njev=int(d.get("njev") or 0), converged=bool(d.get("converged")),
        status=d.get("status"), message=str(d.get("message", "")),
        rank=int(d.get("jacobian_rank") or 0), init=d.get("init") or {},
        absolute_sigma=bool(d.get("absolute_sigma", True)), at_bounds=d.get("at_bounds") or [],
        data_path=Path(data["path"]) if data.get("path") else None,
        data_provenance={"source": data.get("source")} if data.get("source") else {},
        options=d.get("options") or {}, channels=channels,
        colour_space=d.get("colour_space"),
        fit_status=str(d.get("fit_status") or ("converged" if d.get("converged")
                                               else "not converged")),
        diagnosis=d.get("diagnosis") or {},
        loaded_from=path,
        verdict=d.get("verdict") or {},
    )


FitResult.load = staticmethod(load_result)  # FitResult.load(path, name=None)


def verdict_text(v: dict | None) -> str:
    """``dE00 D65 1.2/3.4, FL11 1.3/3.9`` (median/p95), or why there is none."""
    if not v:
        return "no colour verdict"
    if not v.get("available"):
        return f"no colour verdict ({v.get('reason')})"
    return "dE00 " + ", ".join(f"{n} {s['median']:.2f}/{s['p95']:.2f}"
                               for n, s in v["lights"].items()) + " (median/p95)"
