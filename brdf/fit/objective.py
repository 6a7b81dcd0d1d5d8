"""The fit objective: model values, loss residuals and their Jacobian.

The Jacobian is taken in the free (unconstrained) variables ``u``.  When every lobe
of the model has analytic derivatives (:mod:`brdf.models.derivatives`) it is
``dr/df * df/dtheta * dtheta/du`` from one evaluation of the value and its
derivatives (:meth:`Objective.analytic_jacobian`); otherwise it is taken by
grouped finite differences.  A column
group is one shared parameter, or *all bands* of one per-band parameter at once:
the models evaluate each wavelength independently, so perturbing every band of
``albedo`` in one evaluation gives every per-band column (each band's residuals
only see their own column).  A spectral fit with 31 per-band albedos therefore
costs one evaluation per parameter *name*, not per column.
"""

from __future__ import annotations

import time

import numpy as np

from .._checks import describe
from ..errors import BRDFValueError
from ..models.derivatives import supports, value_and_derivatives
from .data import FitData
from .layout import Layout, with_values
from .losses import relative_floor, residual_function

__all__ = ["Objective"]

_EPS = np.finfo(float).eps


class Objective:
    """Residuals and Jacobian of one (layout, data, loss).

    Attributes
    ----------
    n_evals : int
        Model evaluations over the whole dataset so far (fit, Jacobians, init).
    """

    def __init__(self, layout: Layout, data: FitData, loss: str):
        self.layout = layout
        self.data = data
        self.loss = loss
        self._rf = residual_function(loss, data)
        self.n_evals = 0
        self.eval_seconds = 0.0
        if data.wavelengths is not None:
            bands = np.broadcast_to(np.arange(data.wavelengths.size), data.values.shape)
            self._band_of_residual = bands[data.mask]
        else:
            self._band_of_residual = np.zeros(int(data.mask.sum()), dtype=np.int64)
        self._band_of_column = layout.band_of_column
        n_bands = 1 if data.wavelengths is None else int(data.wavelengths.size)
        self._rows_of_band = [np.flatnonzero(self._band_of_residual == b) for b in range(n_bands)]
        self._groups = []  # (columns, is_per_band)
        #: return the Jacobian as a scipy.sparse matrix (set by the fitter for large
        #: per-band problems; scipy's trf then uses its LSMR trust-region solver)
        self.use_sparse = False
        #: analytic Jacobian (every lobe has derivatives and the loss is differentiable);
        #: the fitter may turn it off (``jac="2-point"``)
        self.analytic_available = supports(layout.model)
        self.use_analytic = self.analytic_available
        self._drdf = residual_derivative(loss, data)
        self._rows = np.arange(self._band_of_residual.size)
        #: the instrument's forward model (:class:`brdf.fit.forward.InstrumentForward`):
        #: the model is averaged over the apertures as the instrument measured it
        self.forward = None
        for e in layout.entries:
            cols = np.arange(e.start, e.start + e.size)
            if e.name in layout.band_names:
                self._groups.append((cols, True))
            else:
                self._groups.extend((np.array([c]), False) for c in cols)

    # ------------------------------------------------------------ values
    def model_values_at(self, values: dict) -> np.ndarray:
        """f_r of the model with ``values`` at the data's samples, shaped like ``data.values``."""
        model = with_values(self.layout.model, values)
        return self.eval_model(model, values)

    def eval_model(self, model, values=None) -> np.ndarray:
        d = self.data
        t0 = time.perf_counter()
        if self.forward is not None:  # per-band parameters are the band's: no band averaging
            f = self.forward.values(model, d.wavelengths, bands=not self.layout.band_names)
        else:
            f = np.asarray(model.eval(d.wi, d.wo, wavelength=d.wavelengths), dtype=float)
        self.eval_seconds += time.perf_counter() - t0
        self.n_evals += 1
        if f.shape != d.values.shape:
            if f.ndim == 1 and d.values.ndim == 2 and f.shape[0] == d.values.shape[0]:
                f = np.broadcast_to(f[:, None], d.values.shape)
            else:
                raise BRDFValueError(
                    f"model returned values of shape {f.shape}; the data have shape "
                    f"{d.values.shape} (model/dataset wavelength mismatch?)"
                )
        if not np.all(np.isfinite(f[d.mask])):
            raise BRDFValueError(
                "model returned NaN/Inf at parameters "
                f"{describe(values if values is not None else model.to_dict(), 200)}"
            )
        return f

    def values_and_derivatives_at(self, values: dict):
        """``(f, {name: df/dname})`` of the model with ``values`` (natural parameters),
        or ``None`` without analytic derivatives (:mod:`brdf.models.derivatives`)."""
        d = self.data
        model = with_values(self.layout.model, values)
        t0 = time.perf_counter()
        fwd = self.forward
        if fwd is None:
            got = value_and_derivatives(model, d.wi, d.wo, d.wavelengths)
        elif fwd.band_matrix is not None and d.wavelengths is not None \
                and not self.layout.band_names:
            got = None  # averaged over the instrument's bands too: differences
        else:  # the average over the apertures is linear: average f and its derivatives
            up = fwd.up
            got = value_and_derivatives(model, fwd.wi[up], fwd.wo[up], d.wavelengths)
            if got is not None:
                got = (fwd.average(got[0]), {k: fwd.average(v) for k, v in got[1].items()})
        self.eval_seconds += time.perf_counter() - t0
        if got is None or got[0].shape != d.values.shape:
            return None
        self.n_evals += 1
        if not np.all(np.isfinite(got[0][d.mask])):
            raise BRDFValueError(f"model returned NaN/Inf at parameters {describe(values, 200)}")
        return got

    def model_values(self, u: np.ndarray) -> np.ndarray:
        """f_r at the free vector ``u``."""
        return self.model_values_at(self.layout.values(u))

    def residuals(self, u: np.ndarray) -> np.ndarray:
        """Loss residuals (flat) at the free vector ``u``."""
        return self._rf(self.model_values(u))

    def residuals_of(self, f: np.ndarray) -> np.ndarray:
        """Loss residuals of given model values."""
        return self._rf(f)

    # ---------------------------------------------------------- jacobian
    def jacobian(self, u: np.ndarray, r0: np.ndarray | None = None, *, central: bool = False):
        """d r / d u, shape (M, P): analytic when :attr:`use_analytic`, else by grouped
        finite differences.

        Parameters
        ----------
        u : ndarray (P,)
            Free vector.
        r0 : ndarray, optional
            Residuals at ``u`` (saved an evaluation for forward differences).
        central : bool
            Central differences (step ``eps^(1/3)``, error O(h^2)) instead of forward
            (step ``sqrt(eps)``).
        """
        u = np.asarray(u, dtype=float)
        if self.use_analytic:
            jac = self.analytic_jacobian(u)
            if jac is not None:
                return jac
        if r0 is None and not central:
            r0 = self.residuals(u)
        step = (_EPS ** (1 / 3) if central else np.sqrt(_EPS)) * np.maximum(1.0, np.abs(u))
        m = self._band_of_residual.size
        sparse = self.use_sparse
        jac = None if sparse else np.zeros((m, u.size))
        parts = []  # (rows, cols, data) of the sparse form
        for cols, per_band in self._groups:
            h = step[cols]
            up = u.copy()
            up[cols] += h
            hp = up[cols] - u[cols]  # the step actually taken (exact in floating point)
            rp = self.residuals(up)
            if central:
                um = u.copy()
                um[cols] -= h
                hm = u[cols] - um[cols]
                diff = (rp - self.residuals(um))
                denom = hp + hm
            else:
                diff = rp - r0
                denom = hp
            if per_band:
                bands = self._band_of_column[cols]
                for c, b, dn in zip(cols, bands, denom, strict=True):
                    rows = self._rows_of_band[b]
                    if sparse:
                        parts.append((rows, np.full(rows.size, c), diff[rows] / dn))
                    else:
                        jac[rows, c] = diff[rows] / dn
            elif sparse:
                parts.append((np.arange(m), np.full(m, cols[0]), diff / denom[0]))
            else:
                jac[:, cols[0]] = diff / denom[0]
        if sparse:
            from scipy.sparse import csr_matrix

            rows, cols, data = (np.concatenate(x) for x in zip(*parts, strict=True))
            return csr_matrix((data, (rows, cols)), shape=(m, u.size))
        return jac

    def analytic_jacobian(self, u: np.ndarray):
        """d r / d u from the model's analytic derivatives, shape (M, P); ``None`` when
        the model has none or a derivative is not finite (the caller then differences).
        """
        layout, d = self.layout, self.data
        got = self.values_and_derivatives_at(layout.values(u))
        if got is None:
            return None
        f, deriv = got
        g = self._drdf(f)
        m = d.mask
        dth = layout.derivative(u)
        rows, bands = self._rows, self._band_of_residual
        n_rows = rows.size
        cols_all, data_all = [], []
        for e in layout.entries:
            col = (g * deriv[e.name])[m]
            if e.name in layout.band_names:
                cols = e.start + bands
                cols_all.append(cols)
                data_all.append(col * dth[cols])
            else:
                cols_all.append(np.full(n_rows, e.start))
                data_all.append(col * dth[e.start])
        data = np.concatenate(data_all)
        if not np.all(np.isfinite(data)):
            return None
        cols = np.concatenate(cols_all)
        all_rows = np.tile(rows, len(cols_all))
        if self.use_sparse:
            from scipy.sparse import csr_matrix

            return csr_matrix((data, (all_rows, cols)), shape=(n_rows, u.size))
        jac = np.zeros((n_rows, u.size))
        jac[all_rows, cols] = data
        return jac


def residual_derivative(loss: str, data: FitData):
    """``f -> dr/df`` (elementwise, shaped like ``data.values``) of a loss of
    :func:`brdf.fit.losses.residual_function`."""
    c = data.cos_i
    if loss == "wls":
        w = 1.0 / data.sigma
        return lambda f: w
    if loss == "l2":
        return lambda f: np.ones_like(f)
    if loss == "cosine":
        return lambda f: c
    if loss == "relative":
        w = 1.0 / np.maximum(np.abs(data.values), relative_floor(data))
        return lambda f: w
    if loss == "log":
        def dlog(f):
            x = f * c
            live = x > -1.0 + 1e-12  # the clamp of _log1p_safe
            return np.where(live, c / np.where(live, 1.0 + x, 1.0), 0.0)

        return dlog
    if loss == "cbrt":
        floor = relative_floor(data)  # d cbrt(x)/dx is infinite at 0: bounded at 1e-9 max|y|

        def dcbrt(f):
            x = np.maximum(np.abs(f * c), floor)
            return c / (3.0 * np.cbrt(x) ** 2)

        return dcbrt
    raise BRDFValueError(f"loss must be a known loss; got {loss!r}")
