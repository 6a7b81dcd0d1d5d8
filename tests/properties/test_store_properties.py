"""Laws of the store: save/open round trip, reductions commute with evaluation."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import brdf.store as bs
from brdf import geometry as geo
from brdf.store import Axis, Table

TWO_PI = 2 * np.pi


@st.composite
def tables(draw, wavelength=None):
    """A random table on one of the four angular sets, with optional x, y, wavelength."""
    set_name = draw(st.sampled_from(sorted(bs.AXIS_SETS)))
    axes = []
    for name in bs.AXIS_SETS[set_name]:
        n = draw(st.integers(1, 5))
        if name.startswith("phi"):
            start = draw(st.floats(0, 0.5))
            axes.append(
                Axis(
                    name,
                    start
                    + np.sort(
                        np.unique(
                            np.round(np.linspace(0, TWO_PI - 0.6, n) + draw(st.floats(0, 0.05)), 9)
                        )
                    ),
                )
            )
        else:
            axes.append(Axis(name, np.linspace(0, draw(st.floats(0.3, np.pi / 2)), n)))
    if draw(st.booleans()):
        axes.append(Axis("x", np.linspace(0, 1, draw(st.integers(1, 3)))))
    if wavelength if wavelength is not None else draw(st.booleans()):
        axes.append(Axis("wavelength", np.linspace(400, 700, draw(st.integers(1, 4)))))
    shape = tuple(len(a) for a in axes)
    seed = draw(st.integers(0, 2**31 - 1))
    dtype = draw(st.sampled_from([np.float32, np.float64]))
    values = np.random.default_rng(seed).random(shape).astype(dtype)
    return Table(axes, values, provenance={"seed": seed})


def _queries(seed, n, table):
    rng = np.random.default_rng(seed)
    wi = geo.spherical_to_direction(rng.uniform(0, 1.5, n), rng.uniform(0, TWO_PI, n))
    wo = geo.spherical_to_direction(rng.uniform(0, 1.5, n), rng.uniform(0, TWO_PI, n))
    kw = {"x": rng.uniform(0, 1, n)} if "x" in table.names else {}
    return wi, wo, kw


@pytest.mark.slow  # 12-50 s under load 7-10 (--durations, 2026-12-17)
@settings(deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow])
@given(tables(), st.integers(0, 1000))
def test_save_open_round_trip(table, seed):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "t.h5"
        table.save(path)
        with bs.open(path) as back:
            assert back.axes == table.axes and back.symmetry == table.symmetry
            assert back.values.dtype == table.values.dtype
            assert back.provenance == table.provenance
            wi, wo, kw = _queries(seed, 50, table)
            # lazy (numpy weights + gather) against in-memory (fused, compiled): the same
            # multilinear form in another order, <= 2 (d + 2^d) ulp of the largest value
            full = table.eval(wi, wo, **kw)
            d, eps = len(table.axes), np.finfo(full.dtype).eps
            np.testing.assert_allclose(
                back.eval(wi, wo, **kw), full, rtol=0,
                atol=2 * (d + 2**d) * eps * float(np.max(np.abs(table.values))))
            np.testing.assert_array_equal(back.load().values, table.values)


@settings(deadline=None, max_examples=40)
@given(tables(wavelength=True), st.integers(0, 1000))
def test_grey_commutes_with_eval(table, seed):
    """Multilinear interpolation is linear: eval of the band mean = mean of the band evals."""
    grey, report = table.reduce("grey")
    wi, wo, kw = _queries(seed, 50, table)
    np.testing.assert_allclose(
        grey.eval(wi, wo, **kw), table.eval(wi, wo, **kw).mean(axis=-1), rtol=1e-6, atol=1e-12
    )
    v = np.asarray(table.values, dtype=np.float64)
    d = grey.values.astype(np.float64)[..., None] - v
    assert report["max_rel_error"] == pytest.approx(
        np.abs(d).max() / np.abs(v).max(), rel=1e-6, abs=1e-12
    )
    assert report["rms_rel_error"] == pytest.approx(
        np.sqrt((d * d).sum() / (v * v).sum()), rel=1e-6, abs=1e-12
    )


@settings(deadline=None, max_examples=40)
@given(st.integers(2, 6), st.integers(1, 5), st.integers(0, 1000))
def test_bilateral_eval_is_the_mirror_average(n_theta, half, seed):
    """On a φd grid symmetric about π, the folded table = (f(φd) + f(-φd)) / 2 everywhere."""
    rng = np.random.default_rng(seed)
    n_phi = 2 * half + 2
    axes = [
        Axis("theta_i", np.linspace(0, 1.5, n_theta)),
        Axis("theta_o", np.linspace(0, 1.5, 3)),
        Axis("phi_d", np.linspace(0, TWO_PI, n_phi, endpoint=False)),
    ]
    t = Table(axes, rng.random((n_theta, 3, n_phi)))
    folded, _ = t.reduce("bilateral")
    ti, to, pd = rng.uniform(0, 1.5, 40), rng.uniform(0, 1.5, 40), rng.uniform(0, TWO_PI, 40)
    wi, wo = geo.isotropic_to_directions(ti, to, pd)
    wi2, wo2 = geo.isotropic_to_directions(ti, to, TWO_PI - pd)
    np.testing.assert_allclose(
        folded.eval(wi, wo), 0.5 * (t.eval(wi, wo) + t.eval(wi2, wo2)), atol=1e-12
    )


@settings(deadline=None, max_examples=40)
@given(
    st.sampled_from(["full", "isotropic"]),
    st.integers(1, 5),
    st.integers(1, 4),
    st.integers(0, 1000),
)
def test_reciprocal_table_answers_swapped_queries_alike(set_name, n_theta, half, seed):
    """On grids invariant under the swap, the symmetrised table gives f(wi, wo) = f(wo, wi)."""
    rng = np.random.default_rng(seed)
    th = np.linspace(0, 1.5, n_theta)
    ph = np.linspace(0, TWO_PI, 2 * half, endpoint=False)
    names = bs.AXIS_SETS[set_name]
    axes = [Axis(n, ph if n.startswith("phi") else th) for n in names]
    t = Table(axes, rng.random(tuple(len(a) for a in axes)))
    rec, report = t.reduce("reciprocal")
    wi = geo.spherical_to_direction(rng.uniform(0, 1.5, 60), rng.uniform(0, TWO_PI, 60))
    wo = geo.spherical_to_direction(rng.uniform(0, 1.5, 60), rng.uniform(0, TWO_PI, 60))
    np.testing.assert_allclose(rec.eval(wi, wo), rec.eval(wo, wi), atol=1e-12)
    again, report2 = rec.auto_reduce(0.0)
    assert "reciprocal" not in report2["kinds"] and report["max_rel_error"] >= 0
