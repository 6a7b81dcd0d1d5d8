"""RGL material database files (``.bsdf``): read and evaluate like Mitsuba 3's ``measured``.

Dupuy & Jakob 2018, "An Adaptive Parameterization for Efficient Material
Acquisition and Rendering" (ACM TOG 37(6)).  A file stores its tables in a
*warped* sample space: for an incident direction ``wi`` the half vector ``m``
of a pair (wi, wo) is mapped to the unit square ``u_m = (sqrt(2 θm / π),
(φm - φi + π) / 2π)``; the inverse of the VNDF sampling map takes ``u_m`` to a
point of the RGB / spectral table, which is bilinearly interpolated (and
interpolated across the tabulated incident angles).  When ``jacobian`` is set
the value is multiplied by ``D(u_m) / (4 σ(u_wi))`` (NDF over projected
area).  The result is ``f_r · cos θo``; :meth:`RGLMaterial.eval` divides by
``cos θo`` and returns ``f_r`` (sr^-1, no cosine, as everywhere in the toolkit).

Negative values
---------------
Stored RGB values can be negative (out-of-gamut colours from the spectral to
RGB conversion).  They are kept: :meth:`eval` and :meth:`to_table` return them
unchanged, exactly as Mitsuba's plugin does.  See ``docs/io.md`` for how
fits and renders treat them.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .._checks import as_float_array, describe
from ..errors import BRDFFormatError, BRDFValueError
from ._marginal2d import Marginal2D
from ._pairs import direction_pairs
from .tensor_file import read_tensor_file

__all__ = ["RGLMaterial", "read_rgl"]

_HALF_PI = 0.5 * np.pi
_COS_FLOOR = 1e-12  # cos θo below this is clamped when dividing f_r·cos θo by cos θo


def _shape_error(path, name, arr, expected) -> BRDFFormatError:
    return BRDFFormatError(
        f"RGL file {path}: field {describe(name)} has shape {arr.shape}, dtype {arr.dtype}; "
        f"expected {expected}"
    )


def _validate(path: Path, f: dict[str, np.ndarray]) -> None:
    """Mitsuba's structural checks, with a message that says which one failed."""
    need = ["theta_i", "phi_i", "ndf", "sigma", "vndf", "luminance", "jacobian"]
    if "rgb" not in f and not ("spectra" in f and "wavelengths" in f):
        raise BRDFFormatError(
            f"RGL file {path}: neither an 'rgb' field nor 'spectra' + 'wavelengths'; "
            f"it holds {describe(sorted(f), 80)}"
        )
    missing = [n for n in need if n not in f]
    if missing:
        raise BRDFFormatError(f"RGL file {path}: missing field(s) {missing}")
    for name in ("theta_i", "phi_i") + (("wavelengths",) if "rgb" not in f else ()):
        if f[name].ndim != 1 or f[name].size < 1:
            raise _shape_error(path, name, f[name], "a non-empty 1-D array")
    n_phi, n_theta = f["phi_i"].size, f["theta_i"].size
    for name in ("ndf", "sigma"):
        if f[name].ndim != 2 or min(f[name].shape) < 2:
            raise _shape_error(path, name, f[name], "2-D with both sides >= 2")
    for name in ("vndf", "luminance"):
        a = f[name]
        if a.ndim != 4 or a.shape[:2] != (n_phi, n_theta) or min(a.shape[2:]) < 2:
            raise _shape_error(path, name, a, f"({n_phi}, {n_theta}, >=2, >=2)")
    key = "rgb" if "rgb" in f else "spectra"
    a = f[key]
    n_l = 3 if key == "rgb" else f["wavelengths"].size
    lum = f["luminance"].shape[2:]
    if a.ndim != 5 or a.shape[:3] != (n_phi, n_theta, n_l) or a.shape[3:] != lum:
        raise _shape_error(path, key, a, f"({n_phi}, {n_theta}, {n_l}, {lum[0]}, {lum[1]})")
    if f["jacobian"].size != 1:
        raise _shape_error(path, "jacobian", f["jacobian"], "one value")
    for name in ("theta_i", "phi_i") + (("wavelengths",) if key == "spectra" else ()):
        v = f[name].astype(np.float64)
        if not np.all(np.isfinite(v)) or np.any(np.diff(v) <= 0):
            raise BRDFFormatError(
                f"RGL file {path}: field {name!r} must be finite and strictly increasing; "
                f"got {v[:8]}"
            )
    for name in ("ndf", "sigma", "vndf", "luminance", key):
        if not np.all(np.isfinite(f[name])):
            raise BRDFFormatError(f"RGL file {path}: field {name!r} holds NaN or Inf")


class RGLMaterial:
    """A measured material from the RGL database, evaluated as Mitsuba 3 does.

    Use :func:`read_rgl` (or :func:`brdf.io.load`) to create one.

    Attributes
    ----------
    path : Path
    description : str
    theta_i, phi_i : ndarray
        Tabulated incident elevations / azimuths (radians).
    isotropic : bool
        One (or two) azimuth slices.
    wavelengths : ndarray or None
        nm for spectral files; None for RGB files (3 channels R, G, B).
    channels : int
        Number of values along the last axis of :meth:`eval`.
    """

    def __init__(self, path: str | os.PathLike, fields: dict[str, np.ndarray]):
        self.path = Path(path)
        _validate(self.path, fields)
        self.fields = fields
        self.description = bytes(fields.get("description", np.zeros(0, np.uint8))).decode(
            "utf-8", errors="replace"
        )
        self.theta_i = fields["theta_i"].astype(np.float64)
        self.phi_i = fields["phi_i"].astype(np.float64)
        self.isotropic = self.phi_i.size <= 2
        self.jacobian = bool(fields["jacobian"].ravel()[0])
        self.reduction = 1
        if not self.isotropic:
            span = self.phi_i[-1] - self.phi_i[0]
            self.reduction = int(np.rint(2.0 * np.pi / span))
        if "rgb" in fields:
            self.wavelengths = None
            table, lam = fields["rgb"], np.arange(3, dtype=np.float64)
        else:
            self.wavelengths = fields["wavelengths"].astype(np.float64)
            table, lam = fields["spectra"], self.wavelengths
        self.channels = table.shape[2]
        params = [self.phi_i, self.theta_i]
        self._ndf = Marginal2D(fields["ndf"], normalize=False, sampling=False)
        self._sigma = Marginal2D(fields["sigma"], normalize=False, sampling=False)
        self._vndf = Marginal2D(fields["vndf"], params)
        self._spectra = Marginal2D(table, params + [lam], normalize=False, sampling=False)
        self._lam = lam

    def __repr__(self) -> str:
        kind = "RGB" if self.wavelengths is None else f"{self.channels} wavelengths"
        iso = "isotropic" if self.isotropic else f"anisotropic (reduction {self.reduction})"
        return f"RGLMaterial({self.description!r}, {kind}, {iso}, {self.theta_i.size} θi)"

    @property
    def has_negative(self) -> bool:
        """Whether the stored colour/spectral table holds negative values."""
        key = "rgb" if self.wavelengths is None else "spectra"
        return bool(np.any(self.fields[key] < 0))

    # ---------------------------------------------------------------- eval
    def _lookup(self, wi: np.ndarray, wo: np.ndarray):
        wi, wo = wi.copy(), wo.copy()
        if self.reduction >= 2:  # fold wi into the tabulated azimuth range
            sy = np.where(wi[:, 1] >= 0, -1.0, 1.0)
            sx = np.where(wi[:, 0] >= 0, -1.0, 1.0) if self.reduction == 4 else sy
            wi[:, 0] *= sx
            wi[:, 1] *= sy
            wo[:, 0] *= sx
            wo[:, 1] *= sy
        m = wi + wo
        m /= np.linalg.norm(m, axis=1, keepdims=True)
        theta_i = np.arctan2(np.hypot(wi[:, 0], wi[:, 1]), wi[:, 2])
        phi_i = np.arctan2(wi[:, 1], wi[:, 0])
        theta_m = np.arctan2(np.hypot(m[:, 0], m[:, 1]), m[:, 2])
        phi_m = np.arctan2(m[:, 1], m[:, 0])
        if self.isotropic:
            phi_m = phi_m - phi_i
        u_m = np.stack([np.sqrt(theta_m / _HALF_PI), (phi_m + np.pi) / (2.0 * np.pi)], axis=1)
        u_m[:, 1] -= np.floor(u_m[:, 1])
        u_wi = np.stack([np.sqrt(theta_i / _HALF_PI), (phi_i + np.pi) / (2.0 * np.pi)], axis=1)
        sample, _ = self._vndf.invert(u_m, (phi_i, theta_i))
        scale = np.ones(wi.shape[0])
        if self.jacobian:
            sigma = self._sigma.eval(u_wi)
            ndf = self._ndf.eval(u_m)
            scale = np.divide(ndf, 4.0 * sigma, out=np.zeros_like(ndf), where=sigma > 0)
        return sample, phi_i, theta_i, scale

    def eval_cos(
        self, wi, wo, wavelength=None
    ) -> np.ndarray:
        """``f_r · cos θo`` exactly as Mitsuba's ``measured`` plugin returns it.

        Same arguments and shapes as :meth:`eval`.
        """
        wi, wo = direction_pairs(wi, wo)
        n = wi.shape[0]
        lam, scalar = self._wavelengths(wavelength)
        above = (wi[:, 2] > 0) & (wo[:, 2] > 0)
        out = np.zeros((n, lam.size))
        if np.any(above):
            sample, phi_i, theta_i, scale = self._lookup(wi[above], wo[above])
            k, nl = sample.shape[0], lam.size
            vals = self._spectra.eval(
                np.repeat(sample, nl, axis=0),
                (np.repeat(phi_i, nl), np.repeat(theta_i, nl), np.tile(lam, k)),
            ).reshape(k, nl)
            out[above] = vals * scale[:, None]
        return out[:, 0] if scalar else out

    @property
    def traits(self):
        """Material flags: RGB (linear sRGB channels R, G, B) or spectral, isotropy."""
        from ..traits import CHANNELS, DEFAULT_SPACE, Traits

        colour = (dict(colour="rgb", channels=CHANNELS, colour_space=DEFAULT_SPACE)
                  if self.wavelengths is None else
                  dict(colour="spectral", wavelengths=tuple(float(v) for v in self._lam)))
        return Traits(**colour, isotropic=self.isotropic, lobes=("diffuse", "glossy"))

    def eval(self, wi, wo, wavelength=None, x=None, y=None) -> np.ndarray:
        """The BRDF ``f_r`` (sr^-1, without the cosine) at direction pairs.

        Parameters
        ----------
        wi, wo : array (N, 3) or (3,)
            Unit directions towards the light and the viewer (local frame, +z normal).
        wavelength : None, float or array (L,)
            RGB files: None gives the channels R, G, B (linear sRGB); an array (L,)
            gives spectra upsampled from them (:mod:`brdf.materials.rgb`).
            Spectral files: None for every stored wavelength, a float for one
            (result (N,)), or an array (L,) (result (N, L)), in nm; values are
            linearly interpolated between the stored wavelengths and held
            constant outside them (Mitsuba's rule).

        Returns
        -------
        ndarray (N, 3), (N, L) or (N,)
            0 where either direction is at or below the horizon. Negative stored
            values are kept.

        Raises
        ------
        BRDFValueError
            Bad directions, or a wavelength given for an RGB file.

        Examples
        --------
        >>> mat = read_rgl("paper_white_rgb.bsdf")  # doctest: +SKIP
        >>> mat.eval([0, 0.6, 0.8], [0.6, 0, 0.8]).shape  # doctest: +SKIP
        (1, 3)
        """
        wi, wo = direction_pairs(wi, wo)
        if self.wavelengths is None and wavelength is not None:
            from ..materials.bands import at_wavelengths

            return at_wavelengths(self.eval(wi, wo), self.traits, wavelength, owner=self)
        value = self.eval_cos(wi, wo, wavelength)
        cos_o = np.maximum(wo[:, 2], _COS_FLOOR)
        if value.ndim == 2:
            cos_o = cos_o[:, None]
        return value / cos_o

    def _wavelengths(self, wavelength) -> tuple[np.ndarray, bool]:
        if wavelength is None:
            return self._lam, False
        if self.wavelengths is None:
            raise BRDFValueError(
                f"wavelength must be None for the RGB file {self.path.name} (its last axis "
                f"holds the channels R, G, B); got {wavelength!r}"
            )
        lam = as_float_array(wavelength, "wavelength")
        if lam.ndim > 1:
            raise BRDFValueError(
                f"wavelength must be a float or a 1-D array; got shape {lam.shape}"
            )
        if np.any(lam <= 0):
            raise BRDFValueError(f"wavelength must be > 0 nm; got {lam.ravel()[:6]}")
        from ..materials.bands import warn_outside_domain

        stored = np.asarray(self._lam, dtype=float)
        warn_outside_domain(self, lam, (float(stored.min()), float(stored.max())),
                            f"RGLMaterial {self.path.name} ({stored.size} stored wavelengths)")
        return lam.ravel(), lam.ndim == 0

    def to_mitsuba(self) -> dict:
        """Mitsuba 3's ``measured`` plugin reading this very file (exact by definition)."""
        return {"type": "measured", "filename": str(self.path.resolve())}

    # ---------------------------------------------------------------- store
    def to_table(self, **kwargs):
        """Resample on a regular grid into a :class:`brdf.store.Table`.

        See :func:`brdf.io.resample.to_table` for the arguments; the resampling
        error is recorded in ``table.provenance["resampling_error"]``.
        """
        from .resample import to_table

        return to_table(self, **kwargs)


def read_rgl(path: str | os.PathLike) -> RGLMaterial:
    """Read an RGL ``.bsdf`` file (RGB or spectral, isotropic or anisotropic).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    RGLMaterial

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError
    """
    return RGLMaterial(path, read_tensor_file(path))
