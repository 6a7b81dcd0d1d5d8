"""Ground truth for recovery tests and benchmarks: real-looking materials, plans, noise.

Materials come from the published ABC fits of the 100 MERL materials (Löw et
al. 2012, tabulated in dj_brdf; ``../shared/data/fits``), mapped to a
Lambert + microfacet model:

- diffuse albedo per RGB channel: ``kD`` (clamped to [1e-4, 0.95]);
- roughness: the ABC lobe ``D = A / (1 + B (1 - cos θh))^C`` near its peak is
  ``A exp(-(B C / 2) θh^2)`` to second order in θh, a Beckmann lobe
  ``exp(-θh^2/α^2)`` of ``α_beckmann = sqrt(2 / (B C))``, and matches the GGX
  lobe ``(1 + θh^2/α^2)^-2`` to the same order for ``α_ggx = 2 / sqrt(B C)``
  (both clamped to [2e-3, 0.8]);
- specular: Schlick ``f0 = ((ior - 1)/(ior + 1))^2`` from the fitted ``ior``
  (clamped to [0.02, 0.95]).

The mapping keeps the *ranges* real (αs from ~0.004 to ~0.5, albedos from
~0.001 to ~0.8); it does not claim that Lambert + GGX reproduces MERL data.

The sampling plan mixes uniform directions with directions whose half vector is
drawn from the lobe (θh = atan(α sqrt(u / (1 - u)))), as a goniometer
campaign dense around the specular peak would.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..errors import BRDFFileNotFoundError

__all__ = ["merl_materials", "material_model", "lobe_plan", "noisy"]

WAVELENGTHS_RGB = np.array([450.0, 550.0, 650.0])  # nm: pseudo-bands for the RGB fits


def merl_materials(path: str | Path) -> list[dict]:
    """Lambert + microfacet parameter sets from the MERL ABC fits (see the module docstring).

    Parameters
    ----------
    path : str or Path
        ``merl_abc_low2012_from_dj_brdf.csv`` (columns name, kD_r, kD_g, kD_b,
        A_r, A_g, A_b, B, C, ior).

    Returns
    -------
    list of dict
        ``name``, ``albedo`` (3,), ``f0``, ``alpha_ggx``, ``alpha_beckmann``.
    """
    path = Path(path)
    if not path.is_file():
        raise BRDFFileNotFoundError(f"MERL fits file {str(path)!r} does not exist")
    out = []
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            kd = np.array([float(row[f"kD_{c}"]) for c in "rgb"])
            b, c, ior = float(row["B"]), float(row["C"]), float(row["ior"])
            bc = max(b * c, 1e-12)
            out.append({
                "name": row["name"],
                "albedo": np.clip(kd, 1e-4, 0.95),
                "f0": float(np.clip(((ior - 1) / (ior + 1)) ** 2, 0.02, 0.95)),
                "alpha_ggx": float(np.clip(2.0 / np.sqrt(bc), 2e-3, 0.8)),
                "alpha_beckmann": float(np.clip(np.sqrt(2.0 / bc), 2e-3, 0.8)),
            })
    return out


def material_model(mat: dict, lobe: str = "ggx", *, spectral: bool = False):
    """The Lambert + ``lobe`` (Schlick Fresnel) model of one :func:`merl_materials` entry.

    ``spectral=True`` keeps the three channel albedos (evaluate at
    :data:`WAVELENGTHS_RGB`); otherwise the green channel is used.
    """
    from .. import models

    albedo = mat["albedo"] if spectral else float(mat["albedo"][1])
    alpha = mat["alpha_ggx"] if lobe == "ggx" else mat["alpha_beckmann"]
    return (models.create("lambert", albedo=albedo)
            + models.create(lobe, alpha=alpha, fresnel="schlick", f0=mat["f0"]))


def _hemisphere(rng: np.random.Generator, n: int, max_theta: float) -> np.ndarray:
    # uniform in solid angle on the cap theta <= max_theta
    u = rng.random(n)
    z = 1.0 - u * (1.0 - np.cos(max_theta))
    phi = rng.random(n) * 2 * np.pi
    s = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=-1)


def lobe_plan(n: int, alpha: float, seed: int | np.random.Generator = 0, *,
              max_theta: float = np.radians(80.0), lobe_fraction: float = 0.5):
    """Direction pairs: uniform ones plus ones concentrated on a lobe of width ``alpha``.

    Parameters
    ----------
    n : int
        Number of pairs.
    alpha : float
        Width of the specular lobe to resolve (radians, roughly).
    seed : int or Generator
    max_theta : float
        Largest polar angle of wi and wo (radians).
    lobe_fraction : float
        Share of the pairs drawn around the specular direction.

    Returns
    -------
    wi, wo : ndarray (n, 3)
    """
    rng = np.random.default_rng(seed)
    n_lobe = int(round(lobe_fraction * n))
    wi = _hemisphere(rng, n, max_theta)
    wo = _hemisphere(rng, n, max_theta)
    k = 0
    tries = 0
    while k < n_lobe and tries < 50:
        m = 4 * (n_lobe - k)
        u = rng.random(m)
        th = np.arctan(alpha * np.sqrt(u / (1.0 - u + 1e-300)) * 1.5)
        ph = rng.random(m) * 2 * np.pi
        h = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=-1)
        v = _hemisphere(rng, m, max_theta)
        d = np.sum(v * h, axis=1, keepdims=True)
        o = 2 * d * h - v
        ok = (o[:, 2] > np.cos(max_theta)) & (d[:, 0] > 0)
        take = min(int(ok.sum()), n_lobe - k)
        wi[k:k + take] = v[ok][:take]
        wo[k:k + take] = o[ok][:take] / np.linalg.norm(o[ok][:take], axis=1, keepdims=True)
        k += take
        tries += 1
    return wi, wo


def noisy(values: np.ndarray, seed: int | np.random.Generator, *, relative: float = 0.02,
          floor: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian noise of standard deviation ``relative * |f| + floor``: (values, sigma)."""
    rng = np.random.default_rng(seed)
    sigma = relative * np.abs(values) + floor
    return values + sigma * rng.normal(size=values.shape), sigma
