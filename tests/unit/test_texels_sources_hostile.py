"""Per-texel tasks reopen their measurement file through the safe HDF5 layer (issue 26).

The client scans the positions once; each task reopens the file to read its rows.  A
file edited (or replaced) between the two must give one line, not an h5py traceback.
"""

from __future__ import annotations

import h5py
import numpy as np
import pytest

from brdf.errors import BRDFFormatError
from brdf.fit.texels.sources import open_texels

from .test_texels_helpers import sv_file


@pytest.fixture
def spots(tmp_path):
    return sv_file(tmp_path / "sv.h5")


def _edit(path, name, data):
    with h5py.File(path, "r+") as f:
        del f[name]
        if data is not None:
            f.create_dataset(name, data=data)


def test_a_task_reads_the_same_rows_as_the_file_holds(spots):
    src = open_texels(spots)
    spec = src.spec(0, src.n_texels)
    got = dict(spec.load())
    with h5py.File(spots, "r") as f:
        values = f["values"][()]
    k, d = next(iter(got.items()))
    rows = spec.rows[k]
    a, b = rows if isinstance(rows, tuple) else (rows.min(), rows.max() + 1)
    np.testing.assert_array_equal(d["values"], values[a:b])  # the same bytes, no arithmetic


@pytest.mark.parametrize("edit", ["truncated", "missing", "scalar"])
def test_a_file_edited_after_the_scan_gives_one_line(spots, edit):
    src = open_texels(spots)
    spec = src.spec(0, src.n_texels)
    with h5py.File(spots, "r") as f:
        n = f["values"].shape[0]
    data = {"truncated": np.zeros(n // 2), "missing": None, "scalar": np.float64(1.0)}[edit]
    _edit(spots, "values", data)
    for load in (spec.load, spec.load_rows):
        with pytest.raises(BRDFFormatError, match=r"sv\.h5.*'values'") as err:
            load()
        assert "\n" not in str(err.value)


def test_a_file_replaced_by_another_kind_is_refused(spots):
    src = open_texels(spots)
    spec = src.spec(0, src.n_texels)
    with h5py.File(spots, "r+") as f:
        f.attrs["format"] = "brdf-fit"
    with pytest.raises(BRDFFormatError, match="not a measurement dataset"):
        spec.load_rows()


def test_positions_of_the_wrong_shape_give_one_line(spots):
    with h5py.File(spots, "r") as f:
        n = f["positions"].shape[0]
    _edit(spots, "positions", np.zeros(n))
    with pytest.raises(BRDFFormatError, match=r"positions has shape \(\d+,\); expected \(n, 2\)"):
        open_texels(spots)
