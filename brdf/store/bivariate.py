"""The bivariate (θh, θd) reduction of an isotropic BRDF (Romeiro, Vasilyev, Zickler 2008).

Most isotropic materials vary little with φd at fixed (θh, θd); dropping φd leaves a
compact 2-D table per channel or band.  The result is an ordinary store table in the
``half_diff_isotropic`` axis set whose ``phi_d`` axis has one sample (a table is constant
along a one-sample axis), so it is saved, opened, rendered and plotted like every table:

    axes  theta_h (n_h, dense near 0: θ = (π/2) u², the MERL warp), theta_d (n_d,
          uniform), phi_d (1 sample, π/2), and the source's channel or wavelength axis.

Each (θh, θd) node holds a statistic over φd of the source's values: the **median**
(default; robust to the φd-dependent retro and grazing features) or the mean, over the
φd samples whose wi and wo are above the horizon.  A node with no such sample takes its
θd neighbour's value.

Sources: a material (anything with ``eval(wi, wo)`` and ``traits``: a store table
through :class:`brdf.materials.adapters.TableMaterial`, an RGL or MERL file, a model),
evaluated on a (θh, θd, φd) grid (:func:`bivariate_from_material`); or scattered samples,
binned to the nearest node (:func:`bivariate_from_samples`).

The error of the reduction is reported as the store's reductions report theirs
(:mod:`brdf.store.reduce`): :func:`reduce_bivariate` evaluates the bivariate table at every
stored sample of the original table (above the horizon) and returns
``max_rel_error = max|r - f| / max|f|`` and ``rms_rel_error = sqrt(sum (r - f)² / sum f²)``
with the same ``definition`` text, ``shape_before`` and ``shape_after``.

References
----------
.. [1] Romeiro, F., Vasilyev, Y., Zickler, T. (2008). Passive reflectometry. ECCV 2008,
   LNCS 5305, 859-872. https://doi.org/10.1007/978-3-540-88693-8_63
"""

from __future__ import annotations

import numpy as np

from .. import geometry as geo
from ..errors import BRDFValueError
from .axes import Axis, coords_to_directions
from .reduce import DEFINITION, _blocks
from .table import Table

__all__ = ["bivariate_axes", "bivariate_from_material", "bivariate_from_samples",
           "reduce_bivariate", "bivariate_errors", "STATISTICS"]

STATISTICS = ("median", "mean")
_HALF_PI = 0.5 * np.pi


def _check_n(n, name: str) -> int:
    if not isinstance(n, (int, np.integer)) or n < 2:
        raise BRDFValueError(f"{name} must be an integer >= 2; got {n!r}")
    return int(n)


def bivariate_axes(n_theta_h: int = 90, n_theta_d: int = 90) -> list[Axis]:
    """The angular axes of a bivariate table: ``theta_h`` (warped), ``theta_d``, ``phi_d`` (1)."""
    nh, nd = _check_n(n_theta_h, "n_theta_h"), _check_n(n_theta_d, "n_theta_d")
    th = _HALF_PI * np.linspace(0.0, 1.0, nh) ** 2
    td = np.linspace(0.0, _HALF_PI, nd)
    return [Axis("theta_h", th), Axis("theta_d", td), Axis("phi_d", [_HALF_PI])]


def _band_axis(traits) -> list[Axis]:
    if traits is None or traits.colour == "grey":
        return []
    if traits.is_rgb:
        return [Axis("channel", units=traits.colour_space, labels=traits.channels)]
    return [Axis("wavelength", np.asarray(traits.wavelengths, dtype=float))]


def _statistic(v: np.ndarray, axis: int, statistic: str) -> np.ndarray:
    with np.errstate(all="ignore"):
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN nodes: filled below
            return (np.nanmedian(v, axis=axis) if statistic == "median"
                    else np.nanmean(v, axis=axis))


def _fill_empty(v: np.ndarray) -> np.ndarray:
    """(n_h, n_d, C) with NaN nodes: each takes the nearest valid θd value of its row."""
    out = v.copy()
    for i in np.flatnonzero(np.isnan(v).any(axis=(1, 2))):  # rows, not samples
        ok = ~np.isnan(v[i, :, 0])
        if not ok.any():
            out[i] = 0.0 if i == 0 else out[i - 1]
            continue
        idx = np.flatnonzero(ok)
        near = idx[np.clip(np.searchsorted(idx, np.arange(v.shape[1])), 0, idx.size - 1)]
        out[i] = v[i, near]
    return out


def _table(values: np.ndarray, traits, n_h: int, n_d: int, provenance: dict) -> Table:
    axes = bivariate_axes(n_h, n_d)
    band = _band_axis(traits)
    v = values.reshape(n_h, n_d, 1, -1)
    if not band:
        v = v[..., 0]
    prov = {"reduction": "bivariate (theta_h, theta_d), Romeiro et al. 2008", **provenance}
    return Table(axes + band, v, "brdf", prov)


def bivariate_from_material(material, n_theta_h: int = 90, n_theta_d: int = 90, *,
                            n_phi_d: int = 32, statistic: str = "median",
                            theta_max: float = np.radians(89.0)) -> Table:
    """The bivariate table of a material: a statistic over φd of its values per node.

    Parameters
    ----------
    material : object with ``eval(wi, wo)`` and ``traits``
        Isotropic (its traits say so; else BRDFValueError).
    n_theta_h, n_theta_d : int
        Nodes of θh (warped) and θd (uniform).
    n_phi_d : int
        φd samples in [0, π] per node (bilateral symmetry of an isotropic BRDF).
    statistic : {"median", "mean"}
    theta_max : float
        Pairs with θi or θo beyond it (radians) are left out of the statistic.

    Returns
    -------
    Table
        ``half_diff_isotropic`` axes with a one-sample ``phi_d`` (module docstring).
    """
    if statistic not in STATISTICS:
        raise BRDFValueError(f"statistic must be one of {STATISTICS}; got {statistic!r}")
    traits = getattr(material, "traits", None)
    if traits is not None and not traits.isotropic:
        raise BRDFValueError("the bivariate (theta_h, theta_d) table needs an isotropic "
                             "material; this one is anisotropic")
    nh, nd = _check_n(n_theta_h, "n_theta_h"), _check_n(n_theta_d, "n_theta_d")
    npd = _check_n(n_phi_d, "n_phi_d")
    ax = bivariate_axes(nh, nd)
    pd = (np.arange(npd) + 0.5) * np.pi / npd
    th, td, ph = np.meshgrid(ax[0].values, ax[1].values, pd, indexing="ij")
    wi, wo = geo.half_diff_to_directions(th.ravel(), np.zeros(th.size), td.ravel(),
                                         ph.ravel())
    cmax = np.cos(theta_max)
    ok = (wi[:, 2] > cmax) & (wo[:, 2] > cmax)
    vals = np.asarray(material.eval(wi[ok], wo[ok]), dtype=float)
    vals = vals.reshape(vals.shape[0], -1)
    full = np.full((th.size, vals.shape[1]), np.nan)
    full[ok] = vals
    grid = _statistic(full.reshape(nh, nd, npd, -1), 2, statistic)
    src = f"{type(material).__name__} {getattr(material, 'path', '') or ''}".strip()
    return _table(_fill_empty(grid), traits, nh, nd,
                  {"source": src, "statistic": f"{statistic} over {npd} phi_d in [0, pi]"})


def bivariate_from_samples(wi, wo, values, traits=None, n_theta_h: int = 90,
                           n_theta_d: int = 90, *, statistic: str = "median") -> Table:
    """The bivariate table of scattered samples: each binned to its nearest (θh, θd) node.

    Parameters
    ----------
    wi, wo : ndarray (N, 3)
    values : ndarray (N,) or (N, C)
        f_r (sr^-1); NaN entries are ignored.
    traits : brdf.materials.Traits, optional
        Names the channels or bands of ``values`` (grey when omitted).
    n_theta_h, n_theta_d : int
    statistic : {"median", "mean"}

    Raises
    ------
    BRDFValueError
        Empty data; a bad statistic.
    """
    if statistic not in STATISTICS:
        raise BRDFValueError(f"statistic must be one of {STATISTICS}; got {statistic!r}")
    wi = np.asarray(wi, float).reshape(-1, 3)
    wo = np.asarray(wo, float).reshape(-1, 3)
    y = np.asarray(values, float).reshape(wi.shape[0], -1)
    keep = (wi[:, 2] > 0) & (wo[:, 2] > 0)
    if not keep.any():
        raise BRDFValueError("data hold no sample with wi and wo above the horizon; the "
                             "bivariate table needs samples")
    nh, nd = _check_n(n_theta_h, "n_theta_h"), _check_n(n_theta_d, "n_theta_d")
    ax = bivariate_axes(nh, nd)
    th, _, td, _ = geo.directions_to_half_diff(wi[keep], wo[keep])
    ih = _nearest(ax[0].values, th)
    idd = _nearest(ax[1].values, td)
    cell = ih * nd + idd
    y = y[keep]
    out = np.full((nh * nd, y.shape[1]), np.nan)
    for k in range(y.shape[1]):  # channels: a handful; the samples are vectorised
        good = np.isfinite(y[:, k])
        c, v = cell[good], y[good, k]
        if statistic == "mean":
            cnt = np.bincount(c, minlength=nh * nd)
            tot = np.bincount(c, weights=v, minlength=nh * nd)
            out[cnt > 0, k] = tot[cnt > 0] / cnt[cnt > 0]
            continue
        order = np.lexsort((v, c))
        c, v = c[order], v[order]
        starts = np.flatnonzero(np.r_[True, c[1:] != c[:-1]])
        counts = np.diff(np.r_[starts, c.size])
        lo = v[starts + (counts - 1) // 2]
        hi = v[starts + counts // 2]
        out[c[starts], k] = 0.5 * (lo + hi)
    return _table(_fill_empty(out.reshape(nh, nd, -1)), traits, nh, nd,
                  {"source": "scattered samples", "statistic": f"{statistic} per node",
                   "n_samples": int(keep.sum())})


def _nearest(nodes: np.ndarray, x: np.ndarray) -> np.ndarray:
    j = np.clip(np.searchsorted(nodes, x), 1, nodes.size - 1)
    return np.where(np.abs(x - nodes[j - 1]) <= np.abs(nodes[j] - x), j - 1, j)


def bivariate_errors(original: Table, reduced: Table) -> tuple[float, float, int]:
    """(max, RMS) relative error of ``reduced`` at ``original``'s stored samples, and their count.

    The definition of :mod:`brdf.store.reduce` (``DEFINITION``), over the samples whose
    wi and wo are above the horizon (below it the BRDF is 0 by convention, not data).
    """
    original = original.load()
    maxd = maxf = sumd2 = sumf2 = 0.0
    used = 0
    for _, _, c, f in _blocks(original):
        wi, wo = coords_to_directions(original.axis_set, c)
        wi = wi / np.linalg.norm(wi, axis=-1, keepdims=True)
        wo = wo / np.linalg.norm(wo, axis=-1, keepdims=True)
        ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
        if not ok.any():
            continue
        r = np.asarray(reduced.eval(wi[ok], wo[ok]), dtype=float).reshape(int(ok.sum()), -1)
        f = np.asarray(f[ok], dtype=float).reshape(r.shape)
        d = r - f
        maxd = max(maxd, float(np.max(np.abs(d))))
        maxf = max(maxf, float(np.max(np.abs(f))))
        sumd2 += float(np.sum(d * d))
        sumf2 += float(np.sum(f * f))
        used += int(ok.sum())
    if maxf == 0.0:
        return ((0.0, 0.0) if maxd == 0.0 else (float("inf"), float("inf"))) + (used,)
    return maxd / maxf, float(np.sqrt(sumd2 / sumf2)), used


def reduce_bivariate(table: Table, n_theta_h: int = 90, n_theta_d: int = 90, *,
                     n_phi_d: int = 32, statistic: str = "median"):
    """Reduce an isotropic (or full) table to its bivariate (θh, θd) form, with the error.

    Parameters
    ----------
    table : Table
        Any angular axis set without x, y (a full table must be isotropic to be reduced
        without loss of meaning; the error report says how much φ dependence is lost).
    n_theta_h, n_theta_d, n_phi_d : int
    statistic : {"median", "mean"}

    Returns
    -------
    reduced : Table
    report : dict
        As :func:`brdf.store.reduce.reduce_table`'s: ``kinds`` (["bivariate"]), ``steps``,
        ``max_rel_error``, ``rms_rel_error``, ``shape_before``, ``shape_after``,
        ``definition``; plus ``n_compared`` (stored samples above the horizon).

    Examples
    --------
    >>> import numpy as np
    >>> from brdf.store import Axis, Table
    >>> th = np.linspace(0, 1.4, 8)
    >>> axes = [Axis("theta_i", th), Axis("theta_o", th),
    ...         Axis("phi_d", np.linspace(0, 2 * np.pi, 8, endpoint=False))]
    >>> red, rep = reduce_bivariate(Table(axes, np.full((8, 8, 8), 0.3)), 16, 16)
    >>> red.shape, rep["max_rel_error"] < 1e-12
    ((16, 16, 1), True)
    """
    if any(n in table.names for n in ("x", "y")):
        raise BRDFValueError("reduce_bivariate: the table varies over x, y; reduce "
                             "'spatially_uniform' or select one texel first")
    source = table.load()
    material = _TableEval(source)
    reduced = bivariate_from_material(material, n_theta_h, n_theta_d, n_phi_d=n_phi_d,
                                      statistic=statistic)
    mx, rms, used = bivariate_errors(source, reduced)
    step = {"kind": "bivariate", "max_rel_error": mx, "rms_rel_error": rms,
            "shape": list(reduced.shape)}
    reduced.provenance["reductions"] = list(source.provenance.get("reductions", [])) + [step]
    report = {"kinds": ["bivariate"], "steps": [step], "max_rel_error": mx,
              "rms_rel_error": rms, "shape_before": list(table.shape),
              "shape_after": list(reduced.shape), "definition": DEFINITION,
              "n_compared": used}
    return reduced, report


class _TableEval:
    """A table seen as ``eval(wi, wo)`` + ``traits`` (f_r, no cosine) for the reduction."""

    def __init__(self, table: Table) -> None:
        if table.quantity != "brdf":
            raise BRDFValueError(
                f"reduce_bivariate needs a table of quantity 'brdf' (f_r); got "
                f"{table.quantity!r}")
        self.table = table
        self.traits = table.traits

    def eval(self, wi, wo):
        return np.asarray(self.table.eval(wi, wo), dtype=float)
