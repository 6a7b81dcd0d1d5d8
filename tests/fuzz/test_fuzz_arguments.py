"""Argument bombs: hostile numbers on the command line give a run or one line, never a traceback.

Each case is one ``brdf`` command line whose numbers Hypothesis draws from hostile
ranges (steps down to 1e-300, NaN and inf, 400-digit values, integers beyond 64 bits,
negative counts), run in a worker process (``_runner.Worker``: 60 s, 1 GiB of address
space, ``BRDF_MEMORY_BUDGET=64MiB``).  The only acceptable outcomes are a successful
run or exit 1 with exactly one line on stderr; where every drawn value is invalid
(``MUST_REFUSE``), only the line.  A budget check missing in front of an allocation
shows here as a MemoryError (the address-space cap) or a hang, not as a machine
swapping.  Issue 26, items 2 and 6.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz._runner import Worker

ROOT = Path(__file__).resolve().parents[2]
SPOTS = ROOT / "datasets" / "generated" / "samples" / "svbrdf-spots.h5"
FAST, FULL = 6, 200

_SPECIAL_FLOATS = ["nan", "inf", "-inf", "1e308", "-1e308", "1e-300", "0", "-0", "1e400",
                   "5" * 400, "0." + "5" * 400]
_SPECIAL_INTS = ["-1", "0", str(2**31), str(2**63), str(10**20), str(-(2**63) - 1)]
#: any number text, hostile ones often
numbers = st.one_of(st.sampled_from(_SPECIAL_FLOATS),
                    st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-(2**70), 2**70).map(str))
#: small positive steps: grids and band lists of 1e3 to 1e300 values
tiny_steps = st.floats(min_value=1e-300, max_value=1e-2).map(repr)
counts = st.one_of(st.sampled_from(_SPECIAL_INTS), st.integers(-(2**70), 2**70).map(str))
#: integers every limit refuses (zero, negative, beyond 2**31) and non-finite floats
bad_counts = st.one_of(st.sampled_from(["-1", "0", str(2**31), str(10**20)]),
                       st.integers(max_value=0).map(str),
                       st.integers(min_value=2**32, max_value=2**80).map(str))
bad_seconds = st.sampled_from(["nan", "inf", "-inf", "0", "-1", "1e300"])


def _gen(*extra):
    return ["generate", "--model", "lambert", "--ideal", "--noise", "none", "-q", *extra]


def _render(*extra, material="lambert"):
    return ["render", "--material", material, "--light", "D65", "--size", "4x4",
            "--no-compare", "-q", *extra]


#: name -> (strategy of the drawn values, argv builder given the values and a folder)
TEMPLATES = {
    "grid-step": (tiny_steps, lambda v, d: _gen("--wavelengths", "550", "--plan-param",
                                                f"theta_o=0:80:{v}", "-o", f"{d}/o.h5")),
    "grid-number": (numbers, lambda v, d: _gen("--wavelengths", "550", "--plan-param",
                                               f"theta_i=0:60:{v}", "-o", f"{d}/o.h5")),
    "generate-wavelengths": (st.tuples(numbers, numbers, st.one_of(tiny_steps, numbers)),
                             lambda v, d: _gen("--wavelengths", f"{v[0]}:{v[1]}:{v[2]}",
                                               "-o", f"{d}/o.h5")),
    "fibonacci": (st.tuples(counts, counts),
                  lambda v, d: _gen("--plan", "fibonacci", "--plan-param", f"n_wi={v[0]}",
                                    "--plan-param", f"n_wo={v[1]}", "--wavelengths", "550",
                                    "-o", f"{d}/o.h5")),
    "spots": (tiny_steps, lambda v, d: _gen("--wavelengths", "550", "--plan-param",
                                            f"x=0:1:{v}", "--plan-param", f"y=0:1:{v}",
                                            "-o", f"{d}/o.h5")),
    "samples-x-bands": (st.tuples(st.floats(0.05, 20.0).map(repr), tiny_steps),
                        lambda v, d: _gen("--plan-param", f"theta_o=0:80:{v[0]}",
                                          "--wavelengths", f"400:700:{v[1]}",
                                          "-o", f"{d}/o.h5")),
    "render-wavelengths": (st.one_of(tiny_steps, numbers),
                           lambda v, d: _render("--wavelengths", f"380:780:{v}",
                                                "-o", f"{d}/o.exr")),
    "render-size": (st.tuples(counts, counts),
                    lambda v, d: _render("--size", f"{v[0]}x{v[1]}", "-o", f"{d}/o.exr")),
    "render-exposure": (numbers, lambda v, d: _render("--exposure", v, "--png", f"{d}/o.png",
                                                      "-o", f"{d}/o.exr")),
    "render-light": (st.tuples(numbers, numbers, numbers),
                     lambda v, d: _render("--light", f"D65:1:p={v[0]},{v[1]},{v[2]}",
                                          "-o", f"{d}/o.exr")),
    "spec-value": (numbers, lambda v, d: _render("-o", f"{d}/o.exr",
                                                 material=f"lambert:albedo={v}")),
    "texel-block": (bad_counts, lambda v, d: ["fit", str(SPOTS), "--model", "lambert",
                                              "--per-texel", "--block", v, "-o", f"{d}/m.h5"]),
    "texel-workers": (bad_counts, lambda v, d: ["fit", str(SPOTS), "--model", "lambert",
                                                "--per-texel", "--workers", v,
                                                "-o", f"{d}/m.h5"]),
    "texel-timeout": (bad_seconds, lambda v, d: ["fit", str(SPOTS), "--model", "lambert",
                                                 "--per-texel", "--timeout", v,
                                                 "-o", f"{d}/m.h5"]),
    "demo-seed": (st.integers(max_value=-1).map(str),
                  lambda v, d: ["demo", "--seed", v, "--out", f"{d}/demo"]),
}
#: templates whose every drawn value is invalid: only a refusal will do
MUST_REFUSE = {"texel-block", "texel-workers", "texel-timeout", "demo-seed"}


@pytest.fixture(scope="module")
def worker():
    w = Worker(ROOT, timeout=60.0, budget=1 << 30, env={"BRDF_MEMORY_BUDGET": "64MiB"})
    yield w
    w.close()


def _check(worker, folder: Path, name: str, value) -> None:
    argv = TEMPLATES[name][1](value, folder)
    if str(SPOTS) in argv and not SPOTS.is_file():
        pytest.skip(f"sample dataset {SPOTS} is absent")
    ans = worker.run("cli", json.dumps([str(a) for a in argv]))
    good = ("brdf_error",) if name in MUST_REFUSE else ("ok", "brdf_error")
    assert ans["outcome"] in good, (
        f"brdf {' '.join(map(str, argv))[:300]}: {ans['outcome']} {ans.get('type')}: "
        f"{ans.get('msg', '')}\n{ans.get('tb', '')}")


def _run(worker, tmp_path, name, n):
    @settings(max_examples=n, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(value=TEMPLATES[name][0])
    def run(value):
        _check(worker, tmp_path, name, value)

    run()


@pytest.mark.slow
@pytest.mark.parametrize("name", list(TEMPLATES))
def test_argument_bombs_run_or_give_one_line(worker, tmp_path, name):
    _run(worker, tmp_path, name, FAST)


@pytest.mark.fuzz
@pytest.mark.slow
@pytest.mark.parametrize("name", list(TEMPLATES))
def test_argument_bombs_many(worker, tmp_path, name):
    _run(worker, tmp_path, name, FULL)
