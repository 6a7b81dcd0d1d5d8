"""The Shifted Gamma Distribution (SGD) model of Bagher, Soler and Holzschuch (2012).

    f_r = (rho_d + rho_s F(θd) D(θh) G1(θi) G1(θo) / (cos θi cos θo)) / π,
    D(θh) = kap exp(-x) / (π x^p cos⁴ θh),      x = alpha + tan² θh / alpha,
    G1(θ) = clamp(1 + lam (1 - exp(c max(0, θ - theta0)^k)), 0, 1),
    F(θd) = f0 - f1 cos θd + (1 - f0)(1 - cos θd)^5.

Bagher, Soler, Holzschuch 2012, "Accurate fitting of measured reflectances using a
Shifted Gamma micro-facet distribution", Computer Graphics Forum 31(4),
doi:10.1111/j.1467-8659.2012.03147.x.  Every parameter is per band or channel, as in
the published MERL fits (``brdf.materials.published``).  ``kap`` is the published
(fitted) amplitude; :meth:`SGD.ndf_integral` gives ∫ D cos θh dω = kap alpha
Γ(1 - p, alpha) in closed form and :func:`ndf_normalisation` the kap that makes it 1.
θi, θo are polar angles (radians) and ``theta0`` may be negative (G1 then starts
falling at normal incidence).

Numerics: tan² θh = (Hx² + Hy²) / Hz² with H = wi + wo, D evaluated in log space
(finite for θh -> 90°, where it goes to 0); the G1 exponent is capped at 700 (the
published ``c`` reaches 1e38: exp would overflow, and the clamp gives 0 wherever
lam > 0); 1/(cos θi cos θo) is floored at the smallest normal float, so f_r is finite
up to the horizon and 0 at or below it.  Not clamped: some published parameter sets
give F < 0 at some θd (the value is evaluated exactly as published).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import BRDFValueError
from ._inputs import wavelengths
from .base import Model, columns
from .params import Param
from .registry import register

__all__ = ["SGD", "ndf_normalisation", "upper_gamma"]

_EXP_CAP = 700.0


@register
class SGD(Model):
    """Shifted Gamma Distribution microfacet model (Bagher et al. 2012) plus a Lambert term."""

    name = "sgd"
    LOBES = ("diffuse", "glossy")

    def _declare(self):
        s = dict(spectral=True)
        return (
            Param("rho_d", 0.0, (0.0, 1.0), "", scale=True, doc="diffuse albedo", **s),
            Param("rho_s", 0.1, (0.0, None), "", scale=True, doc="specular amplitude", **s),
            Param("alpha", 0.01, (1e-12, 100.0), "", log=True,
                  doc="SGD shape alpha (small: sharp lobe)", **s),
            Param("p", 0.5, (0.0, 10.0), "", doc="SGD shift exponent p", **s),
            Param("f0", 0.05, (0.0, None), "", doc="Fresnel F0", **s),
            Param("f1", 0.0, (None, None), "", doc="Fresnel linear term F1", **s),
            Param("kap", 1.0, (0.0, None), "", log=True, doc="NDF amplitude K_ap", **s),
            Param("lam", 0.0, (0.0, None), "", doc="shadowing amplitude Λ", **s),
            Param("c", 1.0, (0.0, None), "", doc="shadowing rate c", **s),
            Param("k", 1.0, (0.0, 1e4), "", doc="shadowing exponent k", **s),
            Param("theta0", 0.5, (-np.pi / 2, np.pi / 2), "rad",
                  doc="shadowing onset angle θ0", **s),
        )

    def _lobe_scale(self):
        # D ∝ exp(-tan² θh / alpha): width ~ sqrt(alpha)
        a = np.min(np.atleast_1d(np.asarray(self._values["alpha"], dtype=float)))
        return float(np.clip(np.sqrt(a), 1e-4, 1.0))

    def _evaluate(self, wi, wo, p, mode, out=None):
        xi, yi, zi = columns(wi, mode)
        xo, yo, zo = columns(wo, mode)
        tiny = np.finfo(wi.dtype).tiny
        hx, hy, hz = xi + xo, yi + yo, zi + zo
        hxy2 = hx * hx + hy * hy
        hz2 = np.maximum(hz * hz, tiny)
        tan2 = hxy2 / hz2
        alpha = p["alpha"]
        with np.errstate(over="ignore", invalid="ignore"):
            x = alpha + tan2 / alpha
            # D = kap exp(-x) / (π x^p cos⁴θh), 1/cos⁴θh = (|H|²/Hz²)² = (1 + tan²)²
            log_d = -x - p["p"] * np.log(x) + 2.0 * np.log1p(tan2)
        d = p["kap"] * np.exp(np.where(np.isfinite(log_d), log_d, -np.inf)) / np.pi
        dot1 = 1.0 + (xi * xo + yi * yo + zi * zo)
        cos_d = np.sqrt(np.clip(0.5 * dot1, 0.0, 1.0))
        f = p["f0"] - cos_d * p["f1"] + (1.0 - cos_d) ** 5 * (1.0 - p["f0"])
        g = _g1(zi, np.hypot(xi, yi), p) * _g1(zo, np.hypot(xo, yo), p)
        inv = 1.0 / np.maximum(np.maximum(zi, tiny) * np.maximum(zo, tiny), tiny)
        return (p["rho_d"] + p["rho_s"] * (f * d * g) * inv) / np.pi

    def ndf_integral(self, wavelength=None) -> np.ndarray | float:
        """∫ D(m) cos θm dωm = kap alpha Γ(1 - p, alpha) (1 for a normalised NDF).

        Substituting u = alpha + tan² θ / alpha turns the integral into
        kap alpha ∫_alpha^∞ e^{-u} u^{-p} du.

        Parameters
        ----------
        wavelength : array_like, shape (L,), optional
            nm; needed when a parameter is spectral (per band or channel).

        Returns
        -------
        float or ndarray, shape (L,)
        """
        wl = None if wavelength is None else wavelengths(wavelength)
        p = self._resolved(wl, np.float64)
        val = p["kap"] * p["alpha"] * upper_gamma(1.0 - np.asarray(p["p"]), p["alpha"])
        return float(val) if np.ndim(val) == 0 else val


def _g1(z, r, p):
    """SGD shadowing-masking term for directions with cos θ = z, sin θ = r."""
    theta = np.arctan2(r, z)
    t = np.maximum(theta - p["theta0"], 0.0)
    with np.errstate(over="ignore", divide="ignore"):
        arg = p["c"] * t ** p["k"]
    arg = np.minimum(np.where(np.isnan(arg), 0.0, arg), _EXP_CAP)  # nan: c = 0 times inf
    return np.clip(1.0 + p["lam"] * -np.expm1(arg), 0.0, 1.0)


def upper_gamma(s, x) -> np.ndarray | float:
    """The upper incomplete gamma function Γ(s, x) = ∫_x^∞ t^(s-1) e^(-t) dt for x > 0.

    Any real s (the SGD needs s = 1 - p <= 0 when p >= 1, outside
    ``scipy.special.gammaincc``'s s > 0): for s <= 0 the recurrence
    Γ(s, x) = (Γ(s + 1, x) - x^s e^(-x)) / s is applied upwards from s + n in (0, 1],
    and Γ(0, x) = E1(x).

    Parameters
    ----------
    s : float or array_like
    x : float or array_like
        > 0.

    Raises
    ------
    BRDFValueError
        x <= 0 (Γ(s, 0) diverges for s <= 0), or s < -50.
    """
    from scipy import special

    s_arr, x_arr = np.broadcast_arrays(np.asarray(s, dtype=float), np.asarray(x, dtype=float))
    if np.any(~(x_arr > 0)):
        raise BRDFValueError(f"upper_gamma: x must be > 0; got {x_arr[~(x_arr > 0)].flat[0]!r}")
    if np.any(s_arr < -50) or not np.all(np.isfinite(s_arr)):
        raise BRDFValueError(f"upper_gamma: s must be finite and >= -50; got {s_arr.min()!r}")
    out = np.empty(s_arr.shape)
    for idx in np.ndindex(s_arr.shape):  # one value per channel: not a hot path
        out[idx] = _upper_gamma_scalar(float(s_arr[idx]), float(x_arr[idx]), special)
    return float(out) if out.ndim == 0 else out


def _upper_gamma_scalar(s: float, x: float, special) -> float:
    if s > 0:
        return float(special.gammaincc(s, x) * special.gamma(s))
    n = math.floor(-s) + 1  # s + n in (0, 1]
    if s + n - 1 == 0.0:  # s is 0 or a negative integer: start from Γ(0, x) = E1(x)
        n -= 1
        g = float(special.exp1(x))
    else:
        top = s + n
        g = float(special.gammaincc(top, x) * special.gamma(top))
    for j in range(n, 0, -1):  # from Γ(s + j, x) down to Γ(s + j - 1, x)
        sj = s + j - 1
        g = (g - math.exp(sj * math.log(x) - x)) / sj
    return g


def ndf_normalisation(alpha, p) -> np.ndarray | float:
    """The kap for which the SGD NDF is normalised: 1 / (alpha Γ(1 - p, alpha)).

    Parameters
    ----------
    alpha : float or array_like
        > 0.
    p : float or array_like
    """
    alpha = np.asarray(alpha, dtype=float)
    val = 1.0 / (alpha * upper_gamma(1.0 - np.asarray(p, dtype=float), alpha))
    return float(val) if np.ndim(val) == 0 else val
