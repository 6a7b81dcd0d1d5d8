"""Per-texel parameter maps (``brdf fit --per-texel``) as a spatially varying material."""

from __future__ import annotations

import numpy as np

from ..errors import BRDFValueError
from ..traits import Traits
from .adapters import pairs
from .bands import at_wavelengths

__all__ = ["MapsMaterial"]


class MapsMaterial:
    """The fitted model of the nearest texel at each ``(x, y)``.

    Texels without a fit (no data, failed) reflect nothing; ``unfitted`` counts them.
    Queries are grouped by texel: one model evaluation per distinct texel hit.
    """

    def __init__(self, maps) -> None:
        self.maps = maps
        self.name = str(getattr(maps, "path", "maps"))
        wl = maps.meta.get("wavelengths")
        st = np.asarray(maps.arrays["status"])
        self._fitted = st >= -1
        self.unfitted = int((~self._fitted).sum())
        from .spec import model_of

        lobes = model_of(dict(maps.model)).traits
        self._native = None if wl is None else np.asarray(wl, dtype=float).reshape(-1)
        colour = ({"colour": "spectral", "wavelengths": tuple(float(v) for v in self._native)}
                  if self._native is not None else {"colour": "grey"})
        self._traits = Traits(**colour, spatially_varying=True, isotropic=lobes.isotropic,
                              lobes=lobes.lobes)
        self._models: dict = {}

    @property
    def traits(self) -> Traits:
        return self._traits

    def _texel(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        def nearest(c, q):
            c = np.asarray(c, dtype=float)
            j = np.clip(np.searchsorted(c, q), 1, max(c.size - 1, 1))
            if c.size == 1:
                return np.zeros(q.shape, dtype=np.int64)
            return np.where(np.abs(q - c[j - 1]) <= np.abs(c[j] - q), j - 1, j)

        return nearest(self.maps.x, x), nearest(self.maps.y, y)

    def eval(self, wi, wo, wavelength=None, x=None, y=None) -> np.ndarray:
        wi, wo, lead = pairs(wi, wo)
        if x is None or y is None:
            raise BRDFValueError("x and y are required: per-texel maps vary over the surface")
        x = np.broadcast_to(np.asarray(x, float), lead).reshape(-1)
        y = np.broadcast_to(np.asarray(y, float), lead).reshape(-1)
        ix, iy = self._texel(x, y)
        nb = 1 if self._native is None else self._native.size
        out = np.zeros((wi.shape[0], nb))
        key = ix * len(self.maps.y) + iy
        for k in np.unique(key):
            i, j = divmod(int(k), len(self.maps.y))
            if not self._fitted[i, j]:
                continue
            sel = key == k
            if k not in self._models:
                self._models[k] = self.maps.model_at(i, j)
            f = self._models[k].eval(wi[sel], wo[sel], self._native)
            out[sel] = f.reshape(-1, nb)
        f = out[:, 0] if self._native is None else out
        if wavelength is not None:
            f = at_wavelengths(f, self._traits, wavelength, owner=self)
        return f.reshape(lead + f.shape[1:])

    def to_dict(self) -> dict:
        return {"type": "maps", "path": self.name, "model": self.maps.model}
