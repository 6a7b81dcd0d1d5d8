"""Write any isotropic material as an RGL ``.bsdf`` file, RGB or spectral (Dupuy & Jakob 2018).

The inverse of :mod:`brdf.io.rgl`: the file Mitsuba 3's ``measured`` plugin renders
with importance sampling, built from any material's ``eval`` in the paper's steps:

1. **Retro-reflection -> NDF.**  The luminance of ``f_r(ω, ω)`` at the NDF nodes
   θ_k = (π/2)(k/127)² (the ``ndf`` field's columns, u = sqrt(2θ/π) uniform) gives D by
   power iteration (:func:`brdf.models.ndf_tabulated.ndf_from_retroreflection`, the
   paper's linear eigenproblem: ``shadowing="retro"``), normalised to ∫ D cos θm dωm = 1.
2. **Projected area** σ(θ) = ∫ max(0, ω·m) D(m) dωm at the same nodes (``sigma``; 1 at
   the normal).
3. **Incident elevations** θ_i placed uniformly in σ, from σ = 1 (θ_i = 0) to σ(π/2)
   (θ_i = π/2): the paper's prescription (the steps of σ are the steps of the visible
   microfacet area); one azimuth φ_i = 0 (isotropic).
4. **VNDF tables** (``vndf``, 128 x 128 per θ_i) on the grid of
   u_m = (sqrt(2θm/π), (φm - φi + π)/2π): D_wi(m) times the Jacobian 2π² u sin θm of
   that map, ``D`` and ``σ`` read back from the stored float32 tables exactly as the
   reader interpolates them.
5. **The warped grid.**  A regular 32 x 32 grid of sample points s in [0, 1]² is pushed
   through the VNDF sampling map (the continuous ``Marginal2D`` warp of
   :mod:`brdf.io._marginal2d`, whose inverse the reader applies): s -> u_m -> m ->
   wo = 2 (wi·m) m - wi.  The material is evaluated there and stored as
   ``rgb = f_r cos θo · 4 σ(wi) / D(m)``, so that the reader's
   ``rgb(s) · D(u_m) / (4 σ(u_wi))`` (``jacobian = 1``) is ``f_r cos θo`` at every grid
   point; between them the value is bilinear in s and linear in θ_i (the resampling
   error, measured by :func:`resampling_error`).
6. **Luminance** (``luminance``): Rec. 709 Y of ``rgb``, the density Mitsuba samples s
   from (the residual of the VNDF warp).

Fields written (dtypes of the RGL database files): ``version`` u32 (2,) = (1, 0),
``description`` u8, ``phi_i`` f32 (1,), ``theta_i`` f32 (n_theta_i,), ``ndf`` and
``sigma`` f32 (2, 128), ``vndf`` f32 (1, n_theta_i, 128, 128), ``luminance`` f32
(1, n_theta_i, 32, 32), ``rgb`` f32 (1, n_theta_i, 3, 32, 32), ``jacobian`` u8 (1,) = 1.
``channels="spectral"`` writes ``spectra`` f32 (1, n_theta_i, L, 32, 32) and
``wavelengths`` f32 (L,) instead of ``rgb``, with CIE 1931 ȳ weights in place of the
Rec. 709 ones (luminance and the retro-reflection).
The database's ``valid`` mask (measurement bookkeeping, read by neither Mitsuba nor the
toolkit) is not written.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._checks import describe
from ..errors import BRDFValueError
from ..models.ndf_tabulated import default_nodes, ndf_from_retroreflection
from ._marginal2d import Marginal2D
from ._pairs import rgb_eval
from .tensor_file import write_tensor_file

__all__ = ["rgl_fields", "write_rgl", "resampling_error"]

_HALF_PI = 0.5 * np.pi
_REC709_Y = np.array([0.2126, 0.7152, 0.0722])  # linear sRGB -> luminance Y
#: what ``channels`` takes
CHANNELS = ("rgb", "spectral")
#: wavelengths (nm) of a spectral file when the material has no native bands
DEFAULT_WAVELENGTHS = tuple(float(v) for v in np.arange(380.0, 781.0, 10.0))
_Z_MIN = 2e-3  # directions are evaluated with cos θ >= this (the material is 0 at grazing)
_TINY = 1e-30
#: the stored NDF is floored at this fraction of its peak (see rgl_fields)
NDF_FLOOR = 1e-4


def _theta2u(theta):
    return np.sqrt(np.clip(theta, 0.0, _HALF_PI) / _HALF_PI)


def _rgb_eval(material, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    return rgb_eval(material, wi, wo, "an RGB .bsdf")


class _Channels:
    """How the material is evaluated and weighted: RGB (3 channels) or spectral (L nm)."""

    def __init__(self, material, channels: str, wavelengths) -> None:
        from ..traits import traits_of

        if channels not in CHANNELS:
            raise BRDFValueError(f"channels must be one of {CHANNELS}; got {channels!r}")
        traits = traits_of(material)
        self.material = material
        self.spectral = channels == "spectral"
        if not self.spectral:
            if traits.is_spectral:
                raise BRDFValueError(
                    f"material {describe(repr(material), 60)} is spectral; channels='rgb' "
                    "needs a grey or RGB material (write it with channels='spectral')"
                )
            self.lam = None
            self.weights = _REC709_Y
            return
        if wavelengths is None:
            native = tuple(traits.wavelengths)
            wavelengths = native if len(native) >= 2 else DEFAULT_WAVELENGTHS
        lam = np.asarray(wavelengths, dtype=np.float64).reshape(-1)
        if (
            lam.size < 2
            or not np.all(np.isfinite(lam))
            or np.any(np.diff(lam) <= 0)
            or (lam[0] <= 0)
        ):
            raise BRDFValueError(
                f"wavelengths must be >= 2 strictly increasing values in nm (> 0); got "
                f"{describe(lam)}"
            )
        self.lam = lam
        self.weights = _cie_y(lam)

    @property
    def n(self) -> int:
        return 3 if self.lam is None else int(self.lam.size)

    def eval(self, wi: np.ndarray, wo: np.ndarray, material=None) -> np.ndarray:
        """f_r (sr^-1) as (N, channels)."""
        mat = self.material if material is None else material
        if self.lam is None:
            return _rgb_eval(mat, wi, wo)
        v = np.asarray(mat.eval(wi, wo, wavelength=self.lam), dtype=float)
        return v.reshape(wi.shape[0], self.lam.size)


def _cie_y(lam: np.ndarray) -> np.ndarray:
    """Weights of a luminance sum over the wavelengths ``lam`` (nm): CIE 1931 ȳ x Δλ."""
    import colour

    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"]
    ybar = np.interp(lam, cmfs.wavelengths, cmfs.values[:, 1], left=0.0, right=0.0)
    width = np.gradient(lam)
    w = ybar * width
    if not np.any(w > 0):
        raise BRDFValueError(
            f"wavelengths {describe(lam)} lie outside the visible range (360-830 nm): no "
            "luminance to sample by"
        )
    return w / w.sum()


def _clamp_up(w: np.ndarray) -> np.ndarray:
    w = w.copy()
    w[:, 2] = np.maximum(w[:, 2], _Z_MIN)
    return w / np.linalg.norm(w, axis=1, keepdims=True)


def _solve_linear_cdf(rem, v0, v1, n_cells):
    """t in [0, 1] with t (v0 + (v1 - v0) t / 2) / n_cells = rem (a linear density's CDF)."""
    c = rem * n_cells
    disc = np.sqrt(np.maximum(v0 * v0 + 2.0 * (v1 - v0) * c, 0.0))
    den = v0 + disc
    t = np.divide(2.0 * c, den, out=np.zeros_like(c), where=den > 0)
    return np.clip(t, 0.0, 1.0)


def _sample_slice(data: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The continuous bilinear sampling map of one slice (H, W): s (n, 2) -> u (n, 2).

    The exact inverse of :meth:`Marginal2D.invert` (same trapezoid CDFs): the marginal
    over y, then the conditional over x at that y.
    """
    h, w = data.shape
    cond = np.cumsum(0.5 / (w - 1) * (data[:, :-1] + data[:, 1:]), axis=1)  # (h, w-1)
    rows = cond[:, -1]
    marg = np.cumsum(0.5 / (h - 1) * (rows[:-1] + rows[1:]))  # (h-1,)
    target = s[:, 1] * marg[-1]
    iy = np.minimum(np.sum(marg[None, :] <= target[:, None], axis=1), h - 2)
    rem = target - np.where(iy > 0, marg[np.maximum(iy - 1, 0)], 0.0)
    r0, r1 = rows[iy], rows[iy + 1]
    fy = _solve_linear_cdf(rem, r0, r1, h - 1)
    cx = cond[iy] + (cond[iy + 1] - cond[iy]) * fy[:, None]  # (n, w-1) CDF at that y
    target_x = s[:, 0] * (r0 + (r1 - r0) * fy)
    ix = np.minimum(np.sum(cx <= target_x[:, None], axis=1), w - 2)
    k = np.arange(s.shape[0])
    rem_x = target_x - np.where(ix > 0, cx[k, np.maximum(ix - 1, 0)], 0.0)
    c0 = data[iy, ix] + (data[iy + 1, ix] - data[iy, ix]) * fy
    c1 = data[iy, ix + 1] + (data[iy + 1, ix + 1] - data[iy, ix + 1]) * fy
    fx = _solve_linear_cdf(rem_x, c0, c1, w - 1)
    return np.stack([(ix + fx) / (w - 1), (iy + fy) / (h - 1)], axis=1)


def _check_int(value, name: str, lo: int) -> int:
    if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < lo:
        raise BRDFValueError(f"{name} must be an integer >= {lo}; got {value!r}")
    return int(value)


def _ndf_from_material(material, ndf_res: int, ch: _Channels) -> tuple[np.ndarray, np.ndarray]:
    """The ``ndf`` and ``sigma`` fields (2, ndf_res) from the material's retro-reflection."""
    # 1. retro-reflection -> NDF (power iteration, the paper's eigenproblem)
    nodes = default_nodes(ndf_res)
    w_retro = np.stack([np.sin(nodes), np.zeros_like(nodes), np.cos(nodes)], axis=1)
    retro = ch.eval(_clamp_up(w_retro), _clamp_up(w_retro)) @ ch.weights
    retro = np.maximum(np.nan_to_num(retro, nan=0.0, posinf=0.0), 0.0)
    if not np.any(retro[:-1] > 0):
        raise BRDFValueError(
            f"material {describe(repr(material), 60)} has no retro-reflection "
            "(f_r(w, w) = 0 at every elevation): the NDF cannot be derived from it"
        )
    ndf, _ = ndf_from_retroreflection(nodes, retro, shadowing="retro", theta_max=float(nodes[-2]))
    # D is floored at NDF_FLOOR x its peak: rgb = f cos 4σ / D at a sample whose normal
    # lies in a ~0 tail would be huge, and the bilinear blend with its neighbours explodes
    d_row = np.maximum(ndf.values[:, 0], NDF_FLOOR * ndf.values[:, 0].max()).astype(np.float32)
    s_row = ndf.sigma(nodes)[:, 0].astype(np.float32)  # 2. projected area, same nodes
    ndf_field = np.stack([d_row, d_row])
    sigma_field = np.stack([s_row, s_row])
    return ndf_field, sigma_field


def rgl_fields(
    material,
    *,
    n_theta_i: int = 8,
    ndf_res: int = 128,
    vndf_res: int = 128,
    sample_res: int = 32,
    description: str | None = None,
    ndf_source: str = "auto",
    channels: str = "rgb",
    wavelengths=None,
) -> dict:
    """The fields of an isotropic RGB RGL file for ``material`` (see the module docstring).

    Parameters
    ----------
    material
        Any material of the toolkit contract (``eval(wi, wo)`` -> grey (N,) or RGB
        (N, 3) f_r in sr^-1; ``traits``), isotropic.
    n_theta_i : int
        Incident elevations (>= 2; the database files have 8).
    ndf_res : int
        Columns of ``ndf`` / ``sigma`` (nodes θ = (π/2) u², u uniform; >= 4).
    vndf_res : int
        Side of each VNDF table (>= 2).
    sample_res : int
        Side of each ``luminance`` / ``rgb`` table: the warped grid (>= 2).
    description : str, optional
        Stored in ``description`` (default: the material's own ``description``, as an
        RGL file has, else its repr).
    channels : {"rgb", "spectral"}
        ``"rgb"``: an ``rgb`` field (grey or RGB materials); ``"spectral"``: ``spectra``
        + ``wavelengths`` (any material: RGB ones are upsampled by their ``eval``).
    wavelengths : array_like, optional
        nm of a spectral file (default: the material's native bands, else
        :data:`DEFAULT_WAVELENGTHS`, 380-780 nm every 10 nm).
    ndf_source : {"auto", "retro"}
        ``"retro"``: D by power iteration on the material's retro-reflection;
        ``"auto"`` (default): the same, except that an RGL material (re-encoding) keeps
        its own ``ndf`` and ``sigma`` fields.

    Returns
    -------
    dict of str -> ndarray
        Ready for :func:`brdf.io.tensor_file.write_tensor_file`.

    Raises
    ------
    BRDFValueError
        An anisotropic, spatially varying or spectral material, bad resolutions, or a
        material with no retro-reflection to derive the NDF from.
    """
    from ..traits import traits_of

    traits = traits_of(material)
    if not traits.isotropic or traits.spatially_varying:
        raise BRDFValueError(
            f"material {describe(repr(material), 60)} is "
            f"{'anisotropic' if not traits.isotropic else 'spatially varying'}; the .bsdf "
            "writer builds isotropic files of uniform materials only"
        )
    ch = _Channels(material, channels, wavelengths)
    if ndf_source not in ("auto", "retro"):
        raise BRDFValueError(f"ndf_source must be 'auto' or 'retro'; got {ndf_source!r}")
    n_theta_i = _check_int(n_theta_i, "n_theta_i", 2)
    ndf_res = _check_int(ndf_res, "ndf_res", 4)
    vndf_res = _check_int(vndf_res, "vndf_res", 2)
    sample_res = _check_int(sample_res, "sample_res", 2)

    own = getattr(material, "fields", None) if ndf_source == "auto" else None
    if isinstance(own, dict) and "ndf" in own and "sigma" in own:
        # re-encoding an RGL file: its own NDF (floored as below) and projected area
        d = np.asarray(own["ndf"], np.float64)
        ndf_field = np.maximum(d, NDF_FLOOR * d.max()).astype(np.float32)
        sigma_field = np.asarray(own["sigma"], np.float32)
    else:
        ndf_field, sigma_field = _ndf_from_material(material, ndf_res, ch)
    ndf_tab = Marginal2D(ndf_field, normalize=False, sampling=False)
    sigma_tab = Marginal2D(sigma_field, normalize=False, sampling=False)

    # 3. incident elevations uniform in σ (σ decreases from 1 at the normal)
    fine = np.linspace(0.0, _HALF_PI, 4097)
    sig_fine = sigma_tab.eval(np.stack([_theta2u(fine), np.zeros_like(fine)], axis=1))
    sig_fine = np.minimum.accumulate(sig_fine)  # monotone for the inversion
    targets = np.linspace(sig_fine[0], sig_fine[-1], n_theta_i)
    theta_i = np.interp(targets[::-1], sig_fine[::-1], fine[::-1])[::-1]
    theta_i[0], theta_i[-1] = 0.0, _HALF_PI
    theta_i = np.maximum.accumulate(theta_i)
    if np.any(np.diff(theta_i) <= 0):  # a flat σ (never for a real NDF): fall back
        theta_i = np.linspace(0.0, _HALF_PI, n_theta_i)
    theta_i = theta_i.astype(np.float32)

    # 4. VNDF tables on the u_m grid
    u = np.linspace(0.0, 1.0, vndf_res)
    ux, uy = np.meshgrid(u, u)  # rows y = φ, columns x = θ
    u_grid = np.stack([ux.ravel(), uy.ravel()], axis=1)
    th_m = u_grid[:, 0] ** 2 * _HALF_PI
    ph_m = 2.0 * np.pi * u_grid[:, 1] - np.pi
    m_grid = np.stack(
        [np.sin(th_m) * np.cos(ph_m), np.sin(th_m) * np.sin(ph_m), np.cos(th_m)], axis=1
    )
    d_grid = ndf_tab.eval(u_grid)
    jac_grid = 2.0 * np.pi**2 * u_grid[:, 0] * np.sin(th_m)
    vndf = np.empty((1, n_theta_i, vndf_res, vndf_res), np.float32)
    ss = np.linspace(0.0, 1.0, sample_res)
    sx, sy = np.meshgrid(ss, ss)
    s_grid = np.stack([sx.ravel(), sy.ravel()], axis=1)
    rgb = np.empty((1, n_theta_i, ch.n, sample_res, sample_res), np.float32)
    for k, th in enumerate(theta_i.astype(np.float64)):  # noqa: B007 - slices, not samples
        wi = np.array([np.sin(th), 0.0, np.cos(th)])
        sig_i = float(sigma_tab.eval(np.array([[_theta2u(th), 0.0]]))[0])
        dot = np.maximum(m_grid @ wi, 0.0)
        table = (jac_grid * dot * d_grid / max(sig_i, _TINY)).reshape(vndf_res, vndf_res)
        vndf[0, k] = table
        # 5. the warped grid: s -> u_m -> m -> wo (through the stored float32 table)
        u_m = _sample_slice(vndf[0, k].astype(np.float64), s_grid)
        tm = u_m[:, 0] ** 2 * _HALF_PI
        pm = 2.0 * np.pi * u_m[:, 1] - np.pi
        m = np.stack([np.sin(tm) * np.cos(pm), np.sin(tm) * np.sin(pm), np.cos(tm)], axis=1)
        wo = 2.0 * (m @ wi)[:, None] * m - wi[None, :]
        ok = (wo[:, 2] > 0) & (m @ wi > 0)
        vals = np.zeros((s_grid.shape[0], ch.n))
        if np.any(ok):
            wi_n = np.broadcast_to(wi, (int(ok.sum()), 3))
            f = ch.eval(_clamp_up(wi_n), _clamp_up(wo[ok]))
            d_m = ndf_tab.eval(u_m[ok])
            scale = np.divide(
                4.0 * sig_i * wo[ok, 2], d_m, out=np.zeros_like(d_m), where=d_m > _TINY
            )
            vals[ok] = np.nan_to_num(f, nan=0.0, posinf=0.0, neginf=0.0) * scale[:, None]
        rgb[0, k] = vals.T.reshape(ch.n, sample_res, sample_res)
    # 6. luminance of the residual: the density Mitsuba samples the grid from
    luminance = np.einsum("c,pkcij->pkij", ch.weights, rgb.astype(np.float64))
    text = (
        description
        if description is not None
        else (getattr(material, "description", None) or repr(material))
    )
    return {
        "version": np.array([1, 0], np.uint32),
        "description": np.frombuffer(text.encode("utf-8"), np.uint8),
        "phi_i": np.zeros(1, np.float32),
        "theta_i": theta_i,
        "sigma": sigma_field,
        "ndf": ndf_field,
        "vndf": vndf,
        "luminance": luminance.astype(np.float32),
        **(
            {"rgb": rgb}
            if ch.lam is None
            else {"spectra": rgb, "wavelengths": ch.lam.astype(np.float32)}
        ),
        "jacobian": np.ones(1, np.uint8),
    }


def write_rgl(path: str | os.PathLike, material, **kwargs) -> dict:
    """Write ``material`` as an RGL ``.bsdf`` file (atomically); returns the fields.

    ``kwargs`` go to :func:`rgl_fields`.  The file is read back with
    :func:`brdf.io.rgl.read_rgl` (the reader's own checks) before this returns.
    """
    from .rgl import read_rgl

    fields = rgl_fields(material, **kwargs)
    write_tensor_file(Path(path), fields)
    read_rgl(path)  # the structural checks of the reader (and of Mitsuba)
    return fields


def resampling_error(
    material,
    written,
    *,
    n: int = 10_000,
    seed: int = 0,
    floor: float = 1e-2,
    theta_max: float | None = None,
) -> dict:
    """Error of a written file against its source at ``n`` random direction pairs.

    Directions are uniform on the hemisphere for both wi and wo.  The error of a pair
    is ``|g_file - g_src| / (|g_src| + floor · mean |g_src|)`` per channel, with
    ``g = f_r cos θo`` (what the file stores and Mitsuba's ``eval`` returns: dividing by
    cos θo near grazing only magnifies the interpolation error of a value that
    contributes ~0), so the tail where both are ~0 does not dominate.  ``theta_max``
    (radians) keeps only the pairs with θi and θo below it (default: all ``n``).

    Returns
    -------
    dict
        ``median``, ``p99``, ``max`` of that relative error, ``n``, ``seed``, ``floor``.
    """
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(2, n, 3))
    v[..., 2] = np.abs(v[..., 2]) + 1e-9
    v /= np.linalg.norm(v, axis=2, keepdims=True)
    wi, wo = v[0], v[1]
    if theta_max is not None:
        keep = (wi[:, 2] > np.cos(theta_max)) & (wo[:, 2] > np.cos(theta_max))
        wi, wo = wi[keep], wo[keep]
    lam = getattr(written, "wavelengths", None)
    if lam is None:
        ref, got = _rgb_eval(material, wi, wo), _rgb_eval(written, wi, wo)
    else:
        ref = np.asarray(material.eval(wi, wo, wavelength=lam), float).reshape(-1, lam.size)
        got = written.eval(wi, wo)
    ref, got = ref * wo[:, 2:3], got * wo[:, 2:3]
    scale = floor * float(np.mean(np.abs(ref)))
    rel = np.abs(got - ref) / (np.abs(ref) + max(scale, _TINY))
    return {
        "median": float(np.median(rel)),
        "p99": float(np.quantile(rel, 0.99)),
        "max": float(rel.max()),
        "n": int(wi.shape[0]),
        "seed": seed,
        "floor": floor,
    }
