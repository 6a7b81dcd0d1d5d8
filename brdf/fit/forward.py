"""The instrument in the forward model: a model averaged as the goniometer measured it.

A synthetic goniometer dataset records its instrument in its provenance
(:meth:`brdf.measure.instrument.Instrument.to_dict`).  Its reading of a sample is
the model averaged over the source and detector cones around the nominal arm
directions, weighted by the cone rule and ``cos θi cos θo / (cos θi0 cos θo0)``
(the measurement equation of :mod:`brdf.measure.instrument`).  The posterior of
an ideal-point model fitted to such data is biased by the apertures (the
specular peak is blurred); :class:`InstrumentForward` removes that bias by
averaging the model over the same points.

What is averaged
    apertures (the deterministic cone rule, or with ``aperture_random`` a seeded
    random rule of the same size, equal in expectation); the instrument's bands
    where the model varies with wavelength on its own (band matrix at the
    instrument's nodes).  Per-band model parameters are the band's value and are
    not averaged again.
What is not
    the random arm jitter (its effect is in each sample's sigma) and systematic
    offsets or sample tilt, which a calibration would have to find.

Cost: ``points_per_sample`` model evaluations per sample: 64 for the default
STARR-like 8 x 8 cones with ``rule="full"`` (the simulator's own tensor rule), 17
with ``rule="separable"``: ``Σ_j w_j f(wi_j, wo) + Σ_k w_k f(wi, wo_k) - f(wi, wo)``
(cosine ratios included), which equals the tensor rule up to the cross terms of
fourth order in the cone half-angles (the mixed second-order term vanishes on the
symmetric rings).  :func:`brdf.fit.sample` uses the separable rule when it agrees
with the full one to 1 % of every sample's sigma at the least-squares model (it
reports the largest deviation) and the full rule otherwise.

Least squares can use the same forward model: :func:`instrument_values` evaluates
any model at a dataset's samples as its instrument measured them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BRDFValueError

__all__ = ["InstrumentForward", "from_data", "instrument_values"]


@dataclass
class InstrumentForward:
    """Aperture points of every sample and their weights.

    Attributes
    ----------
    wi, wo : ndarray (P, 3)
        Incident / outgoing direction of every aperture point (sample frame).
    weight : ndarray (P,)
        Cone weight x ``cos θi cos θo / (cos θi0 cos θo0)``; 0 below the horizon.
    seg : ndarray (N + 1,)
        Points of sample ``i`` are ``seg[i]:seg[i + 1]``.
    nodes, band_matrix : ndarray or None
        The instrument's spectral nodes (nm) and band matrix (nodes, bands).
    """

    wi: np.ndarray
    wo: np.ndarray
    weight: np.ndarray
    seg: np.ndarray
    nodes: np.ndarray | None = None
    band_matrix: np.ndarray | None = None
    description: str = ""

    @property
    def n_samples(self) -> int:
        return int(self.seg.size - 1)

    @property
    def points_per_sample(self) -> float:
        return float(self.wi.shape[0] / max(self.n_samples, 1))

    def subset(self, idx: np.ndarray) -> InstrumentForward:
        """The points of samples ``idx`` (in that order)."""
        idx = np.asarray(idx)
        counts = np.diff(self.seg)[idx]
        take = np.concatenate([np.arange(self.seg[i], self.seg[i + 1]) for i in idx]) \
            if idx.size else np.zeros(0, int)
        seg = np.concatenate([[0], np.cumsum(counts)])
        return InstrumentForward(self.wi[take], self.wo[take], self.weight[take], seg,
                                 self.nodes, self.band_matrix, self.description)

    @property
    def up(self) -> np.ndarray:
        """The points above the horizon (weight != 0): where a model is evaluated."""
        return self.weight != 0

    def average(self, f_up: np.ndarray) -> np.ndarray:
        """Per-sample weighted sums of values at the :attr:`up` points: (N, ...)."""
        f_up = np.asarray(f_up, float)
        full = np.zeros((self.wi.shape[0],) + f_up.shape[1:])
        full[self.up] = f_up
        acc = np.add.reduceat(full * self.weight[(slice(None),) + (None,) * (f_up.ndim - 1)],
                              self.seg[:-1], axis=0)
        acc[np.diff(self.seg) == 0] = 0.0
        return acc

    def values(self, model, wavelengths=None, *, bands: bool = True) -> np.ndarray:
        """The model as measured: (N,) broadband or (N, L) at ``wavelengths``."""
        use_bands = bands and self.band_matrix is not None and wavelengths is not None
        wl = self.nodes if use_bands else wavelengths
        up = self.up
        acc = self.average(model.eval(self.wi[up], self.wo[up], wavelength=wl))
        if use_bands and acc.ndim == 2:
            acc = acc @ self.band_matrix
        return acc


def _instrument_of(record: dict):
    from ..measure.instrument import Instrument

    keys = ("source_half_angle", "detector_half_angle", "aperture_rings", "aperture_azimuths",
            "aperture_random", "band_shape")
    kw = {k: record[k] for k in keys if k in record}
    bands = record.get("bands")
    if bands:
        kw.update(wavelengths=np.asarray(bands["centres_nm"], float),
                  fwhm=np.asarray(bands["fwhm_nm"], float), band_shape=bands.get("shape",
                                                                                  "triangular"),
                  spectral_step=bands.get("node_step_nm"))
    else:
        kw["wavelengths"] = None
    light = record.get("light")
    if isinstance(light, str):
        kw["light"] = light
    return Instrument(**kw, arm_jitter=0.0, sample_jitter=0.0)


def from_data(fd, instrument=None, rule: str = "full") -> InstrumentForward | None:
    """The forward model of a dataset's declared instrument (None when it declares none).

    Parameters
    ----------
    fd : FitData
        Its ``provenance["instrument"]`` (as written by :func:`brdf.measure.simulate`)
        is read unless ``instrument`` is given.
    instrument : Instrument, optional
        Use this instrument instead of the declared one.
    rule : {"full", "separable"}
        The aperture quadrature (module docstring).
    """
    if rule not in ("full", "separable"):
        raise BRDFValueError(f"rule must be 'full' or 'separable'; got {rule!r}")
    if instrument is None:
        record = (getattr(fd, "provenance", None) or {}).get("instrument")
        if not isinstance(record, dict):
            return None
        try:
            instrument = _instrument_of(record)
        except (TypeError, ValueError, KeyError) as exc:
            raise BRDFValueError(f"the dataset's instrument record cannot be read: {exc}; "
                                 "pass instrument=False to ignore it") from exc
    j, k = instrument.cone_sizes()
    wi0, wo0 = np.asarray(fd.wi, float), np.asarray(fd.wo, float)
    n = wi0.shape[0]
    if j * k == 1:
        pts_i, pts_o, w = wi0, wo0, np.ones(n)
        per = 1
    else:
        rng = np.random.default_rng(0)
        g = instrument.cones(wi0, wo0, rng, rng)
        J, K = g.wi.shape[1], g.wo.shape[1]
        if rule == "full":
            pts_i = np.broadcast_to(g.wi[:, :, None, :], (n, J, K, 3)).reshape(-1, 3)
            pts_o = np.broadcast_to(g.wo[:, None, :, :], (n, J, K, 3)).reshape(-1, 3)
            cos0 = wi0[:, 2] * wo0[:, 2]
            cz_i = np.maximum(g.wi[..., 2], 0.0)[:, :, None]
            cz_o = np.maximum(g.wo[..., 2], 0.0)[:, None, :]
            with np.errstate(divide="ignore", invalid="ignore"):
                w = ((g.w_i[:, None] * g.w_o[None, :])[None] * (cz_i * cz_o)
                     / cos0[:, None, None]).reshape(-1)
            per = J * K
        else:  # J source points at the nominal detector, K detector points, minus the centre
            pts_i = np.concatenate([g.wi, np.broadcast_to(wi0[:, None], (n, K, 3)),
                                    wi0[:, None]], axis=1).reshape(-1, 3)
            pts_o = np.concatenate([np.broadcast_to(wo0[:, None], (n, J, 3)), g.wo,
                                    wo0[:, None]], axis=1).reshape(-1, 3)
            with np.errstate(divide="ignore", invalid="ignore"):
                wi_ = g.w_i[None] * np.maximum(g.wi[..., 2], 0.0) / wi0[:, 2:3]
                wo_ = g.w_o[None] * np.maximum(g.wo[..., 2], 0.0) / wo0[:, 2:3]
            w = np.concatenate([wi_, wo_, -np.ones((n, 1))], axis=1).reshape(-1)
            per = J + K + 1
        w = np.where(np.isfinite(w), w, 0.0)
        up = (pts_i[:, 2] > 0) & (pts_o[:, 2] > 0)
        w = np.where(up, w, 0.0)
    nodes = W = None
    if instrument.bands is not None and fd.wavelengths is not None:
        nodes, W, _ = instrument.band_matrix()
    seg = np.arange(n + 1) * (per if j * k > 1 else 1)
    desc = (f"apertures {np.rad2deg(instrument.source_half_angle):.3g} deg / "
            f"{np.rad2deg(instrument.detector_half_angle):.3g} deg ({j} x {k} points, "
            f"{rule} rule)"
            + ("" if nodes is None else f", {W.shape[1]} bands on {nodes.size} nodes"))
    return InstrumentForward(np.ascontiguousarray(pts_i), np.ascontiguousarray(pts_o),
                             np.ascontiguousarray(w), seg, nodes, W, desc)


def instrument_values(model, data, instrument=None) -> np.ndarray:
    """A model's values at a dataset's samples as its instrument measured them.

    For least squares: ``brdf.fit.forward.instrument_values(model, data)``
    replaces ``model.eval(data.wi, data.wo, wavelength=data.wavelengths)`` in a
    residual.  Without a declared instrument it is that plain evaluation.
    """
    from .data import as_fit_data

    fd = as_fit_data(data)
    fwd = from_data(fd, instrument)
    if fwd is None:
        return np.asarray(model.eval(fd.wi, fd.wo, wavelength=fd.wavelengths), float)
    return fwd.values(model, fd.wavelengths)
