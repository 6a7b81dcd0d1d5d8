"""A long-lived reader process for the fuzz suite (run by :mod:`tests.fuzz._runner`).

Reads one JSON request a line on stdin (``{"reader": name, "path": file}``), runs the
reader in this process and answers one JSON line on stdout:
``{"outcome": "ok" | "brdf_error" | "exception", "type": ..., "nan": bool}``.
The parent kills and restarts it on a hang (timeout) and records a crash when it dies
by a signal.  Its address space is capped (``RLIMIT_AS``: the size after the imports
plus the budget given in argv[1], in bytes), so a reader that allocates what a file
claims ends in MemoryError here instead of swapping the machine.

Only public entry points are called, so the same worker measures an older checkout.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import sys
import traceback
import warnings

import numpy as np

D = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.8, 0.6]])


def _finite(arrays) -> bool:
    for a in arrays:
        a = np.asarray(a)
        if a.dtype.kind in "fc" and not np.all(np.isfinite(a)):
            return False
    return True


def r_store(p):
    import brdf.store as bs

    with bs.open(p) as t:
        v = np.asarray(t.load().values)
        e = t.eval(D[[0, 1]], D[[1, 2]]) if t.axis_set != "half_diff" else v
    return [v, e]


def r_dataset(p):
    from brdf.measure import open as open_dataset

    ds = open_dataset(p)
    return [ds.values, ds.sigma, ds.wi, ds.wo]


def r_fit(p):
    from brdf.fit import result as r

    res = r.load_result(p)
    if isinstance(res, dict):  # the toolkit before load_result returned the object
        return [np.asarray(res["covariance"], float), np.asarray(list(res["params"].values()))]
    return [res.covariance, res.theta]


def r_maps(p):
    try:
        from brdf.fit.texels import maps
    except ImportError:
        from brdf.fit import maps
    m = maps.load_maps(p)
    return [a for k, a in m.arrays.items() if k in ("params", "has_data")]


def r_chains(p):
    try:
        from brdf.fit.bayes import chains
    except ImportError:  # the toolkit before the Bayesian layer had its sub-package
        from brdf.fit import chains

    out = []
    for k in (0, 1):
        b = chains.BufferedHDFBackend(p, chains.run_group("r", k), read_only=True)
        if b.initialized:
            out += [b.get_chain(), b.get_log_prob()]
    return out


def r_posterior(p):
    """A chain file read back through the public loader (``brdf.io.load``)."""
    import brdf.io

    post = brdf.io.load(p)
    return [post.draws, post.rhat]


def r_resume(p, data):
    """``brdf sample`` resumed on the (mutated) chain file for 2 more steps."""
    from brdf.cli import main

    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(["sample", "--model", "lambert", str(data), "--walkers", "8", "--ensembles",
                   "2", "--max-steps", "40", "--run", "r", "-o", str(p), "--seed", "3", "-q",
                   "--more-steps", "2"])
    if rc == 1:
        raise _CliUserError(err.getvalue().strip())
    return []


def r_exr(p):
    from brdf.render.images import read_exr

    return [read_exr(p)[0]]


def r_spectral_exr(p):
    from brdf.render.images import read_spectral_exr

    wl, cube, _ = read_spectral_exr(p)
    return [wl, cube]


def r_rgl(p):
    from brdf.io.rgl import read_rgl

    return [read_rgl(p).eval(D[[0, 1]], D[[1, 2]])]


def r_merl(p):
    from brdf.io.merl import read_merl

    m = read_merl(p)
    # MERL marks unmeasured cells with negative values; NaN and Inf are never valid
    return [m.raw, m.eval(D[[0, 1]], D[[1, 2]])]


def r_scan(p):
    from brdf.io.scans import read_scans

    ds = read_scans(p)
    return [ds.values, ds.sigma, ds.wi, ds.wo]


def r_info(p):
    from brdf.cli import main

    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(["info", p])
    if rc == 1:
        raise _CliUserError(err.getvalue().strip())
    return []


def r_cli(p):
    """``p``: a JSON list, the arguments of one ``brdf`` command line (argument bombs).

    Exit 1 with exactly one stderr line and no traceback is a refusal; exit 0 is a run;
    anything else (a traceback, several lines, another status) is an exception.
    """
    from brdf.cli import main

    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(json.loads(p))
    lines = [ln for ln in err.getvalue().splitlines() if ln.strip()]
    if rc == 1 and len(lines) == 1 and "Traceback" not in lines[0]:
        raise _CliUserError(lines[0])
    if rc not in (0, 3) or "Traceback" in err.getvalue():
        raise RuntimeError(f"exit {rc}; stderr: {err.getvalue()[-600:]}")
    return []


class _CliUserError(Exception):
    """The command printed one line (the message) and exited 1."""


READERS = {k[2:]: v for k, v in dict(globals()).items() if k.startswith("r_")}


def main() -> None:
    budget = int(sys.argv[1]) if len(sys.argv) > 1 else 2 << 30
    from brdf.errors import BRDFError

    # import every reader's modules now, so the cap applies to what a file makes us allocate
    chains_mod = "brdf.fit.bayes.chains"
    try:
        __import__(chains_mod)
    except ImportError:
        chains_mod = "brdf.fit.chains"
    for mod in ("brdf.store", "brdf.measure", "brdf.fit.result", chains_mod, "brdf.cli",
                "brdf.io.rgl", "brdf.io.merl", "brdf.io.scans", "brdf.render.images",
                "brdf.render", "brdf.measure.specs"):
        __import__(mod)
    with open("/proc/self/status") as fh:
        vm = next(int(x.split()[1]) * 1024 for x in fh if x.startswith("VmSize:"))
    resource.setrlimit(resource.RLIMIT_AS, (vm + budget, vm + budget))
    warnings.simplefilter("ignore")
    out = sys.stdout
    sys.stdout = sys.stderr  # stray prints must not break the protocol
    print(json.dumps({"ready": os.getpid()}), file=out, flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        ans = {"outcome": "ok", "type": None, "nan": False}
        try:
            extra = {k: v for k, v in req.items() if k not in ("reader", "path")}
            arrays = READERS[req["reader"]](req["path"], **extra)
            ans["nan"] = not _finite(arrays)
        except (BRDFError, _CliUserError) as exc:
            ans.update(outcome="brdf_error", type=type(exc).__name__, msg=str(exc)[:300])
        except BaseException as exc:  # noqa: BLE001 - the point is to record it
            ans.update(outcome="exception", type=type(exc).__name__, msg=str(exc)[:300],
                       tb=traceback.format_exc()[-1500:])
        print(json.dumps(ans), file=out, flush=True)


if __name__ == "__main__":
    main()
