"""Measurement 2: store lookup throughput against the machine's random-gather bound.

Random queries (uniform on the hemisphere) of a 90 x 90 x 180 isotropic table
(theta_i, theta_o, phi_d; float32) with 3 and 31 channels, the direction ->
coordinate conversion included, one core.  The bound is measured here, in the
same run: a compiled (numba) loop that reads the 8 corner rows of a random cell
per query, the same bytes a multilinear lookup must read, with no weights and
no coordinate work.  Peers: ``scipy.ndimage.map_coordinates`` (order 1) and
``scipy.interpolate.RegularGridInterpolator`` (linear; also the float64
reference of the values).

Target (issue 10): store >= 50 % of the gather bound (ratio store time / gather
time <= 2).
"""

from __future__ import annotations

import numpy as np

from .._jit import njit
from .._threads import numba_threads
from ._schema import make_entry, series
from ._timing import interleaved

__all__ = ["measure", "make_table", "make_queries", "corner_gather", "SHAPE"]

SHAPE = (90, 90, 180)


def make_table(channels: int, seed: int = 0):
    """A random float32 isotropic table (theta_i, theta_o, phi_d, wavelength)."""
    from ..store import Axis, Table

    rng = np.random.default_rng(seed)
    axes = [Axis("theta_i", np.linspace(0, np.pi / 2, SHAPE[0])),
            Axis("theta_o", np.linspace(0, np.pi / 2, SHAPE[1])),
            Axis("phi_d", np.linspace(0, 2 * np.pi, SHAPE[2], endpoint=False)),
            Axis("wavelength", np.linspace(400, 700, channels))]
    return Table(axes, rng.random(SHAPE + (channels,), dtype=np.float32))


def make_queries(n: int, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(wi, wo) (n, 3) uniform on the upper hemisphere."""
    rng = np.random.default_rng(seed)

    def hemi():
        v = rng.normal(size=(n, 3))
        v[:, 2] = np.abs(v[:, 2])
        return v / np.linalg.norm(v, axis=1, keepdims=True)

    return hemi(), hemi()


@njit(cache=True)
def corner_gather(vals, cells, strides, nch, out):  # pragma: no cover - compiled
    """Sum the 8 corner rows (``nch`` values each) of every cell into ``out``."""
    for q in range(cells.shape[0]):
        base = cells[q]
        for corner in range(8):
            off = base
            for d in range(3):
                if (corner >> d) & 1:
                    off += strides[d]
            for k in range(nch):
                out[q, k] += vals[off + k]
    return out


def _gather_case(table, n: int, seed: int = 2):
    rng = np.random.default_rng(seed)
    vals = np.ascontiguousarray(table.values)
    nch = vals.shape[-1]
    i = rng.integers(0, SHAPE[0] - 1, n)
    j = rng.integers(0, SHAPE[1] - 1, n)
    k = rng.integers(0, SHAPE[2] - 1, n)
    strides = np.array([s // vals.itemsize for s in vals.strides[:3]], dtype=np.int64)
    cells = i * strides[0] + j * strides[1] + k * strides[2]
    flat = vals.reshape(-1)
    corner_gather(flat, cells[:10], strides, nch, np.zeros((10, nch)))
    return lambda: corner_gather(flat, cells, strides, nch, np.zeros((n, nch)))


def _scipy_cases(table, wi, wo, n_map: int):
    from scipy.interpolate import RegularGridInterpolator
    from scipy.ndimage import map_coordinates

    from .. import geometry as geo

    a = table.axes
    ti, to, pd = geo.directions_to_isotropic(wi, wo)
    grid = (a[0].values, a[1].values, np.append(a[2].values, 2 * np.pi))
    padded = np.concatenate([table.values, table.values[:, :, :1]], axis=2).astype(np.float64)
    rgi = RegularGridInterpolator(grid, padded, method="linear")

    def run_rgi():
        t_i, t_o, p_d = geo.directions_to_isotropic(wi, wo)
        return rgi(np.stack([t_i, t_o, p_d], axis=-1))

    def run_map():
        t_i, t_o, p_d = geo.directions_to_isotropic(wi[:n_map], wo[:n_map])
        h = [ax.values[1] - ax.values[0] for ax in a[:3]]
        c = np.stack([np.clip(t_i / h[0], 0, SHAPE[0] - 1), np.clip(t_o / h[1], 0, SHAPE[1] - 1),
                      p_d / h[2]])
        v = table.values
        return np.stack([map_coordinates(v[..., k], c, order=1, mode="grid-wrap")
                         for k in range(v.shape[-1])], axis=-1)

    del ti, to, pd
    return run_map, run_rgi


def measure(quick: bool = False, progress: bool = False) -> dict:
    """Run measurement 2 and return its record (:mod:`brdf.bench._schema`)."""
    n = 100_000 if quick else 1_000_000
    repeat = 3 if quick else 5
    n_map = 20_000 if quick else 200_000  # map_coordinates: one call per channel, slow
    wi, wo = make_queries(n)
    from .. import geometry as geo

    rows, pts = [], {}
    with numba_threads(1):
        for nch in (3, 31):
            table = make_table(nch)
            table.eval(wi[:10], wo[:10])  # compile / load the cached kernels
            run_map, run_rgi = _scipy_cases(table, wi, wo, n_map)
            cases = {"store": lambda t=table: t.eval(wi, wo),
                     "gather bound": _gather_case(table, n), "map_coordinates": run_map,
                     "coordinates only": lambda: geo.directions_to_isotropic(wi, wo)}
            t = interleaved(cases, repeat, warmup=1)
            t["map_coordinates"] = {k: v * n / n_map if k != "repeat" else v
                                    for k, v in t["map_coordinates"].items()}
            t_rgi = interleaved({"rgi": run_rgi}, max(1, repeat - 1), warmup=0)["rgi"]
            ours, ref = np.asarray(table.eval(wi, wo), np.float64), run_rgi()
            diff_map = float(np.max(np.abs(run_map() - ref[:n_map])))
            diff_ours = float(np.max(np.abs(ours - ref)))
            row = {"channels": nch, "queries": n}
            for key, v in [*t.items(), ("RegularGridInterpolator", t_rgi)]:
                row[f"{key}_Mqps"] = n / v["median"] / 1e6
                row[f"{key}_ns_per_query"] = v["median"] / n * 1e9
            row["fraction_of_bound"] = t["gather bound"]["median"] / t["store"]["median"]
            row["ratio_store_over_gather"] = t["store"]["median"] / t["gather bound"]["median"]
            row["max_abs_diff_store_vs_rgi"] = diff_ours
            row["max_abs_diff_map_coordinates_vs_rgi"] = diff_map
            rows.append(row)
            for key, err in (("store", diff_ours), ("map_coordinates", diff_map),
                             ("RegularGridInterpolator", 0.0)):
                pts.setdefault(key, []).append((row[f"{key}_ns_per_query"], err, f"{nch} ch"))
            del table, cases, run_map, run_rgi
    worst = min(rows, key=lambda r: r["fraction_of_bound"])
    ratio = worst["ratio_store_over_gather"]
    frac = worst["fraction_of_bound"]
    notes = [f"{n} queries, median of {repeat} interleaved repeats, one core; the bound reads "
             "the same 8 corner rows per query as a multilinear lookup, random cells, no weights",
             f"map_coordinates timed on the first {n_map} queries and scaled to {n}",
             "RegularGridInterpolator (float64) is the value reference (error 0, not plotted)"]
    if frac < 0.5:
        notes.append(f"target missed at {worst['channels']} channels: {100 * frac:.0f} % of the "
                     f"gather bound (< 50 %); of the store's {worst['store_ns_per_query']:.0f} ns "
                     f"per query, the direction -> (theta_i, theta_o, phi_d) conversion alone "
                     f"(brdf.geometry) takes {worst['coordinates only_ns_per_query']:.0f} ns, the "
                     f"gather {worst['gather bound_ns_per_query']:.0f} ns")
    head = "; ".join(f"{r['channels']} ch: store {r['store_Mqps']:.2f} M/s = "
                     f"{100 * r['fraction_of_bound']:.0f} % of gather {r['gather bound_Mqps']:.2f} "
                     f"M/s (map_coordinates {r['map_coordinates_Mqps']:.2f} M/s)" for r in rows)
    plot = {"title": "90x90x180 isotropic float32 table, random queries",
            "x_label": "ns per query (all channels)", "y_label": "max |value - RGI float64|",
            "series": [series(k, [p[0] for p in v], [p[1] for p in v], [p[2] for p in v])
                       for k, v in pts.items()]}
    return make_entry(
        "store", "store lookup throughput vs the random-gather bound (one core)",
        ratio=ratio, ratio_definition="store eval time / compiled 8-corner random gather time "
        "(worst of 3 and 31 channels); 1/ratio = fraction of the bound",
        peer="numba random gather of the same bytes (bound); scipy map_coordinates, RGI",
        peer_status="present", target=">= 50 % of the gather bound (ratio <= 2)",
        met=frac >= 0.5, headline=head,
        figures={"table": list(SHAPE), "dtype": "float32", "threads": 1, "rows": rows},
        plot=plot, notes=notes)
