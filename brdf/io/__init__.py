"""Foreign formats: RGL ``.bsdf``, MERL ``.binary``, goniometer text scans, Mitsuba 3 export.

Entry points
------------
- :func:`load` recognises a file by its content and returns an object with
  ``eval(wi, wo, wavelength=None)`` (f_r in sr^-1; RGB data put R, G, B on the
  last axis) and ``to_table(...)``;
- :func:`brdf.io.rgl.read_rgl`, :func:`brdf.io.merl.read_merl` /
  :func:`~brdf.io.merl.write_merl`, :func:`brdf.io.scans.read_scans`,
  :func:`brdf.io.tensor_file.read_tensor_file` / ``write_tensor_file``;
- :func:`brdf.io.resample.to_table` (via ``material.to_table``),
  :func:`~brdf.io.resample.resampling_error`, :func:`~brdf.io.resample.random_samples`
  (input for :func:`brdf.fit.fit`);
- :func:`brdf.io.mitsuba_export.to_mitsuba_dict` / ``to_mitsuba_xml``.

See ``docs/io.md``.
"""

from __future__ import annotations

import os

from .. import formats as _formats

__all__ = ["load", "detect_format", "FORMATS"]

FORMATS = tuple(_formats.FORMATS)  # the registry's keys (brdf.formats)


def detect_format(path: str | os.PathLike) -> str:
    """The format of a file from its first bytes: one of :data:`FORMATS`
    (:func:`brdf.formats.detect`, the one detector).

    Raises
    ------
    BRDFFileNotFoundError
        No such file.
    BRDFFormatError
        Not a format this toolkit reads.
    """
    return _formats.detect(path)


def load(path: str | os.PathLike, format: str | None = None):
    """Open a measured BRDF in any supported format.

    Parameters
    ----------
    path : str or os.PathLike
    format : str, optional
        Force one of :data:`FORMATS` instead of detecting it.

    Returns
    -------
    object
        :class:`~brdf.io.rgl.RGLMaterial`, :class:`~brdf.io.merl.MERLMaterial`,
        a :class:`brdf.measure.Dataset` (scans, measurement HDF5), a
        :class:`brdf.store.Table` (store HDF5), a :class:`brdf.fit.FitResult` (fit
        results), :class:`brdf.fit.texels.maps.TexelMaps` (per-texel maps) or a
        :class:`brdf.fit.bayes.Posterior` (chain file: its only saved run,
        :func:`brdf.fit.bayes.chains.read_chains`).

    Raises
    ------
    BRDFFileNotFoundError, BRDFFormatError

    Examples
    --------
    >>> mat = load("paper_white_rgb.bsdf")  # doctest: +SKIP
    >>> mat.eval([0, 0, 1], [0.6, 0, 0.8]).shape  # doctest: +SKIP
    (1, 3)
    """
    return _formats.open_file(path, format)
