"""Validate and broadcast direction pairs (shared by the readers' ``eval``), and a
material's values at pairs as RGB (shared by the MERL and RGL writers)."""

from __future__ import annotations

import numpy as np

from .._checks import as_directions
from ..errors import BRDFValueError


def direction_pairs(wi, wo) -> tuple[np.ndarray, np.ndarray]:
    """``wi``, ``wo`` as unit-vector arrays of one common shape (N, 3).

    Raises
    ------
    BRDFValueError
        Non-unit or non-finite vectors, or shapes that do not broadcast.
    """
    wi = as_directions(wi, "wi").reshape(-1, 3)
    wo = as_directions(wo, "wo").reshape(-1, 3)
    if wi.shape != wo.shape:
        if wi.shape[0] != 1 and wo.shape[0] != 1:
            raise BRDFValueError(
                f"wi and wo must hold the same number of directions (or one of them a single "
                f"direction); got {wi.shape[0]} and {wo.shape[0]}"
            )
        wi, wo = np.broadcast_arrays(wi, wo)
    return np.ascontiguousarray(wi), np.ascontiguousarray(wo)


def rgb_eval(material, wi: np.ndarray, wo: np.ndarray, target: str) -> np.ndarray:
    """``material.eval`` as (N, 3): RGB as it is, grey copied to the three channels.

    Raises
    ------
    BRDFValueError
        Any other shape (a spectral material), naming ``target`` (``"MERL"``, ``"an RGB
        .bsdf"``), the format the values are for.
    """
    v = np.asarray(material.eval(wi, wo), dtype=float)
    if v.shape == (wi.shape[0],):
        return np.repeat(v[:, None], 3, axis=1)
    if v.shape != (wi.shape[0], 3):
        raise BRDFValueError(
            f"material must evaluate to RGB (N, 3) or grey (N,) values for {target}; "
            f"{type(material).__name__}.eval gives shape {v.shape[1:] or '()'} per pair "
            "(a spectral material: convert it to RGB first)")
    return v
