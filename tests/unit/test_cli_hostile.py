"""Hostile command lines (issue 26, items 2, 5, 6 and 8): one line, a non-zero exit, no traceback.

Every case runs through :func:`brdf.cli.main` in-process and must print exactly one
line on stderr that names the argument at fault (and never the file's content), with
exit status 1.  The memory budget is set to 64 MiB for the whole module, so the
argument bombs (grids, wavelength steps, image sizes) are refused before they
allocate; nothing here allocates more than a few MB.
"""

from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from brdf.cli import main
from brdf.errors import BRDFFormatError, BRDFValueError

ROOT = Path(__file__).resolve().parents[2]
SAMPLES = ROOT / "datasets" / "generated" / "samples"
GRID = SAMPLES / "ideal-grid.h5"
SPOTS = SAMPLES / "svbrdf-spots.h5"
SECRET = "hunter2-do-not-print"
BUDGET = 64 << 20


@pytest.fixture(autouse=True)
def small_budget(monkeypatch):
    monkeypatch.setenv("BRDF_MEMORY_BUDGET", str(BUDGET))


def _one_line_failure(capsys, argv, *names, absent=()):
    """Run ``brdf argv``; assert exit 1 and one stderr line that names every ``names``."""
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 1, (rc, out, err)
    assert "Traceback" not in err, err
    assert len(lines) == 1, err
    assert lines[0].startswith(f"brdf {argv[0]}: error:"), err
    for name in names:
        assert name in lines[0], (name, lines[0])
    for word in absent:
        assert word not in err, (word, err)
    return lines[0]


def _gen(*extra):
    return ["generate", "--model", "lambert", "--ideal", "--noise", "none", *extra]


def _render(tmp, *extra, material="lambert"):
    return ["render", "--material", material, "--light", "D65", "--size", "8x8",
            "-o", tmp / "o.exr", *extra]


def _needs(path: Path) -> None:
    if not path.is_file():
        pytest.skip(f"sample dataset {path} is absent (datasets/generated/samples)")


# --- item 2: memory from arguments -----------------------------------------------------

ARGUMENT_BOMBS = [
    ("grid", lambda t: _gen("--wavelengths", "450,550", "--plan-param", "theta_o=0:80:0.00001",
                            "-o", t / "o.h5"), ("theta_o", "GiB", "budget")),
    ("generate-wavelengths", lambda t: _gen("--wavelengths", "400:700:1e-9", "-o", t / "o.h5"),
     ("--wavelengths", "400:700:1e-9", "TiB")),
    ("render-wavelengths", lambda t: _render(t, "--wavelengths", "380:780:0.0000001"),
     ("--wavelengths", "4e+09 bands", "TiB")),
    ("render-bands-squared", lambda t: _render(t, "--wavelengths", "380:780:0.05"),
     ("--wavelengths", "8001 bands", "488 MiB")),  # colour weights: an L x L matrix
    ("samples-x-bands", lambda t: _gen("--plan-param", "theta_o=0:80:1", "--wavelengths",
                                       "400:700:0.1", "-o", t / "o.h5"),
     ("--plan-param x --wavelengths", "4860 geometries x 3001 bands")),
    ("render-size", lambda t: _render(t, "--size", "100000x100000"), ("size", "100000x100000")),
    ("fibonacci", lambda t: _gen("--plan", "fibonacci", "--plan-param", "n_wi=100000",
                                 "--plan-param", "n_wo=100000", "-o", t / "o.h5"),
     ("n_wi x n_wo", "budget")),
    ("spots", lambda t: _gen("--plan-param", "x=0:1:0.0001", "--plan-param", "y=0:1:0.0001",
                             "-o", t / "o.h5"), ("x x y", "budget")),
]


@pytest.mark.parametrize("case", ARGUMENT_BOMBS, ids=[c[0] for c in ARGUMENT_BOMBS])
def test_argument_bombs_are_refused_before_allocating(case, tmp_path, capsys):
    _, argv, names = case
    _one_line_failure(capsys, argv(tmp_path), *names)
    assert not (tmp_path / "o.h5").exists() and not (tmp_path / "o.exr").exists()


def _bomb_dataset(path: Path, n: int) -> None:
    """A measurement dataset of a few KB whose gzip datasets claim 80 MiB in all: each
    below the 64 MiB budget, together above it (chunks never written)."""
    with h5py.File(path, "w", libver=("v108", "latest")) as f:
        f.attrs["format"] = "brdf-toolkit/measurement"
        f.attrs["schema_version"] = np.int64(1)
        for name, cols in (("wi", 3), ("wo", 3), ("values", 2), ("sigma", 2)):
            f.create_dataset(name, shape=(n, cols), dtype="f8", chunks=(4096, cols),
                             compression="gzip")


@pytest.mark.parametrize("command", ["info", "fit"])
def test_a_file_whose_datasets_claim_more_than_the_budget_in_all(command, tmp_path, capsys):
    p = tmp_path / "bomb.h5"
    _bomb_dataset(p, 1 << 20)  # 24 + 24 + 16 + 16 MiB
    assert p.stat().st_size < 100_000
    argv = ["info", p] if command == "info" else ["fit", p, "--model", "lambert"]
    _one_line_failure(capsys, argv, "bomb.h5", "in all", "budget")


def test_the_budget_is_summed_over_the_files_of_one_job():
    from brdf._budget import claim_file, job, memory_budget

    half = memory_budget() // 2 + 1
    claim_file("a", "'a'", half)  # outside a job: each file alone
    claim_file("b", "'b'", half)
    with job():
        claim_file("a", "'a'", half)
        claim_file("a", "'a'", half)  # the same file twice counts once
        with pytest.raises(BRDFFormatError, match="other files this command opened"):
            claim_file("b", "'b'", half)


def test_two_files_that_fit_alone_are_refused_together_in_one_job(table_file, tmp_path,
                                                                 monkeypatch):
    from brdf._budget import job
    from brdf._hdf5 import open_untrusted

    other = tmp_path / "other.h5"
    other.write_bytes(table_file.read_bytes())
    with h5py.File(table_file, "r") as f:
        claimed = []
        f.visititems(lambda n, o: claimed.append(o.nbytes) if isinstance(o, h5py.Dataset)
                     else None)
    monkeypatch.setenv("BRDF_MEMORY_BUDGET", str(int(1.5 * sum(claimed))))
    for p in (table_file, other):  # alone, each fits
        open_untrusted(p, "store").close()
    with job():
        open_untrusted(table_file, "store").close()
        open_untrusted(table_file, "store").close()  # the same file again: counted once
        with pytest.raises(BRDFFormatError, match="other files this command opened"):
            open_untrusted(other, "store")


def test_memory_budget_parsing_and_default(monkeypatch):
    from brdf import _budget

    for text, want in (("100KiB", 100 << 10), ("1.5GiB", 3 << 29), ("2e6", 2_000_000),
                       ("3 MB", 3_000_000)):
        monkeypatch.setenv("BRDF_MEMORY_BUDGET", text)
        assert _budget.memory_budget() == want
    for bad in ("lots", "nan", "inf", "-1", "0"):
        monkeypatch.setenv("BRDF_MEMORY_BUDGET", bad)
        with pytest.raises(BRDFValueError, match="BRDF_MEMORY_BUDGET"):
            _budget.memory_budget()
    monkeypatch.delenv("BRDF_MEMORY_BUDGET")
    _budget._default_budget.cache_clear()
    try:
        budget, avail = _budget.memory_budget(), _budget._available()
    finally:
        _budget._default_budget.cache_clear()
    if avail is None:
        assert budget == 2 << 30
    else:  # a quarter of what /proc/meminfo (or the cgroup) says is free, read twice here:
        # other processes may take or free memory between the reads (10 % allowed)
        want = max(256 << 20, 0.25 * avail)
        assert abs(budget - want) <= 0.1 * want


# --- item 6: raw tracebacks --------------------------------------------------------------

def _spots(tmp, *extra):
    return ["fit", SPOTS, "--model", "lambert", "--per-texel", "-o", tmp / "maps.h5", *extra]


CLEAR_LINES = [
    ("wavelengths-nan", lambda t: _render(t, "--wavelengths", "380:780:nan"),
     ("--wavelengths", "finite")),
    ("exposure-overflow", lambda t: _render(t, "--exposure", "1e308", "--png", t / "o.png"),
     ("--exposure",)),
    ("spec-400-digits", lambda t: _render(t, material="lambert:albedo=" + "5" * 400),
     ("albedo", "finite")),
    ("spec-1e400", lambda t: _render(t, material="lambert:albedo=1e400"), ("albedo", "finite")),
    ("demo-seed", lambda t: ["demo", "--seed", "-1", "--out", t / "demo"], ("--seed", "-1")),
    ("block-1e20", lambda t: _spots(t, "--block", "100000000000000000000"), ("--block",)),
    ("timeout-nan", lambda t: _spots(t, "--timeout", "nan"), ("--timeout", "finite")),
    ("sample-into-folder", lambda t: ["sample", GRID, "--model", "lambert", "-o", t],
     ("--output", "is a folder")),
    ("render-onto-folder", lambda t: ["render", "--material", "lambert", "--light", "D65",
                                      "-o", t], ("--output", "is a folder")),
    ("light-position-nan", lambda t: _render(t, "--light", "D65:1:p=0,0,nan"),
     ("--light", "finite")),
]


@pytest.mark.parametrize("case", CLEAR_LINES, ids=[c[0] for c in CLEAR_LINES])
def test_bad_arguments_give_one_clear_line(case, tmp_path, capsys):
    _, argv, names = case
    argv = argv(tmp_path)
    if GRID in argv or SPOTS in argv:
        _needs(GRID if GRID in argv else SPOTS)
    _one_line_failure(capsys, argv, *names)
    assert not (tmp_path / "demo").exists()


def test_a_save_onto_proc_names_the_target_not_its_temporary(tmp_path, capsys):
    if not os.path.isdir("/proc/self"):
        pytest.skip("no /proc here")
    line = _one_line_failure(capsys, ["render", "--material", "lambert", "--light", "D65",
                                      "--size", "8x8", "-o", "/proc/brdf-test.exr"],
                             "'/proc/brdf-test.exr'")
    assert ".brdf-test.exr." not in line  # the temporary sibling stays out of the message


class _GarbageServer:
    """A TCP server on 127.0.0.1 answering every connection ``HTTP/1.1 400``; it stops by
    itself after ``lifetime`` seconds (or at :meth:`close`)."""

    def __init__(self, lifetime: float = 60.0):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.deadline = time.monotonic() + lifetime
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        while not self.stop.is_set() and time.monotonic() < self.deadline:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            with conn:
                conn.settimeout(1.0)
                try:
                    conn.recv(4096)
                    conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
                except OSError:
                    pass
        self.sock.close()

    def close(self):
        self.stop.set()
        self.thread.join(5.0)


@pytest.mark.slow
def test_a_scheduler_address_that_answers_garbage(tmp_path, capsys):
    pytest.importorskip("distributed")
    _needs(SPOTS)
    server = _GarbageServer()
    try:
        _one_line_failure(capsys, _spots(tmp_path, "--scheduler",
                                         f"tcp://127.0.0.1:{server.port}", "--timeout", "2"),
                          f"127.0.0.1:{server.port}", "dask scheduler")
    finally:
        server.close()


def test_merl_from_a_grey_material_and_a_clear_error_for_spectral():
    from brdf import models
    from brdf.io.merl import MERL_SCALES, merl_from_material

    m = merl_from_material(models.create("lambert", albedo=0.5), progress=False)
    measured = m.raw[:, m.raw[0] >= 0]
    # Lambert is constant: raw = albedo / pi / scale, per channel
    want = np.broadcast_to((0.5 / np.pi / np.asarray(MERL_SCALES))[:, None], measured.shape)
    np.testing.assert_allclose(measured, want, rtol=1e-12)

    class Spectral:
        def eval(self, wi, wo):
            return np.zeros((len(wi), 31))

    with pytest.raises(BRDFValueError, match=r"RGB \(N, 3\) or grey"):
        merl_from_material(Spectral(), progress=False)


# --- item 5: errors quote no file content beyond 80 characters ----------------------------

def test_plan_file_errors_do_not_echo_the_file(tmp_path, capsys):
    p = tmp_path / "arms.csv"
    p.write_text(f"{SECRET},1,2,3\n")
    _one_line_failure(capsys, _gen("--plan", "goniometer", "--plan-param", f"file={p}",
                                   "-o", tmp_path / "o.h5"), "arms.csv", absent=(SECRET,))


def test_a_corrupt_tensor_field_name_gives_a_short_error(tmp_path):
    import struct

    from brdf.io.rgl import read_rgl
    from brdf.io.tensor_file import write_tensor_file

    good = tmp_path / "a.bsdf"
    write_tensor_file(good, {"theta_i": np.zeros(3)})
    data = good.read_bytes()
    bad = tmp_path / "b.bsdf"  # field 0's name: 60 000 bytes of 0xff (no UTF-8)
    bad.write_bytes(data[:18] + struct.pack("<H", 60000) + b"\xff" * 60000 + data[20:])
    with pytest.raises(BRDFFormatError) as exc:
        read_rgl(bad)
    assert len(str(exc.value)) < 200 and "\n" not in str(exc.value)


# --- item 8: silently accepted ------------------------------------------------------------

SILENT = [
    ("duplicate-parameter", lambda t: _render(t, material="ggx:alpha=0.1,alpha=0.2"),
     ("'alpha'", "twice")),
    ("empty-parameter", lambda t: _render(t, material="lambert:albedo=0.5,,"),
     ("empty parameter",)),
    ("workers-negative", lambda t: _spots(t, "--workers", "-1"), ("--workers", "-1")),
    ("mcmc-steps-zero", lambda t: _spots(t, "--mcmc-steps", "0"), ("--mcmc-steps", "0")),
    ("missing-folder", lambda t: ["fit", GRID, "--model", "lambert", "-o",
                                  t / "missing" / "dir" / "fit.h5"],
     ("--output", "does not exist", "create it first")),
    ("output-device", lambda t: ["fit", GRID, "--model", "lambert", "-o", "/dev/null"],
     ("--output", "not a regular file")),
    ("point-light-inside", lambda t: _render(t, "--light", "D65:1:p=0,0,0.5"),
     ("--light", "inside")),
]


@pytest.mark.parametrize("case", SILENT, ids=[c[0] for c in SILENT])
def test_suspicious_input_is_refused(case, tmp_path, capsys):
    _, argv, names = case
    argv = argv(tmp_path)
    if GRID in argv or SPOTS in argv:
        _needs(GRID if GRID in argv else SPOTS)
    _one_line_failure(capsys, argv, *names)
    assert not (tmp_path / "missing").exists()  # no folder made silently


@pytest.fixture(scope="module")
def table_file(tmp_path_factory):
    from brdf import models
    from brdf.store import Axis

    th = np.linspace(0.0, 1.4, 4)
    table = models.create("lambert", albedo=0.4).tabulate(
        [Axis("theta_i", th), Axis("theta_o", th),
         Axis("phi_d", np.linspace(0, 2 * np.pi, 6, endpoint=False))])
    path = tmp_path_factory.mktemp("table") / "t.h5"
    table.save(path)
    return path


@pytest.mark.parametrize("command", ["generate", "reduce"])
def test_an_output_that_replaces_its_input_needs_force(command, table_file, tmp_path, capsys):
    t = tmp_path / "t.h5"
    t.write_bytes(table_file.read_bytes())
    link = tmp_path / "link.h5"  # the same file under another name is caught too
    link.symlink_to(t)
    argv = (["generate", "--table", link, "-o", t] if command == "generate"
            else ["reduce", link, "--tol", "0.01", "-o", t])
    before = t.read_bytes()
    _one_line_failure(capsys, argv, "--force", "input")
    assert t.read_bytes() == before
    if command == "reduce":  # with --force it goes ahead
        assert main([str(a) for a in argv] + ["--force"]) == 0
        capsys.readouterr()


def test_negative_sigma_in_an_edited_dataset_is_refused(tmp_path, capsys):
    _needs(GRID)
    p = tmp_path / "neg.h5"
    p.write_bytes(GRID.read_bytes())
    with h5py.File(p, "r+") as f:  # an edit through h5py: the checksums stay right
        sigma = f["sigma"][()]
        sigma.flat[5] = -0.1
        f["sigma"][...] = sigma
    _one_line_failure(capsys, ["fit", p, "--model", "lambert"], "sigma", "-0.1")


def _path_cases(tmp: Path) -> dict[str, tuple[Path, str]]:
    loop = tmp / "loop"
    loop.symlink_to(loop)
    dangling = tmp / "dangling.h5"
    dangling.symlink_to(tmp / "nowhere.h5")
    fifo = tmp / "pipe.h5"
    os.mkfifo(fifo)
    return {"folder": (tmp, "is a folder"), "device": (Path("/dev/null"), "character device"),
            "fifo": (fifo, "FIFO"), "loop": (loop, "symbolic-link loop"),
            "dangling": (dangling, "dangling symbolic link"),
            "missing": (tmp / "absent.h5", "no such file")}


@pytest.mark.parametrize("kind", ["folder", "device", "fifo", "loop", "dangling", "missing"])
@pytest.mark.parametrize("command", ["info", "fit", "render", "reduce"])
def test_a_path_that_is_not_a_file_is_named_for_what_it_is(kind, command, tmp_path, capsys):
    path, words = _path_cases(tmp_path)[kind]
    argv = {"info": ["info", path], "fit": ["fit", path, "--model", "lambert"],
            "render": _render(tmp_path, material=str(path)),
            "reduce": ["reduce", path, "--tol", "0.1", "-o", tmp_path / "r.h5"]}[command]
    line = _one_line_failure(capsys, argv, words)
    if kind != "missing":
        assert "no such file" not in line


def test_api_saves_onto_a_folder_or_proc_name_the_target(tmp_path):
    from brdf._atomic import atomic_path

    with pytest.raises(BRDFValueError, match="is a folder"), atomic_path(tmp_path):
        pass
    if os.path.isdir("/proc/self"):
        with pytest.raises(OSError) as exc, atomic_path("/proc/brdf-test.h5"):
            pass
        assert exc.value.filename == "/proc/brdf-test.h5"
    assert [p.name for p in tmp_path.iterdir()] == []  # no temporary left behind
