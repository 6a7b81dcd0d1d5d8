"""Per-band fits that use their structure: the bands decouple given the lobe shape.

In a per-band fit (``spectral="per_band"``) the lobe's shape (a roughness) is shared
by every band while the amplitudes (an albedo) and the Fresnel parameters (a
dielectric's ``eta``, a conductor's ``eta`` and ``k``) have one value per band.  Once
the shape is fixed, each band is a problem of its own in two or three unknowns: the
linear amplitudes are solved exactly (bounded linear least squares) and the one or
two non-linear per-band parameters are found by a grid search, band by band.

The joint Levenberg-Marquardt (or trust-region) refinement of all bands at once
cannot do this: a conductor's reflectance is nearly the same along a curve of
(``eta``, ``k``) (the normal-incidence reflectance F0 fixes most of it), so from one
start shared by every band most bands slide into a local minimum along that curve,
or onto a bound (measured: Lambert + GGX conductor, 16 bands, 400 noise-free
samples: cost 17-43 from the defaults against 1e-26 at the truth).

:func:`release_bands` does the band-by-band search at the shared values of a first
fit and returns a per-band start; :func:`brdf.fit.least_squares.fit` refines it
jointly and keeps whichever optimum has the lower cost (the shared parameters then
move too, so the search and the refinement repeat while the cost drops).

References: Golub & Pereyra, *Separable nonlinear least squares: the variable
projection method and its applications*, Inverse Problems 19 (2003) R1 (the exact
elimination of the linear amplitudes).
"""

from __future__ import annotations

import numpy as np

from .initial import _linear_weights, _probe_values, _solve_many, inside, linear_entries
from .layout import Entry, with_values
from .objective import Objective

__all__ = ["release_bands", "band_axis", "AXIS_POINTS", "CHUNK_VALUES"]

#: grid points of one non-linear per-band parameter (alone: AXIS_POINTS[0]; two of
#: them: AXIS_POINTS[1] each, a product grid)
AXIS_POINTS = (48, 20)
#: the grid of a parameter spans [start / SPAN[0], start * SPAN[1]] within its bounds
#: (start: the largest of its values, 1 when they are 0): a conductor's default eta
#: 0.958 gives 0.032-4.8, its k 6.69 gives 0.22-33 (and k = 0)
SPAN = (30.0, 5.0)
#: model values (samples x bands x grid points) evaluated at once by the search
CHUNK_VALUES = 1_000_000


def band_axis(e: Entry, value, n: int) -> np.ndarray:
    """Grid values of one per-band, non-linear parameter, strictly inside its bounds.

    Log-spaced over [s / SPAN[0], s * SPAN[1]] (s: the largest start value) cut to
    the bounds; with a lower bound of 0 (a conductor's ``k``: no absorption) that
    bound is a grid point too.
    """
    t = e.transform
    v = np.asarray(value, dtype=float)
    s = float(np.max(np.abs(v))) if v.size and np.max(np.abs(v)) > 0 else 1.0
    lo = max(t.lo, s / SPAN[0]) if np.isfinite(t.lo) else s / SPAN[0]
    hi = min(t.hi, s * SPAN[1])
    if not hi > lo:
        lo, hi = (t.lo, t.hi) if np.isfinite(t.hi - t.lo) and t.lo > 0 else (s / SPAN[0], s)
    g = np.geomspace(lo, hi, n - int(np.isfinite(t.lo) and t.lo == 0))
    if np.isfinite(t.lo) and t.lo == 0:
        g = np.concatenate([[0.0], g])
    span = t.hi - t.lo if np.isfinite(t.hi - t.lo) else max(1.0, abs(hi))
    return np.unique(np.clip(g, t.lo + 1e-6 * span, t.hi - 1e-6 * span))


def release_bands(obj: Objective, u: np.ndarray) -> np.ndarray | None:
    """A per-band start from the free vector ``u`` of a first fit.

    With the shared entries at ``u``, every band gets the best point of a grid over
    its non-linear per-band entries (one or two of them), with its linear per-band
    entries solved exactly at each point (bounded, weighted linear least squares with
    the row weights of :mod:`brdf.fit.initial`: the loss itself for ``wls``, ``l2``,
    ``cosine`` and ``relative``, its first-order form for ``log`` and ``cbrt``), or
    keeps its values at ``u`` when those are better.

    The grid is evaluated as extra bands: the models evaluate every band
    independently, so G grid points of an L-band problem are one evaluation of G * L
    bands (in chunks of ~:data:`CHUNK_VALUES` values), plus one per linear entry for
    its basis function (exact: the model is affine in it).

    Returns
    -------
    ndarray or None
        The start (free variables), or ``None`` when the layout has no per-band
        non-linear entries, or more than two.
    """
    layout, fd = obj.layout, obj.data
    if not layout.band_names or fd.values.ndim != 2 or fd.wavelengths is None:
        return None
    base = layout.values(u)
    per_band = [e for e in layout.entries if e.name in layout.band_names]
    lin_names = {e.name for e in linear_entries(obj, base)}
    lin = [e for e in per_band if e.name in lin_names]
    nonlin = [e for e in per_band if e.name not in lin_names]
    if not 1 <= len(nonlin) <= 2:
        return None
    n = AXIS_POINTS[len(nonlin) - 1]
    axes = [band_axis(e, base[e.name], n) for e in nonlin]
    mesh = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)  # (G, k)
    n_s, n_b = fd.values.shape
    wl = np.asarray(fd.wavelengths, dtype=float)
    w = np.where(fd.mask, _linear_weights(obj), 0.0)
    y = np.where(fd.mask, fd.values, 0.0)
    probes = {e.name: _probe_values(e, base[e.name])[:2] for e in lin}
    lo = np.array([e.transform.lo for e in lin])
    hi = np.array([e.transform.hi for e in lin])

    def grid_costs(grid: dict, reps: int):
        """(cost (reps, L), amplitudes (reps, L, K)) with the non-linear entries at
        ``grid`` ((reps * L,) each: point g is bands g * L ... g * L + L - 1)."""
        big = {k: (grid[k] if k in grid else np.tile(v, reps) if k in layout.band_names
                   else v) for k, v in base.items()}
        wl_big = np.tile(wl, reps)
        # the first probe amplitudes, then each amplitude at its second probe
        at = {e.name: np.full(n_b * reps, probes[e.name][0]) for e in lin}
        f0 = _values(with_values(layout.model, {**big, **at}), fd, wl_big)
        wb, yb = np.tile(w, reps), np.tile(y, reps)
        f = f0
        amps = np.zeros((n_b * reps, len(lin)))
        if lin:
            basis = []
            for e in lin:
                a, b = probes[e.name]
                fb = _values(with_values(layout.model, {**big, **at, e.name: np.full(
                    n_b * reps, b)}), fd, wl_big)
                basis.append((fb - f0) / (b - a))
            B = np.stack(basis, axis=-1)  # (N, reps * L, K)
            offset = f0 - B @ np.array([probes[e.name][0] for e in lin])
            A = B * wb[..., None]  # (N, reps * L, K)
            rhs = (yb - offset) * wb
            if len(lin) == 1:  # a bounded 1-D quadratic: the clipped optimum is exact
                aa = np.einsum("nb,nb->b", A[..., 0], A[..., 0])
                ab = np.einsum("nb,nb->b", A[..., 0], rhs)
                a1 = np.where(aa > 0, ab / np.where(aa > 0, aa, 1.0), probes[lin[0].name][0])
                amps = np.clip(a1, lo[0], hi[0])[:, None]
            else:
                amps = _solve_many(list(zip(np.moveaxis(A, 1, 0), rhs.T, strict=True)), lo, hi)
            f = offset + np.einsum("nbk,bk->nb", B, amps)
        r = (f - yb) * wb
        return (0.5 * np.einsum("nb,nb->b", r, r)).reshape(reps, n_b), \
            amps.reshape(reps, n_b, len(lin))

    chunk = max(1, CHUNK_VALUES // (n_s * n_b))
    costs = np.empty((mesh.shape[0], n_b))
    amps = np.empty((mesh.shape[0], n_b, len(lin)))
    for g0 in range(0, mesh.shape[0], chunk):  # chunks of grid points, not of samples
        pts = mesh[g0:g0 + chunk]
        grid = {e.name: np.repeat(pts[:, j], n_b) for j, e in enumerate(nonlin)}
        costs[g0:g0 + pts.shape[0]], amps[g0:g0 + pts.shape[0]] = grid_costs(grid,
                                                                              pts.shape[0])
    best = np.argmin(costs, axis=0)  # (L,)
    r = (obj.model_values(u) - y) * w
    keep = 0.5 * np.einsum("nb,nb->b", r, r) <= costs[best, np.arange(n_b)]
    out = dict(base)
    for j, e in enumerate(nonlin):
        out[e.name] = np.where(keep, base[e.name], mesh[best, j])
    for j, e in enumerate(lin):
        out[e.name] = np.where(keep, base[e.name], amps[best, np.arange(n_b), j])
    for e in per_band:  # off the flat ends of the bounded maps
        out[e.name] = np.where(keep, out[e.name], _off_bounds(out[e.name], e))
    return layout.to_free(out)


def _values(model, fd, wavelengths) -> np.ndarray:
    """f_r of ``model`` at the data's pairs over ``wavelengths``: (N, len(wavelengths))."""
    f = np.asarray(model.eval(fd.wi, fd.wo, wavelength=wavelengths), dtype=float)
    return np.broadcast_to(f[:, None], (fd.n_samples, wavelengths.size)) if f.ndim == 1 else f


def _off_bounds(v: np.ndarray, e: Entry) -> np.ndarray:
    """Values moved inside finite bounds: 1e-3 of a finite interval (as
    :func:`brdf.fit.initial.inside`), 1e-3 x max(1, median |v|) from a half-line's end
    (its softplus map is flat within ~1e-9 of it: a start there would not move)."""
    v = inside(v, e)
    t = e.transform
    if np.isfinite(t.hi - t.lo) or t.log:
        return v
    d = 1e-3 * max(1.0, float(np.median(np.abs(v))))
    if np.isfinite(t.lo):
        v = np.maximum(v, t.lo + d)
    if np.isfinite(t.hi):
        v = np.minimum(v, t.hi - d)
    return v
