"""Measurement 1: model evaluation time per (direction, wavelength).

GGX conductor with spectral eta, k (a gold-like smooth curve) evaluated by

- ``brdf.models`` (numba kernels), float32 and float64, a fresh result per call;
- a plain-numpy textbook form ((N, L) complex temporaries), float32 and float64;
- Mitsuba 3 ``llvm_ad_spectral`` ``roughconductor`` (float32, 4 wavelengths per
  lane, eta and k a ``regular`` spectrum of L samples), in a subprocess
  (:mod:`brdf.bench._mitsuba_worker`), with the same thread count.

for N = 1e4, 1e5, 1e6 directions and L = 3, 4, 31, 81 wavelengths.  Accuracy:
max relative error against the numpy form in extended precision (long double);
Mitsuba's against ``brdf.models`` with ``shadowing="separable"`` (Mitsuba's
Smith G1(wi) G1(wo)) in float64, divided by its cos factor.

The headline pairs (:data:`HEAD_L`: L = 3, 4 and 31 at N = 1e6) are timed in the
Mitsuba subprocess, ours float32 and float64 interleaved call by call with
Mitsuba's; at L = 3 Mitsuba's ``llvm_ad_rgb`` (3 RGB channels a lane, eta and k
RGB values: no spectrum lookup) is timed too and reported beside it.

Target (issue 17): no slower than Mitsuba at N = 1e6 for L = 3, 4 and 31, in
float32 and in float64 (every ratio ours / Mitsuba float32 <= 1).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

from .._threads import numba_threads
from ._schema import make_entry, series
from ._timing import interleaved

__all__ = ["measure", "directions", "optical_constants", "wavelength_grid",
           "numpy_ggx_conductor", "run_mitsuba", "LLVM", "LLVM_HINT"]

LLVM = "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1"  # Debian's libllvm19 (../shared/PEERS.md)
#: what to install when Mitsuba's llvm variants cannot run (library code never installs it)
LLVM_HINT = ("install Debian's libllvm19 (apt-get install -y libllvm19) or point "
             "DRJIT_LIBLLVM_PATH at a libLLVM >= 16")
ALPHA = 0.2
SEED = 1
#: band counts of the headline pairs (RGB, Mitsuba's 4 lanes, a 10 nm spectrum)
HEAD_L = (3, 4, 31)


def wavelength_grid(n_wl: int) -> np.ndarray:
    """The band grid (nm) of L bands: 3, 4 and 31 over 400-700 nm, 81 over 380-780 nm."""
    if n_wl == 81:
        return np.linspace(380.0, 780.0, 81)
    return np.linspace(400.0, 700.0, n_wl)


def optical_constants(wl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smooth gold-like eta, k on ``wl`` (synthetic, for timing): eta 1.5 -> 0.2, k 1.8 -> 4."""
    t = (wl - wl[0]) / max(wl[-1] - wl[0], 1e-12)
    return 1.5 - 1.3 * t, 1.8 + 2.2 * t


def directions(n: int, seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """(wi, wo) (n, 3) float64, uniform-ish on the upper hemisphere, z >= 1e-3-ish."""
    rng = np.random.default_rng([seed, n])

    def hemi():
        v = rng.normal(size=(n, 3))
        v[:, 2] = np.abs(v[:, 2]) + 1e-3
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    return hemi(), hemi()


def numpy_ggx_conductor(wi, wo, alpha, eta, k, separable: bool = False):
    """Textbook numpy GGX conductor: D, Smith G (height-correlated or separable) and the
    exact complex-index Fresnel; (N, L) temporaries; precision follows ``wi``'s dtype."""
    dt = wi.dtype
    cdt = np.result_type(dt, np.complex64)
    h = wi + wo
    h = h / np.sqrt(np.sum(h * h, axis=1, keepdims=True))
    ci, co, ch = wi[:, 2], wo[:, 2], h[:, 2]
    a2 = dt.type(alpha) ** 2
    one, half = dt.type(1), dt.type(0.5)
    d = a2 / (dt.type(np.pi) * (ch * ch * (a2 - one) + one) ** 2)
    li = half * (np.sqrt(one + a2 * (one - ci * ci) / (ci * ci)) - one)
    lo = half * (np.sqrt(one + a2 * (one - co * co) / (co * co)) - one)
    g = one / ((one + li) * (one + lo)) if separable else one / (one + li + lo)
    c = np.sum(wi * h, axis=1)[:, None].astype(cdt)
    n = (np.asarray(eta, dt) + 1j * np.asarray(k, dt)).astype(cdt)[None, :]
    ct = np.sqrt(1 - (1 - c * c) / (n * n))
    rs = (c - n * ct) / (c + n * ct)
    rp = (n * c - ct) / (n * c + ct)
    f = half * (np.abs(rs) ** 2 + np.abs(rp) ** 2)
    return (d * g / (4 * ci * co))[:, None] * f


def run_mitsuba(cases: list[dict], threads: int, repeat: int, *, n_check: int = 2000,
                check_l: int = 31, timeout: float = 120.0) -> dict:
    """Time Mitsuba 3 in a subprocess; ``{"status": "present", ...}`` or ``"absent: why"``.

    Dr.Jit's llvm variants need libLLVM >= 16: ``DRJIT_LIBLLVM_PATH`` when set, else
    :data:`LLVM`.  Where neither is there the peer is reported absent, with what to
    install (:data:`LLVM_HINT`); nothing is installed from here.
    """
    llvm = os.environ.get("DRJIT_LIBLLVM_PATH") or LLVM
    if not os.path.exists(llvm):
        return {"status": f"absent: {llvm} not found; {LLVM_HINT}"}
    env = dict(os.environ, DRJIT_LIBLLVM_PATH=llvm)
    req = {"cases": cases, "alpha": ALPHA, "threads": threads, "repeat": repeat, "seed": SEED,
           "n_check": n_check, "check_L": check_l}
    try:
        proc = subprocess.run([sys.executable, "-m", "brdf.bench._mitsuba_worker"],
                              input=json.dumps(req), capture_output=True, text=True,
                              timeout=timeout, env=env, check=False)
    except subprocess.TimeoutExpired:
        return {"status": f"absent: the Mitsuba subprocess took more than {timeout:.0f} s"}
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        return {"status": f"absent: Mitsuba subprocess exited with {proc.returncode}: "
                          f"{tail[0][:300]}"}
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["status"] = "present"
    return out


def _mitsuba_error(check: dict) -> float:
    """Max relative difference of Mitsuba's f_r cos / cos against brdf.models (separable, f64)."""
    from .. import models

    n, n_wl, m = check["n"], check["L"], check["m"]
    wl = wavelength_grid(n_wl)
    eta, k = optical_constants(wl)
    wi, wo = directions(n, SEED)
    wi = wi[:m].astype(np.float32).astype(np.float64)
    wo = wo[:m].astype(np.float32).astype(np.float64)
    sep = models.create("ggx", alpha=ALPHA, eta=eta, k=k, shadowing="separable")
    ref = sep.eval(wi, wo, wl)  # (m, L)
    lanes = np.array(check["lanes"])  # (4, m)
    idx = np.abs(lanes[..., None] - wl).argmin(axis=-1)  # (4, m)
    ref4 = np.take_along_axis(ref, idx.T, axis=1).T  # (4, m)
    mit = np.array(check["values_cos"]) / wi[:, 2]
    big = ref4 > 1e-6 * ref4.max()
    return float(np.max(np.abs(mit[big] / ref4[big] - 1)))


def _accuracy(n_wl: int, m: int) -> dict:
    """Max relative errors against the long-double numpy form on ``m`` pairs."""
    from .. import models

    wl = wavelength_grid(n_wl)
    eta, k = optical_constants(wl)
    wi, wo = directions(m, SEED + 7)
    ld = np.longdouble
    ref = numpy_ggx_conductor(wi.astype(ld), wo.astype(ld), ALPHA, eta.astype(ld), k.astype(ld))
    big = ref > 1e-6 * ref.max()
    model = models.create("ggx", alpha=ALPHA, eta=eta, k=k)

    def err(v):
        return float(np.max(np.abs(v.astype(ld)[big] / ref[big] - 1)))

    w32 = (wi.astype(np.float32), wo.astype(np.float32))
    return {"brdf.models float64": err(model.eval(wi, wo, wl)),
            "brdf.models float32": err(model.eval(*w32, wl)),
            "numpy float64": err(numpy_ggx_conductor(wi, wo, ALPHA, eta, k)),
            "numpy float32": err(numpy_ggx_conductor(*w32, ALPHA, eta.astype(np.float32),
                                                     k.astype(np.float32)))}


def _headline(peer: dict, n: int) -> dict:
    """Per L of HEAD_L: Mitsuba's and our interleaved ns and the ratios (from the worker).

    ``ratio_*`` are against ``llvm_ad_spectral`` (the peer of the target); at L = 3
    ``ratio_*_vs_rgb`` against ``llvm_ad_rgb`` as well (3 RGB channels a lane)."""
    out = {}
    for r in peer.get("results", []):
        if r["n"] != n or r["spectrum"] != "regular" or "ours_float32_ns_median" not in r:
            continue
        mit = r["ns_median"]
        rgb = r.get("mitsuba_rgb_ns_median")
        h = {"mitsuba_spectral_ns": mit, "mitsuba_rgb_ns": rgb,
             "ours_float32_ns": r["ours_float32_ns_median"],
             "ours_float64_ns": r["ours_float64_ns_median"], "repeat": r["repeat"]}
        for dt in ("float32", "float64"):
            h[f"ratio_{dt}"] = h[f"ours_{dt}_ns"] / mit
            h[f"ratio_{dt}_vs_rgb"] = h[f"ours_{dt}_ns"] / rgb if rgb else None
        out[r["L"]] = h
    return out


def measure(quick: bool = False, progress: bool = False, *, threads: int = 1,
            mitsuba: bool = True) -> dict:
    """Run measurement 1 and return its record (:mod:`brdf.bench._schema`)."""
    from .. import models

    sizes = [10_000, 100_000, 1_000_000]
    bands = [3, 4, 31, 81]
    repeat = 3 if quick else 7
    numpy_limit = 3.2e6 if quick else 8.1e6  # N * L of the numpy form (its temporaries)
    rows, notes = [], []
    with numba_threads(threads):
        for n_wl in bands:
            wl = wavelength_grid(n_wl)
            eta, k = optical_constants(wl)
            model = models.create("ggx", alpha=ALPHA, eta=eta, k=k)
            e32, k32 = eta.astype(np.float32), k.astype(np.float32)
            for n in sizes:
                if quick and n == sizes[-1] and n_wl != 31:
                    continue
                wi, wo = directions(n, SEED)
                a, b = wi.astype(np.float32), wo.astype(np.float32)
                cases = {"brdf.models float64": lambda wi=wi, wo=wo, m=model, w=wl: m.eval(
                             wi, wo, w),
                         "brdf.models float32": lambda a=a, b=b, m=model, w=wl: m.eval(a, b, w)}
                if n * n_wl <= numpy_limit:
                    cases["numpy float64"] = lambda wi=wi, wo=wo, e=eta, k=k: \
                        numpy_ggx_conductor(wi, wo, ALPHA, e, k)
                    cases["numpy float32"] = lambda a=a, b=b, e=e32, k=k32: \
                        numpy_ggx_conductor(a, b, ALPHA, e, k)
                t = interleaved(cases, repeat, warmup=1)
                for key, v in t.items():
                    rows.append({"impl": key, "n": n, "L": n_wl,
                                 "ns_median": v["median"] / (n * n_wl) * 1e9,
                                 "ns_min": v["min"] / (n * n_wl) * 1e9,
                                 "ns_max": v["max"] / (n * n_wl) * 1e9, "repeat": repeat})
                del wi, wo, a, b, cases
    notes.append(f"{'quick: N = 1e6 only at L = 31 in this process; ' if quick else ''}numpy "
                 f"form only where N L <= {numpy_limit:.2g} (its (N, L) complex temporaries); "
                 f"{repeat} repeats ({max(repeat, 7)} for the Mitsuba cases); {threads} "
                 "thread(s) for both")
    big = sizes[-1]
    mit_cases = [{"n": n, "L": n_wl, "constant": n_wl == 31 and n == big,
                  "ours": ["float32", "float64"] if (n == big and n_wl in HEAD_L) else [],
                  "rgb": n == big and n_wl == 3, "repeat": max(repeat, 7)}
                 for n_wl in bands for n in sizes
                 if not quick or n == 100_000 or (n == big and n_wl in HEAD_L)]
    peer = (run_mitsuba(mit_cases, threads, repeat, timeout=90.0 if quick else 300.0)
            if mitsuba else {"status": "absent: disabled (mitsuba=False)"})
    mit_err = None
    if peer["status"] == "present":
        for r in peer["results"]:
            rows.append({"impl": f"mitsuba llvm_ad_spectral float32 ({r['spectrum']} eta,k)",
                         "n": r["n"], "L": r["L"], "ns_median": r["ns_median"],
                         "ns_min": r["ns_min"], "ns_max": r["ns_max"], "repeat": r["repeat"]})
        if peer.get("check"):
            mit_err = _mitsuba_error(peer["check"])
    acc = _accuracy(31, 5000 if quick else 20_000)
    if mit_err is not None:
        acc["mitsuba llvm_ad_spectral float32"] = mit_err

    def ns(impl, n=big, n_wl=31):
        hit = [r["ns_median"] for r in rows if r["impl"] == impl and r["n"] == n and r["L"] == n_wl]
        return hit[0] if hit else None

    mit_name = "mitsuba llvm_ad_spectral float32 (regular eta,k)"
    head = _headline(peer, big)
    for n_wl, h in sorted(head.items()):
        for dt in ("float32", "float64"):
            rows.append({"impl": f"brdf.models {dt} (interleaved with Mitsuba)", "n": big,
                         "L": n_wl, "ns_median": h[f"ours_{dt}_ns"], "repeat": h["repeat"]})
        if h["mitsuba_rgb_ns"]:
            rows.append({"impl": "mitsuba llvm_ad_rgb float32 (rgb eta,k)", "n": big,
                         "L": n_wl, "ns_median": h["mitsuba_rgb_ns"], "repeat": h["repeat"]})
    ratios = {f"L={n_wl} {dt}": h[f"ratio_{dt}"] for n_wl, h in sorted(head.items())
              for dt in ("float32", "float64")}
    complete = sorted(head) == sorted(HEAD_L)
    ratio = max(ratios.values()) if complete else None
    np64 = ns("numpy float64", n=100_000)
    if head:
        headline = f"N=1e6, {threads} thread, ns per (direction, wavelength), ours f32 / f64 " \
                   "vs Mitsuba llvm_ad_spectral f32: " + "; ".join(
                       f"L={n_wl}: {h['ours_float32_ns']:.3g} / {h['ours_float64_ns']:.3g} vs "
                       f"{h['mitsuba_spectral_ns']:.3g} ({h['ratio_float32']:.2f} / "
                       f"{h['ratio_float64']:.2f})" for n_wl, h in sorted(head.items()))
        if head.get(3, {}).get("mitsuba_rgb_ns"):
            h = head[3]
            headline += (f"; L=3 vs llvm_ad_rgb {h['mitsuba_rgb_ns']:.3g} ns "
                         f"({h['ratio_float32_vs_rgb']:.2f} / {h['ratio_float64_vs_rgb']:.2f})")
    else:
        headline = (f"N=1e6, L=31, {threads} thread: brdf.models f32 "
                    f"{ns('brdf.models float32'):.3g} ns, f64 {ns('brdf.models float64'):.3g} ns "
                    "per (direction, wavelength); Mitsuba absent")
    if np64:
        headline += f"; numpy f64 (N=1e5, L=31) {np64:.3g} ns"
    missed = [k for k, v in ratios.items() if v > 1]
    if missed:
        notes.append("target missed at " + ", ".join(f"{k} ({ratios[k]:.2f})" for k in missed))
    rgb_ratios = {f"L=3 {dt}": head[3][f"ratio_{dt}_vs_rgb"] for dt in ("float32", "float64")
                  if 3 in head and head[3][f"ratio_{dt}_vs_rgb"]}
    if rgb_ratios:
        notes.append("against Mitsuba llvm_ad_rgb at L = 3 (3 channels a lane, no spectrum "
                     "lookup; not the target's peer): " + ", ".join(
                         f"{k} {v:.2f}{' (slower)' if v > 1 else ''}"
                         for k, v in rgb_ratios.items()))
    if mit_err is not None:
        notes.append(f"Mitsuba vs brdf.models (separable Smith G, float64): max relative "
                     f"difference {mit_err:.2g} over 4 x 2000 (direction, wavelength) lanes")
    pts = []
    for impl, err in acc.items():
        key = mit_name if impl.startswith("mitsuba") else impl
        t_ns = ns(key) or ns(key, n=100_000)
        if t_ns:
            pts.append((impl, t_ns, err))
    plot = {"title": "GGX conductor, L = 31 (N = 1e6; numpy at 1e5)",
            "x_label": "ns per (direction, wavelength)",
            "y_label": "max relative error (vs long-double numpy)",
            "series": [series(p[0], [p[1]], [p[2]], [p[0]]) for p in pts]}
    return make_entry(
        "models", "model evaluation, ns per (direction, wavelength), GGX conductor spectral eta/k",
        ratio=ratio, ratio_definition="the largest of brdf.models float32 and float64 / "
        "Mitsuba llvm_ad_spectral float32 (regular eta, k) at N = 1e6 and L = 3, 4, 31, "
        "median ns per (direction, wavelength), ours and Mitsuba interleaved call by call "
        "in one process (figures.ratios; figures.ratios_vs_rgb: L = 3 against llvm_ad_rgb)",
        peer="Mitsuba 3 llvm_ad_spectral / llvm_ad_rgb", peer_status=peer["status"],
        target="every ratio <= 1 at N = 1e6, L = 3, 4, 31, float32 and float64",
        met=None if ratio is None else ratio <= 1.0, headline=headline,
        figures={"threads": threads, "rows": rows, "accuracy_max_rel": acc,
                 "headline": {str(k): v for k, v in sorted(head.items())}, "ratios": ratios,
                 "ratios_vs_rgb": rgb_ratios,
                 "mitsuba": {k: v for k, v in peer.items() if k not in ("results", "check")}},
        plot=plot, notes=notes)
