"""Real measured targets: the RGL white paper (Dupuy & Jakob 2018), near-Lambertian.

../shared/data/README.md gives its albedo as "about 0.83"; a Lambert fit of the
green channel must find it, and a glossy lobe must not make the fit worse.
"""

from __future__ import annotations

import numpy as np

from brdf import io
from brdf.fit import compare, fit
from brdf.io import resample


def test_paper_white_albedo(shared_data):
    mat = io.load(shared_data / "rgl" / "paper_white_rgb.bsdf")
    data = resample.random_samples(mat, 2000, channel="G", seed=0)
    res = fit("lambert", data)
    assert res.converged
    assert abs(res.params["albedo"] - 0.83) < 0.03, res.params
    assert np.isfinite(res.stderr["albedo"]) and res.stderr["albedo"] < 0.01
    c = compare(["lambert", "lambert+ggx"], data, progress=False)
    rows = {r["model"]: r for r in c.rows}
    assert rows["lambert+ggx"]["rmse"] <= rows["lambert"]["rmse"]
