"""RGB values as colour: upsampling linear RGB f_r to spectra, and RGB materials.

RGB data (RGL ``*_rgb.bsdf``, MERL ``.binary``, RGB store tables, fits to them) are values
per channel of a linear RGB space, not three grey materials.  To shade them under a
spectral light they are upsampled with **Mallett & Yuksel 2019** (colour-science's
``colour.recovery`` basis ``MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019``): three basis spectra
b_R, b_G, b_B with b_R + b_G + b_B = 1 and sRGB colour (under D65) equal to the primaries,
so

    f_r(λ) = R b_R(λ) + G b_G(λ) + B b_B(λ).

The published basis reproduces its primaries under D65 to ~1.3e-3 with colour-science's
CIE 1931 2° observer at 1 nm; a 3 x 3 correction (within 1.3e-3 of the identity, computed
once from colour-science) makes that exact, so the round trip below is limited only by
the band sampling.
**Band grids.**  The renderer samples f_r at its bands and integrates them with
``spectra.xyz_weights`` (the band values interpolated onto 1 nm); a basis exact at 1 nm
is then off by the band sampling (3.4 % on R of ``rgb(0.115, 0.507, 0.411)`` at 10 nm).
So where :func:`basis` is asked for a band grid (strictly increasing, >= 5 bands, from
<= 420 nm to >= 680 nm, steps <= 50 nm) the 3 x 3 correction is solved on that grid
instead: ``C_grid`` with ``sRGB(basis(grid) @ W_D65(grid)) = I``, where ``W_D65(grid)``
are the very weights the renderer uses (spectra, CIE 1931 2°, white Y = 1).  An RGB
material then renders under D65 to its own RGB values to rounding (1e-6 tested at 5, 10
and 20 nm grids) whatever the grid.  At wavelengths that are not such a grid (single
wavelengths, a few plot bands) the 1 nm correction applies; the two differ by < 1e-2.
Under other lights no RGB-to-spectrum map can be exact for every colour: the render
shows the metamerism of the Mallett-Yuksel spectra, and the band sampling error of the
light's weights (as for any spectral material).

The map is *linear*: it applies to f_r values of any magnitude (a glossy peak of 1e3
sr^-1), to negative, out-of-gamut values (the RGL files hold some), and it commutes with
every linear step of the renderer (sums of lobes, lights, interpolation).  Under D65 the
upsampled material renders to its own RGB values (to ~2e-4 relative at 1 nm, measured in
tests/unit/test_materials_rgb.py); under other lights it shows the metamerism this choice
of spectra implies.  Other RGB spaces are converted to linear sRGB first (a 3 x 3 matrix,
colour-science's ``RGB_to_RGB`` without chromatic adaptation: both are D65 spaces, or
Bradford adaptation where the whites differ).

References
----------
Mallett, I., Yuksel, C. (2019). Spectral Primary Decomposition for Rendering with sRGB
Reflectance. Eurographics Symposium on Rendering. doi:10.2312/sr.20191216
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .._checks import as_float_array, did_you_mean
from ..errors import BRDFValueError
from ..traits import CHANNEL_WAVELENGTHS, CHANNELS, DEFAULT_SPACE

__all__ = ["CHANNELS", "DEFAULT_SPACE", "UPSAMPLING", "CHANNEL_WAVELENGTHS", "basis",
           "rgb_to_spectral", "check_space", "to_srgb_matrix"]

UPSAMPLING = "Mallett 2019"


def check_space(colour_space: str) -> str:
    """A known ``colour.RGB_COLOURSPACES`` name, or one clear error."""
    import colour

    if not isinstance(colour_space, str) or colour_space not in colour.RGB_COLOURSPACES:
        hint = did_you_mean(colour_space, colour.RGB_COLOURSPACES)
        raise BRDFValueError(
            f"colour_space must be an RGB colour space known to colour-science (e.g. 'sRGB'); "
            f"got {colour_space!r}" + (f"; {hint}" if hint else "")
        )
    return colour_space


@lru_cache(maxsize=1)
def _d65_correction() -> np.ndarray:
    """3 x 3 ``C`` with ``sRGB_D65(basis.T @ C) = I``: the published basis spectra, whose
    sRGB under D65 is the identity to ~1.3e-3 with colour-science's CIE 1931 2° at 1 nm,
    combined so that it is the identity to rounding (a linear correction: every
    property above holds)."""
    import colour

    msds = colour.recovery.MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019
    shape = colour.SpectralShape(380, 780, 1)
    cmfs = colour.MSDS_CMFS["CIE 1931 2 Degree Standard Observer"].copy().align(shape)
    ill = colour.SDS_ILLUMINANTS["D65"].copy().align(shape)
    wl = np.arange(380.0, 781.0)
    grid, vals = np.asarray(msds.wavelengths, float), np.asarray(msds.values, float)
    white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    m = np.empty((3, 3))
    for k in range(3):
        sd = colour.SpectralDistribution(dict(zip(wl, np.interp(wl, grid, vals[:, k]),
                                                  strict=True)))
        xyz = colour.sd_to_XYZ(sd, cmfs, ill, method="Integration") / 100.0
        m[:, k] = colour.XYZ_to_RGB(xyz, "sRGB", illuminant=white,
                                    chromatic_adaptation_transform=None,
                                    apply_cctf_encoding=False)
    return np.linalg.inv(m).T  # B = C @ b has sRGB(B_k) = (m @ C.T)[:, k] = e_k


@lru_cache(maxsize=8)
def to_srgb_matrix(colour_space: str) -> np.ndarray:
    """3 x 3 matrix from linear ``colour_space`` RGB to linear sRGB."""
    import colour

    if colour_space == "sRGB":
        return np.eye(3)
    src = colour.RGB_COLOURSPACES[colour_space]
    dst = colour.RGB_COLOURSPACES["sRGB"]
    return np.asarray(colour.matrix_RGB_to_RGB(src, dst), dtype=float)


def basis(wavelengths, colour_space: str = DEFAULT_SPACE) -> np.ndarray:
    """(3, L) spectra whose combination ``rgb @ basis`` is the upsampled spectrum.

    Parameters
    ----------
    wavelengths : array_like, shape (L,)
        nm.  Outside the basis' 380-780 nm the end values are kept (there the CIE
        observers see nothing).
    colour_space : str
        The linear RGB space of the values to upsample.

    Examples
    --------
    >>> b = basis([450.0, 550.0, 650.0])
    >>> b.shape, bool(np.allclose(b.sum(axis=0), 1.0, atol=2e-3))  # 1 before the D65 fix
    ((3, 3), True)
    """
    import colour

    check_space(colour_space)
    wl = as_float_array(wavelengths, "wavelength").reshape(-1)
    msds = colour.recovery.MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019
    grid = np.asarray(msds.wavelengths, dtype=float)
    vals = np.asarray(msds.values, dtype=float)  # (K, 3)
    b = np.stack([np.interp(wl, grid, vals[:, k]) for k in range(3)])  # (3, L) sRGB basis
    b = _d65_correction() @ b
    if _is_band_grid(wl):
        b = _grid_correction(tuple(wl.tolist())) @ b
    return to_srgb_matrix(colour_space).T @ b


#: what counts as a render's band grid (see the module docstring, "Band grids")
_GRID_MIN_BANDS = 5
_GRID_COVER = (420.0, 680.0)  # nm: the grid starts at or below, ends at or above
_GRID_MAX_STEP = 50.0  # nm


def _is_band_grid(wl: np.ndarray) -> bool:
    """True for a strictly increasing grid covering the visible at <= 50 nm steps."""
    if wl.size < _GRID_MIN_BANDS or not (wl[0] <= _GRID_COVER[0] and wl[-1] >= _GRID_COVER[1]):
        return False
    step = np.diff(wl)
    return bool(np.all(step > 0) and np.all(step <= _GRID_MAX_STEP))


@lru_cache(maxsize=32)
def _grid_correction(grid: tuple) -> np.ndarray:
    """3 x 3 ``C`` with ``sRGB(C @ b(grid) @ W) = I`` for the 1 nm-corrected basis ``b``
    sampled on ``grid`` and the renderer's D65 weights ``W = spectra.xyz_weights(D65,
    grid)`` (CIE 1931 2°, white Y = 1), converted without adaptation as the renderer's
    default (``white_balance=None``) does."""
    import colour

    import spectra

    wl = np.asarray(grid, dtype=float)
    msds = colour.recovery.MSDS_BASIS_FUNCTIONS_sRGB_MALLETT2019
    src, vals = np.asarray(msds.wavelengths, float), np.asarray(msds.values, float)
    b = _d65_correction() @ np.stack([np.interp(wl, src, vals[:, k]) for k in range(3)])
    w = np.asarray(spectra.xyz_weights("D65", wl, observer="CIE 1931 2"), dtype=float)
    xyz = b @ w  # (3 basis spectra, XYZ)
    m = np.asarray(spectra.xyz_to_rgb(xyz, space="linear Rec.709", adaptation=None,
                                      encode=False), dtype=float).T  # column k: basis k
    cond = np.linalg.cond(m)
    if not np.isfinite(cond) or cond > 1e3:  # a covering grid is within 1e-2 of I
        return np.eye(3)
    return np.linalg.inv(m).T


def rgb_to_spectral(rgb, wavelengths, colour_space: str = DEFAULT_SPACE) -> np.ndarray:
    """Upsample linear RGB values (..., 3) to spectra (..., L) (Mallett & Yuksel 2019).

    Examples
    --------
    >>> s = rgb_to_spectral([[0.5, 0.5, 0.5]], [400.0, 500.0, 600.0, 700.0])
    >>> bool(np.allclose(s, 0.5, atol=1e-3))
    True
    """
    rgb = as_float_array(rgb, "rgb", finite=False)
    if rgb.shape[-1:] != (3,):
        raise BRDFValueError(f"rgb must have 3 channels on its last axis; got shape {rgb.shape}")
    return rgb @ basis(wavelengths, colour_space)
