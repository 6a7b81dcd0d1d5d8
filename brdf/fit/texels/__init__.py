"""Per-texel fitting of spatially varying materials: the layer above :mod:`brdf.fit`.

- :mod:`.fit`: :func:`fit_texels` cuts the texels into blocks, one dask task a block;
- :mod:`.sources`: lazy per-block reads of the samples (table, dataset, file);
- :mod:`.dask`: the schedulers (local pools, ``distributed`` clusters);
- :mod:`.maps`: the maps file (parameter maps, status, resume);
- :mod:`.mcmc`: MCMC for a chosen subset of texels.
"""

from __future__ import annotations

from .fit import TexelRun, fit_block, fit_texels
from .maps import load_maps
from .schedulers import SCHEDULERS, MissingDependencyError, connect, require_dask

__all__ = ["fit_texels", "fit_block", "TexelRun", "MissingDependencyError", "SCHEDULERS",
           "require_dask", "connect", "load_maps"]
