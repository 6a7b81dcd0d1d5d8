"""Interpolation next to the horizon converges at second order (issue 25 item 2).

A smooth isotropic closed form (the issue's) is tabulated with polar nodes at exactly
π/2 in every layout the store has: full 4D, full 4D with a wavelength axis (5D),
isotropic (θi, θo, φd), half/difference (θh, φh, θd, φd) and its isotropic form (the
MERL layout).  Node values at the horizon are limits and, in the half/difference
layouts, nodes below it hold the reflection of f (``brdf.store.horizon``), so the
multilinear error is O(h²) everywhere, also in the cells next to the horizon:

- at random pairs (uniform in cos θ, so many graze) the 19-node table is within 2 %;
- with the azimuths of the queries on the azimuth nodes (so only the polar axes
  interpolate), halving the polar step divides the max error by ~4, over all pairs and
  over the pairs within one polar step of the horizon (θ in the last cell).
"""

from __future__ import annotations

import numpy as np
import pytest

from brdf import geometry as geo
from brdf.store import Axis, from_function
from brdf.store.axes import coords_to_directions

LAMBDAS = np.array([400.0, 500.0, 600.0, 700.0])
LAYOUTS = ("full", "full_spectral", "isotropic", "half_diff", "half_diff_isotropic")


def smooth(wi, wo, lam=None, x=None, y=None):
    """0.3 + 0.2 exp(2 (wi_x wo_x + wi_y wo_y - 1)) (1 + cos θi cos θo) (x 1 + 0.3 sin(λ/100))."""
    dot = wi[:, 0] * wo[:, 0] + wi[:, 1] * wo[:, 1]
    v = 0.3 + 0.2 * np.exp(2.0 * (dot - 1.0)) * (1.0 + wi[:, 2] * wo[:, 2])
    return v if lam is None else v * (1.0 + 0.3 * np.sin(lam / 100.0))


def _phi(n):
    return np.linspace(0.0, 2 * np.pi, n, endpoint=False)


def axes_of(layout, n_theta, n_phi):
    """Polar axes linspace(0, π/2, n_theta); azimuths n_phi (φi, φh) and 2 n_phi (φo, φd)."""
    th = np.linspace(0.0, np.pi / 2, n_theta)
    a, b = _phi(n_phi), _phi(2 * n_phi)
    if layout in ("full", "full_spectral"):
        axes = [Axis("theta_i", th), Axis("phi_i", a), Axis("theta_o", th), Axis("phi_o", b)]
        return axes + [Axis("wavelength", LAMBDAS)] if layout == "full_spectral" else axes
    if layout == "isotropic":
        return [Axis("theta_i", th), Axis("theta_o", th), Axis("phi_d", b)]
    if layout == "half_diff":
        return [Axis("theta_h", th), Axis("phi_h", a), Axis("theta_d", th), Axis("phi_d", b)]
    return [Axis("theta_h", th), Axis("theta_d", th), Axis("phi_d", b)]


def _max_rel(table, wi, wo, spectral):
    got = table.eval(wi, wo)
    if spectral:
        ref = np.stack([smooth(wi, wo, np.full(len(wi), lam)) for lam in LAMBDAS], axis=-1)
    else:
        ref = smooth(wi, wo)
    return float(np.max(np.abs(got - ref) / ref))


def _random_pairs(rng, n):
    def one():
        return geo.spherical_to_direction(np.arccos(rng.uniform(0, 1, n)), rng.uniform(0, 6.28, n))

    return one(), one()


def _on_azimuth_nodes(layout, rng, n, n_phi):
    """Pairs above the horizon whose azimuth coordinates sit on the nodes of both grids."""
    a, b = _phi(n_phi), _phi(2 * n_phi)
    pick = rng.integers
    if layout.startswith("half_diff"):
        c = {
            "theta_h": rng.uniform(0, np.pi / 2, 4 * n),
            "theta_d": rng.uniform(0, np.pi / 2, 4 * n),
            "phi_h": a[pick(0, a.size, 4 * n)],
            "phi_d": b[pick(0, b.size, 4 * n)],
        }
        wi, wo = coords_to_directions("half_diff", c)
        ok = np.flatnonzero((wi[:, 2] > 1e-9) & (wo[:, 2] > 1e-9))[:n]
        assert ok.size == n
        return wi[ok], wo[ok]
    ti, to = rng.uniform(0, np.pi / 2, n), rng.uniform(0, np.pi / 2, n)
    pi_ = a[pick(0, a.size, n)]
    po = pi_ + b[pick(0, b.size, n)]  # φo on the φo and the φd grids (b contains a)
    return geo.angles_to_directions(ti, pi_, to, po)


@pytest.mark.parametrize("layout", LAYOUTS)
def test_19_node_table_is_within_2_percent_at_random_pairs(layout):
    t = from_function(smooth, axes_of(layout, 19, 36), progress=False)
    rng = np.random.default_rng(19)
    wi, wo = _random_pairs(rng, 3000)
    err = _max_rel(t, wi, wo, layout == "full_spectral")
    # measured: full and 5D 4.6e-3, isotropic 2.0e-3, half/difference 3.6e-3
    assert err < 0.02, err
    h = np.pi / 2 / 18
    near = (wi[:, 2] < np.sin(h)) | (wo[:, 2] < np.sin(h))  # within one polar step
    assert near.sum() > 300
    assert _max_rel(t, wi[near], wo[near], layout == "full_spectral") < 0.02


@pytest.mark.parametrize("layout", LAYOUTS)
def test_error_falls_4x_when_the_polar_step_halves_also_in_the_last_cell(layout):
    n_phi = 6
    rng = np.random.default_rng(7)
    wi, wo = _on_azimuth_nodes(layout, rng, 3000, n_phi)
    spectral = layout == "full_spectral"
    errors, errors_near = [], []
    for n_theta in (19, 37):
        t = from_function(smooth, axes_of(layout, n_theta, n_phi), progress=False)
        h = np.pi / 2 / (n_theta - 1)
        near = (wi[:, 2] < np.sin(h)) | (wo[:, 2] < np.sin(h))  # in the last cell
        assert near.sum() > 100
        errors.append(_max_rel(t, wi, wo, spectral))
        errors_near.append(_max_rel(t, wi[near], wo[near], spectral))
    ratio, ratio_near = errors[0] / errors[1], errors_near[0] / errors_near[1]
    # O(h²): 4; a max over random pairs moves a little between grids (measured 4.0-5.0)
    assert 3.0 < ratio < 6.0, (errors, ratio)
    assert 3.0 < ratio_near < 6.0, (errors_near, ratio_near)
