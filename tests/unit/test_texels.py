"""Per-texel fitting (brdf.fit.texels): known parameter maps are recovered from every input
kind; bad input gives one clear error."""

from __future__ import annotations

import sys

import h5py
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from brdf.errors import (
    BRDFError,
    BRDFFileNotFoundError,
    BRDFFormatError,
    BRDFKeyError,
    BRDFTypeError,
    BRDFValueError,
)
from brdf.fit.texels import MissingDependencyError, fit_texels
from brdf.fit.texels import maps as maps_mod
from brdf.fit.texels.maps import NO_DATA, load_maps

from .test_texels_helpers import NX, NY, XS, YS, sv_dataset, sv_file, sv_table, truth_maps

RUN = {"scheduler": "synchronous", "progress": False}


def _rel_err(maps, truth):
    return {k: float(np.max(np.abs(maps.param(k) - v.T) / v.T)) for k, v in truth.items()}


@pytest.fixture(scope="module")
def exact_file(tmp_path_factory):
    return sv_file(tmp_path_factory.mktemp("tx") / "sv.h5")


def test_noise_free_file_recovers_maps(exact_file, tmp_path):
    out = tmp_path / "maps.h5"
    run = fit_texels("blinn_phong", exact_file, out, block=4, **RUN)
    m = load_maps(out)
    assert m.complete and run.texels_fitted == NX * NY == run.texels_converged
    assert m.x.tolist() == XS.tolist() and m.y.tolist() == YS.tolist()
    assert m.labels == ["kd", "ks", "exponent"]
    assert max(_rel_err(m, truth_maps()).values()) < 1e-6
    assert np.all(m.rmse < 1e-9) and np.all(m.status >= 1) and np.all(m.rank == 3)
    assert np.all(m.stderr < 1e-6)
    assert m.summary()["fitted"] == NX * NY and run.blocks_run == 2


def test_noisy_spectral_dataset_within_stderr(tmp_path):
    """Default detector noise, two bands: kd, ks per band; errors consistent with stderr."""
    truth = truth_maps(3)
    ds = sv_dataset(wavelengths=[500.0, 600.0], noise=None, seed=4, maps=truth)
    out = tmp_path / "maps.h5"
    fit_texels("blinn_phong", ds, out, block=5, **RUN)
    m = load_maps(out)
    assert m.labels == ["kd[500nm]", "kd[600nm]", "ks[500nm]", "ks[600nm]", "exponent"]
    z = []
    for p, lab in enumerate(m.labels):
        t = truth[lab.split("[")[0]].T
        assert np.max(np.abs(m.param(lab) - t) / t) < 0.05  # the noise is small
        z.append((m.param(lab) - t) / m.stderr[..., p])
    z = np.concatenate([a.ravel() for a in z])
    assert np.max(np.abs(z)) < 5 and 0.3 < np.std(z) < 2.0  # wls with absolute sigma


def test_in_memory_dataset_scattered_rows_and_missing_texel(exact_file, tmp_path):
    """Shuffled rows (non-contiguous texels) give the same maps; a texel without samples is
    NO_DATA."""
    from brdf import measure

    ds = measure.open(exact_file)
    gone = np.all(ds.positions == [XS[1], YS[0]], axis=1)
    keep = np.flatnonzero(~gone)
    perm = np.random.default_rng(0).permutation(keep)
    d = {"wi": ds.wi[perm], "wo": ds.wo[perm], "values": ds.values[perm],
         "positions": ds.positions[perm]}
    out = tmp_path / "m.h5"
    fit_texels("blinn_phong", d, out, block=2, **RUN)
    m = load_maps(out)
    assert m.status[1, 0] == NO_DATA and not m.has_data[1, 0]
    assert np.all(np.isnan(m.params[1, 0]))
    with pytest.raises(BRDFValueError, match="has no fit"):
        m.model_at(1, 0)
    ok = m.has_data.astype(bool)
    for k, v in truth_maps().items():
        assert np.max(np.abs(m.param(k)[ok] - v.T[ok]) / v.T[ok]) < 1e-6
    assert m.summary()["texels_with_data"] == NX * NY - 1
    path = tmp_path / "shuffled.h5"  # the same rows in a file: each task reads them lazily
    measure.Dataset(d["wi"], d["wo"], d["values"], positions=d["positions"]).save(path)
    fit_texels("blinn_phong", path, tmp_path / "f.h5", block=2, **RUN)
    for name in ("params", "status", "rank"):
        np.testing.assert_array_equal(load_maps(tmp_path / "f.h5").arrays[name], m.arrays[name])


@pytest.mark.parametrize("on_disk", [False, True])
def test_store_table_with_xy_axes(on_disk, tmp_path):
    table = sv_table()
    data = table
    if on_disk:
        data = tmp_path / "t.h5"
        table.save(data)
    out = tmp_path / "m.h5"
    fit_texels("blinn_phong", data, out, block=4, **RUN)
    m = load_maps(out)
    assert max(_rel_err(m, truth_maps()).values()) < 1e-6


def test_threads_scheduler_matches_synchronous(exact_file, tmp_path):
    a, b = tmp_path / "a.h5", tmp_path / "b.h5"
    fit_texels("blinn_phong", exact_file, a, block=2, **RUN)
    fit_texels("blinn_phong", exact_file, b, block=2, scheduler="threads", workers=2,
               progress=False)
    ma, mb = load_maps(a), load_maps(b)
    np.testing.assert_array_equal(ma.params, mb.params)
    np.testing.assert_array_equal(ma.status, mb.status)


def test_failed_texel_is_recorded_and_the_rest_fitted(exact_file, tmp_path):
    from brdf import measure

    ds = measure.open(exact_file)
    values = ds.values.copy()
    bad = np.all(ds.positions == [XS[2], YS[1]], axis=1)
    values[np.flatnonzero(bad)[0]] = np.nan
    d = {"wi": ds.wi, "wo": ds.wo, "values": values, "positions": ds.positions}
    out = tmp_path / "m.h5"
    run = fit_texels("blinn_phong", d, out, block=2, **RUN)
    m = load_maps(out)
    assert run.texels_failed == 1 and m.status[2, 1] == maps_mod.FAILED
    (errs,) = m.meta["errors"].values()
    assert errs[0][:2] == [2, 1] and "NaN" in errs[0][2]
    assert m.summary()["fitted"] == NX * NY - 1


@settings(deadline=None, max_examples=60)
@given(st.integers(1, 7), st.integers(1, 7), st.data())
def test_flat_pieces_tile_the_range(nx, ny, data):
    lo = data.draw(st.integers(0, nx * ny - 1))
    hi = data.draw(st.integers(lo + 1, nx * ny))
    cells = []
    for k0, k1, ix0, ix1, iy0, iy1 in maps_mod.flat_pieces(lo, hi, ny):
        got = [ix * ny + iy for ix in range(ix0, ix1) for iy in range(iy0, iy1)]
        assert got == list(range(lo + k0, lo + k1))
        cells += got
    assert cells == list(range(lo, hi))


# ----------------------------------------------------------------- bad input
def test_no_positions(tmp_path):
    from brdf import measure

    ds = sv_dataset()
    flat = measure.Dataset(ds.wi, ds.wo, ds.values)
    with pytest.raises(BRDFValueError, match="no positions"):
        fit_texels("lambert", flat, tmp_path / "m.h5", **RUN)
    flat.save(tmp_path / "flat.h5")
    with pytest.raises(BRDFValueError, match="no positions"):
        fit_texels("lambert", tmp_path / "flat.h5", tmp_path / "m.h5", **RUN)
    assert not (tmp_path / "m.h5").exists()


def test_table_without_xy_and_other_types(tmp_path):
    from brdf import store

    t = sv_table()
    flat = store.Table(t.axes[:3], np.asarray(t.values)[..., 0, 0])
    with pytest.raises(BRDFValueError, match="x and y axes"):
        fit_texels("lambert", flat, tmp_path / "m.h5", **RUN)
    with pytest.raises(BRDFTypeError, match="data must be"):
        fit_texels("lambert", 3.0, tmp_path / "m.h5", **RUN)
    with pytest.raises(BRDFFileNotFoundError):
        fit_texels("lambert", tmp_path / "nope.h5", tmp_path / "m.h5", **RUN)
    (tmp_path / "junk.h5").write_text("not hdf5")
    with pytest.raises(BRDFFormatError):
        fit_texels("lambert", tmp_path / "junk.h5", tmp_path / "m.h5", **RUN)


def test_unknown_model(exact_file, tmp_path):
    with pytest.raises(BRDFKeyError, match="unknown model 'nope'"):
        fit_texels("nope", exact_file, tmp_path / "m.h5", **RUN)


@pytest.mark.parametrize("block", [0, -3, 1.5, True, "8"])
def test_bad_block(block, exact_file, tmp_path):
    with pytest.raises(BRDFValueError, match="block must be a positive"):
        fit_texels("lambert", exact_file, tmp_path / "m.h5", block=block, **RUN)


def test_unreachable_scheduler_fails_fast(exact_file, tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    attempts = []

    class CountedClient(distributed.Client):
        def __init__(self, *args, **kwargs):
            attempts.append(kwargs.get("timeout"))
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(distributed, "Client", CountedClient)
    with pytest.raises(BRDFValueError, match="no dask scheduler answered within 1 s"):
        fit_texels("lambert", exact_file, tmp_path / "m.h5", scheduler="tcp://127.0.0.1:9",
                   timeout=1.0, progress=False)
    assert attempts == [1.0]  # one connection attempt, bounded by the caller's timeout
    assert not (tmp_path / "m.h5").exists()  # nothing written before the cluster answered


def test_bad_scheduler_name(exact_file, tmp_path):
    with pytest.raises(BRDFValueError, match="scheduler must be one of"):
        fit_texels("lambert", exact_file, tmp_path / "m.h5", scheduler="thread")
    with pytest.raises(BRDFTypeError, match="scheduler must be"):
        fit_texels("lambert", exact_file, tmp_path / "m.h5", scheduler=4)


def test_output_of_another_run_or_not_maps(exact_file, tmp_path):
    out = tmp_path / "m.h5"
    fit_texels("blinn_phong", exact_file, out, **RUN)
    with pytest.raises(BRDFValueError, match="another run .*model"):
        fit_texels("phong", exact_file, out, **RUN)
    with pytest.raises(BRDFValueError, match="exists"):
        fit_texels("blinn_phong", exact_file, out, resume=False, **RUN)
    fit_texels("phong", exact_file, out, overwrite=True, **RUN)
    assert load_maps(out).model["type"] == "phong"
    with pytest.raises(BRDFFormatError, match="not a texel-maps file"):
        fit_texels("phong", exact_file, exact_file, **RUN)


def test_missing_dask_names_the_extra(exact_file, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "dask", None)
    with pytest.raises(MissingDependencyError, match=r"dask\[array,distributed\]") as ei:
        fit_texels("lambert", exact_file, tmp_path / "m.h5", **RUN)
    assert isinstance(ei.value, BRDFError) and isinstance(ei.value, ImportError)


def test_maps_file_missing():
    with pytest.raises(BRDFFileNotFoundError):
        load_maps("/nonexistent/maps.h5")


def test_file_layout_is_self_describing(exact_file, tmp_path):
    out = tmp_path / "m.h5"
    fit_texels("blinn_phong", exact_file, out, block=4, **RUN)
    with h5py.File(out, "r") as f:
        assert f.attrs["format"] == "brdf-toolkit/texel-maps" and f["params"].shape == (NX, NY, 3)
        assert f["params"].attrs["dims"] == "x,y,parameter"
        assert [s.decode() for s in f["parameter"][()]] == ["kd", "ks", "exponent"]
        assert f["done"][()].tolist() == [1, 1] and f["params"].chunks is None


def test_model_at_matches_the_true_model(tmp_path):
    """The fitted model of a texel evaluates like brdf.models with the true parameters."""
    from brdf import models

    truth = truth_maps(2)
    ds = sv_dataset(wavelengths=[450.0, 650.0], maps=truth)
    out = tmp_path / "m.h5"
    fit_texels("blinn_phong", ds, out, block=6, **RUN)
    m = load_maps(out)
    rng = np.random.default_rng(1)
    wi, wo = rng.normal(size=(2, 50, 3))
    wi[:, 2], wo[:, 2] = np.abs(wi[:, 2]) + 0.1, np.abs(wo[:, 2]) + 0.1
    wi /= np.linalg.norm(wi, axis=1, keepdims=True)
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    wl = np.array([450.0, 650.0])
    for ix, iy in ((0, 0), (2, 1)):
        true = models.create("blinn_phong", **{k: float(v[iy, ix]) for k, v in truth.items()})
        np.testing.assert_allclose(m.model_at(ix, iy).eval(wi, wo, wl), true.eval(wi, wo, wl),
                                   rtol=1e-6)
    assert m.values_at(1, 1)["kd"].shape == (2,)


def test_lazy_table_object_and_nan_positions(tmp_path):
    from brdf import store

    path = tmp_path / "t.h5"
    sv_table().save(path)
    with store.open(path) as lazy:
        assert lazy.is_lazy
        fit_texels("blinn_phong", lazy, tmp_path / "m.h5", block=5, **RUN)
    assert max(_rel_err(load_maps(tmp_path / "m.h5"), truth_maps()).values()) < 1e-6
    ds = sv_dataset()
    pos = ds.positions.copy()
    pos[3, 0] = np.nan
    d = {"wi": ds.wi, "wo": ds.wo, "values": ds.values, "positions": pos}
    with pytest.raises(BRDFValueError, match="positions hold NaN"):
        fit_texels("blinn_phong", d, tmp_path / "n.h5", **RUN)


@pytest.mark.parametrize(
    "module", ["brdf.fit.texels.fit", "brdf.fit.texels.maps", "brdf.fit.texels.mcmc"]
)
def test_docstring_examples(module):
    import doctest
    import importlib

    res = doctest.testmod(importlib.import_module(module), optionflags=doctest.ELLIPSIS)
    assert res.attempted > 0 and res.failed == 0


def test_missing_distributed_for_a_cluster(exact_file, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(MissingDependencyError, match="dask.distributed"):
        fit_texels("lambert", exact_file, tmp_path / "m.h5", scheduler="tcp://127.0.0.1:9",
                   progress=False)


def test_progress_bar_shows_and_can_be_silenced(exact_file, tmp_path, capsys):
    fit_texels("blinn_phong", exact_file, tmp_path / "a.h5", scheduler="synchronous")
    assert "fit texels" in capsys.readouterr().err
    fit_texels("blinn_phong", exact_file, tmp_path / "b.h5", **RUN)
    assert capsys.readouterr().err == ""
