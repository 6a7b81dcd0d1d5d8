"""Tabulated isotropic microfacet distributions: D(θh), the projected area σ, Smith G1, the VNDF.

The pieces a data-driven microfacet model is built of, public so that a writer of RGL
``.bsdf`` files (the ``ndf`` and ``sigma`` fields) and importance sampling of the visible
normals reuse them (Dupuy & Jakob 2018):

- :class:`TabulatedNDF`: an isotropic normal distribution D(θm) (sr^-1) per channel or
  band, tabulated at polar nodes (default :func:`default_nodes`, denser near the pole)
  and interpolated linearly in log D, normalised so that ∫ D(m) cos θm dωm = 1;
- its projected area σ(ω) = ∫ max(0, ω·m) D(m) dωm (Dupuy & Jakob 2018, eq. 3), the Smith
  Λ(ω) = σ(ω)/cos θ - 1 and G1(ω) = cos θ / σ(ω) (Heitz 2014), and the distribution of
  visible normals D_ω(m) = max(0, ω·m) D(m) / σ(ω);
- :func:`ndf_from_retroreflection`: D from the retro-reflection f_r(ω, ω) by power
  iteration (Dupuy et al. 2015).  Writing the microfacet BRDF at ωi = ωo = ω (h = ω,
  θd = 0) as f_r(ω, ω) = F(0) D(ω) G(ω, ω) / (4 cos² θ) gives D(ω) ∝ f_r(ω, ω) cos² θ /
  G(ω, ω), and G(ω, ω) depends on D through σ.  With the exact retro-reflective
  shadowing G(ω, ω) = G1(ω) = cos θ / σ(ω) (``shadowing="retro"``) this is the linear
  eigenproblem D = c f_r(ω, ω) cos θ (K D) of the paper, K the projected-area operator,
  solved by power iteration; with the toolkit's height-correlated Smith form
  G = 1 / (1 + 2Λ) (``"correlated"``, :mod:`brdf.models.microfacet`'s default) or the
  separable G1² (``"separable"``), the same iteration carries the affine or quadratic
  dependence on σ and converges the same way (measured: < 30 iterations to 1e-10).

The φ integral of σ has a closed form: with a = cos θ cos θm and b = sin θ sin θm,
∫_0^{2π} max(0, a + b cos φ) dφ = 2π a when a >= b, else 2 (a φ* + sqrt(b² - a²)) with
cos φ* = -a / b, so σ is one polar quadrature (Gauss-Legendre on every node interval,
exact for the interpolated D up to the kernel's smoothness).

References
----------
.. [1] Dupuy, J., Heitz, E., Iehl, J.-C., Poulin, P., Ostromoukhov, V. (2015).
   Extracting microfacet-based BRDF parameters from arbitrary materials with power
   iterations. Computer Graphics Forum 34(4), 21-30. https://doi.org/10.1111/cgf.12675
.. [2] Dupuy, J., Jakob, W. (2018). An adaptive parameterization for efficient material
   acquisition and rendering. ACM Trans. Graph. 37(6), 274.
   https://doi.org/10.1145/3272127.3275059
.. [3] Heitz, E. (2014). Understanding the masking-shadowing function in
   microfacet-based BRDFs. JCGT 3(2), 48-107. http://jcgt.org/published/0003/02/03/
.. [4] Pharr, M., Jakob, W., Humphreys, G. Physically Based Rendering, 4th ed.,
   section 9.8 "Measured BSDFs" (https://pbr-book.org/4ed/Reflection_Models/Measured_BSDFs).
"""

from __future__ import annotations

import numpy as np

from .._checks import as_float_array, describe
from ..errors import BRDFValueError

__all__ = ["TabulatedNDF", "default_nodes", "projected_area_kernel",
           "ndf_from_retroreflection", "SHADOWING"]

#: how G(ω, ω) at the retro-reflection is written in terms of σ (see the module docstring)
SHADOWING = ("correlated", "separable", "retro")
_HALF_PI = 0.5 * np.pi
_TINY = 1e-300
_QUAD = np.polynomial.legendre.leggauss(12)


def default_nodes(n: int = 128) -> np.ndarray:
    """Polar nodes θ_k = (π/2) (k / (n - 1))² (radians), dense near the pole.

    The spacing grows from ~(π/2)/(n-1)² at θ = 0 to ~π/(n-1) at grazing: narrow lobes
    are resolved where they live (the warp MERL's θh axis uses).
    """
    if not isinstance(n, (int, np.integer)) or n < 4:
        raise BRDFValueError(f"n (NDF nodes) must be an integer >= 4; got {n!r}")
    return _HALF_PI * np.linspace(0.0, 1.0, int(n)) ** 2


def _phi_integral(ct, st, cm, sm) -> np.ndarray:
    """∫_0^{2π} max(0, cos θ cos θm + sin θ sin θm cos φ) dφ (broadcasting)."""
    a = ct * cm
    b = st * sm
    full = a >= b
    bb = np.where(full | (b <= 0.0), 1.0, b)
    ratio = np.clip(-a / bb, -1.0, 1.0)
    part = 2.0 * (a * np.arccos(ratio) + np.sqrt(np.maximum(b * b - a * a, 0.0)))
    return np.where(full, 2.0 * np.pi * np.maximum(a, 0.0), np.where(b <= 0.0, 0.0, part))


def projected_area_kernel(theta: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Matrix K with σ(θ_k) = Σ_j K[k, j] D(node_j) for D piecewise linear over ``nodes``.

    Parameters
    ----------
    theta : ndarray (M,)
        Polar angles (radians) where σ is wanted.
    nodes : ndarray (n,)
        Strictly increasing NDF nodes on [0, π/2].

    Returns
    -------
    ndarray (M, n)
        The quadrature weights (sr); ``K @ D`` is σ in the units of D times sr.
    """
    x, w = _QUAD
    lo, hi = nodes[:-1], nodes[1:]
    half = 0.5 * (hi - lo)
    tm = (lo[:, None] + half[:, None] * (x[None, :] + 1.0))  # (n-1, q)
    t = (x[None, :] + 1.0) * 0.5                             # position in the interval
    wq = half[:, None] * w[None, :] * np.sin(tm)             # dθm sin θm
    th = np.asarray(theta, float)[:, None, None]
    p = _phi_integral(np.cos(th), np.sin(th), np.cos(tm)[None], np.sin(tm)[None])
    pw = p * wq[None]                                        # (M, n-1, q)
    k = np.zeros((th.shape[0], nodes.size))
    k[:, :-1] += np.sum(pw * (1.0 - t)[None], axis=2)
    k[:, 1:] += np.sum(pw * t[None], axis=2)
    return k


class TabulatedNDF:
    """An isotropic NDF D(θm) tabulated per channel: values (n, C) at ``nodes`` (n,).

    Parameters
    ----------
    nodes : array_like (n,)
        Strictly increasing polar angles (radians) in [0, π/2], the first 0.
    values : array_like (n,) or (n, C)
        D at the nodes (sr^-1, >= 0), one column per channel or band.
    normalise : bool
        Scale every column so that ∫ D cos θm dωm = 1 (default True).
    n_sigma : int
        Nodes (uniform in θ on [0, π/2]) of the σ table that σ, Λ and G1 interpolate.

    Raises
    ------
    BRDFValueError
        Nodes not increasing / outside [0, π/2], negative or non-finite values, a column
        that integrates to 0.
    """

    def __init__(self, nodes, values, *, normalise: bool = True, n_sigma: int = 257) -> None:
        nodes = as_float_array(nodes, "nodes").reshape(-1)
        if (nodes.size < 4 or np.any(np.diff(nodes) <= 0) or nodes[0] != 0.0
                or nodes[-1] > _HALF_PI + 1e-12):
            raise BRDFValueError(
                f"nodes must be >= 4 strictly increasing polar angles from 0 to at most "
                f"π/2 (radians); got {describe(nodes)}")
        v = as_float_array(values, "values")
        v = v.reshape(v.shape[0], -1) if v.ndim else v.reshape(1, 1)
        if v.shape[0] != nodes.size or np.any(v < 0):
            raise BRDFValueError(
                f"values must be >= 0 with one row per node ({nodes.size}); got "
                f"{describe(v)}")
        self.nodes = nodes
        self._sig_theta = np.linspace(0.0, _HALF_PI, int(n_sigma))
        self._kernel = projected_area_kernel(self._sig_theta, nodes)
        norm = self._kernel[0] @ v  # σ(normal) = ∫ D cos θm dωm
        if np.any(norm <= 0):
            raise BRDFValueError(
                f"values: every channel's D must have a positive integral; got "
                f"∫ D cos dω = {describe(norm)}")
        self.values = v / norm if normalise else v
        self._sigma = self._kernel @ self.values  # (n_sigma, C)
        self._log = np.log(np.maximum(self.values, _TINY))

    @property
    def n_channels(self) -> int:
        return int(self.values.shape[1])

    def __repr__(self) -> str:
        return f"TabulatedNDF({self.nodes.size} nodes, {self.n_channels} channel(s))"

    def normalisation(self) -> np.ndarray:
        """∫ D(m) cos θm dωm per channel (1 for a normalised NDF), shape (C,)."""
        return self._kernel[0] @ self.values

    def d(self, theta) -> np.ndarray:
        """D(θm) in sr^-1, shape (N, C): linear in log D between nodes, 0 beyond π/2."""
        th = np.asarray(theta, float).reshape(-1)
        out = _interp_columns(self.nodes, self._log, np.clip(th, 0.0, self.nodes[-1]))
        out = np.exp(out)
        out[out < 1e-290] = 0.0
        out[~(th <= _HALF_PI)] = 0.0
        return out

    def sigma(self, theta) -> np.ndarray:
        """Projected area σ(ω) (dimensionless; 1 at the normal), shape (N, C)."""
        th = np.clip(np.asarray(theta, float).reshape(-1), 0.0, _HALF_PI)
        return _interp_columns(self._sig_theta, self._sigma, th)

    def smith_lambda(self, theta) -> np.ndarray:
        """Λ(ω) = σ(ω) / cos θ - 1 (>= 0), shape (N, C); inf at and beyond grazing."""
        th = np.asarray(theta, float).reshape(-1)
        c = np.cos(th)[:, None]
        s = self.sigma(th)
        ok = c > 1e-12
        lam = np.where(ok, s / np.where(ok, c, 1.0) - 1.0, np.inf)
        return np.maximum(lam, 0.0)

    def g1(self, theta) -> np.ndarray:
        """Smith masking G1(ω) = cos θ / σ(ω) in [0, 1], shape (N, C)."""
        th = np.asarray(theta, float).reshape(-1)
        c = np.maximum(np.cos(th), 0.0)[:, None]
        s = self.sigma(th)
        return np.clip(c / np.maximum(s, _TINY), 0.0, 1.0)

    def vndf(self, w, m) -> np.ndarray:
        """Distribution of visible normals D_w(m) = max(0, w·m) D(m) / σ(w) (sr^-1), (N, C).

        ``w`` and ``m`` are unit vectors (..., 3) that broadcast; integrates to 1 over m.
        """
        w = np.asarray(w, float)
        m = np.asarray(m, float)
        w, m = np.broadcast_arrays(w, m)
        w, m = w.reshape(-1, 3), m.reshape(-1, 3)
        dot = np.maximum(np.sum(w * m, axis=1), 0.0)[:, None]
        th_m = np.arctan2(np.hypot(m[:, 0], m[:, 1]), m[:, 2])
        th_w = np.arctan2(np.hypot(w[:, 0], w[:, 1]), w[:, 2])
        return dot * self.d(th_m) / np.maximum(self.sigma(th_w), _TINY)

    def to_arrays(self) -> dict:
        """``{"nodes": (n,), "values": (n, C)}``: what :class:`TabulatedNDF` is rebuilt from."""
        return {"nodes": self.nodes.copy(), "values": self.values.copy()}


def _interp_columns(x: np.ndarray, y: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Piecewise-linear interpolation of every column of ``y`` (n, C) at ``at`` (N,)."""
    j = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    dx = x[j + 1] - x[j]
    t = np.clip((at - x[j]) / dx, 0.0, 1.0)[:, None]
    return y[j] * (1.0 - t) + y[j + 1] * t


def _retro_g(sigma: np.ndarray, cos: np.ndarray, shadowing: str) -> np.ndarray:
    """G(ω, ω) of the shadowing form, from σ(ω) and cos θ (both (n, C))."""
    s = np.maximum(sigma, cos)  # σ >= cos θ for every NDF (Λ >= 0)
    if shadowing == "retro":
        return cos / s
    if shadowing == "separable":
        return (cos / s) ** 2
    return cos / np.maximum(2.0 * s - cos, _TINY)  # 1 / (1 + 2Λ)


def _extrapolate_tail(nodes: np.ndarray, d: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """D beyond the sampled range: the slope density P22 = D cos⁴ θ as a power of tan θ.

    The exponent is fitted on the last two sampled nodes and capped at -4 (GGX's tail;
    Beckmann's falls faster), so D stays finite up to grazing.
    """
    idx = np.flatnonzero(inside & (nodes > 0))
    out = ~inside
    if idx.size < 2 or not out.any():
        return d
    a, b = idx[-2], idx[-1]
    ta, tb = np.tan(nodes[a]), np.tan(nodes[b])
    pa = np.log(np.maximum(d[a] * np.cos(nodes[a]) ** 4, _TINY))
    pb = np.log(np.maximum(d[b] * np.cos(nodes[b]) ** 4, _TINY))
    p = np.minimum((pb - pa) / np.log(tb / ta), -4.0)
    th = np.minimum(nodes[out], _HALF_PI - 1e-6)
    t = np.tan(th)[:, None]
    c4 = np.cos(th)[:, None] ** 4
    d = d.copy()
    d[out] = np.exp(pb[None, :] + p[None, :] * np.log(t / tb)) / c4
    return d


def ndf_from_retroreflection(nodes, f_retro, *, shadowing: str = "correlated",
                             theta_max: float | None = None, max_iter: int = 200,
                             tol: float = 1e-10) -> tuple:
    """The NDF whose microfacet BRDF has the retro-reflection ``f_retro``: power iteration.

    Parameters
    ----------
    nodes : array_like (n,)
        NDF nodes (radians, from 0 to <= π/2; :func:`default_nodes`).
    f_retro : array_like (n,) or (n, C)
        f_r(ω, ω) (sr^-1) of the specular part at θ = ``nodes`` (any positive scale: the
        NDF is normalised), one column per channel or band.
    shadowing : {"correlated", "separable", "retro"}
        How G(ω, ω) is written (module docstring); the model evaluating the NDF must use
        the same form.
    theta_max : float, optional
        The largest sampled retro-reflection angle (radians): beyond it D is extrapolated
        (the slope density as a power of tan θ, :func:`_extrapolate_tail`) instead of
        read from ``f_retro``.  Default: every node is sampled.
    max_iter : int
    tol : float
        Stop when max |D_new - D| / max D < tol.

    Returns
    -------
    ndf : TabulatedNDF
    info : dict
        ``iterations``, ``change`` (the last relative change), ``converged``, and
        ``f0_over_4``: F(0) / 4 ... the scale c with f_retro = c D G / cos² (per channel),
        so that F(0) = 4 c.

    Raises
    ------
    BRDFValueError
        Bad shadowing, a retro-reflection that is negative, non-finite or zero everywhere.
    """
    if shadowing not in SHADOWING:
        raise BRDFValueError(f"shadowing must be one of {SHADOWING}; got {shadowing!r}")
    nodes = as_float_array(nodes, "nodes").reshape(-1)
    f = as_float_array(f_retro, "f_retro")
    f = f.reshape(f.shape[0], -1)
    if f.shape[0] != nodes.size:
        raise BRDFValueError(f"f_retro must have one row per node ({nodes.size}); got "
                             f"{describe(f)}")
    if np.any(f < 0) or np.any(np.all(f <= 0, axis=0)):
        raise BRDFValueError(
            "f_retro (the retro-reflection f_r(w, w)) must be >= 0 and positive somewhere in "
            f"every channel; got {describe(f)}")
    cos = np.cos(nodes)[:, None] * np.ones_like(f)
    kern = projected_area_kernel(nodes, nodes)
    inside = np.ones(nodes.size, bool) if theta_max is None else nodes <= theta_max + 1e-12
    d = _extrapolate_tail(nodes, f * cos * cos, inside)  # start: G = 1
    d = d / (kern[0] @ d)
    change, it = np.inf, 0
    for it in range(1, int(max_iter) + 1):  # noqa: B007 - iterations, not samples
        sig = kern @ d
        new = f * cos * cos / np.maximum(_retro_g(sig, cos, shadowing), _TINY)
        new = _extrapolate_tail(nodes, new, inside)
        new = new / (kern[0] @ new)
        change = float(np.max(np.abs(new - d)) / max(float(np.max(d)), _TINY))
        d = new
        if change < tol:
            break
    ndf = TabulatedNDF(nodes, d)
    sig = ndf.sigma(nodes)
    g = _retro_g(sig, cos, shadowing)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = f * cos * cos / np.maximum(ndf.values * g, _TINY)
    # the scale where the specular part is strongest (D largest): F(0)/4
    k = np.argmax(ndf.values, axis=0)
    scale = c[k, np.arange(c.shape[1])]
    return ndf, {"iterations": it, "change": change, "converged": change < tol,
                 "f0_over_4": scale}
