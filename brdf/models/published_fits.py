"""Published parameter sets of the ABC and SGD models for the MERL 100 materials.

``published("abc", "gold-metallic-paint")`` is the RGB material of Löw et al.'s (2012)
ABC fit, ``published("sgd", ...)`` that of Bagher et al.'s (2012) SGD fit, evaluated as
published (:mod:`brdf.models.abc`, :mod:`brdf.models.sgd`).  The parameters are read
from the CSV tables transcribed from the public-domain dj_brdf toolkit (Dupuy), which
are not part of this package: they are looked up in ``path``, else in the folder named
by ``$BRDF_FITS_DIR``, else in ``../shared/data/fits`` beside the checkout.

- ``merl_abc_low2012_from_dj_brdf.csv``: name, kD_r,g,b, A_r,g,b, B, C, ior;
- ``merl_sgd_bagher2012_from_dj_brdf.csv``: name, otherName, then per channel r,g,b
  rhoD, rhoS, alpha, p, f0, f1, kap, lambda, c, k, theta0, error.

The RGB channels are MERL's (treated as linear sRGB, as MERL renderers do).
"""

from __future__ import annotations

import csv
import functools
import os
from pathlib import Path

from .._checks import describe, did_you_mean
from ..errors import BRDFFileNotFoundError, BRDFFormatError, BRDFKeyError, BRDFTypeError
from .registry import create

__all__ = ["published_names", "published_parameters", "published_model", "fits_dir",
           "canonical_name", "FILES"]

#: the CSV file of each published model
FILES = {"abc": "merl_abc_low2012_from_dj_brdf.csv",
         "sgd": "merl_sgd_bagher2012_from_dj_brdf.csv"}
#: model parameter <- CSV column stem (per channel: stem_r, stem_g, stem_b)
_SGD_COLUMNS = {"rho_d": "rhoD", "rho_s": "rhoS", "alpha": "alpha", "p": "p", "f0": "f0",
                "f1": "f1", "kap": "kap", "lam": "lambda", "c": "c", "k": "k",
                "theta0": "theta0"}
_ABC_RGB = {"kd": "kD", "a": "A"}
_ABC_GREY = {"b": "B", "c": "C", "eta": "ior"}
_ENV = "BRDF_FITS_DIR"


def fits_dir(path: str | os.PathLike | None = None) -> Path:
    """The folder holding the published CSV tables (see the module docstring).

    Raises
    ------
    BRDFFileNotFoundError
        No such folder.
    """
    if path is not None:
        if not isinstance(path, (str, os.PathLike)):
            raise BRDFTypeError(f"path must be a folder path; got {describe(path)}")
        cands = [Path(path)]
    else:
        env = os.environ.get(_ENV)
        root = Path(__file__).resolve().parents[2]
        cands = ([Path(env)] if env else []) + [root.parent / "shared" / "data" / "fits"]
    for c in cands:
        if c.is_dir():
            return c
    raise BRDFFileNotFoundError(
        f"the published MERL fits were not found in {[str(c) for c in cands]}; pass path= "
        f"(the folder holding {sorted(FILES.values())}) or set ${_ENV}")


@functools.lru_cache(maxsize=8)
def _table(model: str, folder: str) -> tuple[dict[str, dict[str, float]], dict[str, str]]:
    """(rows by material name, aliases: SGD's otherName -> name)."""
    file = Path(folder) / FILES[model]
    if not file.is_file():
        raise BRDFFileNotFoundError(f"published {model} fits: {file} is not a file")
    rows: dict[str, dict[str, float]] = {}
    aliases: dict[str, str] = {}
    with open(file, newline="", encoding="utf-8") as fh:
        for i, row in enumerate(csv.DictReader(fh), start=2):
            name = (row.get("name") or "").strip()
            try:
                vals = {k: float(v) for k, v in row.items()
                        if k not in ("name", "otherName") and v not in (None, "")}
            except ValueError as exc:
                raise BRDFFormatError(f"{file}, line {i}: {exc}; expected numbers") from exc
            rows[name] = vals
            other = (row.get("otherName") or "").strip()
            if other and other != name:
                aliases[other] = name
    return rows, {a: n for a, n in aliases.items() if a not in rows}


def _check_model(model) -> str:
    if model not in FILES:
        hint = did_you_mean(str(model), FILES, ignore_case=True)
        raise BRDFKeyError(f"published models are {sorted(FILES)}; got {model!r}"
                           + (f" ({hint})" if hint else ""))
    return model


def published_names(model: str, path: str | os.PathLike | None = None) -> tuple[str, ...]:
    """The MERL material names with a published ``model`` ("abc" or "sgd") fit, sorted."""
    return tuple(sorted(_table(_check_model(model), str(fits_dir(path)))[0]))


def published_parameters(model: str, material: str,
                         path: str | os.PathLike | None = None) -> dict:
    """The ``create(model, **params)`` parameters of ``material``'s published fit.

    Per-channel parameters are 3-lists (R, G, B); ABC's b, c, eta are numbers.

    Raises
    ------
    BRDFKeyError
        Unknown model or material (the message lists the closest names).
    BRDFFileNotFoundError
        The CSV tables are absent.
    """
    model = _check_model(model)
    if not isinstance(material, str):
        raise BRDFTypeError(f"material must be a MERL material name (str); got "
                            f"{describe(material)}")
    rows, aliases = _table(model, str(fits_dir(path)))
    material = aliases.get(material, material)
    if material not in rows:
        hint = did_you_mean(material, list(rows) + list(aliases), ignore_case=True)
        raise BRDFKeyError(
            f"no published {model} fit for material {material!r}"
            + (f"; {hint}" if hint else "")
            + f" ({len(rows)} names, e.g. {', '.join(sorted(rows)[:4])}: see "
            "brdf.models.published_names)")
    row = rows[material]
    rgb = lambda stem: [row[f"{stem}_{c}"] for c in "rgb"]  # noqa: E731
    if model == "abc":
        out = {k: rgb(v) for k, v in _ABC_RGB.items()}
        out.update({k: row[v] for k, v in _ABC_GREY.items()})
        return out
    return {k: rgb(v) for k, v in _SGD_COLUMNS.items()}


def canonical_name(model: str, material: str, path: str | os.PathLike | None = None) -> str:
    """The table's own name of ``material`` (SGD's ``otherName`` aliases resolved)."""
    return _table(_check_model(model), str(fits_dir(path)))[1].get(material, material)


def published_model(model: str, material: str, path: str | os.PathLike | None = None):
    """The :class:`~brdf.models.abc.ABC` or :class:`~brdf.models.sgd.SGD` model of a MERL
    material with its published parameters (one value per R, G, B channel);
    :func:`brdf.materials.published` wraps it as an RGB material."""
    return create(model, **published_parameters(model, material, path))
