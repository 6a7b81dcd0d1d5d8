"""Compiled kernels cannot mix in numba's on-disk cache (issue 26, item 1).

Several processes compile different specialisations of the microfacet kernels (float32
and float64, the serial kernel and the threaded one, >= 2^18 values) into ONE fresh
``NUMBA_CACHE_DIR`` at once; then fresh processes load from that cache and every model
kind (GGX / Beckmann x correlated / separable shadowing x the four Fresnel kinds) is
checked against an independent numpy form (textbook D and Smith Λ with tan θ and
arccos, ``brdf.models.fresnel``'s numpy Fresnel).  A second test mixes up the cache
deliberately (each index entry sent to another specialisation's data file, what the
race of numba/numba#4807 and #10128 leaves behind): numba's stock cache then runs the
wrong code (GGX values for a Beckmann lobe); brdf._kernel_cache refuses the entry.

Tolerances: float64 1e-10 relative (the angle-based reference loses ~1e-13 in arccos
and tan near the pole; 1e-10 is the bound of test_models_numerics); float32 2e-4
relative where f > 1e-6 max (float32 inputs are exact in the float64 reference; the
kernel's ~40 float32 operations, Beckmann's exp(-tan²θh/α²) amplifying the rounding
of its argument (<= 30) by its size: 30 * 6e-8 * a few).  A mixed-up kernel is off by
factors (GGX vs Beckmann, correlated vs separable, one Fresnel for another).
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
WL = [450.0, 550.0, 650.0]  # L = 3: the band-by-band Fresnel closures
SERIAL_ROWS = 4096  # 12 288 values: mf_spectral_serial
PARALLEL_ROWS = (1 << 18) // 3 + 1  # 262 146 values >= PARALLEL_MIN: mf_spectral
DISTS = ("ggx", "beckmann")
SHADOWINGS = ("correlated", "separable")
FRESNEL = {
    "none": {},
    "schlick": {"f0": [0.04, 0.5, 0.9]},
    "dielectric": {"eta": [1.5, 0.7, 2.4]},
    "conductor": {"eta": [0.2, 1.1, 1.5], "k": [3.9, 2.6, 1.8]},
}
ALPHA = 0.3
TOL = {"float64": 1e-10, "float32": 2e-4}


def _kinds():
    return [(d, s, f) for d in DISTS for s in SHADOWINGS for f in FRESNEL]


def _directions(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(2):
        v = rng.normal(size=(n, 3))
        v[:, 2] = np.abs(v[:, 2]) + 0.05  # no exactly-grazing rows: tan θ stays finite
        out.append(v / np.linalg.norm(v, axis=1, keepdims=True))
    return out


def _evaluate(dtype: str, rows: int, kinds) -> dict:
    """f_r of each kind from the toolkit (what a child process runs)."""
    from brdf.models import create

    wi, wo = (w.astype(dtype) for w in _directions(rows))
    out = {}
    for d, s, f in kinds:
        m = create(d, alpha=ALPHA, shadowing=s, fresnel=f, **FRESNEL[f])
        out[f"{d}-{s}-{f}-{dtype}-{rows}"] = m.eval(wi, wo, WL)
    return out


def _reference(wi, wo, dist: str, shadowing: str, fresnel: str) -> np.ndarray:
    """Textbook f_r (float64): D and Λ from tan θ of the normalised half vector."""
    from scipy.special import erf

    from brdf.models import fresnel as F

    a = ALPHA
    h = (wi + wo) / np.linalg.norm(wi + wo, axis=1)[:, None]
    th_h = np.arccos(np.clip(h[:, 2], -1.0, 1.0))
    t2 = np.tan(th_h) ** 2 / a**2
    if dist == "ggx":
        d = 1 / (np.pi * a * a * np.cos(th_h) ** 4 * (1 + t2) ** 2)
    else:
        d = np.exp(-t2) / (np.pi * a * a * np.cos(th_h) ** 4)

    def lam(w):
        at = a * np.tan(np.arccos(w[:, 2]))  # alpha tan θ
        if dist == "ggx":
            return 0.5 * (-1 + np.sqrt(1 + at * at))
        x = 1 / at
        return 0.5 * (erf(x) - 1) + np.exp(-x * x) / (2 * x * np.sqrt(np.pi))

    li, lo = lam(wi), lam(wo)
    g = 1 / (1 + li + lo) if shadowing == "correlated" else 1 / ((1 + li) * (1 + lo))
    c = np.sum(wi * h, axis=1)[:, None]
    p = {k: np.asarray(v, float) for k, v in FRESNEL[fresnel].items()}
    fr = {
        "none": lambda: np.ones((c.shape[0], 3)),
        "schlick": lambda: F.schlick(c, p["f0"]),
        "dielectric": lambda: F.dielectric(c, p["eta"]),
        "conductor": lambda: F.conductor(c, p["eta"], p["k"]),
    }[fresnel]()
    return (d * g / (4 * wi[:, 2] * wo[:, 2]))[:, None] * fr


def _check(values: dict) -> list[str]:
    """The kinds whose values miss the reference (empty: every kind right)."""
    bad = []
    refs = {}
    for name, got in values.items():
        d, s, f, dtype, rows = name.split("-")
        rows = int(rows)
        wi, wo = (w.astype(dtype).astype(float) for w in _directions(rows))
        ref = refs.get((d, s, f, dtype, rows))
        if ref is None:
            ref = refs[(d, s, f, dtype, rows)] = _reference(wi, wo, d, s, f)
        keep = ref > 1e-6 * ref.max()
        rel = np.abs(got.astype(float)[keep] / ref[keep] - 1)
        if not (got.shape == ref.shape and keep.sum() > 100 and rel.max() < TOL[dtype]):
            bad.append(f"{name}: max relative error {rel.max():.3g} (tolerance {TOL[dtype]:g})")
    return bad


def _child() -> None:
    """``python -c 'from ... import _child; _child()' JOB_JSON``: wait for the go file,
    evaluate, write the values (npz) when asked."""
    job = json.loads(sys.argv[1])
    go = job.get("go")
    while go and not os.path.exists(go):
        time.sleep(0.002)
    values = {}
    for dtype, rows, kinds in job["work"]:
        values.update(_evaluate(dtype, rows, [tuple(k) for k in kinds]))
    if job.get("out"):
        np.savez(job["out"], **values)
    from brdf.models import kernels

    misses = sum(
        sum(k.stats.cache_misses.values())
        for k in (kernels.mf_spectral, kernels.mf_spectral_serial)
    )
    print(json.dumps({"misses": misses}))


def _spawn(job: dict, env: dict) -> subprocess.Popen:
    code = "from tests.regression.test_kernel_cache_race import _child; _child()"
    return subprocess.Popen(
        [sys.executable, "-c", code, json.dumps(job)],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _finish(procs, timeout: float = 900.0) -> list[dict]:
    out = []
    for p in procs:
        stdout, stderr = p.communicate(timeout=timeout)
        assert p.returncode == 0, stderr[-2000:]
        out.append(json.loads(stdout.strip().splitlines()[-1]))
    return out


def _env(cache: Path) -> dict:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "NUMBA_NUM_THREADS": "2"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def _load_and_check(tmp_path: Path, env: dict, work) -> tuple[list[str], list[dict]]:
    """Fresh processes load from the cache and evaluate ``work``; the kinds that miss."""
    outs = [tmp_path / f"check{i}.npz" for i in range(len(work))]
    stats = _finish(
        [_spawn({"work": w, "out": str(o)}, env) for w, o in zip(work, outs, strict=True)]
    )
    bad = []
    for o in outs:
        with np.load(o) as z:
            bad += _check({k: z[k] for k in z.files})
    return bad, stats


# Requested only (-m extreme): four processes compile the kernels cold and two load them
# (442 s at load 13-15 on 2 cores), and a natural race rarely hits the window (it passed
# on the old cache too), so the deterministic mixed-up-cache test below is the one that
# guards the bug in every run; this one checks the whole concurrent path end to end.
@pytest.mark.extreme
def test_racing_compilers_leave_a_cache_that_gives_every_kind_right(tmp_path):
    cache = tmp_path / "numba"
    env = _env(cache)
    go = tmp_path / "go"
    kinds = _kinds()
    # each racer compiles one (dtype, kernel) specialisation: the same callee closures
    # (the geometry and Fresnel rows of every kind) are saved into the same index files by
    # all four at once, float32 and float64 entries side by side
    jobs = [
        [("float64", PARALLEL_ROWS, kinds)],
        [("float32", PARALLEL_ROWS, kinds[::-1])],
        [("float64", SERIAL_ROWS, kinds[::-1])],
        [("float32", SERIAL_ROWS, kinds)],
    ]
    procs = [_spawn({"go": str(go), "work": w}, env) for w in jobs]
    time.sleep(1.0)  # every racer imported and waiting
    go.write_text("")
    _finish(procs)
    assert any(cache.rglob("*.nbi"))
    both = [
        (dt, rows, kinds) for dt in ("float64", "float32") for rows in (SERIAL_ROWS, PARALLEL_ROWS)
    ]
    bad, _ = _load_and_check(tmp_path, env, [both, both[::-1]])
    assert bad == [], "\n".join(bad)


def _mix_up(cache: Path) -> int:
    """Send every index entry to the data file of another entry with the same signature
    (the state the upstream race leaves); drop the indexes where there is no such pair
    (the callers, so they are rebuilt from the mixed-up callees).  Returns the entries
    moved."""
    from numba.core.serialize import dumps

    moved = 0
    for nbi in cache.rglob("*.nbi"):
        with open(nbi, "rb") as fh:
            version = pickle.load(fh)
            stamp, overloads = pickle.loads(fh.read())
        groups: dict = {}
        for key in overloads:
            groups.setdefault(key[0], []).append(key)
        pairs = [g for g in groups.values() if len(g) > 1]
        if not pairs:
            nbi.unlink()
            continue
        for g in pairs:
            names = [overloads[k] for k in g]
            for k, name in zip(g, names[1:] + names[:1], strict=True):
                overloads[k] = name
            moved += len(g)
        nbi.write_bytes(pickle.dumps(version, protocol=-1) + dumps((stamp, overloads)))
    return moved


@pytest.mark.slow  # 84 s at load ~14: one process compiles, one loads the mixed-up cache
def test_an_entry_pointing_at_another_specialisation_is_not_run(tmp_path):
    cache = tmp_path / "numba"
    env = _env(cache)
    work = [("float64", SERIAL_ROWS, _kinds())]
    _finish([_spawn({"work": work}, env)])
    assert _mix_up(cache) >= 8  # 4 geometry closures + 4 Fresnel closures at float64
    bad, stats = _load_and_check(tmp_path, env, [work])
    assert bad == [], "\n".join(bad)
    assert stats[0]["misses"] == 1  # the caller rebuilt, from callees compiled anew
