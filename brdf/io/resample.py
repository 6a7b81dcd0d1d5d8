"""Resample a measured material on a regular grid into store tables, with the error.

The material is evaluated (vectorised, in blocks) at every grid point; the
table interpolates multilinearly between them.  :func:`resampling_error`
compares the table with the material at random direction pairs that are *not*
grid points, which is the error a user of the table inherits.

Grids
-----
``"half_diff"`` (default for isotropic materials): θh square-root spaced on
[0, π/2] (dense near the specular peak, as MERL), θd uniform on [0, π/2], φd
uniform on [0, 2π) (periodic).  ``"isotropic"``: θi, θo uniform on
[0, theta_max], φd periodic.  Anisotropic materials use the full
(θi, φi, θo, φo).  Nodes whose θo exceeds ``theta_max`` (only the half/difference
grid has them) store ``(f_r cos θo) / cos(theta_max)``: f_r itself is
ill-posed at grazing angles (Mitsuba's tables hold f_r cos θo), and this keeps
those nodes bounded.
"""

from __future__ import annotations

import numpy as np
from tqdm.auto import tqdm

from .._checks import check_in_range
from .._hdf5 import require_memory
from ..errors import BRDFValueError

__all__ = ["to_table", "resampling_error", "random_samples", "DEFAULT_THETA_MAX"]

DEFAULT_THETA_MAX = np.radians(88.0)  # f_r = (f_r cos θo) / cos θo is ill-posed at 90°


GRIDS = ("half_diff", "isotropic")


def _grid_axes(material, grid: str, n_theta: int, n_phi: int, theta_max: float):
    from ..store import Axis

    theta = np.linspace(0.0, theta_max, n_theta)
    phi = np.linspace(0.0, 2.0 * np.pi, n_phi, endpoint=False)
    if not getattr(material, "isotropic", True):
        return [Axis("theta_i", theta), Axis("phi_i", phi), Axis("theta_o", theta),
                Axis("phi_o", phi)]
    if grid == "isotropic":
        return [Axis("theta_i", theta), Axis("theta_o", theta), Axis("phi_d", phi)]
    theta_h = (np.arange(n_theta) / (n_theta - 1)) ** 2 * (np.pi / 2)
    theta_d = np.linspace(0.0, np.pi / 2, n_theta)
    return [Axis("theta_h", theta_h), Axis("theta_d", theta_d), Axis("phi_d", phi)]


def _values(material, wi, wo, theta_max: float) -> np.ndarray:
    """f_r, with cos θo floored at cos(theta_max) when the material gives f_r cos θo."""
    if hasattr(material, "eval_cos"):
        return material.eval_cos(wi, wo) / np.maximum(wo[:, 2], np.cos(theta_max))[:, None]
    return material.eval(wi, wo)


def _evaluate_grid(material, axes, block: int, progress: bool | None,
                   theta_max: float = DEFAULT_THETA_MAX) -> np.ndarray:
    from ..store.axes import axis_set_of, coords_to_directions

    names = tuple(a.name for a in axes)
    kind = axis_set_of(names)
    shape = tuple(len(a) for a in axes)
    total = int(np.prod(shape))
    out = np.empty((total, material.traits.n_bands or 1))
    show = (total > 16 * block) if progress is None else progress
    for start in tqdm(range(0, total, block), disable=not show, desc="resample", unit="block"):
        flat = np.arange(start, min(start + block, total))
        multi = np.unravel_index(flat, shape)
        coords = {a.name: a.values[m] for a, m in zip(axes, multi, strict=True)}
        wi, wo = coords_to_directions(kind, coords)
        wi = wi / np.linalg.norm(wi, axis=-1, keepdims=True)
        wo = wo / np.linalg.norm(wo, axis=-1, keepdims=True)
        out[flat] = _values(material, wi, wo, theta_max)
    return out.reshape(shape + (material.traits.n_bands or 1,))


def to_table(
    material,
    *,
    grid: str = "half_diff",
    n_theta: int = 45,
    n_phi: int = 90,
    theta_max: float = DEFAULT_THETA_MAX,
    axes=None,
    n_check: int = 20000,
    seed: int = 0,
    block: int = 1 << 15,
    progress: bool | None = None,
):
    """Resample ``material`` (a material with spectral or RGB traits) into a store table.

    Parameters
    ----------
    material : RGLMaterial or similar
        Evaluated with ``material.eval(wi, wo)`` -> (N, channels).
    grid : {"half_diff", "isotropic"}
        Axes of an isotropic material (see the module docstring); anisotropic
        materials always get (theta_i, phi_i, theta_o, phi_o).
    n_theta, n_phi : int
        Samples per polar axis and per azimuth axis (azimuths uniform on
        [0, 2π), periodic).
    theta_max : float
        Largest polar angle of the θi/θo grids, and the cos θo floor (radians).
    axes : list of brdf.store.Axis, optional
        Use these angular axes instead.
    n_check : int
        Random pairs for :func:`resampling_error` (0 skips the check).
    seed : int
        Seed of those pairs.
    block, progress
        Grid points per ``eval`` call; tqdm bar (default: only for big grids).

    Returns
    -------
    Table
        A spectral material gives one Table with a last ``wavelength`` axis; an
        RGB one a table with a channel axis (R, G, B, linear sRGB).  The
        resampling error is in ``provenance["resampling_error"]``.

    Raises
    ------
    BRDFValueError
        Grid sizes below 2 or ``theta_max`` outside (0, π/2].
    """
    from ..store import Axis, Table

    if axes is None:
        for name, n in (("n_theta", n_theta), ("n_phi", n_phi)):
            if not isinstance(n, (int, np.integer)) or n < 2:
                raise BRDFValueError(f"{name} must be an integer >= 2; got {n!r}")
        check_in_range(theta_max, "theta_max", 0.0, np.pi / 2, lo_open=True)
        if grid not in GRIDS:
            raise BRDFValueError(f"grid must be one of {GRIDS}; got {grid!r}")
        require_memory(8.0 * n_theta * n_theta * n_phi * 8, "n_theta x n_phi", (n_theta, n_phi))
        axes = _grid_axes(material, grid, int(n_theta), int(n_phi), float(theta_max))
    values = _evaluate_grid(material, list(axes), block, progress, float(theta_max))
    prov = {
        "source": f"{type(material).__name__} {getattr(material, 'path', '')}".strip(),
        "description": getattr(material, "description", ""),
        "resampled": "material evaluated at every grid point; multilinear in between",
        "theta_max": float(theta_max),
    }
    traits = material.traits
    if traits.is_rgb:
        band = Axis("channel", units=traits.colour_space, labels=traits.channels)
    else:
        band = Axis("wavelength", np.asarray(traits.wavelengths, dtype=float))
    table = Table(list(axes) + [band], values, "brdf", prov)
    if n_check:
        table.provenance["resampling_error"] = resampling_error(
            material, table, n=n_check, seed=seed, theta_max=float(theta_max))
    return table


def _cap_directions(rng: np.random.Generator, k: int, theta_max: float) -> np.ndarray:
    """``k`` directions uniform in solid angle on the cap θ <= theta_max."""
    z = rng.uniform(np.cos(theta_max), 1.0, k)
    phi = rng.uniform(0.0, 2.0 * np.pi, k)
    s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def random_samples(material, n: int = 4000, *, seed: int = 0,
                   theta_max: float = np.radians(80.0), channel: int | str | None = None) -> dict:
    """Random direction pairs and the material's values: input for :func:`brdf.fit.fit`.

    Parameters
    ----------
    material : RGLMaterial, MERLMaterial or similar
    n : int
        Number of pairs, wi and wo each uniform in solid angle on θ <= ``theta_max``.
    seed : int
    theta_max : float
        Radians.
    channel : int or {"R", "G", "B"}, optional
        For RGB data: keep one channel (values (N,)); by default all (N, 3), with
        ``channels`` and ``colour_space`` naming them (``wavelengths`` None).

    Returns
    -------
    dict
        ``wi``, ``wo`` (N, 3), ``values``, ``wavelengths`` and ``provenance``.

    Examples
    --------
    >>> import brdf.fit  # doctest: +SKIP
    >>> data = random_samples(read_rgl("paper_white_rgb.bsdf"), channel="G")  # doctest: +SKIP
    >>> brdf.fit.fit("lambert+ggx", data).report()  # doctest: +SKIP
    """
    if not isinstance(n, (int, np.integer)) or n < 1:
        raise BRDFValueError(f"n must be a positive integer; got {n!r}")
    require_memory(128.0 * n, "n (samples)", n)  # directions, values and sigma per sample
    check_in_range(theta_max, "theta_max", 0.0, np.pi / 2, lo_open=True)
    rng = np.random.default_rng(seed)
    wi, wo = _cap_directions(rng, n, theta_max), _cap_directions(rng, n, theta_max)
    values = material.eval(wi, wo)
    traits = material.traits
    lam = np.asarray(traits.wavelengths, dtype=float) if traits.wavelengths else None
    channels = traits.channels
    if channel is not None:
        if not traits.is_rgb:
            raise BRDFValueError("channel applies to RGB data; this material is spectral")
        names = {"R": 0, "G": 1, "B": 2}
        k = names.get(channel, channel)
        if not isinstance(k, (int, np.integer)) or not 0 <= k < values.shape[1]:
            raise BRDFValueError(f"channel must be 0-2 or one of R, G, B; got {channel!r}")
        values = values[:, k]
        channels = ()
    return {
        "wi": wi, "wo": wo, "values": values, "wavelengths": lam,
        "channels": channels, "colour_space": traits.colour_space if channels else None,
        "provenance": {"source": f"{type(material).__name__} {getattr(material, 'path', '')}",
                       "sampling": "uniform solid angle, both directions",
                       "theta_max": float(theta_max), "seed": int(seed), "channel": channel},
    }


def resampling_error(material, table, *, n: int = 20000, seed: int = 0,
                     theta_max: float = DEFAULT_THETA_MAX) -> dict:
    """Error of ``table`` against ``material`` at ``n`` random pairs (θi, θo <= theta_max).

    Returns
    -------
    dict
        ``nrmse`` (RMS difference over RMS value), ``median_rel``, ``p95_rel``
        and ``max_rel`` (|table - material| / |material| over the points whose
        value exceeds 1e-3 of the largest one), ``max_abs`` (sr^-1), ``n``,
        ``seed``.
    """
    rng = np.random.default_rng(seed)
    wi, wo = _cap_directions(rng, n, theta_max), _cap_directions(rng, n, theta_max)
    ref = material.eval(wi, wo)
    got = table.eval(wi, wo)
    if got.shape != ref.shape:
        raise BRDFValueError(f"table returns shape {got.shape}, material {ref.shape}")
    diff = np.abs(got - ref)
    scale = np.abs(ref)
    big = scale > 1e-3 * scale.max()
    rel = diff[big] / scale[big]
    rms = float(np.sqrt(np.mean(ref**2)))
    return {
        "nrmse": float(np.sqrt(np.mean(diff**2)) / rms) if rms > 0 else 0.0,
        "median_rel": float(np.median(rel)) if rel.size else 0.0,
        "p95_rel": float(np.quantile(rel, 0.95)) if rel.size else 0.0,
        "max_rel": float(rel.max()) if rel.size else 0.0,
        "max_abs": float(diff.max()),
        "n": int(n),
        "seed": int(seed),
    }
