"""Published fits of the MERL materials as RGB materials: ABC (Löw et al. 2012) and SGD
(Bagher et al. 2012), from the tables :mod:`brdf.models.published_fits` reads."""

from __future__ import annotations

import os

from ..models.published_fits import FILES, canonical_name, published_model
from ..traits import CHANNELS, DEFAULT_SPACE
from .adapters import FittedMaterial

__all__ = ["published"]


def published(model: str, material: str, path: str | os.PathLike | None = None):
    """The published ``model`` fit of MERL ``material`` as an RGB material.

    Parameters
    ----------
    model : {"abc", "sgd"}
        Löw et al. 2012 (ABC) or Bagher et al. 2012 (SGD).
    material : str
        A MERL material name, e.g. ``"gold-metallic-paint"`` (SGD also accepts the
        table's ``otherName``, e.g. ``"metallic-gold"``).
    path : str or os.PathLike, optional
        The folder holding the CSV tables (default: ``$BRDF_FITS_DIR``, else
        ``../shared/data/fits`` beside the checkout).

    Returns
    -------
    brdf.materials.adapters.FittedMaterial
        ``.model`` is the :class:`~brdf.models.abc.ABC` or :class:`~brdf.models.sgd.SGD`
        model with one value per channel; ``eval(wi, wo)`` gives (..., 3) f_r in sr^-1
        on the R, G, B channels (linear sRGB); it renders and plots as every material.

    Raises
    ------
    BRDFKeyError
        Unknown model or material (with the closest names).
    BRDFFileNotFoundError
        The CSV tables are absent.
    """
    m = published_model(model, material, path)
    canonical = canonical_name(model, material, path)
    return FittedMaterial(m, channels=CHANNELS, colour_space=DEFAULT_SPACE,
                          name=f"{model}:{canonical}", source=FILES[model])
