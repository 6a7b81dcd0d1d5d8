"""Fits of the tabulated models: the data-driven microfacet model and the bivariate table.

``brdf fit DATA --model datadriven -o fit.h5`` (or ``--model bivariate``) and
:func:`fit_tabulated` build them from

- a material (an RGL ``.bsdf``, a MERL ``.binary``, a store table, a fit result, any
  object of the material contract): evaluated where the model needs it, the
  retro-reflection f_r(ω, ω) at the NDF nodes (θ <= 89°) and a (θh, θd, φd) grid for the
  Fresnel and diffuse terms (:mod:`brdf.materials.datadriven`), or the (θh, θd, φd) grid of
  :func:`brdf.store.bivariate.bivariate_from_material`;
- scattered data (a measurement dataset, a dict, a path to one): the retro-reflection
  samples are the pairs with angle(wi, wo) <= ``retro_tol`` (default 8°: a goniometer's
  detector hides its source near wi = wo), placed at the polar angle of their half vector;
  pairs short of the exact retro-reflection are carried to it by the fitted model's ratio
  f(h, h) / f(wi, wo), and the model refitted (twice).

The result (:class:`TabulatedFit`) reports its metrics as a least-squares fit does
(:func:`brdf.fit.losses.metrics` on the data, or on 4000 random pairs of a material
source), saves into the fit file as group ``/fits/<name>`` with attribute ``kind``
(``"datadriven"`` or ``"bivariate"``) and the tables as datasets, and loads back from it
(:func:`brdf.fit.result.load_result`, so ``brdf.materials.load("fit.h5")`` opens it).
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from .. import _hdf5
from .._atomic import file_lock
from .._json import to_jsonable
from ..errors import BRDFFormatError, BRDFTypeError, BRDFValueError

__all__ = ["fit_tabulated", "TabulatedFit", "TABULATED_MODELS", "is_tabulated"]

#: the tabulated models and the options each accepts (spec ``name:key=value``)
TABULATED_MODELS = {  # options per model; brdf.models.registry.TABULATED names them
    "datadriven": ("n_theta_h", "n_theta_d", "shadowing", "diffuse", "loss", "retro_tol"),
    "bivariate": ("n_theta_h", "n_theta_d", "n_phi_d", "statistic"),
}
_THETA_MAX = np.radians(89.0)


def is_tabulated(spec: Any) -> bool:
    """True when ``spec`` (text or dict) names a tabulated model (``datadriven``, ``bivariate``)."""
    if isinstance(spec, dict):
        return spec.get("type") in TABULATED_MODELS
    if isinstance(spec, str):
        name = spec.strip().split(":", 1)[0].strip()
        return name in TABULATED_MODELS and "+" not in spec
    return False


def _spec(spec: Any) -> tuple[str, dict]:
    from ..materials.spec import model_dict

    d = model_dict(spec, "--model") if not isinstance(spec, dict) else dict(spec)
    name = d.pop("type")
    allowed = TABULATED_MODELS.get(name)
    if allowed is None:
        raise BRDFValueError(f"--model: {name!r} is not a tabulated model "
                             f"({', '.join(TABULATED_MODELS)})")
    bad = [k for k in d if k not in allowed]
    if bad:
        raise BRDFValueError(f"--model {name}: unknown option {bad[0]!r}; its options are "
                             f"{list(allowed)}")
    return name, d


def _as_material(data: Any):
    """The material ``data`` names, or None when it is scattered data (a dataset)."""
    from .. import io
    from ..materials import Traits, as_material

    if isinstance(data, (str, os.PathLike)):
        path = Path(str(data))
        if not path.exists():
            from ..errors import BRDFFileNotFoundError

            raise BRDFFileNotFoundError(f"data file {str(path)!r} does not exist")
        kind = io.detect_format(path)
        if kind in ("rgl", "merl", "store", "fit"):
            from ..materials import load

            return load(path, what="DATA"), path
        return None, path
    from ..store import Table

    if isinstance(data, Table) or (isinstance(getattr(data, "traits", None), Traits)
                                   and not hasattr(data, "wi")):
        return as_material(data, "DATA"), None
    return None, None


def _traits_of_data(fd):
    from ..traits import Traits

    lobes = ("diffuse", "glossy")
    if fd.channels:
        return Traits(colour="rgb", channels=tuple(fd.channels),
                      colour_space=fd.colour_space, lobes=lobes)
    if fd.wavelengths is not None:
        return Traits(colour="spectral", wavelengths=tuple(float(v) for v in fd.wavelengths),
                      lobes=lobes)
    return Traits(lobes=lobes)


def _native_traits(traits):
    """The traits of a fitted material with the source's colour (grey, bands or channels)."""
    from ..traits import Traits

    return Traits(colour=traits.colour, channels=traits.channels,
                  colour_space=traits.colour_space, wavelengths=traits.wavelengths,
                  lobes=("diffuse", "glossy"))


def _material_grid(material):
    """Retro-reflection at the NDF nodes and a (θh, θd, φd) grid of pairs, from a material."""
    from .. import geometry as geo
    from ..models.ndf_tabulated import default_nodes

    th = np.linspace(0.0, 1.0, 48) ** 2 * (0.5 * np.pi)
    td = np.linspace(0.0, _THETA_MAX, 32)
    pd = (np.arange(8) + 0.5) * np.pi / 8
    h, d, p = (a.ravel() for a in np.meshgrid(th, td, pd, indexing="ij"))
    wi, wo = geo.half_diff_to_directions(h, np.zeros(h.size), d, p)
    cmax = np.cos(_THETA_MAX)
    ok = (wi[:, 2] > cmax) & (wo[:, 2] > cmax)
    wi, wo = wi[ok], wo[ok]
    y = np.asarray(material.eval(wi, wo), dtype=float).reshape(wi.shape[0], -1)
    rt = np.clip(default_nodes(128), 1e-3, _THETA_MAX)
    rt = np.unique(rt)
    w = geo.spherical_to_direction(rt, np.zeros(rt.size))
    rv = np.asarray(material.eval(w, w), dtype=float).reshape(rt.size, -1)
    return wi, wo, y, rt, rv


def _retro_samples(fd, tol: float):
    """(θh, values, wi, wo) of the pairs of ``fd`` with angle(wi, wo) <= tol (radians)."""
    cosang = np.clip(np.sum(fd.wi * fd.wo, axis=1), -1.0, 1.0)
    ang = np.arctan2(np.linalg.norm(np.cross(fd.wi, fd.wo), axis=1), cosang)
    sel = (ang <= tol) & (fd.wi[:, 2] > 0) & (fd.wo[:, 2] > 0)
    h = fd.wi[sel] + fd.wo[sel]
    theta = np.arctan2(np.hypot(h[:, 0], h[:, 1]), h[:, 2])
    nb = 1 if fd.values.ndim == 1 else fd.values.shape[1]
    v = fd.values[sel].reshape(int(sel.sum()), nb)
    m = fd.mask[sel].reshape(v.shape)
    return theta, np.where(m, v, np.nan), fd.wi[sel], fd.wo[sel]


def _to_retro(fitted, wi, wo) -> np.ndarray:
    """f(h, h) / f(wi, wo) of the fitted model: carries a near-retro pair to the retro."""
    h = wi + wo
    h = h / np.linalg.norm(h, axis=1, keepdims=True)
    a = np.asarray(fitted.eval(h, h), float).reshape(h.shape[0], -1)
    b = np.asarray(fitted.eval(wi, wo), float).reshape(a.shape)
    ok = (a > 0) & (b > 0)
    return np.where(ok, a / np.where(ok, b, 1.0), 1.0)


def fit_tabulated(spec: Any, data: Any, *, n_samples: int = 4000,
                  nan_policy: str = "raise") -> TabulatedFit:
    """Fit a tabulated model (``"datadriven"``, ``"bivariate"``, with options) to ``data``.

    Parameters
    ----------
    spec : str or dict
        ``"datadriven"``, ``"datadriven:n_theta_h=64,shadowing=separable"``,
        ``"bivariate:statistic=mean"`` ... (:data:`TABULATED_MODELS` lists the options).
    data : path, material, Table, dataset or dict
        See the module docstring.
    n_samples : int
        Random pairs of a material source on which the metrics are measured.
    nan_policy : {"raise", "omit"}
        For scattered data (:func:`brdf.fit.as_fit_data`).

    Returns
    -------
    TabulatedFit

    Raises
    ------
    BRDFValueError
        Empty data, no retro-reflection samples (``datadriven`` on scattered data), an
        unknown option.
    """
    from ..io.resample import random_samples
    from .data import as_fit_data
    from .losses import metrics

    name, opts = _spec(spec)
    start = time.perf_counter()
    material, path = _as_material(data)
    info: dict = {}
    if material is not None:
        check = as_fit_data(random_samples(material, n_samples, seed=0))
        traits = _native_traits(material.traits)
        if name == "datadriven":
            from ..materials.datadriven import fit_datadriven_arrays

            wi, wo, y, rt, rv = _material_grid(material)
            opts.pop("retro_tol", None)
            fitted, info = fit_datadriven_arrays(wi, wo, y, rt, rv, traits=traits, **opts)
        else:
            from ..store.bivariate import bivariate_from_material, reduce_bivariate

            table = getattr(material, "table", None)
            if table is not None and not any(n in table.names for n in ("x", "y")):
                reduced, rep = reduce_bivariate(table, **opts)
                info["reduction"] = rep
            else:
                reduced = bivariate_from_material(material, **opts)
            fitted = _bivariate_material(reduced)
    else:
        fd = as_fit_data(data if path is None else path, nan_policy=nan_policy)
        check = fd
        traits = _traits_of_data(fd)
        if name == "datadriven":
            from ..materials.datadriven import fit_datadriven_arrays

            tol = float(opts.pop("retro_tol", np.radians(8.0)))
            rt, rv, wi_r, wo_r = _retro_samples(fd, tol)
            values = np.where(fd.mask, fd.values, np.nan).reshape(fd.n_samples, -1)
            if rt.size == 0:
                raise BRDFValueError(
                    f"data hold no retro-reflection sample (a pair with angle(wi, wo) <= "
                    f"{np.degrees(tol):.3g} deg) among {fd.n_samples}; the data-driven "
                    "microfacet model extracts its NDF from f_r(w, w): measure wi = wo "
                    "(e.g. brdf generate --plan grid with theta_o = theta_i, phi_o = 0), or "
                    "raise retro_tol")
            fitted, info = fit_datadriven_arrays(fd.wi, fd.wo, values, rt, rv,
                                                 traits=traits, **opts)
            if rt.size and np.max(np.sum((wi_r - wo_r) ** 2, axis=1)) > 1e-12:
                # a goniometer cannot measure wi = wo exactly (the detector hides the
                # source): near-retro pairs are carried to the retro-reflection at their
                # half vector by the fitted model's ratio, and the model refitted
                for _ in range(2):
                    fitted, info = fit_datadriven_arrays(
                        fd.wi, fd.wo, values, rt, rv * _to_retro(fitted, wi_r, wo_r),
                        traits=traits, **opts)
                info["retro_corrected"] = True
        else:
            from ..store.bivariate import bivariate_from_samples

            values = np.where(fd.mask, fd.values, np.nan)
            fitted = _bivariate_material(bivariate_from_samples(
                fd.wi, fd.wo, values, traits if traits.colour != "grey" else None, **opts))
    fit_seconds = time.perf_counter() - start
    f = np.asarray(fitted.eval(check.wi, check.wo), dtype=float).reshape(check.values.shape)
    t0 = time.perf_counter()
    fitted.eval(check.wi, check.wo)
    eval_s = (time.perf_counter() - t0) / max(check.n_samples, 1)
    return TabulatedFit(kind=name, material=fitted, options=opts, info=to_jsonable(info),
                        metrics=metrics(f, check), fit_seconds=fit_seconds,
                        eval_seconds=eval_s, n_samples=check.n_samples,
                        n_values=check.n_values, data_path=path)


def _bivariate_material(table):
    from ..materials.adapters import TableMaterial

    return TableMaterial(table, name="bivariate")


class TabulatedFit:
    """The result of :func:`fit_tabulated`: a material, its metrics, timings; save / load.

    Attributes
    ----------
    kind : {"datadriven", "bivariate"}
    material : DataDrivenMicrofacet or TableMaterial
    metrics : dict
        As :func:`brdf.fit.losses.metrics` (rmse sr^-1, relative errors, ...).
    fit_seconds, eval_seconds : float
        Wall time of the fit; time of one evaluation per direction pair (s).
    info : dict
        Power iterations, the diffuse choice, the reduction report (bivariate of a table).
    """

    converged = True
    fit_status = "converged"
    loss = "tabulated"
    fresnel: dict = {}
    channels: tuple = ()
    colour_space = None

    def __init__(self, *, kind, material, options, info, metrics, fit_seconds, eval_seconds,
                 n_samples, n_values, data_path=None) -> None:
        self.kind = kind
        self.material = material
        self.options = dict(options)
        self.info = dict(info)
        self.metrics = dict(metrics)
        self.fit_seconds = float(fit_seconds)
        self.eval_seconds = float(eval_seconds)
        self.n_samples = int(n_samples)
        self.n_values = int(n_values)
        self.data_path = Path(data_path) if data_path else None
        #: dE00 of renders of the fit vs the measured material (brdf.verdict.colour.verdict)
        self.verdict: dict = {}
        t = material.traits
        self.channels = tuple(t.channels)
        self.colour_space = t.colour_space
        #: the bands (nm) of a spectral fit, else None (as FitResult.wavelengths)
        self.wavelengths = np.asarray(t.wavelengths, float) if t.is_spectral else None
        self.message = (f"{kind} table: {self.size_bytes} bytes"
                        + (f"; reduction max rel. error {info['reduction']['max_rel_error']:.3g}"
                           if "reduction" in info else ""))

    # the fields every fit result answers (brdf fit's summary and JSON)
    model_name = property(lambda self: self.kind)
    traits = property(lambda self: self.material.traits)
    rmse = property(lambda self: float(self.metrics["rmse"]))
    eval_ns_per_sample = property(lambda self: 1e9 * self.eval_seconds)
    bic = property(lambda self: float("nan"))
    aic = property(lambda self: float("nan"))

    def eval(self, wi, wo, wavelength=None, x=None, y=None):
        return self.material.eval(wi, wo, wavelength, x, y)

    @property
    def model(self):
        """A tabulated fit has tables, no analytic model: one clear error for those who ask."""
        raise BRDFTypeError(
            f"the {self.kind} fit is a tabulated material (tables, no parameters): it renders, "
            "plots and exports, but cannot seed a parametric fit or `brdf sample`; fit an "
            "analytic model (e.g. --model lambert+ggx) for that")

    def arrays(self) -> dict:
        """The tables that define the material (what the fit file stores)."""
        if self.kind == "datadriven":
            return self.material.to_arrays()
        t = self.material.table
        out = {f"axis_{a.name}": np.asarray(a.values, float) for a in t.axes}
        out["values"] = np.asarray(t.values, float)
        return out

    @property
    def size_bytes(self) -> int:
        return int(sum(np.asarray(v).nbytes for v in self.arrays().values()))

    def to_dict(self) -> dict:
        t = self.material.traits
        return to_jsonable({
            "model": self.kind, "kind": self.kind, "model_dict": {"type": self.kind,
                                                                  **self.options},
            "params": {}, "stderr": {}, "fixed": [], "metrics": self.metrics,
            "rmse": self.metrics.get("rmse"), "rel_error": self.metrics.get("rel_error_mean"),
            "aic": None, "bic": None, "n_params": 0, "n_evaluations": 0,
            "size_bytes": self.size_bytes, "loss": self.loss, "fresnel": {},
            "channels": list(t.channels), "colour_space": t.colour_space,
            "wavelengths": list(t.wavelengths) or None, "traits": t.to_dict(),
            "fit_seconds": self.fit_seconds, "eval_ns_per_sample": self.eval_ns_per_sample,
            "converged": True, "fit_status": "converged", "message": self.message,
            "info": self.info, "options": self.options, "n_samples": self.n_samples,
            "n_values": self.n_values,
            "shadowing": getattr(self.material, "shadowing", None),
            "data": {"path": self.data_path}, "verdict": self.verdict,
        })

    def report(self) -> str:
        m = self.metrics
        return (f"Fit of {self.kind} (tabulated, {self.size_bytes} bytes): {self.message}\n"
                f"  rmse {m['rmse']:.4g} sr^-1, relative error mean {m['rel_error_mean']:.3g} "
                f"median {m['rel_error_median']:.3g}, rms log {m['rms_log']:.3g}\n"
                f"  fit {self.fit_seconds:.3f} s; eval {self.eval_ns_per_sample:.1f} ns/sample")

    def __repr__(self) -> str:
        return f"<TabulatedFit {self.kind} rmse={self.rmse:.3g}>"

    def save(self, path, name: str | None = None) -> Path:
        """Store in the fit file as ``/fits/<name>`` (attrs ``kind``, ``json``), atomically."""
        from .. import __version__

        path = Path(path)
        name = name or self.kind
        if "/" in name or not name:
            raise BRDFValueError(f"name must be a non-empty HDF5 group name without '/'; "
                                 f"got {name!r}")
        with file_lock(path), _hdf5.atomic_h5(path, "fit", update=True) as f:
            fits = f.require_group("fits")
            if name in fits:
                del fits[name]
            g = fits.create_group(name)
            g.attrs.update(kind=self.kind, json=json.dumps(self.to_dict()),
                           toolkit_version=__version__)
            for key, v in self.arrays().items():
                _hdf5.create_dataset(g, key, data=v)
        return path


def load_tabulated(g, label: str) -> TabulatedFit:
    """Rebuild a :class:`TabulatedFit` from its fit-file group (``kind`` attribute set)."""
    from ..traits import Traits

    try:
        d = json.loads(g.attrs["json"])
        kind = str(g.attrs["kind"])
        arrays = {k: np.asarray(_hdf5.read(g[k], label)) for k in g}
        td = dict(d["traits"])
        traits = Traits(colour=td["colour"], channels=tuple(td.get("channels") or ()),
                        colour_space=td.get("colour_space"),
                        wavelengths=tuple(td.get("wavelengths") or ()),
                        lobes=tuple(td.get("lobes") or ("diffuse", "glossy")))
        if kind == "datadriven":
            from ..materials.datadriven import DataDrivenMicrofacet

            material = DataDrivenMicrofacet.from_arrays(arrays, shadowing=d["shadowing"],
                                                        traits=traits)
        elif kind == "bivariate":
            from ..store import Table
            from ..store.bivariate import bivariate_axes

            ax = bivariate_axes(arrays["axis_theta_h"].size, arrays["axis_theta_d"].size)
            if traits.is_rgb:
                from ..store import Axis

                ax.append(Axis("channel", units=traits.colour_space, labels=traits.channels))
            elif traits.is_spectral:
                from ..store import Axis

                ax.append(Axis("wavelength", arrays["axis_wavelength"]))
            material = _bivariate_material(Table(ax, arrays["values"], "brdf"))
        else:
            raise BRDFFormatError(f"file {label}: unknown tabulated fit kind {kind!r}")
    except BRDFFormatError:
        raise
    except (KeyError, ValueError, TypeError) as exc:
        raise BRDFFormatError(f"file {label}: tabulated fit is incomplete or corrupt "
                              f"({type(exc).__name__}: {str(exc)[:80]})") from None
    nan = float("nan")
    r = TabulatedFit(kind=kind, material=material, options=d.get("options") or {},
                        info=d.get("info") or {},
                        metrics={k: (nan if v is None else v)
                                 for k, v in (d.get("metrics") or {}).items()},
                        fit_seconds=d.get("fit_seconds") or nan,
                        eval_seconds=(d.get("eval_ns_per_sample") or nan) * 1e-9,
                        n_samples=d.get("n_samples") or 0, n_values=d.get("n_values") or 0,
                        data_path=(d.get("data") or {}).get("path"))
    r.verdict = d.get("verdict") or {}
    return r
