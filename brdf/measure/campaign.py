"""Synthetic measurement campaigns: source x plan x instrument x noise -> Dataset.

:func:`simulate` runs the goniometer over a plan and returns a
:class:`~brdf.measure.dataset.Dataset`; :func:`generate` also writes it (HDF5,
atomically) to ``datasets/generated/`` by default.

Pipeline per sample (vectorised over chunks of samples, never a Python loop
over samples):

1. arm pointing and sample orientation errors (systematic + seeded jitter) give
   the actual directions in the sample frame (:meth:`Instrument.actual_directions`);
2. the source and detector cones are sampled (:meth:`Instrument.cones`) and the
   source is evaluated at every pair and at the spectral nodes;
3. the aperture average (cosine-weighted, over the nominal cosines) and the band
   matrix give the noise-free measured value (:mod:`brdf.measure.instrument`);
4. the exposure (given or automatic) sets the electron count, and
   :meth:`NoiseModel.measure` draws the reading, subtracts dark and stray light
   and estimates the standard uncertainty;
5. the jitter's angular contribution (local slope x jitter, central differences
   at ±σ) is added in quadrature.

Randomness: one :class:`numpy.random.SeedSequence` from ``seed`` spawns
independent streams for the jitter, the random aperture points and the noise,
so the same seed gives bit-identical data whatever the chunking.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..errors import BRDFTypeError, BRDFValueError, BRDFWarning
from ..timestamps import utc_now
from .dataset import FLAG_BELOW_HORIZON, Dataset
from .instrument import Instrument
from .noise import NoiseModel, as_noise
from .plans import Plan
from .sources import as_source

__all__ = ["simulate", "generate", "DEFAULT_FOLDER"]

DEFAULT_FOLDER = Path("datasets") / "generated"
_TARGET_FLOATS = 2_000_000  # model values per chunk (~16 MB)


def _seed(seed: Any) -> tuple[np.random.SeedSequence, Any]:
    if seed is None:  # a fresh 63-bit seed, recorded so that the campaign can be replayed
        seed = int(np.random.SeedSequence().entropy % (2**63))
        return np.random.SeedSequence(seed), seed
    if isinstance(seed, np.random.Generator):
        child = np.random.SeedSequence(int(seed.integers(0, 2**63)))
        return child, {"generator_derived": int(child.entropy)}
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0:
        return np.random.SeedSequence(int(seed)), int(seed)
    raise BRDFTypeError(f"seed must be a non-negative int, a numpy Generator or None; got {seed!r}")


def _noise_free(src, plan: Plan, ins: Instrument, nodes, W, ci, co, rng_a, progress) -> tuple:
    """Aperture- and band-averaged values (N, L) or (N,), and the below-horizon mask."""
    from tqdm.auto import tqdm

    n = len(plan)
    j, k = ins.cone_sizes()
    pairs = j * k
    kn = 1 if nodes is None else nodes.size
    step = max(1, _TARGET_FLOATS // (pairs * kn))
    nb = 1 if W is None else W.shape[1]
    out = np.empty((n, nb)) if W is not None else np.empty(n)
    below = np.zeros(n, bool)
    cos0 = plan.wi[:, 2] * plan.wo[:, 2]
    with tqdm(total=n, unit="sample", desc="goniometer", disable=not progress,
              leave=False) as bar:
        for a in range(0, n, step):
            b = min(n, a + step)
            g = ins.cones(ci[a:b], co[a:b], *rng_a)
            m, J, K = b - a, g.wi.shape[1], g.wo.shape[1]
            wi = np.broadcast_to(g.wi[:, :, None, :], (m, J, K, 3)).reshape(-1, 3)
            wo = np.broadcast_to(g.wo[:, None, :, :], (m, J, K, 3)).reshape(-1, 3)
            pos = None
            if plan.positions is not None:
                pos = np.repeat(plan.positions[a:b], J * K, axis=0)
            up = (wi[:, 2] > 0) & (wo[:, 2] > 0)
            f = np.zeros((wi.shape[0], kn) if nodes is not None else wi.shape[0])
            if up.any():
                f[up] = src.eval(wi[up], wo[up], nodes,
                                 None if pos is None else pos[up])
            cz_i = np.maximum(g.wi[..., 2], 0.0)[:, :, None]
            cz_o = np.maximum(g.wo[..., 2], 0.0)[:, None, :]
            # (cos/cos0) first: exactly 1 for the nominal direction, so f passes unchanged
            wgt = (g.w_i[:, None] * g.w_o[None, :])[None] * (
                (cz_i * cz_o) / cos0[a:b, None, None])
            if nodes is None:
                out[a:b] = np.einsum("njk,njk->n", wgt, f.reshape(m, J, K))
            else:
                out[a:b] = np.einsum("njk,njkl->nl", wgt, f.reshape(m, J, K, kn)) @ W
            below[a:b] = g.below
            bar.update(b - a)
    return out, below


def _angular_u2(src, plan: Plan, ins: Instrument, nodes, W) -> np.ndarray:
    """Σ over jitter axes of ((f(+σ) - f(-σ)) / 2)²: the jitter's variance contribution.

    Central differences at ±σ of the point (no aperture) band value; in chunks.
    """
    sig = [ins.arm_jitter] * 4 + [ins.sample_jitter] * 3
    n = len(plan)
    kn = 1 if nodes is None else nodes.size
    step = max(1, _TARGET_FLOATS // kn)
    out = np.zeros((n, W.shape[1]) if nodes is not None else n)
    for a in range(0, n, step):
        sl = slice(a, min(n, a + step))
        wi, wo = plan.wi[sl], plan.wo[sl]
        m = wi.shape[0]
        pos = None if plan.positions is None else plan.positions[sl]
        cos0 = wi[:, 2] * wo[:, 2]
        for c, s in enumerate(sig):
            if s <= 0:
                continue
            vals = []
            for sign in (1.0, -1.0):
                jit = np.zeros((m, 7))
                jit[:, c] = sign * s
                ci, co = ins.actual_directions(wi, wo, jit)
                up = (ci[:, 2] > 0) & (co[:, 2] > 0)
                f = np.zeros((m, kn) if nodes is not None else m)
                if up.any():
                    f[up] = src.eval(ci[up], co[up], nodes, None if pos is None else pos[up])
                ratio = np.maximum(ci[:, 2], 0) * np.maximum(co[:, 2], 0) / cos0
                vals.append((f @ W) * ratio[:, None] if nodes is not None else f * ratio)
            out[sl] += (0.5 * (vals[0] - vals[1])) ** 2
    return out


def simulate(source: Any, plan: Plan, instrument: Instrument | None = None,
             noise: Any = None, *, seed: Any = None, progress: bool | None = None,
             on_unreachable: str = "drop") -> Dataset:
    """Run a synthetic gonioreflectometer campaign.

    Parameters
    ----------
    source : model, model dict, brdf.store.Table, SpatiallyVarying or callable
        The ground truth (see :func:`brdf.measure.sources.as_source`).
    plan : Plan
        Geometries (and exposures) to measure.
    instrument : Instrument, optional
        Default :class:`Instrument` (NIST STARR-like, 400-700 nm every 10 nm).
    noise : NoiseModel, "default", "none" or dict, optional
        Default :class:`NoiseModel`; ``"none"`` turns every noise source off.
    seed : int, numpy.random.Generator or None
        Recorded in the provenance (a fresh one is drawn and recorded when None).
    progress : bool, optional
        tqdm progress bar; default on for campaigns of 2000 samples or more.
    on_unreachable : {"drop", "raise"}
        Geometries outside ``instrument.limits``: dropped with a BRDFWarning, or
        an error.

    Returns
    -------
    Dataset
        Values in sr^-1 with standard uncertainties; provenance holds the source
        dict (ground truth), instrument, noise, plan, seed, version and time.

    Raises
    ------
    BRDFTypeError, BRDFValueError
        A bad source, plan or seed; saturation with ``saturation="raise"``.

    Examples
    --------
    >>> from brdf.measure import plans, Instrument
    >>> lam = lambda wi, wo, wl, x, y: np.full((len(wi), len(wl)), 0.5 / np.pi)
    >>> ds = simulate(lam, plans.grid([0.0, 0.5], [0.2, 0.6], [0.0, 3.0]),
    ...               Instrument.ideal([500.0, 600.0]), "none", seed=1)
    >>> bool(np.all(ds.values == 0.5 / np.pi))
    True
    """
    if not isinstance(plan, Plan):
        raise BRDFTypeError(f"plan must be a brdf.measure.plans.Plan; got {type(plan).__name__}")
    ins = instrument if instrument is not None else Instrument()
    if not isinstance(ins, Instrument):
        raise BRDFTypeError(f"instrument must be an Instrument; got {type(ins).__name__}")
    nm: NoiseModel = as_noise(noise)
    src = as_source(source)
    if on_unreachable not in ("drop", "raise"):
        raise BRDFValueError(f"on_unreachable must be 'drop' or 'raise'; got {on_unreachable!r}")
    n_planned = len(plan)
    plan = plan.within(ins.limits, on_violation="raise" if on_unreachable == "raise" else "drop")
    if len(plan) < n_planned:
        warnings.warn(f"{n_planned - len(plan)} of {n_planned} planned geometries are outside "
                      "the goniometer's limits and were dropped", BRDFWarning, stacklevel=2)
    if src.spatial and plan.positions is None:
        raise BRDFValueError("a spatially varying source needs a plan with positions "
                             "(plan.at_positions(x, y))")
    ss, seed_record = _seed(seed)
    rng_j, rng_ai, rng_ao, rng_n = (np.random.default_rng(s) for s in ss.spawn(4))
    if progress is None:
        progress = len(plan) >= 2000

    nodes, W, rel = ins.band_matrix()
    jitter = ins.draw_jitter(len(plan), rng_j)
    ci, co = ins.actual_directions(plan.wi, plan.wo, jitter)
    f, below = _noise_free(src, plan, ins, nodes, W, ci, co, (rng_ai, rng_ao), progress)
    f2 = f if f.ndim == 2 else f[:, None]

    rate = ins.signal_rate * rel  # (L,)
    cos_i0 = plan.wi[:, 2]
    if plan.exposure is not None:
        t = plan.exposure
    else:
        peak = np.max(rate[None, :] * np.pi * cos_i0[:, None] * np.maximum(f2, 0.0)
                      + nm.stray_light * rate[None, :], axis=1) + nm.dark_current
        t = nm.auto_exposure(peak)
    k = rate[None, :] * t[:, None] * np.pi * cos_i0[:, None]
    values, sigma, flags = nm.measure(f2, k, rate, t, rng_n)
    use_ang = ins.angular_uncertainty and (ins.arm_jitter > 0 or ins.sample_jitter > 0)
    if use_ang:
        u2 = _angular_u2(src, plan, ins, nodes, W)
        sigma = np.sqrt(sigma ** 2 + (u2 if u2.ndim == 2 else u2[:, None]))
    flags = flags | np.where(below[:, None], FLAG_BELOW_HORIZON, 0).astype(np.uint8)
    if f.ndim == 1:
        values, sigma, flags = values[:, 0], sigma[:, 0], flags[:, 0]

    prov = {
        "source": src.to_dict(),
        "instrument": ins.to_dict(),
        "noise": nm.to_dict(),
        "plan": dict(plan.to_dict(), n_planned=n_planned,
                     n_dropped=n_planned - len(plan)),
        "seed": seed_record,
        "toolkit_version": __version__,
        "created": utc_now(),
        "generator": "brdf.measure.simulate",
        "sigma": ("standard uncertainty (k=1): counting noise, dark and stray-light "
                  "corrections" + (", arm/sample jitter" if use_ang else "")
                  + "; not the systematic offsets set in the instrument (arm offsets, "
                  "sample tilt/rotation), which a calibration would have to find"),
        "position_units": "1 (normalised sample coordinates)",
    }
    return Dataset(plan.wi, plan.wo, values, sigma,
                   wavelengths=None if ins.bands is None else ins.bands.wavelengths,
                   positions=plan.positions, flags=flags, exposure=t, quantity="brdf",
                   provenance=prov, grid=plan.grid)


def generate(source: Any, plan: Plan, instrument: Instrument | None = None, noise: Any = None,
             *, seed: Any = None, path: str | os.PathLike | None = None,
             progress: bool | None = None, on_unreachable: str = "drop") -> tuple[Dataset, Path]:
    """:func:`simulate`, then save to ``path`` (default ``datasets/generated/<name>.h5``).

    The default name is ``<source type>_<plan kind>_seed<seed>.h5`` in
    :data:`DEFAULT_FOLDER` relative to the current directory.

    Returns
    -------
    (Dataset, pathlib.Path)
    """
    ds = simulate(source, plan, instrument, noise, seed=seed, progress=progress,
                  on_unreachable=on_unreachable)
    if path is None:
        kind = ds.provenance["source"].get("type", "source")
        s = ds.provenance["seed"]
        s = s if isinstance(s, int) else s.get("generator_derived", "x")
        path = DEFAULT_FOLDER / f"{kind}_{plan.kind}_seed{s}.h5"
    return ds, ds.save(path)
