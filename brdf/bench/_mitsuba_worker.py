"""Mitsuba 3 ``llvm_ad_spectral`` side of :mod:`brdf.bench.models`, run in a subprocess.

Reads a JSON request on stdin, prints one JSON object on stdout.  A crash of
Dr.Jit / LLVM (it aborts the process on an unsupported libLLVM) therefore
cannot take the benchmark down: the parent reports the peer as absent.

Request: ``{"cases": [{"n": N, "L": L}, ...], "alpha": a, "threads": t,
"repeat": r, "seed": s, "n_check": m, "check_L": L}``.  Directions and optical
constants come from :func:`brdf.bench.models.directions` and
:func:`~brdf.bench.models.optical_constants`, so the parent evaluates the same
pairs.  Per case: ``roughconductor`` (GGX) with eta, k as a ``regular`` spectrum
of L samples; every lane carries 4 wavelengths drawn from the L grid; the
median of ``repeat`` evaluations (after one that compiles) is divided by
4 N (direction, wavelength) pairs.  A case with ``"ours": ["float32", ...]`` also
times ``brdf.models`` in those dtypes on the same N pairs x L bands, interleaved
call by call with Mitsuba in this process (``ours_float32_ns_median``, ...), so
the headline ratios are not skewed by a change of load between the processes.
A case with ``"rgb": true`` (L = 3) also times ``llvm_ad_rgb`` with eta, k as
RGB values (3 channels a lane, t / 3N), in the same interleaved loop.
"""

from __future__ import annotations

import json
import sys
import time


def _spectrum(wl, values):
    text = ", ".join(f"{x:.9g}" for x in values)
    return {"type": "regular", "wavelength_min": float(wl[0]), "wavelength_max": float(wl[-1]),
            "values": text}


def _our_case(wi, wo, wl, eta, k, alpha: float, threads: int):
    """brdf.models on the same pairs (their dtype), all L bands, a fresh result per call."""
    import numba

    from brdf import models

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    model = models.create("ggx", alpha=alpha, eta=eta, k=k)
    model.eval(wi[:1000], wo[:1000], wl)  # load the compiled kernels

    def ours():
        return model.eval(wi, wo, wl)

    ours()
    return ours


def _rgb_case(wi, wo, eta, k, alpha: float):
    """Mitsuba ``llvm_ad_rgb`` roughconductor, eta and k as 3 RGB values (a callable)."""
    import drjit as dr
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    si = dr.zeros(mi.SurfaceInteraction3f, wi.shape[0])
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    si.wi = mi.Vector3f(wo[:, 0], wo[:, 1], wo[:, 2])
    w = mi.Vector3f(wi[:, 0], wi[:, 1], wi[:, 2])
    dr.eval(si, w)
    bsdf = mi.load_dict({"type": "roughconductor", "distribution": "ggx", "alpha": alpha,
                         "eta": {"type": "rgb", "value": [float(x) for x in eta]},
                         "k": {"type": "rgb", "value": [float(x) for x in k]}})
    ctx = mi.BSDFContext()

    def run():
        v = bsdf.eval(ctx, si, w)
        dr.eval(v)
        dr.sync_thread()
        return v

    run()  # compiles the kernel
    run()
    mi.set_variant("llvm_ad_spectral")
    return run


def main() -> int:
    try:
        import drjit as dr
        import mitsuba as mi
    except ImportError:  # the parent reports the peer as absent, with this line
        print("Mitsuba 3 is not installed (it is optional): pip install "
              "'brdf-toolkit[mitsuba]' (or pip install mitsuba)", file=sys.stderr)
        return 1
    import numpy as np

    from brdf.bench.models import directions, optical_constants, wavelength_grid

    req = json.loads(sys.stdin.read())
    mi.set_variant("llvm_ad_spectral")
    dr.set_thread_count(int(req["threads"]))
    ctx = mi.BSDFContext()
    results, check = [], None
    for case in req["cases"]:
        n, n_wl = int(case["n"]), int(case["L"])
        wl = wavelength_grid(n_wl)
        eta, k = optical_constants(wl)
        wi, wo = directions(n, req["seed"])
        wi, wo = wi.astype(np.float32), wo.astype(np.float32)
        rng = np.random.default_rng([req["seed"], n, n_wl])
        lanes = rng.choice(wl, size=(4, n))
        si = dr.zeros(mi.SurfaceInteraction3f, n)
        si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
        si.wi = mi.Vector3f(wo[:, 0], wo[:, 1], wo[:, 2])  # Mitsuba's wi: towards the viewer
        si.wavelengths = mi.Spectrum(*[mi.Float(x) for x in lanes])
        w = mi.Vector3f(wi[:, 0], wi[:, 1], wi[:, 2])  # Mitsuba's wo: towards the light
        dr.eval(si, w)
        kinds = {"regular": (_spectrum(wl, eta), _spectrum(wl, k))}
        if case.get("constant"):
            kinds["constant"] = (float(eta[n_wl // 2]), float(k[n_wl // 2]))
        for kind, (e_spec, k_spec) in kinds.items():
            bsdf = mi.load_dict({"type": "roughconductor", "distribution": "ggx",
                                 "alpha": float(req["alpha"]), "eta": e_spec, "k": k_spec})

            def run(bsdf=bsdf, si=si, w=w):
                v = bsdf.eval(ctx, si, w)
                dr.eval(v)
                dr.sync_thread()
                return v

            v = run()  # compiles the kernel
            others = {}  # name -> (callable, values per call)
            if kind == "regular":
                for dt in case.get("ours", []):
                    a, b = (wi, wo) if dt == "float32" else directions(n, req["seed"])
                    others[f"ours_{dt}"] = (_our_case(a, b, wl, eta, k, float(req["alpha"]),
                                                      int(req["threads"])), n * n_wl)
                if case.get("rgb") and n_wl == 3:
                    others["mitsuba_rgb"] = (_rgb_case(wi, wo, eta, k, float(req["alpha"])),
                                             3 * n)
            times, other_times = [], {name: [] for name in others}
            for _ in range(int(case.get("repeat", req["repeat"]))):  # interleaved
                t0 = time.perf_counter()
                run()
                times.append(time.perf_counter() - t0)
                for name, (fn, _) in others.items():
                    if name == "mitsuba_rgb":
                        mi.set_variant("llvm_ad_rgb")
                    t0 = time.perf_counter()
                    fn()
                    other_times[name].append(time.perf_counter() - t0)
                    mi.set_variant("llvm_ad_spectral")
            per = np.array(times) / (4 * n) * 1e9
            row = {"n": n, "L": n_wl, "spectrum": kind, "ns_median": float(np.median(per)),
                   "ns_min": float(per.min()), "ns_max": float(per.max()), "repeat": len(times)}
            for name, (_, count) in others.items():
                row[f"{name}_ns_median"] = float(np.median(other_times[name])) / count * 1e9
            results.append(row)
            if kind == "regular" and n_wl == req["check_L"] and check is None:
                m = min(n, int(req["n_check"]))
                vals = np.array(v.numpy() if hasattr(v, "numpy") else v)
                vals = vals.reshape(4, -1) if vals.shape[0] == 4 else vals.T.reshape(4, -1)
                check = {"n": n, "L": n_wl, "m": m, "lanes": lanes[:, :m].tolist(),
                         "values_cos": vals[:, :m].tolist()}
    print(json.dumps({"variant": mi.variant(), "mitsuba_version": mi.__version__,
                      "threads": dr.thread_count(), "results": results, "check": check}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
