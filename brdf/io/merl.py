"""MERL BRDF database files (``.binary``; Matusik, Pfister, Brand, McMillan 2003).

Layout: three int32 ``(n_theta_h, n_theta_d, n_phi_d) = (90, 90, 180)``, then
``3 * 90 * 90 * 180`` float64 values, channel-major (all of R, then G, then
B), each channel C-ordered over (theta_h, theta_d, phi_d).  Stored numbers
are multiplied by 1/1500 (R), 1.15/1500 (G), 1.66/1500 (B) to give f_r in
sr^-1.  Negative numbers mark cells that were not measured.

Indexing (the reference ``BRDFRead.cpp``):

- θh: index ``floor(90 sqrt(θh / (π/2)))`` (square-root mapped), so the cell
  ``k`` starts at ``θh = (k/90)^2 π/2``;
- θd: index ``floor(θd / (π/2) · 90)``, cell ``k`` starts at ``k π/180``;
- φd in [0, π): index ``floor(φd / π · 180)``; φd and φd + π are the same
  pair with wi and wo swapped (reciprocity), so φd in [π, 2π) uses φd - π.

All indices are clamped to the table.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .. import geometry as geo
from .._atomic import atomic_path
from .._checks import as_float_array
from .._paths import require_file
from ..errors import BRDFFormatError, BRDFValueError
from ._pairs import direction_pairs, rgb_eval

__all__ = [
    "MERLMaterial", "read_merl", "write_merl", "merl_from_material", "merl_axes_values",
    "merl_indices", "MERL_SHAPE", "MERL_SCALES",
]

MERL_SHAPE = (90, 90, 180)
MERL_SCALES = np.array([1.0 / 1500.0, 1.15 / 1500.0, 1.66 / 1500.0])
_N = MERL_SHAPE[0] * MERL_SHAPE[1] * MERL_SHAPE[2]
_FILE_SIZE = 12 + 3 * _N * 8


def merl_axes_values() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Start of each MERL cell: θh (square-root spaced), θd and φd over [0, 2π)."""
    k = np.arange(MERL_SHAPE[0], dtype=np.float64)
    theta_h = (k / MERL_SHAPE[0]) ** 2 * (np.pi / 2)
    theta_d = np.arange(MERL_SHAPE[1], dtype=np.float64) * (np.pi / 2) / MERL_SHAPE[1]
    phi_d = np.arange(2 * MERL_SHAPE[2], dtype=np.float64) * np.pi / MERL_SHAPE[2]
    return theta_h, theta_d, phi_d


def merl_indices(theta_h, theta_d, phi_d) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MERL cell indices of half/difference angles (radians; φd any real)."""
    nh, nd, nphi = MERL_SHAPE
    th = np.clip(np.asarray(theta_h, dtype=np.float64), 0.0, None)
    ih = np.floor(np.sqrt(th / (np.pi / 2) * nh * nh))
    idd = np.floor(np.asarray(theta_d, dtype=np.float64) / (np.pi / 2) * nd)
    phi = geo.wrap_angle(phi_d)
    phi = np.where(phi > np.pi, phi - np.pi, phi)  # reciprocity
    ip = np.floor(phi / np.pi * nphi)
    return (
        np.clip(ih, 0, nh - 1).astype(np.intp),
        np.clip(idd, 0, nd - 1).astype(np.intp),
        np.clip(ip, 0, nphi - 1).astype(np.intp),
    )


class MERLMaterial:
    """A MERL-format BRDF: the raw stored numbers and their f_r values.

    Parameters
    ----------
    raw : array (3, 90, 90, 180)
        The numbers as stored in the file (before the channel scales).
    path : path, optional
        Where it came from.
    """

    wavelengths = None
    channels = 3

    def __init__(self, raw: np.ndarray, path: str | os.PathLike | None = None):
        raw = np.asarray(raw, dtype=np.float64)
        if raw.shape != (3,) + MERL_SHAPE:
            raise BRDFValueError(f"raw must have shape (3, 90, 90, 180); got {raw.shape}")
        self.raw = raw
        self.path = None if path is None else Path(path)
        self.description = self.path.name if self.path else "MERL BRDF"

    def __repr__(self) -> str:
        return f"MERLMaterial({self.description!r}, {self.unmeasured_fraction:.1%} unmeasured)"

    @property
    def values(self) -> np.ndarray:
        """f_r (sr^-1), shape (90, 90, 180, 3): (θh, θd, φd, channel)."""
        return np.moveaxis(self.raw, 0, -1) * MERL_SCALES

    @property
    def measured(self) -> np.ndarray:
        """True where every channel holds a measurement (non-negative), (90, 90, 180)."""
        return np.all(self.raw >= 0, axis=0)

    @property
    def unmeasured_fraction(self) -> float:
        return float(1.0 - self.measured.mean())

    @property
    def traits(self):
        """Material flags: RGB (linear sRGB), isotropic, diffuse and glossy."""
        from ..traits import CHANNELS, DEFAULT_SPACE, Traits

        return Traits(colour="rgb", channels=CHANNELS, colour_space=DEFAULT_SPACE,
                      isotropic=True, lobes=("diffuse", "glossy"))

    def eval(self, wi, wo, wavelength=None, x=None, y=None) -> np.ndarray:
        """f_r by nearest-cell look-up, as the reference MERL code does.

        Parameters
        ----------
        wi, wo : array (N, 3) or (3,)
            Unit directions (local frame).
        wavelength : None or array (L,)
            None gives R, G, B; an array (L,) spectra upsampled from them
            (:mod:`brdf.materials.rgb`).

        Returns
        -------
        ndarray (N, 3)
            R, G, B; 0 below the horizon.  Unmeasured cells return their stored
            (negative) value scaled, like the reference reader; use
            :meth:`measured_at` to mask them.
        """
        wi, wo = direction_pairs(wi, wo)
        if wavelength is not None:
            from ..materials.bands import at_wavelengths

            return at_wavelengths(self.eval(wi, wo), self.traits, wavelength, owner=self)
        idx = self._indices(wi, wo)
        out = np.moveaxis(self.raw[(slice(None),) + idx], 0, -1) * MERL_SCALES
        out[(wi[:, 2] <= 0) | (wo[:, 2] <= 0)] = 0.0
        return out

    def measured_at(self, wi, wo) -> np.ndarray:
        """True where the cell of each pair was measured."""
        wi, wo = direction_pairs(wi, wo)
        return self.measured[self._indices(wi, wo)]

    @staticmethod
    def _indices(wi, wo):
        th, _, td, pd = geo.directions_to_half_diff(wi, wo)
        return merl_indices(th, td, pd)

    def to_table(self, unmeasured: str = "keep"):
        """The data as store tables on the MERL grid (axes theta_h, theta_d, phi_d).

        φd covers [0, 2π) with 360 samples (the 180 stored ones repeated for
        φd + π, reciprocity), so the axis is periodic.  Coordinates are the
        starts of the MERL cells.

        Parameters
        ----------
        unmeasured : {"keep", "zero"}
            Keep the stored negative markers (exact round trip through
            :func:`write_merl`) or replace them by 0.

        Returns
        -------
        brdf.store.Table
            Axes theta_h, theta_d, phi_d and a channel axis R, G, B (linear sRGB).
        """
        from ..store import Axis, Table

        if unmeasured not in ("keep", "zero"):
            raise BRDFValueError(f"unmeasured must be 'keep' or 'zero'; got {unmeasured!r}")
        th, td, pd = merl_axes_values()
        axes = [Axis("theta_h", th), Axis("theta_d", td), Axis("phi_d", pd)]
        vals = self.raw * MERL_SCALES[:, None, None, None]
        if unmeasured == "zero":
            vals = np.where(self.raw < 0, 0.0, vals)
        vals = np.concatenate([vals, vals], axis=3)  # φd + π (reciprocity)
        prov = {
            "source": f"MERL binary {self.path}" if self.path else "MERL data",
            "format": "merl",
            "channel_scales": MERL_SCALES.tolist(),
            "unmeasured": unmeasured,
            "unmeasured_fraction": self.unmeasured_fraction,
            "grid": "cell starts; theta_h square-root spaced; phi_d + pi repeated",
        }
        band = Axis("channel", units="sRGB", labels=("R", "G", "B"))
        return Table(axes + [band], np.ascontiguousarray(np.moveaxis(vals, 0, -1)), "brdf", prov)

    @classmethod
    def from_values(cls, values) -> MERLMaterial:
        """From f_r values (90, 90, 180, 3) or (90, 90, 360, 3), or an RGB table.

        The stored numbers are chosen so that reading them back (stored x
        scale, in float64) reproduces ``values`` exactly.
        """
        if getattr(values, "channels", ()):  # an RGB store table on the MERL grid
            values = np.asarray(values.values)
        v = as_float_array(values, "values")
        if v.shape == (90, 90, 360, 3):
            v = v[:, :, :180]
        if v.shape != MERL_SHAPE + (3,):
            raise BRDFValueError(
                f"values must have shape (90, 90, 180, 3) or (90, 90, 360, 3); got {v.shape}"
            )
        target = np.moveaxis(v, -1, 0)
        s = MERL_SCALES[:, None, None, None]
        raw = target / s
        # a float64 product is monotone in x: step to the neighbour that scales back exactly
        for _ in range(2):
            got = raw * s
            raw = np.where(got < target, np.nextafter(raw, np.inf), raw)
            raw = np.where(got > target, np.nextafter(raw, -np.inf), raw)
        return cls(raw)


def read_merl(path: str | os.PathLike) -> MERLMaterial:
    """Read a MERL ``.binary`` file.

    Raises
    ------
    BRDFFileNotFoundError
        No such file.
    BRDFFormatError
        Wrong size, or dimensions other than 90 x 90 x 180 (checked before
        anything is allocated), or NaN / infinite values.
    """
    p = require_file(path)
    size = p.stat().st_size
    try:
        fh = open(p, "rb")  # noqa: SIM115 - closed by the with below
    except OSError as exc:
        raise BRDFFormatError(f"MERL file {p} cannot be read ({exc.strerror})") from None
    with fh:
        head = fh.read(12)
        if len(head) < 12:
            raise BRDFFormatError(
                f"MERL file {p}: {size} bytes is too short for the 12-byte header"
            )
        dims = tuple(int(d) for d in np.frombuffer(head, dtype="<i4"))
        if dims != MERL_SHAPE:
            raise BRDFFormatError(
                f"MERL file {p}: dimensions {dims}; expected {MERL_SHAPE} "
                "(theta_h, theta_d, phi_d)"
            )
        if size != _FILE_SIZE:
            raise BRDFFormatError(
                f"MERL file {p}: {size} bytes; a 90 x 90 x 180 RGB file has exactly "
                f"{_FILE_SIZE} bytes (truncated or trailing data)"
            )
        raw = np.fromfile(fh, dtype="<f8", count=3 * _N)
    if raw.size != 3 * _N:
        raise BRDFFormatError(f"MERL file {p}: truncated ({raw.size} of {3 * _N} values)")
    bad = int(np.count_nonzero(~np.isfinite(raw)))
    if bad:
        raise BRDFFormatError(
            f"MERL file {p}: {bad} values are NaN or infinite; expected finite numbers "
            "(negative values mark unmeasured cells)")
    return MERLMaterial(raw.reshape((3,) + MERL_SHAPE).astype(np.float64), p)


def write_merl(path: str | os.PathLike, material) -> None:
    """Write a MERL ``.binary`` file atomically.

    Parameters
    ----------
    path : str or os.PathLike
    material : MERLMaterial, RGB store table or array
        A :class:`MERLMaterial` is written with its raw numbers unchanged (a
        read/write round trip is byte-identical); tables or f_r arrays go
        through :meth:`MERLMaterial.from_values`.
    """
    if not isinstance(material, MERLMaterial):
        material = MERLMaterial.from_values(material)
    raw = material.raw
    if not np.all(np.isfinite(raw)):
        raise BRDFValueError("material holds NaN/Inf values; a MERL file cannot store them")
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(np.asarray(MERL_SHAPE, dtype="<i4").tobytes())
        fh.write(np.ascontiguousarray(raw, dtype="<f8").tobytes())


def _rgb_eval(material, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
    return rgb_eval(material, wi, wo, "MERL")


def merl_from_material(material, *, block: int = 1 << 16, progress: bool | None = None
                       ) -> MERLMaterial:
    """Sample any RGB material (``eval(wi, wo)`` -> (N, 3)) at the MERL cell centres.

    A grey material (``eval`` -> (N,)) is copied to the three channels; any other
    shape raises :class:`~brdf.errors.BRDFValueError`.

    Cells whose centre puts wi or wo below the horizon are marked unmeasured
    (stored -1, as in the MERL files).  Negative values of the material (RGL
    out-of-gamut RGB) are stored as 0: in MERL a negative number means
    "not measured".
    """
    from tqdm.auto import tqdm

    nh, nd, nphi = MERL_SHAPE
    th = ((np.arange(nh) + 0.5) / nh) ** 2 * (np.pi / 2)
    td = (np.arange(nd) + 0.5) * (np.pi / 2) / nd
    pd = (np.arange(nphi) + 0.5) * np.pi / nphi
    total = nh * nd * nphi
    raw = np.empty((3, total))
    show = (total > 16 * block) if progress is None else progress
    for start in tqdm(range(0, total, block), disable=not show, desc="merl", unit="block"):
        flat = np.arange(start, min(start + block, total))
        ih, idd, ip = np.unravel_index(flat, MERL_SHAPE)
        wi, wo = geo.half_diff_to_directions(th[ih], 0.0, td[idd], pd[ip])
        wi /= np.linalg.norm(wi, axis=1, keepdims=True)
        wo /= np.linalg.norm(wo, axis=1, keepdims=True)
        ok = (wi[:, 2] > 0) & (wo[:, 2] > 0)
        vals = np.full((flat.size, 3), -1.0)
        if ok.any():
            vals[ok] = np.maximum(_rgb_eval(material, wi[ok], wo[ok]), 0.0) / MERL_SCALES
        raw[:, flat] = vals.T
    return MERLMaterial(raw.reshape((3,) + MERL_SHAPE))
