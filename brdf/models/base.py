"""The :class:`Model` base class: one narrow interface for every analytic BRDF.

A model is a set of structural *options* (e.g. the Fresnel term of a microfacet
model) and *parameter values* validated against the :class:`~brdf.models.params.Param`
declarations.  Models are immutable: :meth:`Model.with_values` returns a new one.

Evaluation modes (all vectorised, no Python loop over samples):

- ``eval(wi, wo)``: grey parameters, result shape ``(N,)``;
- ``eval(wi, wo, wavelength)``: ``wavelength`` of shape ``(L,)``, result ``(N, L)``;
- ``eval_pointwise(wi, wo, wavelength)``: one wavelength per sample, shape ``(N,)``.

Values are f_r in sr^-1 **without** the cosine factor; 0 below the horizon.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from .._checks import as_float_array, check_nanometres, describe, did_you_mean
from ..errors import BRDFKeyError, BRDFTypeError, BRDFValueError
from ..geometry import above_horizon
from ._inputs import out_buffer, prepare, prepare_unchecked, wavelengths
from .params import Param, SampledSpectrum, resolve

__all__ = ["Model", "columns"]


def columns(w: np.ndarray, mode: str):
    """x, y, z columns of directions (N, 3), shaped (N, 1) in spectral mode so that
    they broadcast against (L,) parameter arrays, else (N,)."""
    if mode == "spectral":
        return w[:, 0:1], w[:, 1:2], w[:, 2:3]
    return w[:, 0], w[:, 1], w[:, 2]


class Model:
    """Base class of every analytic BRDF model.

    Subclasses set ``name`` and ``OPTIONS`` (``{option: (default, allowed values)}``),
    implement ``_declare(**options) -> tuple[Param, ...]`` and
    ``_evaluate(wi, wo, p, mode)`` (see :func:`columns`), and may override
    ``_lobe_scale`` (angular width of the narrowest lobe, radians) for the
    albedo quadrature.
    """

    name: ClassVar[str] = "model"
    #: True when ``_evaluate`` already returns 0 below the horizon (skips a pass)
    _ZERO_BELOW: ClassVar[bool] = False
    #: True where the spectral/grey _evaluate checks that wi, wo are unit vectors itself
    #: (and raises prepare's error), so eval need not make a pass over them first
    _KERNEL_CHECKS_UNIT: ClassVar[bool] = False
    OPTIONS: ClassVar[dict[str, tuple[Any, tuple]]] = {}
    #: the lobe kinds this model has (brdf.materials.LOBE_KINDS), read by the render plan
    LOBES: ClassVar[tuple[str, ...]] = ("glossy",)

    def __init__(self, **kwargs: Any) -> None:
        options = {}
        explicit = {k for k in self.OPTIONS if k in kwargs}
        for key, (default, allowed) in self.OPTIONS.items():
            value = kwargs.pop(key, default)
            try:
                ok = type(value) is type(default) and value in allowed
            except (TypeError, ValueError):  # e.g. an array
                ok = False
            if not ok:
                raise BRDFValueError(
                    f"{self.name}: option {key!r} must be one of {list(allowed)}; got {value!r}"
                )
            options[key] = value
        options = self._infer_options(options, kwargs, explicit)
        self._options = options
        self._params = tuple(self._declare(**options))
        known = {p.name for p in self._params}
        unknown = [k for k in kwargs if k not in known]
        if unknown:
            hint = did_you_mean(unknown[0], sorted(known | set(self.OPTIONS)), n=2)
            hint = f" ({hint})" if hint else ""
            raise BRDFKeyError(
                f"{self.name}: unknown parameter {unknown[0]!r}{hint}; its parameters are "
                f"{[p.name for p in self._params]} and options {list(self.OPTIONS)}"
            )
        self._values = {
            p.name: p.validate(kwargs.get(p.name, p.default), self._label(p.name))
            for p in self._params
        }

    # ----------------------------------------------------------------- hooks
    def _infer_options(self, options: dict, kwargs: dict, explicit: set) -> dict:
        return options

    def _declare(self, **options) -> tuple[Param, ...]:
        raise NotImplementedError

    def _evaluate(self, wi: np.ndarray, wo: np.ndarray, p: dict, mode: str, out=None):
        """f_r for (N, 3) directions; ``out`` is a hint the kernel may write into."""
        raise NotImplementedError

    def _lobe_scale(self) -> float:
        return 1.0

    def _anisotropy(self) -> float:
        """Narrow/wide width ratio of an anisotropic lobe (1 when isotropic)."""
        return 1.0

    def _label(self, pname: str) -> str:
        return f"{self.name}.{pname}"

    # ------------------------------------------------------------ properties
    @property
    def params(self) -> tuple[Param, ...]:
        """Ordered parameter declarations."""
        return self._params

    @property
    def values(self) -> dict[str, Any]:
        """Parameter values by name (floats, 1-D arrays, spectra or callables)."""
        return dict(self._values)

    @property
    def options(self) -> dict[str, Any]:
        """Structural options (not fitted), e.g. ``{"fresnel": "conductor"}``."""
        return dict(self._options)

    @property
    def traits(self):
        """The material flags (:class:`brdf.materials.Traits`): spectral or grey, lobes,
        isotropy.  An analytic model is defined at every wavelength and position."""
        from ..traits import Traits

        spectral = any(not isinstance(v, float) for v in self._values.values())
        return Traits(colour="spectral" if spectral else "grey",
                      isotropic=self._anisotropy() == 1.0, lobes=self._lobe_kinds())

    def _lobe_kinds(self) -> tuple[str, ...]:
        return tuple(self.LOBES)

    def __repr__(self) -> str:
        parts = [f"{k}={v!r}" for k, v in self._options.items()]
        for k, v in self._values.items():
            parts.append(f"{k}={describe(v, 30) if not isinstance(v, float) else repr(v)}")
        return f"{type(self).__name__}({', '.join(parts)})"

    # ------------------------------------------------------------ evaluation
    def _resolved(self, wl: np.ndarray | None, dtype) -> dict:
        p = {}
        for par in self._params:
            v = resolve(par, self._values[par.name], wl, self._label(par.name))
            p[par.name] = v if isinstance(v, float) else np.ascontiguousarray(v, dtype=dtype)
        return p

    def eval(self, wi, wo, wavelength=None, x=None, y=None, *, dtype=None,
             out=None) -> np.ndarray:
        """f_r(wi, wo) in sr^-1, without the cosine factor.

        Parameters
        ----------
        wi, wo : array_like, shape (..., 3)
            Unit vectors in the local frame (towards light / viewer); they broadcast.
        wavelength : array_like, shape (L,), optional
            Wavelengths in nm.  Required when a parameter is spectral.
        x, y : array_like, optional
            Texture coordinates (the material contract's arguments); an analytic model
            is spatially uniform and ignores them.
        dtype : float32 or float64, optional
            Computation precision (default float64, float32 when both wi and wo are
            float32 arrays).
        out : ndarray, optional
            C-contiguous array of the result's shape and dtype to write into (saves
            the allocation and first-touch page faults of a large result; the
            compiled microfacet kernels write into it directly).

        Returns
        -------
        ndarray, shape (...,) or (..., L)
            0 where wi or wo is at or below the horizon.

        Raises
        ------
        BRDFValueError
            Non-unit directions, a spectral parameter without ``wavelength``, or a
            parameter array whose length differs from ``wavelength``'s.

        Examples
        --------
        >>> from brdf.models import create
        >>> m = create("lambert", albedo=0.5)
        >>> float(m.eval([0, 0, 1.0], [0, 0, 1.0])[()]) * 3.141592653589793
        0.5
        """
        if self._KERNEL_CHECKS_UNIT and out is None:
            wi, wo, lead, dt, _ = prepare_unchecked(wi, wo, dtype)
        else:
            wi, wo, lead, dt = prepare(wi, wo, dtype)
        if wavelength is None:
            mode, wl = "grey", None
        else:
            mode, wl = "spectral", wavelengths(wavelength)
        p = self._resolved(wl, dt)
        shape = (wi.shape[0],) if wl is None else (wi.shape[0], wl.shape[0])
        buf = None if out is None else out_buffer(out, lead + shape[1:], shape, dt)
        res = self._finish(self._evaluate(wi, wo, p, mode, out=buf), wi, wo, shape, dt)
        if buf is None:
            return res.reshape(lead + shape[1:])
        if res is not buf:
            np.copyto(buf, res)
        return out

    def eval_pointwise(self, wi, wo, wavelength, *, grid=None, dtype=None) -> np.ndarray:
        """f_r at one wavelength per sample: ``wavelength`` has shape (N,), result (N,).

        Used by :meth:`tabulate` and by measurement code where each sample has its
        own wavelength.

        Parameters
        ----------
        wi, wo : array_like, shape (N, 3)
        wavelength : array_like, shape (N,)
            nm, one per direction pair.
        grid : array_like, shape (L,), optional
            The wavelengths that per-wavelength parameter arrays are given on (what
            ``wavelength`` is in :meth:`eval`); every sample wavelength must be one of
            them.  Needed only when a parameter is a plain array; sampled spectra and
            callables are evaluated at the sample wavelengths directly.

        Raises
        ------
        BRDFValueError
            A length mismatch, a sample wavelength not on ``grid``, or a parameter
            array without ``grid`` (unless the distinct sample wavelengths are exactly
            as many as its values).
        """
        wi, wo, lead, dt = prepare(wi, wo, dtype)
        wl = as_float_array(wavelength, "wavelength").reshape(-1)
        if wl.shape[0] != wi.shape[0]:
            raise BRDFValueError(
                f"eval_pointwise needs one wavelength per direction pair; got {wl.shape[0]} "
                f"wavelengths for {wi.shape[0]} pairs"
            )
        check_nanometres(wl, "wavelength")
        if grid is None:
            nodes, index = np.unique(wl, return_inverse=True)
        else:
            nodes = wavelengths(grid, "grid")
            order = np.argsort(nodes, kind="stable")
            pos = np.clip(np.searchsorted(nodes[order], wl), 0, nodes.size - 1)
            index = order[pos]
            off = np.abs(nodes[index] - wl) > 1e-9 * np.abs(wl)
            if np.any(off):
                raise BRDFValueError(
                    f"wavelength {wl[np.argmax(off)]!r} nm is not on grid {describe(nodes)}; "
                    "every sample wavelength must be a grid wavelength"
                )
        try:
            resolved = self._resolved(nodes, dt)
        except BRDFValueError as exc:
            if grid is not None:
                raise
            raise BRDFValueError(
                f"{exc}; with eval_pointwise pass grid= (the wavelengths the parameter "
                "arrays are given on)"
            ) from exc
        p = {k: (v if isinstance(v, float) else np.ascontiguousarray(v[index]))
             for k, v in resolved.items()}
        out = self._evaluate(wi, wo, p, "paired")
        return self._finish(out, wi, wo, (wi.shape[0],), dt).reshape(lead)

    def _finish(self, out, wi, wo, shape, dt) -> np.ndarray:
        if (self._ZERO_BELOW and isinstance(out, np.ndarray) and out.shape == shape
                and out.dtype == dt):
            return out
        above = above_horizon(wi[:, 2]) & above_horizon(wo[:, 2])
        if len(shape) == 2:
            above = above[:, None]
        out = np.broadcast_to(np.asarray(out, dtype=dt), shape)
        return np.where(above, out, dt.type(0))

    def albedo(self, wi, wavelength=None, *, n_theta: int = 12, n_phi: int = 8) -> np.ndarray:
        """Directional-hemispherical reflectance  a(wi) = ∫ f_r(wi, wo) cos θo dωo.

        Quadrature over the half vector h (dωo = 4 (wi·h) dωh).  For each azimuth
        φh the polar range of h whose mirror wo stays above the horizon is
        [0, θc(φh)] with tan 2θc = cosθi / -(sinθi cos(φh - φi)), so the integrand
        is smooth on the domain; θh uses composite Gauss-Legendre on panels that
        double in width from 1/8 of the model's narrowest lobe (so exponents up to
        1e6 and alpha down to 1e-4 are resolved) plus panels graded towards θc (the
        boundary layer where wo grazes the horizon) and edges at total internal
        reflection (dielectric eta < 1); φh uses Gauss-Legendre panels clustered
        around φi ± π/2, where θc turns fast at grazing incidence, and where total
        internal reflection enters.  Measured at θi = 89.9° against scipy's
        adaptive cubature over wo (tests/regression/test_energy.py): GGX alpha = 1
        6e-13, dielectric eta = 0.7 1.5e-5; ~1e-4 for lobes with a kink
        (exponent 1, Oren-Nayar).

        Parameters
        ----------
        wi : array_like, shape (..., 3)
            Incident unit vectors.
        wavelength : array_like, shape (L,), optional
        n_theta, n_phi : int
            Gauss-Legendre nodes per θh panel and per azimuth panel.

        Returns
        -------
        ndarray, shape (...,) or (..., L); 0 for wi at or below the horizon.
        """
        from .quadrature import directional_albedo

        return directional_albedo(self, wi, wavelength, n_theta, n_phi)

    # ------------------------------------------------------------- sampling
    def _sampling_lobes(self, v: dict) -> list | None:
        """The lobes to sample, ``[(estimate, sample, pdf), ...]``, or None (no sampling).

        ``v`` holds the parameter values as floats or (L,) arrays; ``estimate`` is a
        float >= 0 (the lobe's albedo estimate, the mixture weight),
        ``sample(wi, u) -> wo`` and ``pdf(wi, wo) -> (N,)`` work on (N, 3) float64
        directions and (N, 2) uniforms (see :mod:`brdf.models.sampling`).
        """
        return None

    @property
    def can_sample(self) -> bool:
        """True when :meth:`sample` and :meth:`pdf` are implemented for this material."""
        return type(self)._sampling_lobes is not Model._sampling_lobes

    def _mixture(self, wavelength) -> list:
        from .sampling_mixture import mixture

        return mixture(self, wavelength)

    def pdf(self, wi, wo, wavelength=None) -> np.ndarray:
        """Solid-angle density (sr^-1) with which :meth:`sample` draws wo given wi.

        Parameters
        ----------
        wi, wo : array_like, shape (..., 3)
            Unit vectors in the local frame; they broadcast.
        wavelength : array_like, shape (L,), optional
            nm; give the same as to :meth:`sample` (the lobe probabilities are
            estimated from the parameters at these wavelengths).

        Returns
        -------
        ndarray, shape (...,)
            0 where wi or wo is at or below the horizon.  Over the upper hemisphere it
            integrates to the fraction of valid (above-horizon) samples: 1 for diffuse
            lobes, less for a microfacet or power lobe at grazing incidence.

        Raises
        ------
        BRDFTypeError
            The material has no importance sampling (:attr:`can_sample` is False).
        """
        from .sampling_mixture import mixture_pdf

        lobes = self._mixture(wavelength)
        wi, wo, lead, _ = prepare(wi, wo, np.float64)
        return mixture_pdf(lobes, wi, wo).reshape(lead)

    def sample(self, wi, u, wavelength=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Importance-sample outgoing directions: ``(wo, pdf, weight)``.

        Parameters
        ----------
        wi : array_like, shape (..., 3)
            Incident unit vectors (towards the light) in the local frame.
        u : array_like, shape (..., 2)
            Uniform numbers in [0, 1); broadcast against wi's leading shape.  For a
            mixture of lobes ``u[..., 0]`` also chooses the lobe (it is rescaled
            inside the chosen lobe's interval, so stratification carries over).
        wavelength : array_like, shape (L,), optional
            nm, passed to :meth:`eval`; required when a parameter is spectral.

        Returns
        -------
        wo : ndarray, shape (..., 3)
            Unit vectors; may be below the horizon (an invalid sample).
        pdf : ndarray, shape (...,)
            :meth:`pdf` at (wi, wo), sr^-1; 0 for an invalid sample.
        weight : ndarray, shape (...,) or (..., L)
            f_r(wi, wo) cosθo / pdf, per band as :meth:`eval` returns; 0 where pdf is
            0.  Its mean is a Monte Carlo estimate of :meth:`albedo`.

        Raises
        ------
        BRDFTypeError
            The material has no importance sampling (:attr:`can_sample` is False).
        BRDFValueError
            u outside [0, 1), or of a shape that is not (..., 2).

        Examples
        --------
        >>> import numpy as np
        >>> from brdf.models import create
        >>> m = create("lambert", albedo=0.5) + create("ggx", alpha=0.2)
        >>> u = np.random.default_rng(1).random((1000, 2))
        >>> wo, pdf, w = m.sample([0.0, 0.6, 0.8], u)
        >>> wo.shape, pdf.shape, w.shape
        ((1000, 3), (1000,), (1000,))
        """
        from .sampling_mixture import sample_mixture

        lobes = self._mixture(wavelength)
        wi, u, lead = _sample_inputs(wi, u)
        wo, pdf = sample_mixture(lobes, wi, u)
        f = self.eval(wi, wo, wavelength)
        ok = pdf > 0
        scale = np.where(ok, np.maximum(wo[:, 2], 0.0) / np.where(ok, pdf, 1.0), 0.0)
        weight = f * (scale[:, None] if f.ndim == 2 else scale)
        return (wo.reshape(lead + (3,)), pdf.reshape(lead),
                weight.reshape(lead + f.shape[1:]))

    # -------------------------------------------------------- serialisation
    def to_dict(self) -> dict[str, Any]:
        """A JSON-able ``{"type": name, **options, **params}``; arrays become lists.

        Raises
        ------
        BRDFTypeError
            When a parameter is a callable (not serialisable).
        """
        d: dict[str, Any] = {"type": self.name, **self._options}
        for k, v in self._values.items():
            d[k] = _jsonable(v, self._label(k))
        return d

    def with_values(self, **values: Any) -> Model:
        """A new model with the same options and some parameter values replaced.

        Cheap (validation of the given values only); the fitting code may call it in
        its inner loop.  Unknown names raise :class:`BRDFKeyError`.
        """
        unknown = [k for k in values if k not in self._values]
        if unknown:
            raise BRDFKeyError(
                f"{self.name}: unknown parameter {unknown[0]!r}; its parameters are "
                f"{list(self._values)}"
            )
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new._values = dict(self._values)
        decl = {p.name: p for p in self._params}
        for k, v in values.items():
            new._values[k] = decl[k].validate(v, self._label(k))
        new._rebind()
        return new

    def _rebind(self) -> None:
        """Hook for compound models to push new values into their components."""

    # ------------------------------------------------------ flat parameters
    def vector_names(self) -> list[str]:
        """Names of the entries of :meth:`vector` (``"eta[3]"`` for spectral arrays)."""
        names = []
        for p in self._params:
            v = self._values[p.name]
            names += [p.name] if isinstance(v, float) else [
                f"{p.name}[{i}]" for i in range(len(_vectorisable(v, p.name)))]
        return names

    def vector(self) -> np.ndarray:
        """All parameter values as one flat float64 vector, in ``params`` order.

        A grey parameter gives one entry, a per-wavelength array its L entries.
        Sampled spectra and callables are not vectorisable (resolve them to arrays
        first).
        """
        parts = [np.atleast_1d(_vectorisable(self._values[p.name], p.name))
                 for p in self._params]
        return np.concatenate(parts) if parts else np.zeros(0)

    def vector_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) bounds matching :meth:`vector` entry by entry."""
        lo, hi = [], []
        for p in self._params:
            n = np.atleast_1d(_vectorisable(self._values[p.name], p.name)).size
            lo += [p.lower] * n
            hi += [p.upper] * n
        return np.array(lo), np.array(hi)

    def vector_log(self) -> np.ndarray:
        """Boolean mask of the :meth:`vector` entries naturally fitted in log space."""
        out = []
        for p in self._params:
            out += [p.log] * np.atleast_1d(_vectorisable(self._values[p.name], p.name)).size
        return np.array(out, dtype=bool)

    def from_vector(self, theta) -> Model:
        """A new model whose parameters are read from the flat vector ``theta``."""
        theta = as_float_array(theta, "theta").reshape(-1)
        sizes = [np.atleast_1d(_vectorisable(self._values[p.name], p.name)).size
                 for p in self._params]
        if theta.size != sum(sizes):
            raise BRDFValueError(
                f"theta must have {sum(sizes)} entries ({self.vector_names()}); "
                f"got {theta.size}"
            )
        vals, i = {}, 0
        for p, n in zip(self._params, sizes, strict=True):
            v = self._values[p.name]
            vals[p.name] = float(theta[i]) if isinstance(v, float) else theta[i:i + n]
            i += n
        return self.with_values(**vals)

    def eval_with(self, theta, wi, wo, wavelength=None, *, dtype=None) -> np.ndarray:
        """``self.from_vector(theta).eval(wi, wo, wavelength)``: the fitting entry point."""
        return self.from_vector(theta).eval(wi, wo, wavelength, dtype=dtype)

    # ------------------------------------------------------------- tabulate
    def tabulate(self, axes, **kwargs):
        """Sample the model on a grid of store axes: ``brdf.store.from_function``.

        Parameters
        ----------
        axes : sequence of brdf.store.Axis
            Any canonical store axes (angles in radians, wavelength in nm); a
            ``wavelength`` axis is required when a parameter is spectral.
        **kwargs
            Passed on to ``brdf.store.from_function`` (``dtype``, ``block_size``,
            ``progress``, ``symmetry``, ``provenance``).

        Returns
        -------
        brdf.store.Table
            quantity ``"brdf"``; provenance records ``{"model": to_dict()}`` when the
            model is serialisable.

        Examples
        --------
        >>> import numpy as np
        >>> from brdf.models import create
        >>> from brdf.store import Axis
        >>> th = np.linspace(0, 1.5, 4)
        >>> axes = [Axis("theta_i", th), Axis("theta_o", th),
        ...         Axis("phi_d", np.linspace(0, 2 * np.pi, 6, endpoint=False)),
        ...         Axis("wavelength", [450.0, 650.0])]
        >>> create("ggx", alpha=0.3, eta=[0.2, 1.1], k=[3.9, 2.6]).tabulate(axes).shape
        (4, 4, 6, 2)
        """
        from .. import store  # imported late: the store is a sibling package

        grid = next((a.values for a in axes if getattr(a, "name", None) == "wavelength"), None)

        def f(wi, wo, wavelength, x, y):
            if wavelength is None:
                return self.eval(wi, wo)
            return self.eval_pointwise(wi, wo, wavelength, grid=grid)

        prov = dict(kwargs.pop("provenance", None) or {})
        try:
            prov.setdefault("model", self.to_dict())
        except BRDFTypeError:  # a callable parameter: provenance names the class only
            pass
        prov.setdefault("source", f"brdf.models {type(self).__name__}.tabulate")
        return store.from_function(f, axes, provenance=prov, **kwargs)

    # ---------------------------------------------------------------- sums
    def __add__(self, other: Model) -> Model:
        from .compound import Sum

        if not isinstance(other, Model):
            return NotImplemented
        return Sum([self, other])


def _vectorisable(v, name):
    if isinstance(v, float | np.ndarray):
        return v
    raise BRDFTypeError(
        f"parameter {name!r} is a spectrum or callable; the flat vector API needs a float "
        "or a per-wavelength array"
    )


def _jsonable(v, label):
    if isinstance(v, float):
        return v
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, SampledSpectrum):
        return v.to_dict()
    raise BRDFTypeError(f"parameter {label!r} is a callable and cannot be serialised")


def _sample_inputs(wi, u):
    """(N, 3) float64 wi, (N, 2) u in [0, 1), and the broadcast lead shape."""
    from .._checks import as_directions

    wi = as_directions(wi, "wi")
    u = as_float_array(u, "u")
    if u.ndim < 1 or u.shape[-1] != 2:
        raise BRDFValueError(f"u must have shape (..., 2) (two uniform numbers per sample); "
                             f"got shape {u.shape}")
    bad = (u < 0.0) | (u >= 1.0)
    if np.any(bad):
        raise BRDFValueError(f"u must lie in [0, 1); got {u[bad].reshape(-1)[0]!r}")
    try:
        lead = np.broadcast_shapes(wi.shape[:-1], u.shape[:-1])
    except ValueError as exc:
        raise BRDFValueError(
            f"wi and u must broadcast together; got shapes {wi.shape} and {u.shape}"
        ) from exc
    wi = np.ascontiguousarray(np.broadcast_to(wi, lead + (3,)).reshape(-1, 3), np.float64)
    u = np.ascontiguousarray(np.broadcast_to(u, lead + (2,)).reshape(-1, 2))
    return wi, u, lead
