"""Issue 26, items 3 and 4: every toolkit file kind is schema-checked before use.

Fit results, per-texel maps and chain files edited the ways the issue's campaign edited
them (a field emptied, reshaped, stored as bytes, made scalar; emcee's ensemble attributes
past the stored length, an unusable random state, blobs; a truncated file) are refused
with one ``BRDFFormatError`` line naming the file and the field, quoting at most 60
characters of the file; ``brdf info`` and ``brdf.io.load`` read every kind; spectral maps
record their wavelengths and render like the per-texel models evaluated directly.
"""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest

import brdf.io
from brdf.cli import main
from brdf.errors import BRDFError, BRDFFormatError, BRDFKeyError

WL = np.array([450.0, 550.0, 650.0])


def _pairs(n, rng):
    wo = rng.normal(size=(n, 3))
    wo[:, 2] = np.abs(wo[:, 2]) + 0.2
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    wi = np.tile([0.0, 0.0, 1.0], (n, 1))
    return wi, wo


def _spectral_data(rng):
    wi, wo = _pairs(60, rng)
    alb = np.array([0.3, 0.5, 0.7])
    return {"wi": wi, "wo": wo, "wavelengths": WL, "values": np.tile(alb / np.pi, (60, 1))
            + rng.normal(0, 1e-3, (60, 3)), "sigma": np.full((60, 3), 1e-3)}


class _Files:
    """The seed files, each made on first use: fit.h5, maps.h5 (2 x 2 spectral texels) and
    chains.h5 (run "r")."""

    def __init__(self, out):
        self.out = out

    def __truediv__(self, name: str):
        p = self.out / name
        if not p.exists():
            getattr(self, "_" + name.split(".")[0])(p)
        return p

    def _fit(self, p):
        from brdf.fit import fit

        fit("lambert", _spectral_data(np.random.default_rng(0))).save(p)

    def _chains(self, p):
        from brdf.fit import sample

        sample("lambert", _spectral_data(np.random.default_rng(0)), max_steps=16, n_walkers=8,
               n_ensembles=2, check_every=8, backend=p, run="r", progress=False)

    def _maps(self, p):
        from brdf.fit.texels import fit_texels

        rng = np.random.default_rng(0)
        wi, wo = _pairs(60, rng)
        pos = np.repeat([[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]], 15, axis=0)
        scale = np.repeat([0.4, 0.6, 0.8, 1.0], 15)[:, None]
        data = {"wi": wi, "wo": wo, "wavelengths": WL, "positions": pos,
                "values": scale * np.array([0.3, 0.5, 0.7]) / np.pi}
        fit_texels("lambert", data, p, scheduler="synchronous", progress=False)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return _Files(tmp_path_factory.mktemp("readers"))


def _edit(files, tmp_path, kind, fn):
    p = tmp_path / f"{kind}.h5"
    shutil.copyfile(files / f"{kind}.h5", p)
    with h5py.File(p, "r+") as f:
        fn(f)
    return p


def _replace(f, name, data):
    del f[name]
    f[name] = data


def _refused(fn, *words):
    with pytest.raises(BRDFFormatError) as exc:
        fn()
    msg = str(exc.value)
    assert "\n" not in msg and len(msg) < 400, msg
    for w in words:
        assert w in msg, msg
    return msg


# ------------------------------------------------------------------ fit results
def test_fit_file_reads_back(files):
    r = brdf.io.load(files / "fit.h5")
    assert r.theta.shape == (3,) and np.allclose(r.params["albedo"], [0.3, 0.5, 0.7], atol=0.01)


@pytest.mark.parametrize(("edit", "words"), [
    (lambda f: _replace(f, "fits/lambert/theta", np.zeros(0)), ("theta", "shape (0,)")),
    (lambda f: _replace(f, "fits/lambert/covariance", np.zeros(9)), ("covariance", "(3, 3)")),
    (lambda f: _replace(f, "fits/lambert/theta", np.array([b"ab", b"cd", b"ef"])),
     ("theta", "float")),
    (lambda f: _replace(f, "fits/lambert/correlation", np.float64(1.0)), ("correlation",)),
    (lambda f: f["fits/lambert"].attrs.__setitem__("json", "{bad"), ("json", "not valid JSON")),
])
def test_fit_file_edits_are_refused(files, tmp_path, edit, words):
    p = _edit(files, tmp_path, "fit", edit)
    _refused(lambda: brdf.io.load(p), repr(str(p)), *words)


def test_fit_file_without_rmse_is_one_line_also_in_info(files, tmp_path, capsys):
    # the campaign's three flipped bytes turned the metric's key "rmse" into another one
    def drop_rmse(f):
        d = json.loads(f["fits/lambert"].attrs["json"])
        d["metrics"]["rmsf"] = d["metrics"].pop("rmse")
        f["fits/lambert"].attrs["json"] = json.dumps(d)

    p = _edit(files, tmp_path, "fit", drop_rmse)
    _refused(lambda: brdf.io.load(p), "['metrics']['rmse']", "missing")
    assert main(["info", str(p)]) == 1
    err = capsys.readouterr().err.strip()
    assert "rmse" in err and len(err.splitlines()) == 1


def test_fit_file_whose_model_does_not_match_theta(files, tmp_path):
    def four(f):
        d = json.loads(f["fits/lambert"].attrs["json"])
        d["labels"].append("albedo[750nm]")
        f["fits/lambert"].attrs["json"] = json.dumps(d)
        for k, v in (("theta", np.zeros(4)), ("covariance", np.eye(4)),
                     ("correlation", np.eye(4)), ("stderr", np.zeros(4))):
            _replace(f, f"fits/lambert/{k}", v)

    p = _edit(files, tmp_path, "fit", four)
    _refused(lambda: brdf.io.load(p), "3 free parameters", "4 values")


# ------------------------------------------------------------------ texel maps
def test_maps_file_records_wavelengths(files):
    m = brdf.io.load(files / "maps.h5")
    assert np.array_equal(m.meta["wavelengths"], WL)
    with h5py.File(files / "maps.h5") as f:
        assert np.array_equal(f["wavelengths"][()], WL) and f["wavelengths"].attrs["units"] == "nm"


@pytest.mark.parametrize(("edit", "words"), [
    (lambda f: _replace(f, "x", np.zeros(0)), ("'/x'", "shape (0,)")),
    (lambda f: _replace(f, "converged", np.zeros((4, 1), "u1")), ("'/converged'", "(2, 2)")),
    (lambda f: _replace(f, "rmse", np.array([[b"a", b"b"], [b"c", b"d"]])), ("'/rmse'", "float")),
    (lambda f: _replace(f, "status", np.int8(1)), ("'/status'", "shape ()")),
    (lambda f: _replace(f, "status", np.full((2, 2), 99, "i1")), ("'/status'", "99")),
    (lambda f: _replace(f, "x", np.array([1.0, 0.0])), ("'/x'", "increasing")),
    (lambda f: _replace(f, "wavelengths", np.array([450.0, 550.0])), ("wavelengths", "3")),
    (lambda f: f.attrs.__setitem__("n_blocks", 99), ("n_blocks",)),
    (lambda f: f.attrs.__setitem__("labels", "x" * 5000), ("labels", "JSON")),
])
def test_maps_file_edits_are_refused(files, tmp_path, edit, words):
    from brdf.materials import load as load_material

    p = _edit(files, tmp_path, "maps", edit)
    msg = _refused(lambda: brdf.io.load(p), repr(str(p)), *words)
    assert "x" * 61 not in msg  # no file content beyond 60 characters
    _refused(lambda: load_material(str(p)))


def test_maps_file_of_an_earlier_version_names_wavelengths_in_labels(files, tmp_path):
    p = _edit(files, tmp_path, "maps", lambda f: f.__delitem__("wavelengths"))
    assert np.array_equal(brdf.io.load(p).meta["wavelengths"], WL)


def test_spectral_maps_render_like_the_texel_models(files):
    """The render of the maps equals the render of a material that evaluates each texel's
    fitted Lambert closed form (albedo(λ) / π, nearest texel) directly."""
    from brdf.materials import Traits
    from brdf.materials import load as load_material
    from brdf.render.pipeline import default_scene, render
    from brdf.render.scene import PointLight

    m = brdf.io.load(files / "maps.h5")
    mat = load_material(str(files / "maps.h5"))
    assert mat.traits.colour == "spectral" and mat.traits.spatially_varying
    albedo = m.arrays["params"]  # (2, 2, 3): per texel, per band

    class Direct:
        traits = Traits(colour="spectral", wavelengths=tuple(WL), spatially_varying=True)

        def eval(self, wi, wo, wavelength=None, x=None, y=None):
            ix = (np.asarray(x) > 0.5).astype(int)  # texels at 0 and 1: nearest
            iy = (np.asarray(y) > 0.5).astype(int)
            up = (np.asarray(wi)[:, 2] > 0) & (np.asarray(wo)[:, 2] > 0)
            f = albedo[ix, iy] / np.pi * up[:, None]  # (M, 3) on the native bands
            return np.stack([np.interp(wavelength, WL, row) for row in f])

    light = [PointLight(position=(2.0, 2.0, 5.0), intensity=10.0)]
    img_maps, _ = render(default_scene(mat, light, width=24, height=24), plan=False)
    img_ref, _ = render(default_scene(Direct(), light, width=24, height=24), plan=False)
    assert np.ptp(img_maps) > 0.01  # the texels differ: the image is not flat
    # same f_r up to rounding (one division by π, one interpolation): 1e-12 relative
    np.testing.assert_allclose(img_maps, img_ref, rtol=1e-10, atol=1e-12)


# ------------------------------------------------------------------ chain files
def test_chain_file_loads_and_info_describes_it(files, capsys):
    from brdf.fit.bayes import Posterior

    post = brdf.io.load(files / "chains.h5")
    assert isinstance(post, Posterior) and post.draws.shape[1] == 3
    assert main(["info", str(files / "chains.h5")]) == 0
    out = capsys.readouterr().out
    assert "chain file: 1 run(s): r (2 ensembles x 8 walkers, 16 steps" in out


def _ens(f, k=0):
    return f[f"runs/r/ensemble_{k}"]


CHAIN_EDITS = [
    (lambda f: _ens(f).attrs.__setitem__("iteration", np.uint64(2**64 - 1)), "iteration"),
    (lambda f: _ens(f).attrs.__setitem__("iteration", np.int64(17)), "iteration"),
    (lambda f: _ens(f).attrs.__setitem__("has_blobs", True), "has_blobs"),
    (lambda f: _ens(f).attrs.__setitem__("random_state_0", "PCG64"), "random_state_0"),
    (lambda f: _ens(f).attrs.__setitem__("random_state_1", np.arange(10)), "random_state_1"),
    (lambda f: _ens(f).attrs.__setitem__("random_state_2", np.int64(10**6)), "random_state_2"),
    (lambda f: _ens(f).attrs.__delitem__("random_state_4"), "random_state"),
    (lambda f: _ens(f).attrs.__setitem__("random_state_7", 1), "random_state_7"),
    (lambda f: _ens(f).attrs.__setitem__("nwalkers", np.int64(3)), "nwalkers"),
    (lambda f: _replace(f, "runs/r/ensemble_1/chain", _ens(f, 1)["chain"][()]), "resizable"),
    (lambda f: _ens(f)["chain"].__setitem__(15, np.nan), "last stored step"),
    (lambda f: _replace(f, "runs/r/posterior/draws", np.zeros((5, 2))), "draws"),
]


@pytest.mark.parametrize(("edit", "word"), CHAIN_EDITS)
def test_chain_file_edits_are_refused_on_load(files, tmp_path, edit, word):
    p = _edit(files, tmp_path, "chains", edit)
    _refused(lambda: brdf.io.load(p), repr(str(p)), word)
    assert main(["info", str(p)]) == 1


@pytest.mark.slow
@pytest.mark.parametrize(("edit", "word"), CHAIN_EDITS[:4] + [
    (lambda f: None, "truncated"),
])
def test_chain_file_edits_are_refused_on_resume(files, tmp_path, edit, word):
    from brdf.fit import sample

    p = _edit(files, tmp_path, "chains", edit)
    if word == "truncated":
        data = p.read_bytes()
        p.write_bytes(data[: len(data) // 2])
    rng = np.random.default_rng(0)
    wi, wo = _pairs(60, rng)
    data = {"wi": wi, "wo": wo, "wavelengths": WL, "values": np.tile([0.1, 0.16, 0.22], (60, 1)),
            "sigma": np.full((60, 3), 1e-3)}
    with pytest.raises(BRDFError) as exc:
        sample("lambert", data, max_steps=16, n_walkers=8, n_ensembles=2, check_every=8,
               backend=p, run="r", more_steps=2, progress=False)
    assert word in str(exc.value) and "\n" not in str(exc.value)


def test_chain_file_without_saved_run(files, tmp_path):
    p = _edit(files, tmp_path, "chains", lambda f: f["runs/r"].__delitem__("posterior"))
    with pytest.raises(BRDFKeyError, match="saved runs"):
        brdf.io.load(p)
    assert main(["info", str(p)]) == 0


# ------------------------------------------------------------------ decompression bombs
def test_consistent_bomb_is_refused_before_it_is_read(files, tmp_path, monkeypatch):
    """A fit whose 15 000 labels, theta and (P, P) matrices all agree: each gzip matrix is a
    few KiB on disk claiming 1.7 GiB (under a 2 GiB budget), 3.4 GiB together."""
    from brdf.errors import BRDFValueError

    # the default budget is a quarter of this machine's memory: pin it so the sum, not each
    # array, is what exceeds it
    monkeypatch.setenv("BRDF_MEMORY_BUDGET", "2GiB")

    n = 15_000

    def bomb(f):
        g = f["fits/lambert"]
        d = json.loads(g.attrs["json"])
        d["labels"] = [f"a{i}" for i in range(n)]
        g.attrs["json"] = json.dumps(d)
        for k in ("theta", "stderr"):
            _replace(f, f"fits/lambert/{k}", np.zeros(n))
        for k in ("covariance", "correlation"):
            del g[k]
            g.create_dataset(k, shape=(n, n), dtype="f8", chunks=(256, 256),
                             compression="gzip", fillvalue=0.0)

    p = _edit(files, tmp_path, "fit", bomb)
    assert p.stat().st_size < 1 << 20
    # refused by the file walk's sum over the file (a BRDFFormatError) or, where the walk
    # let it through, by the schema check's sum over the arrays it will read (BRDFValueError)
    with pytest.raises((BRDFValueError, BRDFFormatError)) as exc:
        brdf.io.load(p)
    msg = str(exc.value)
    assert "\n" not in msg and "memory" in msg and "BRDF_MEMORY_BUDGET" in msg, msg
