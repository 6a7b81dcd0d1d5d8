"""Frames and angle conversions in the local shading frame.

Conventions (``../shared/CONVENTIONS.md``): the normal is +z, the tangent +x,
the bitangent +y; ``wi`` points towards the light and ``wo`` towards the viewer,
both away from the surface.  θ is the polar angle from +z, φ the azimuth from
+x towards +y in [0, 2π).  Every function is vectorised over leading axes: the
last axis of a direction array holds x, y, z.

Angles are computed with ``atan2``/``hypot`` forms, never ``acos`` of a dot
product, so they stay accurate to ~1e-16 at the pole (θ = 0) and at the
horizon (θ = π/2).

Coordinate systems
------------------
- spherical ``(theta, phi)`` <-> unit vector: :func:`spherical_to_direction`,
  :func:`direction_to_spherical`;
- Rusinkiewicz (1998) half/difference ``(theta_h, phi_h, theta_d, phi_d)``:
  :func:`directions_to_half_diff`, :func:`half_diff_to_directions`;
- isotropic ``(theta_i, theta_o, phi_d)`` with ``phi_d = phi_o - phi_i``:
  :func:`directions_to_isotropic`, :func:`isotropic_to_directions`;
- full ``(theta_i, phi_i, theta_o, phi_o)``: :func:`directions_to_angles`,
  :func:`angles_to_directions`.
"""

from __future__ import annotations

import numpy as np

from .errors import BRDFValueError

__all__ = [
    "TWO_PI",
    "stable_tangent",
    "wrap_angle",
    "fold_angle",
    "spherical_to_direction",
    "direction_to_spherical",
    "angles_to_directions",
    "directions_to_angles",
    "directions_to_half_diff",
    "half_diff_to_directions",
    "directions_to_isotropic",
    "isotropic_to_directions",
    "reflect",
    "half_vector",
    "cos_theta",
    "polar_angle",
    "difference_azimuth",
    "HORIZON_COS",
    "above_horizon",
    "check_angles",
]

TWO_PI = 2.0 * np.pi

#: The horizon rule, used by the models and the store's eval: a direction is at or
#: below the horizon (BRDF 0) when cos θ = z <= HORIZON_COS.  A table node there is not
#: a query: the store's tabulation puts the limit from above in it (brdf.store.horizon).
#: The float nearest π/2 (``numpy.pi / 2``, the end of a polar axis) has
#: cos = 6.1e-17 > 0, and the rotations of the half/difference frame leave a few
#: 1e-17 of rounding in z where θh + θd = π/2; without a margin those nodes read as
#: "just above the horizon" and a lobe's 1/cos θ factors give 1e14-1e18.  1e-15 is
#: 16 ulps of 1: θ within 1e-15 rad of π/2 is the horizon, while grazing directions
#: down to cos θ = 1e-14 keep their exact value.
HORIZON_COS = 1e-15


def above_horizon(z):
    """True where ``z`` (cos θ) is strictly above the horizon: ``z > HORIZON_COS``.

    Examples
    --------
    >>> import numpy as np
    >>> above_horizon(np.cos([0.0, 1.5707963, np.pi / 2, 2.0])).tolist()
    [True, True, False, False]
    """
    return np.asarray(z) > HORIZON_COS


def wrap_angle(phi):
    """Wrap azimuths into [0, 2π).

    ``np.mod`` can return exactly 2π for a tiny negative input (rounding); that
    value is mapped to 0 so the result is always inside the half-open interval.
    """
    phi = np.mod(phi, TWO_PI)
    return np.where(phi >= TWO_PI, 0.0, phi)


def fold_angle(phi_d):
    """Fold a difference azimuth into [0, π] (bilateral symmetry: φd ~ 2π - φd)."""
    phi_d = wrap_angle(phi_d)
    return np.where(phi_d > np.pi, TWO_PI - phi_d, phi_d)


#: rounding slack of the angle-range checks (rad)
_ANGLE_SLACK = 1e-9


def check_angles(theta, phi=None, names=("theta", "phi")) -> None:
    """Refuse polar angles outside [0, π] and azimuths outside [-4π, 4π] (unit traps).

    A polar angle of 45 or an azimuth of 90 is almost surely in degrees: the
    error says "radians" and how to convert.  NaN passes through (it is not a unit
    trap).  Rounding slack: 1e-9 rad.

    Raises
    ------
    BRDFValueError
    """
    for value, name, hi, lo in ((theta, names[0], np.pi, 0.0),
                                (phi, names[1], 2 * TWO_PI, -2 * TWO_PI)):
        if value is None:
            continue
        a = np.asarray(value, dtype=float)
        bad = (a < lo - _ANGLE_SLACK) | (a > hi + _ANGLE_SLACK)
        if np.any(bad):
            v = float(a[bad].ravel()[0])
            span = "[0, π]" if name == names[0] else "[-4π, 4π]"
            raise BRDFValueError(
                f"{name} must be an angle in radians within {span}; got {v!r} "
                f"(degrees? convert with numpy.radians: {v!r}° = {np.radians(v):.6g} rad)")


def spherical_to_direction(theta, phi):
    """Unit vectors (..., 3) from polar angle ``theta`` and azimuth ``phi`` (radians).

    Raises
    ------
    BRDFValueError
        ``theta`` outside [0, π] or ``phi`` outside [-4π, 4π] (angles in degrees):
        see :func:`check_angles`.

    Examples
    --------
    >>> spherical_to_direction(0.0, 0.0).tolist()
    [0.0, 0.0, 1.0]
    """
    theta = np.asarray(theta, dtype=float)
    phi = np.asarray(phi, dtype=float)
    check_angles(theta, phi)
    s = np.sin(theta)
    return np.stack(np.broadcast_arrays(s * np.cos(phi), s * np.sin(phi), np.cos(theta)), axis=-1)


def direction_to_spherical(w):
    """Polar angle θ in [0, π] and azimuth φ in [0, 2π) of vectors ``w`` (..., 3).

    ``w`` need not be normalised.  At the pole the azimuth is 0 by convention.
    """
    w = np.asarray(w, dtype=float)
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    theta = np.arctan2(np.hypot(x, y), z)
    phi = wrap_angle(np.arctan2(y, x))
    return theta, phi


def polar_angle(w):
    """Polar angle θ in [0, π] of vectors ``w`` (..., 3): ``atan2(hypot(x, y), z)``."""
    w = np.asarray(w, dtype=float)
    return np.arctan2(np.hypot(w[..., 0], w[..., 1]), w[..., 2])


def difference_azimuth(wi, wo):
    """φo - φi in (-π, π] straight from the components (one atan2, no wrapping).

    ``atan2(cross_z, dot_xy)`` of the horizontal parts of ``wi`` and ``wo``.  A
    direction on the pole has azimuth 0 by convention (as in
    :func:`direction_to_spherical`), so there φd is the other direction's azimuth.
    """
    wi = np.asarray(wi, dtype=float)
    wo = np.asarray(wo, dtype=float)
    xi, yi, xo, yo = wi[..., 0], wi[..., 1], wo[..., 0], wo[..., 1]
    # on the pole (x = y = 0) replace the direction's horizontal part by (1, 0)
    pole_i = (xi == 0.0) & (yi == 0.0)
    pole_o = (xo == 0.0) & (yo == 0.0)
    if np.any(pole_i) or np.any(pole_o):
        xi, xo = np.where(pole_i, 1.0, xi), np.where(pole_o, 1.0, xo)
    # within ~1e-150 of the pole the products below underflow into subnormals and
    # lose their precision (θ = 5e-324 gave φd off by 0.5 rad): scale such horizontal
    # parts by 2**600, which is exact and leaves the angle unchanged
    xi, yi = _unsubnormal(xi, yi)
    xo, yo = _unsubnormal(xo, yo)
    return np.arctan2(xi * yo - yi * xo, xi * xo + yi * yo)


_TINY_HORIZONTAL = 1e-150
_SCALE = 2.0 ** 600


def _unsubnormal(x, y):
    """(x, y) times 2**600 where both are below 1e-150 in magnitude (exact)."""
    tiny = (np.abs(x) < _TINY_HORIZONTAL) & (np.abs(y) < _TINY_HORIZONTAL)
    if not np.any(tiny):
        return x, y
    k = np.where(tiny, _SCALE, 1.0)
    return x * k, y * k


def angles_to_directions(theta_i, phi_i, theta_o, phi_o):
    """``(wi, wo)`` from the four angles of the full 4-D parameterisation."""
    return spherical_to_direction(theta_i, phi_i), spherical_to_direction(theta_o, phi_o)


def directions_to_angles(wi, wo):
    """``(theta_i, phi_i, theta_o, phi_o)`` from direction pairs."""
    theta_i, phi_i = direction_to_spherical(wi)
    theta_o, phi_o = direction_to_spherical(wo)
    return theta_i, phi_i, theta_o, phi_o


def cos_theta(w):
    """The z component (cosine of the polar angle) of directions ``w``."""
    return np.asarray(w, dtype=float)[..., 2]


def reflect(w):
    """Mirror direction about the normal: (x, y, z) -> (-x, -y, z)."""
    w = np.asarray(w, dtype=float)
    return w * np.array([-1.0, -1.0, 1.0])


def half_vector(wi, wo):
    """Normalised half vector ``(wi + wo) / |wi + wo|``.

    Where ``wi == -wo`` the half vector is undefined; the normal (0, 0, 1) is
    returned there instead of NaN.
    """
    h = np.asarray(wi, dtype=float) + np.asarray(wo, dtype=float)
    norm = np.sqrt(np.einsum("...i,...i->...", h, h))
    tiny = norm < 1e-300
    safe = np.where(tiny, 1.0, norm)[..., None]
    return np.where(tiny[..., None], np.array([0.0, 0.0, 1.0]), h / safe)


def _frame_of(h):
    """cos/sin of θ and φ of unit vectors ``h`` straight from their components."""
    x, y, z = h[..., 0], h[..., 1], h[..., 2]
    sin_t = np.hypot(x, y)
    pole = sin_t < 1e-300
    safe = np.where(pole, 1.0, sin_t)
    cos_p = np.where(pole, 1.0, x / safe)
    sin_p = np.where(pole, 0.0, y / safe)
    return z, sin_t, cos_p, sin_p


def _check_finite_directions(w: np.ndarray, name: str) -> None:
    """Refuse NaN / Inf components of direction array ``w`` (..., 3), naming the first."""
    ok = np.isfinite(w)
    if not ok.all():
        bad = np.argwhere(~ok.reshape(-1, w.shape[-1]) if w.ndim else ~ok.reshape(1, 1))
        n = int(np.any(~ok, axis=-1).sum()) if w.ndim else 1
        row = int(bad[0, 0])
        value = w.reshape(-1, w.shape[-1])[row].tolist() if w.ndim else float(w)
        raise BRDFValueError(
            f"{name} must be finite unit directions (x, y, z); got {n} non-finite "
            f"direction(s), the first at index {row}: {value}")


def directions_to_half_diff(wi, wo):
    """Rusinkiewicz half/difference angles ``(theta_h, phi_h, theta_d, phi_d)``.

    The half vector h = normalise(wi + wo) gives (θh, φh); the difference vector
    is wi expressed in the frame in which h is the pole: rotate by -φh about z,
    then by -θh about y; its spherical angles are (θd, φd).

    Examples
    --------
    >>> wi = spherical_to_direction(0.3, 0.0); wo = spherical_to_direction(0.3, np.pi)
    >>> th, ph, td, pd = directions_to_half_diff(wi, wo)
    >>> bool(abs(th) < 1e-15 and abs(td - 0.3) < 1e-15)
    True

    Raises
    ------
    BRDFValueError
        A NaN or infinite component in ``wi`` or ``wo`` (its angles would be NaN).
    """
    wi = np.asarray(wi, dtype=float)
    wo = np.asarray(wo, dtype=float)
    _check_finite_directions(wi, "wi")
    _check_finite_directions(wo, "wo")
    h = half_vector(wi, wo)
    cos_t, sin_t, cos_p, sin_p = _frame_of(h)
    theta_h = np.arctan2(sin_t, cos_t)
    phi_h = wrap_angle(np.arctan2(h[..., 1], h[..., 0]))
    x, y, z = wi[..., 0], wi[..., 1], wi[..., 2]
    # rotate by -phi_h about z
    x1 = cos_p * x + sin_p * y
    y1 = -sin_p * x + cos_p * y
    # rotate by -theta_h about y
    x2 = cos_t * x1 - sin_t * z
    z2 = sin_t * x1 + cos_t * z
    theta_d = np.arctan2(np.hypot(x2, y1), z2)
    phi_d = wrap_angle(np.arctan2(y1, x2))
    return theta_h, phi_h, theta_d, phi_d


def half_diff_to_directions(theta_h, phi_h, theta_d, phi_d):
    """Inverse of :func:`directions_to_half_diff`: ``(wi, wo)`` from the four angles.

    In the half-vector frame wi is d = (θd, φd) and wo its reflection about the
    pole, (-dx, -dy, dz); both are rotated by θh about y, then by φh about z.
    """
    check_angles(theta_h, phi_h, ("theta_h", "phi_h"))
    check_angles(theta_d, phi_d, ("theta_d", "phi_d"))
    d = spherical_to_direction(theta_d, phi_d)
    theta_h = np.asarray(theta_h, dtype=float)
    phi_h = np.asarray(phi_h, dtype=float)
    ct, st = np.cos(theta_h), np.sin(theta_h)
    cp, sp = np.cos(phi_h), np.sin(phi_h)

    def to_world(v):
        x, y, z = v[..., 0], v[..., 1], v[..., 2]
        x1 = ct * x + st * z
        z1 = -st * x + ct * z
        return np.stack(np.broadcast_arrays(cp * x1 - sp * y, sp * x1 + cp * y, z1), axis=-1)

    return to_world(d), to_world(d * np.array([-1.0, -1.0, 1.0]))


def directions_to_isotropic(wi, wo):
    """Isotropic coordinates ``(theta_i, theta_o, phi_d)``, φd = φo - φi in [0, 2π)."""
    return polar_angle(wi), polar_angle(wo), wrap_angle(difference_azimuth(wi, wo))


def isotropic_to_directions(theta_i, theta_o, phi_d):
    """Representative ``(wi, wo)`` of isotropic coordinates, with φi = 0."""
    return spherical_to_direction(theta_i, 0.0), spherical_to_direction(theta_o, phi_d)


def stable_tangent(n: np.ndarray) -> np.ndarray:
    """A unit tangent orthogonal to unit normals ``n`` (..., 3), with no singularity.

    The branch-free construction of Duff et al. 2017 ("Building an Orthonormal
    Basis, Revisited", JCGT 6(1)): exact orthonormality for every normal,
    including n = (0, 0, -1) where the older Frisvad form divides by zero.

    Examples
    --------
    >>> t = stable_tangent(np.array([[0.0, 0.0, -1.0]]))
    >>> bool(abs(t @ np.array([0.0, 0.0, -1.0]))[0] < 1e-15)
    True
    """
    n = np.asarray(n, dtype=float)
    x, y, z = n[..., 0], n[..., 1], n[..., 2]
    sign = np.where(z >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + z)
    b = x * y * a
    return np.stack([1.0 + sign * x * x * a, sign * b, -sign * x], axis=-1)
