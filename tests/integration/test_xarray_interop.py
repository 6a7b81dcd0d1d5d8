"""Files the toolkit writes open in xarray by dimension name (netCDF-4 via h5netcdf).

The reference is xarray's own netCDF reader: it must see the named dimensions with their
coordinates and the same values h5py reads, with no knowledge of the toolkit.
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import models

xr = pytest.importorskip("xarray", reason="xarray (a dependency of the arviz test extra) is absent")
pytest.importorskip("h5netcdf", reason="h5netcdf (a dependency of the arviz test extra) is absent")


def test_store_table_opens_by_name(tmp_path):
    m = models.create("lambert", albedo=[0.2, 0.5])
    axes = {"theta_i": np.linspace(0, 1.4, 5), "theta_o": np.linspace(0, 1.4, 6),
            "phi_d": np.linspace(0, 3.1, 4), "wavelength": [500.0, 600.0]}
    m.tabulate(axes).save(tmp_path / "t.h5")
    with xr.open_dataset(tmp_path / "t.h5", engine="h5netcdf") as ds:
        v = ds["values"]
        assert v.dims == ("theta_i", "theta_o", "phi_d", "wavelength")
        np.testing.assert_array_equal(ds["wavelength"].values, [500.0, 600.0])
        assert ds["theta_i"].attrs["units"] == "rad"
        got = v.isel(theta_i=1, theta_o=4, phi_d=0).sel(wavelength=600.0).item()
    assert got == pytest.approx(0.5 / np.pi, rel=1e-15)


def test_mapping_axes_equal_axis_objects():
    from brdf.store import Axis

    m = models.create("lambert", albedo=0.3)
    coords = {"theta_i": [0.0, 0.5], "theta_o": [0.0, 1.0], "phi_d": [0.0, 1.0]}
    a = m.tabulate(coords)
    b = m.tabulate([Axis(k, v) for k, v in coords.items()])
    assert [x.name for x in a.axes] == list(coords)
    np.testing.assert_array_equal(np.asarray(a.values), np.asarray(b.values))


def test_measurement_dataset_opens_by_name(tmp_path):
    from brdf import measure

    src = models.create("lambert", albedo=[0.1, 0.4, 0.7])
    plan = measure.plans.in_plane([0.2, 0.6], [0.1, 0.5, 0.9])
    ds = measure.simulate(src, plan, measure.Instrument.ideal(wavelengths=[450.0, 550.0, 650.0]),
                          seed=1)
    path = ds.save(tmp_path / "m.h5")
    with xr.open_dataset(path, engine="h5netcdf") as x:
        assert x["values"].dims == ("sample", "wavelength")
        assert x["wi"].dims == ("sample", "xyz")
        np.testing.assert_array_equal(x["wavelength"].values, [450.0, 550.0, 650.0])
        np.testing.assert_array_equal(x["values"].values, ds.values)
    back = measure.open(path)  # the toolkit's reader is not disturbed by the scales
    np.testing.assert_array_equal(back.values, ds.values)
