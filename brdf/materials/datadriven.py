"""The data-driven microfacet model (Dupuy et al. 2015): tabulated D, σ, F and a diffuse term.

f_r(wi, wo) = F_c(θd) D_c(θh) G_c(wi, wo) / (4 cos θi cos θo) + ρ_c(θd) / π

per channel or band c, with

- D_c a :class:`~brdf.models.ndf_tabulated.TabulatedNDF` (normalised, ∫ D cos dω = 1)
  extracted from the retro-reflection f_r(ω, ω) by power iteration
  (:func:`~brdf.models.ndf_tabulated.ndf_from_retroreflection`);
- G_c the Smith shadowing *derived from that NDF*: Λ(ω) = σ(ω)/cos θ - 1 from its
  projected area σ, G = 1 / (1 + Λ(wi) + Λ(wo)) (``shadowing="correlated"``, the
  toolkit's GGX default) or G1(wi) G1(wo) with G1 = cos θ / σ (``"separable"``);
- F_c(θd) a Fresnel-like term tabulated on θd nodes (linear interpolation, >= 0), the
  term that carries angle-dependent colour, and ρ_c(θd) >= 0 a diffuse albedo on the
  same nodes (a Lambertian term whose level may follow θd, as a coat's transmission
  makes it): both the non-negative linear least-squares solution given D and G, after
  the retro-reflection's diffuse plateau is set aside before the power iteration
  (:func:`fit_datadriven_arrays`).

The material satisfies the contract of :mod:`brdf.materials` (``eval``, ``traits``): grey
values (N,), spectral (N, L) on its bands, or RGB (N, 3) on its channels, carried to any
wavelengths as every material is.  :meth:`DataDrivenMicrofacet.to_arrays` /
:meth:`~DataDrivenMicrofacet.from_arrays` are what the fit file stores
(:mod:`brdf.fit.tabulated`).

References
----------
.. [1] Dupuy, J., Heitz, E., Iehl, J.-C., Poulin, P., Ostromoukhov, V. (2015).
   Extracting microfacet-based BRDF parameters from arbitrary materials with power
   iterations. Computer Graphics Forum 34(4), 21-30. https://doi.org/10.1111/cgf.12675
.. [2] Heitz, E. (2014). Understanding the masking-shadowing function in
   microfacet-based BRDFs. JCGT 3(2), 48-107.
"""

from __future__ import annotations

import numpy as np

from .._checks import as_float_array, describe
from ..errors import BRDFValueError
from ..models.ndf_tabulated import TabulatedNDF, default_nodes, ndf_from_retroreflection

__all__ = ["DataDrivenMicrofacet", "fit_datadriven_arrays", "half_diff_angles",
           "MODEL_SHADOWING", "DIFFUSE_FRACTIONS"]

MODEL_SHADOWING = ("correlated", "separable")
_HALF_PI = 0.5 * np.pi


def half_diff_angles(wi: np.ndarray, wo: np.ndarray):
    """(θh, θd, cos θi, cos θo) of (N, 3) unit direction pairs, atan2 forms (radians)."""
    h = wi + wo
    n = np.linalg.norm(h, axis=1, keepdims=True)
    h = h / np.where(n > 0, n, 1.0)
    th = np.arctan2(np.hypot(h[:, 0], h[:, 1]), h[:, 2])
    cross = np.cross(wi, h)
    td = np.arctan2(np.linalg.norm(cross, axis=1), np.sum(wi * h, axis=1))
    return th, np.clip(td, 0.0, _HALF_PI), wi[:, 2], wo[:, 2]


def _hats(nodes: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(j, 1 - t, t): x between nodes j and j + 1 (linear interpolation weights)."""
    x = np.clip(x, nodes[0], nodes[-1])
    j = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    t = (x - nodes[j]) / (nodes[j + 1] - nodes[j])
    return j, 1.0 - t, t


class DataDrivenMicrofacet:
    """The data-driven microfacet material (see the module docstring).

    Parameters
    ----------
    ndf : TabulatedNDF
        C channels.
    fresnel_nodes : array_like (m,)
        θd nodes (radians, increasing, 0 to π/2).
    fresnel : array_like (m, C)
        F at the nodes (>= 0).
    diffuse : array_like (m, C)
        Diffuse albedo ρ(θd) per channel at ``fresnel_nodes`` (f_r = ρ(θd)/π; a
        constant column is Lambert).
    shadowing : {"correlated", "separable"}
    traits : brdf.materials.Traits
        grey (C = 1), spectral (C bands) or RGB (C = 3).
    name : str
    """

    kind = "datadriven"

    def __init__(self, ndf: TabulatedNDF, fresnel_nodes, fresnel, diffuse, *,
                 shadowing: str = "correlated", traits=None, name: str = "datadriven") -> None:
        from ..traits import Traits

        if shadowing not in MODEL_SHADOWING:
            raise BRDFValueError(f"shadowing must be one of {MODEL_SHADOWING}; got "
                                 f"{shadowing!r}")
        c = ndf.n_channels
        fn = as_float_array(fresnel_nodes, "fresnel_nodes").reshape(-1)
        fv = as_float_array(fresnel, "fresnel").reshape(fn.size, -1)
        kd = as_float_array(diffuse, "diffuse").reshape(fn.size, -1)
        if fn.size < 2 or np.any(np.diff(fn) <= 0) or fn[0] < 0 or fn[-1] > _HALF_PI + 1e-12:
            raise BRDFValueError(f"fresnel_nodes must be >= 2 increasing angles in [0, π/2]; "
                                 f"got {describe(fn)}")
        if fv.shape[1] != c or kd.shape[1] != c or np.any(kd < 0) or np.any(fv < 0):
            raise BRDFValueError(
                f"fresnel ({fv.shape[1]} columns) and diffuse ({kd.shape[1]}) must be >= 0 "
                f"with one column per NDF channel ({c})")
        self.ndf = ndf
        self.fresnel_nodes = fn
        self.fresnel = fv
        self.diffuse = kd
        self.shadowing = shadowing
        self.name = name
        traits = traits if traits is not None else Traits(lobes=("diffuse", "glossy"))
        if (traits.n_bands or 1) != c:
            raise BRDFValueError(f"traits declare {traits.n_bands or 1} channel(s); the "
                                 f"tables have {c}")
        self._traits = traits

    @property
    def traits(self):
        return self._traits

    def __repr__(self) -> str:
        return (f"DataDrivenMicrofacet({self.ndf.nodes.size} θh x {self.fresnel_nodes.size} "
                f"θd nodes, {self.ndf.n_channels} channel(s), {self._traits.colour})")

    # ------------------------------------------------------------ evaluation
    def specular_basis(self, wi: np.ndarray, wo: np.ndarray):
        """(θd, S) with S = D(θh) G / (4 cos θi cos θo), (N, C): f_r = F(θd) S + ρ/π.

        0 where wi or wo is at or below the horizon.
        """
        th, td, ci, co = half_diff_angles(wi, wo)
        ok = (ci > 0) & (co > 0)
        ti = np.arctan2(np.hypot(wi[:, 0], wi[:, 1]), wi[:, 2])
        to = np.arctan2(np.hypot(wo[:, 0], wo[:, 1]), wo[:, 2])
        if self.shadowing == "correlated":
            lam_i = self.ndf.smith_lambda(np.where(ok, ti, 0.0))
            lam_o = self.ndf.smith_lambda(np.where(ok, to, 0.0))
            g = 1.0 / (1.0 + lam_i + lam_o)
        else:
            g = self.ndf.g1(np.where(ok, ti, 0.0)) * self.ndf.g1(np.where(ok, to, 0.0))
        den = 4.0 * np.where(ok, ci * co, 1.0)
        s = self.ndf.d(th) * g / den[:, None]
        return td, np.where(ok[:, None], s, 0.0)

    def eval(self, wi, wo, wavelength=None, x=None, y=None) -> np.ndarray:
        """f_r (sr^-1, no cosine): native channels when ``wavelength`` is None, else (..., L)."""
        from .adapters import pairs
        from .bands import at_wavelengths

        wi, wo, lead = pairs(wi, wo)
        td, s = self.specular_basis(wi, wo)
        j, a, b = _hats(self.fresnel_nodes, td)
        a, b = a[:, None], b[:, None]
        f = (self.fresnel[j] * a + self.fresnel[j + 1] * b) * s
        ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
        f = f + np.where(ok[:, None], (self.diffuse[j] * a + self.diffuse[j + 1] * b) / np.pi,
                         0.0)
        if self._traits.colour == "grey":
            f = f[:, 0]
        if wavelength is not None:
            f = at_wavelengths(f, self._traits, wavelength, owner=self)
        return f.reshape(lead + f.shape[1:])

    # ------------------------------------------------------------ storage
    def to_arrays(self) -> dict:
        """The tables (``ndf_nodes``, ``ndf``, ``fresnel_nodes``, ``fresnel``, ``diffuse``)."""
        return {"ndf_nodes": self.ndf.nodes.copy(), "ndf": self.ndf.values.copy(),
                "fresnel_nodes": self.fresnel_nodes.copy(), "fresnel": self.fresnel.copy(),
                "diffuse": self.diffuse.copy()}

    def to_dict(self) -> dict:
        """A JSON-able description (sizes, options, traits; the tables are arrays)."""
        return {"type": self.kind, "name": self.name, "shadowing": self.shadowing,
                "n_theta_h": int(self.ndf.nodes.size),
                "n_theta_d": int(self.fresnel_nodes.size),
                "traits": self._traits.to_dict()}

    @classmethod
    def from_arrays(cls, arrays: dict, *, shadowing: str, traits, name: str = "datadriven"):
        """Inverse of :meth:`to_arrays` (the NDF is stored normalised)."""
        ndf = TabulatedNDF(arrays["ndf_nodes"], arrays["ndf"], normalise=False)
        return cls(ndf, arrays["fresnel_nodes"], arrays["fresnel"], arrays["diffuse"],
                   shadowing=shadowing, traits=traits, name=name)


def _retro_on_nodes(nodes: np.ndarray, theta: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Retro-reflection samples (R,), (R, C) resampled on the NDF nodes (n, C).

    A cubic spline of log f_r in θ, mirrored about θ = 0 (the retro-reflection of an
    isotropic material is even in θ); held constant beyond the sampled range.
    """
    from scipy.interpolate import CubicSpline

    order = np.argsort(theta, kind="stable")
    theta, values = theta[order], values[order]
    uniq, inv = np.unique(np.round(theta, 9), return_inverse=True)
    cnt = np.bincount(inv, minlength=uniq.size).astype(float)
    mean = np.stack([np.bincount(inv, weights=values[:, k], minlength=uniq.size) / cnt
                     for k in range(values.shape[1])], axis=1)
    logv = np.log(np.maximum(mean, 1e-30 * max(float(np.max(mean)), 1e-300)))
    if uniq.size >= 4:
        x = np.concatenate((-uniq[::-1][uniq[::-1] > 0], uniq))
        y = np.concatenate((logv[::-1][uniq[::-1] > 0], logv))
        spline = CubicSpline(x, y, axis=0)
        out = spline(np.clip(nodes, uniq[0], uniq[-1]))
    else:
        out = np.stack([np.interp(nodes, uniq, logv[:, k]) for k in range(logv.shape[1])],
                       axis=1)
    return np.exp(out)


def fit_datadriven_arrays(wi, wo, values, retro_theta, retro_values, *, traits=None,
                          n_theta_h: int = 128, n_theta_d: int = 64,
                          shadowing: str = "correlated", diffuse="auto",
                          loss: str = "relative", smooth: float = 0.3):
    """Fit the data-driven microfacet model to samples (the core of every source).

    Steps: (1) the retro-reflection samples are resampled on the NDF nodes (a cubic spline
    of log f_r in θ); (2) a diffuse albedo ρ = s π min_{θ <= 75°} f_r(ω, ω) is set aside
    (a plateau of the retro-reflection is the diffuse term, not the NDF's); (3) the NDF
    of the rest by power iteration (:func:`ndf_from_retroreflection`), hence σ and G;
    (4) F(θd) and ρ(θd) per channel by non-negative linear least squares on every
    sample, with a light second-difference penalty.  The diffuse fraction s is chosen among
    :data:`DIFFUSE_FRACTIONS` by the weighted residual sum of squares of step (4).

    Parameters
    ----------
    wi, wo : ndarray (N, 3)
        Unit directions of the lobe samples.
    values : ndarray (N, C)
        f_r (sr^-1) at those pairs; NaN entries are left out.
    retro_theta : ndarray (R,)
        Polar angles (radians) of retro-reflection samples (wi = wo).
    retro_values : ndarray (R, C)
        f_r(ω, ω) there.
    traits : brdf.materials.Traits, optional
        The material's channels (grey when omitted and C = 1).
    n_theta_h, n_theta_d : int
        NDF nodes (:func:`default_nodes`) and Fresnel θd nodes (uniform on [0, π/2]).
    shadowing : {"correlated", "separable"}
    diffuse : {"auto", True, False} or float
        ``"auto"`` (default): the fraction s of step (2) that fits best, s = 0 (no diffuse
        term: ρ = 0) unless another lowers the residual by more than 2 %; ``True``: the
        best s > 0; ``False``: no diffuse term; a number in [0, 1): that s.
    loss : {"relative", "cosine"}
        Residuals (f - y) / max(|y|, 1e-3 max|y|) (default: every sample counts alike,
        what a rendered colour sees), or (f - y) cos θi.
    smooth : float
        Weight of the second-difference penalty on F (relative to the median column
        norm of the weighted design matrix); 0 switches it off.

    Returns
    -------
    material : DataDrivenMicrofacet
    info : dict
        ``power_iterations``, ``diffuse_fraction`` (s), ``rss`` per tried s, ``n_retro``,
        ``n_samples``.

    Raises
    ------
    BRDFValueError
        Fewer than 2 distinct retro-reflection angles, empty data, shapes that disagree.
    """
    if shadowing not in MODEL_SHADOWING:
        raise BRDFValueError(f"shadowing must be one of {MODEL_SHADOWING}; got {shadowing!r}")
    if loss not in ("cosine", "relative"):
        raise BRDFValueError(f"loss must be 'cosine' or 'relative' for the data-driven "
                             f"model; got {loss!r}")
    if diffuse == "auto" or diffuse is True:
        fractions = DIFFUSE_FRACTIONS if diffuse == "auto" else DIFFUSE_FRACTIONS[1:]
    elif diffuse is False:
        fractions = (0.0,)
    elif isinstance(diffuse, (int, float)) and 0.0 <= float(diffuse) < 1.0:
        fractions = (float(diffuse),)
    else:
        raise BRDFValueError(f"diffuse must be 'auto', true, false or a fraction in [0, 1); "
                             f"got {diffuse!r}")
    wi = np.asarray(wi, float).reshape(-1, 3)
    wo = np.asarray(wo, float).reshape(-1, 3)
    y = np.asarray(values, float).reshape(wi.shape[0], -1)
    rt = np.asarray(retro_theta, float).reshape(-1)
    rv = np.asarray(retro_values, float).reshape(rt.size, -1)
    if y.shape[0] == 0:
        raise BRDFValueError("data is empty: the data-driven model needs samples")
    n_angles = np.unique(np.round(rt, 6)).size
    if n_angles < 2:
        raise BRDFValueError(
            f"the data hold {n_angles} distinct retro-reflection angle(s) (wi = wo); the "
            "data-driven microfacet model extracts its NDF from the retro-reflection "
            "f_r(w, w): measure wi = wo at >= 2 (better >= 20) elevations, e.g. a grid "
            "plan with theta_o = theta_i and phi_o = 0")
    if rv.shape[1] != y.shape[1]:
        raise BRDFValueError(f"retro values have {rv.shape[1]} channel(s), the data "
                             f"{y.shape[1]}")
    c = y.shape[1]
    if traits is None:
        from ..traits import Traits

        if c != 1:
            raise BRDFValueError(f"traits are needed for {c}-channel data")
        traits = Traits(lobes=("diffuse", "glossy"))
    nodes = default_nodes(n_theta_h)
    fnodes = np.linspace(0.0, _HALF_PI, int(n_theta_d))
    retro = _retro_on_nodes(nodes, rt, np.where(np.isfinite(rv), rv, 0.0))
    plateau = np.pi * np.min(retro[nodes <= np.radians(75.0)], axis=0)
    fit = _Fit(wi, wo, y, fnodes, loss, smooth, traits, shadowing)
    tried = []
    for s in fractions:  # a handful of candidate fractions; each step is vectorised
        kd = np.maximum(s * plateau, 0.0)
        spec = np.maximum(retro - kd[None, :] / np.pi, 1e-10 * np.max(retro, axis=0))
        ndf, info = ndf_from_retroreflection(nodes, spec, shadowing=shadowing,
                                             theta_max=float(np.max(rt)))
        mat, rss = fit.solve(ndf, s > 0)
        tried.append((s, rss, mat, info["iterations"]))
    best = min(tried, key=lambda t: t[1])
    if diffuse == "auto" and tried[0][1] <= 1.02 * best[1]:
        best = tried[0]  # no diffuse term unless it clearly helps
    return best[2], {"power_iterations": best[3], "diffuse_fraction": best[0],
                     "rss": {f"{t[0]:g}": t[1] for t in tried}, "n_retro": int(rt.size),
                     "n_samples": int(y.shape[0])}


#: fractions s of the retro-reflection's plateau tried as the diffuse term
DIFFUSE_FRACTIONS = (0.0, 0.5, 0.8, 0.9, 0.95, 0.99)


class _Fit:
    """Step (4) of :func:`fit_datadriven_arrays`: F(θd) by NNLS given D, G and ρ."""

    def __init__(self, wi, wo, y, fnodes, loss, smooth, traits, shadowing) -> None:
        self.wi, self.wo, self.y, self.fnodes = wi, wo, y, fnodes
        self.smooth, self.traits, self.shadowing = smooth, traits, shadowing
        self.ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
        self.finite = np.isfinite(y)
        self.loss = loss

    def solve(self, ndf: TabulatedNDF, with_diffuse: bool):
        from scipy.optimize import nnls

        fn, c = self.fnodes, self.y.shape[1]
        mat = DataDrivenMicrofacet(ndf, fn, np.ones((fn.size, c)), np.zeros((fn.size, c)),
                                   shadowing=self.shadowing, traits=self.traits)
        td, s = mat.specular_basis(self.wi, self.wo)
        j, a, b = _hats(fn, td)
        fres = np.zeros((fn.size, c))
        rho = np.zeros((fn.size, c))
        rss = 0.0
        for k in range(c):  # channels: a handful; the samples are vectorised
            use = self.ok & self.finite[:, k]
            if not use.any():
                raise BRDFValueError(f"channel {k} has no finite value above the horizon")
            yk = self.y[use, k]
            if self.loss == "cosine":
                w = np.maximum(self.wi[use, 2], 0.0)
            else:
                w = 1.0 / np.maximum(np.abs(yk), 1e-3 * np.max(np.abs(yk)))
            m = fn.size
            blocks = 2 if with_diffuse else 1
            A = np.zeros((int(use.sum()), blocks * m))
            rows = np.arange(A.shape[0])
            for blk, sk in enumerate((s[use, k], np.full(A.shape[0], 1.0 / np.pi))[:blocks]):
                np.add.at(A, (rows, blk * m + j[use]), a[use] * sk)
                np.add.at(A, (rows, blk * m + j[use] + 1), b[use] * sk)
            Aw, bw = A * w[:, None], yk * w
            # a light second-difference penalty keeps F and ρ smooth where samples are few
            reg = []
            idx = np.arange(m - 2)
            for blk in range(blocks):
                cols = Aw[:, blk * m:(blk + 1) * m]
                lam = self.smooth * float(np.median(np.linalg.norm(cols, axis=0)))
                r_ = np.zeros((m - 2, A.shape[1]))
                o = blk * m
                r_[idx, o + idx], r_[idx, o + idx + 1], r_[idx, o + idx + 2] = \
                    lam, -2.0 * lam, lam
                reg.append(r_)
            full = np.vstack((Aw, np.vstack(reg)))
            rhs = np.concatenate((bw, np.zeros(full.shape[0] - bw.size)))
            # NNLS on the reduced system: with G = A^T A = R^T R (Cholesky),
            # |A x - b|^2 = |R x - R^-T A^T b|^2 + const, the same minimiser on 2m rows
            gram = full.T @ full
            gram[np.diag_indices_from(gram)] += 1e-12 * np.trace(gram) / gram.shape[0]
            chol = np.linalg.cholesky(gram)  # lower: G = L L^T, R = L^T
            sol, _ = nnls(chol.T, np.linalg.solve(chol, full.T @ rhs),
                          maxiter=50 * A.shape[1])
            fres[:, k] = sol[:m]
            if with_diffuse:
                rho[:, k] = sol[m:]
            r = Aw @ sol - bw
            rss += float(r @ r)
        return DataDrivenMicrofacet(ndf, fn, fres, rho, shadowing=self.shadowing,
                                    traits=self.traits), rss
