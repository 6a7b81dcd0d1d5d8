"""The measurement Dataset type and its HDF5 format."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from brdf import measure
from brdf.errors import BRDFFileNotFoundError, BRDFFormatError, BRDFValueError
from brdf.geometry import spherical_to_direction
from tests.conftest import random_hemisphere


def _dataset(rng, n=7, wavelengths=(450.0, 550.0, 650.0), positions=True, grid=None):
    wi, wo = random_hemisphere(rng, n), random_hemisphere(rng, n)
    shape = (n,) if wavelengths is None else (n, len(wavelengths))
    values = rng.random(shape)
    sigma = 0.01 * rng.random(shape)
    sigma.flat[0] = np.inf
    flags = np.zeros(shape, np.uint8)
    flags.flat[0] = measure.FLAG_SATURATED
    return measure.Dataset(
        wi, wo, values, sigma, wavelengths=wavelengths,
        positions=rng.random((n, 2)) if positions else None, flags=flags,
        exposure=rng.random(n) + 0.1,
        provenance={"source": {"type": "lambert", "albedo": 0.5}, "seed": 3}, grid=grid)


@pytest.mark.parametrize("wavelengths", [(450.0, 550.0, 650.0), None])
def test_hdf5_round_trip_is_exact(tmp_path, rng, wavelengths):
    ds = _dataset(rng, wavelengths=wavelengths)
    path = ds.save(tmp_path / "sub" / "d.h5")
    back = measure.open(path)
    for name in ("wi", "wo", "values", "sigma", "positions", "flags", "exposure"):
        np.testing.assert_array_equal(getattr(back, name), getattr(ds, name), err_msg=name)
    if wavelengths is None:
        assert back.wavelengths is None and back.values.ndim == 1
    else:
        np.testing.assert_array_equal(back.wavelengths, wavelengths)
    assert back.provenance["source"] == {"type": "lambert", "albedo": 0.5}
    assert back.provenance["seed"] == 3
    assert "toolkit_version" in back.provenance and "created" in back.provenance
    assert back.quantity == "brdf"


def test_large_provenance_round_trips(tmp_path, rng):
    ds = _dataset(rng)
    ds.provenance["plan"] = {"arms": rng.random((5000, 4)).tolist()}  # ~400 kB of JSON
    back = measure.open(ds.save(tmp_path / "big.h5"))
    assert back.provenance["plan"] == ds.provenance["plan"]


def test_file_is_self_describing(tmp_path, rng):
    path = _dataset(rng).save(tmp_path / "d.h5")
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == "brdf-toolkit/measurement"
        assert int(f.attrs["schema_version"]) == measure.dataset.SCHEMA_VERSION
        assert f.attrs["units"] == "sr^-1"
        assert json.loads(f.attrs["provenance"])["source"]["type"] == "lambert"
        assert f["wavelengths"].attrs["units"] == "nm"
        assert f["values"].attrs["dims"] == "sample,wavelength"
        assert f["exposure"].attrs["units"] == "s"


def test_save_is_atomic(tmp_path, rng, monkeypatch):
    path = tmp_path / "d.h5"
    first = _dataset(rng)
    first.save(path)
    before = path.read_bytes()

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(h5py.Group, "create_group", boom)
    ds = _dataset(rng, grid=None)
    ds.grid = {"axes": {"theta_i": np.zeros(1)}, "index": np.zeros((7, 1), np.int64)}
    with pytest.raises(RuntimeError, match="disk full"):
        ds.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["d.h5"]  # no temporary left behind


def test_open_errors(tmp_path):
    with pytest.raises(BRDFFileNotFoundError, match="does not exist"):
        measure.open(tmp_path / "missing.h5")
    text = tmp_path / "t.h5"
    text.write_text("not hdf5")
    with pytest.raises(BRDFFormatError, match="not an HDF5 file"):
        measure.open(text)
    other = tmp_path / "o.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something-else"
    with pytest.raises(BRDFFormatError, match="not a measurement dataset"):
        measure.open(other)
    newer = tmp_path / "n.h5"
    with h5py.File(newer, "w") as f:
        f.attrs["format"] = "brdf-measurement"
        f.attrs["schema_version"] = 99
    with pytest.raises(BRDFFormatError, match="schema_version 99"):
        measure.open(newer)
    broken = tmp_path / "b.h5"
    with h5py.File(broken, "w") as f:
        f.attrs.update(format="brdf-measurement", schema_version=1, quantity="brdf")
        f["wi"] = np.zeros((1, 3))
    with pytest.raises(BRDFFormatError, match="incomplete: missing"):
        measure.open(broken)


def test_bad_construction_names_the_argument(rng):
    wi, wo = random_hemisphere(rng, 3), random_hemisphere(rng, 3)
    with pytest.raises(BRDFValueError, match="values must have shape"):
        measure.Dataset(wi, wo, np.ones(4))
    with pytest.raises(BRDFValueError, match="need wavelengths"):
        measure.Dataset(wi, wo, np.ones((3, 2)))
    with pytest.raises(BRDFValueError, match="to match wavelengths"):
        measure.Dataset(wi, wo, np.ones((3, 2)), wavelengths=[500.0, 600.0, 700.0])
    with pytest.raises(BRDFValueError, match="values must be finite"):
        measure.Dataset(wi, wo, [1.0, np.nan, 1.0])
    with pytest.raises(BRDFValueError, match="sigma must be >= 0"):
        measure.Dataset(wi, wo, np.ones(3), [0.1, -0.1, 0.1])
    with pytest.raises(BRDFValueError, match="wi must hold unit vectors"):
        measure.Dataset(wi * 2, wo, np.ones(3))
    with pytest.raises(BRDFValueError, match="at least one sample"):
        measure.Dataset(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    with pytest.raises(BRDFValueError, match="strictly increasing"):
        measure.Dataset(wi, wo, np.ones((3, 2)), wavelengths=[600.0, 500.0])
    with pytest.raises(BRDFValueError, match="positions must have shape"):
        measure.Dataset(wi, wo, np.ones(3), positions=np.ones((3, 3)))


def test_to_table_places_every_sample_in_its_cell(rng):
    """Independent check: build directions from the axes by hand and compare."""
    ti, to, po = np.array([0.1, 0.5]), np.array([0.2, 0.4, 0.9]), np.array([0.0, 2.0])
    cells = [(a, b, c) for a in range(2) for b in range(3) for c in range(2)]
    rng.shuffle(cells)  # a scattered order
    idx = np.array([(a, 0, b, c) for a, b, c in cells])
    wi = spherical_to_direction(ti[idx[:, 0]], 0.0)
    wo = spherical_to_direction(to[idx[:, 2]], po[idx[:, 3]])
    vals = rng.random((len(cells), 2))
    grid = {"axes": {"theta_i": ti, "phi_i": [0.0], "theta_o": to, "phi_o": po}, "index": idx}
    ds = measure.Dataset(wi, wo, vals, 0.1 * vals, wavelengths=[500.0, 600.0], grid=grid)
    table = ds.to_table()
    assert [a.name for a in table.axes] == ["theta_i", "phi_i", "theta_o", "phi_o", "wavelength"]
    for n, (a, b, c) in enumerate(cells):
        np.testing.assert_array_equal(table.values[a, 0, b, c], vals[n])
    np.testing.assert_array_equal(ds.to_table(sigma=True).values[1, 0, 2, 1],
                                  0.1 * vals[cells.index((1, 2, 1))])
    with pytest.raises(BRDFValueError, match="not filled exactly once"):
        measure.Dataset(wi[1:], wo[1:], vals[1:], wavelengths=[500.0, 600.0],
                        grid={"axes": grid["axes"], "index": idx[1:]}).to_table()
    with pytest.raises(BRDFValueError, match="has no grid"):
        ds.select(np.arange(3)).to_table()


def test_select_keeps_rows(rng):
    ds = _dataset(rng)
    keep = ds.values[:, 0] > np.median(ds.values[:, 0])
    sub = ds.select(keep)
    assert sub.n_samples == int(keep.sum()) > 0
    np.testing.assert_array_equal(sub.positions, ds.positions[keep])
    np.testing.assert_array_equal(ds.select([2, 0]).values, ds.values[[2, 0]])
