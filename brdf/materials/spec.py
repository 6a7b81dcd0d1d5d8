"""One way to name an analytic model: the spec grammar every command and the API share.

A model spec is one of

- text: lobes joined by ``+``, each ``name[:key=value,key=value...]``, e.g.
  ``lambert:albedo=0.5+ggx:alpha=0.1,fresnel=schlick,f0=0.04``.  A value is a number,
  JSON (``[0.2, 0.5, 0.3]``, ``{"wavelengths": [...], "values": [...]}``), the path of a
  CSV spectrum, or a word (an option such as ``fresnel=dielectric``);
- JSON text (``'{"type": "ggx", "alpha": 0.1}'``) or the path of a ``.json`` file holding
  such a dict (``{"type": "sum", "components": [...]}`` for sums: ``Model.to_dict()``);
- a dict of that form, or a model object (returned as it is).

Fresnel defaults (the rule a user expects, applied to specs, not to model objects): a
microfacet lobe (``ggx``, ``beckmann``) **alone** is a conductor (``eta``, ``k``); in a
sum **with a diffuse lobe** (``lambert``, ``oren_nayar``) it is a dielectric coat
(``eta`` = 1.5: plastic, paint, vinyl).  Giving ``f0`` means Schlick, ``k`` a conductor;
``fresnel=...`` always wins.  The fitted result and its JSON name the Fresnel used.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from ..errors import BRDFFileNotFoundError, BRDFKeyError, BRDFTypeError, BRDFValueError

__all__ = ["parse_model", "model_dict", "split_terms", "model_of"]

_TERM = re.compile(r"\+(?=\s*[A-Za-z_])")  # '+' before a name; '1e+3' stays a number


def split_terms(text: str) -> list[str]:
    """``"lambert:albedo=0.5+ggx:alpha=1e+0"`` -> ``["lambert:albedo=0.5", "ggx:alpha=1e+0"]``."""
    return [t.strip() for t in _TERM.split(text)]


def _split_items(rest: str, what: str, spec: str) -> list[str]:
    items, depth, cur = [], 0, ""
    for ch in rest:
        if ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    if depth != 0:
        raise BRDFValueError(f"{what}: unbalanced brackets in {spec!r}")
    items.append(cur)
    return [i.strip() for i in items if i.strip()]


def _value(text: str, what: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        pass
    if text.lower() in ("nan", "inf", "-inf", "+inf", "infinity"):
        raise BRDFValueError(f"{what}: value {text!r} must be a finite number")
    if os.path.isfile(text):
        import spectra

        return spectra.Spectrum.from_csv(text)
    return text


def _term_dict(term: str, what: str, spec: str) -> dict:
    name, _, rest = term.partition(":")
    name = name.strip()
    if not name:
        raise BRDFValueError(f"{what}: empty model name in {spec!r}")
    d: dict[str, Any] = {"type": name}
    for item in _split_items(rest, what, spec):
        key, eq, value = item.partition("=")
        if not eq or not key.strip():
            raise BRDFValueError(
                f"{what}: parameter {item!r} must be key=value (in {spec!r})")
        d[key.strip()] = _value(value.strip(), f"{what} {key.strip()}")
    return d


def model_dict(spec: Any, what: str = "model") -> dict:
    """The ``{"type": ...}`` dict a spec names (text, JSON text or file, dict), defaults applied.

    Parameters
    ----------
    spec : str, os.PathLike or dict
    what : str
        How error messages name the argument (``"--model"`` on the command line).

    Examples
    --------
    >>> model_dict("lambert+ggx:alpha=0.1")["components"][1]["fresnel"]
    'dielectric'
    >>> model_dict("ggx")
    {'type': 'ggx'}
    """
    if isinstance(spec, dict):
        d = dict(spec)
    elif isinstance(spec, (str, os.PathLike)):
        text = str(spec).strip()
        if text.startswith("{"):
            try:
                d = json.loads(text)
            except json.JSONDecodeError as exc:
                raise BRDFValueError(
                    f"{what}: {text[:40]!r} is not valid JSON ({exc.msg} at character "
                    f"{exc.pos})") from None
        elif text.lower().endswith(".json"):
            p = Path(text)
            if not p.is_file():
                raise BRDFFileNotFoundError(f"{what}: no such file {text!r}")
            try:
                d = json.loads(p.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
                raise BRDFValueError(
                    f"{what}: {text!r} is not a JSON model file ({type(exc).__name__})"
                ) from None
        elif not text:
            raise BRDFValueError(f"{what}: empty model spec")
        else:
            terms = [_term_dict(t, what, text) for t in split_terms(text)]
            d = terms[0] if len(terms) == 1 else {"type": "sum", "components": terms}
    else:
        raise BRDFTypeError(
            f"{what} must be a model spec (text such as 'lambert+ggx:alpha=0.1', JSON or a "
            f".json file), a dict or a model; got {type(spec).__name__}")
    if not isinstance(d, dict) or "type" not in d:
        raise BRDFValueError(f"{what}: a model dict needs a 'type' entry; got {str(d)[:60]!r}")
    return _with_defaults(d)


def _lobe_class(name: str):
    from .. import models

    try:
        return models.model_class(name)
    except BRDFKeyError:
        return None


def _with_defaults(d: dict) -> dict:
    """The Fresnel rule: a microfacet lobe beside a diffuse one is a dielectric coat."""
    if d.get("type") != "sum":
        return d
    comps = [dict(c) if isinstance(c, dict) else c for c in d.get("components", [])]
    classes = [_lobe_class(c.get("type", "")) if isinstance(c, dict) else None for c in comps]
    diffuse = any(cls is not None and "diffuse" in cls.LOBES for cls in classes)
    if diffuse:
        for c, cls in zip(comps, classes, strict=True):
            if (cls is not None and "fresnel" in cls.OPTIONS and "fresnel" not in c
                    and "f0" not in c and "k" not in c):
                c["fresnel"] = "dielectric"
    return {**d, "components": comps}


def parse_model(spec: Any, what: str = "model"):
    """A :class:`brdf.models.Model` from a spec (see the module docstring).

    Raises
    ------
    BRDFKeyError
        An unknown model or parameter name (with "did you mean").
    BRDFValueError
        Malformed text or JSON, a value outside its bounds.

    Examples
    --------
    >>> m = parse_model("lambert:albedo=0.3+ggx:alpha=0.1")
    >>> m.components[1].options["fresnel"], m.values["lambert.albedo"]
    ('dielectric', 0.3)
    """
    from .. import models

    if isinstance(spec, models.Model):
        return spec
    d = model_dict(spec, what)
    try:
        return models.from_dict(d)
    except (BRDFKeyError, BRDFValueError, BRDFTypeError) as exc:
        msg = str(exc).strip("'\"")
        raise type(exc)(f"{what}: {msg}") from None


def model_of(spec: Any, what: str = "model"):
    """The analytic model a spec names, where a fit-result file (``fit.h5[#NAME]``) or
    a :class:`brdf.fit.FitResult` also names one (its fitted model: the seed of a new
    fit or of ``brdf sample``)."""
    from .. import models

    if isinstance(spec, models.Model):
        return spec
    if hasattr(spec, "model") and hasattr(spec, "layout"):  # a FitResult
        return spec.model
    if isinstance(spec, (str, os.PathLike)):
        path, _, group = str(spec).partition("#")
        if os.path.isfile(path) and not path.lower().endswith(".json"):
            from ..io import detect_format

            kind = detect_format(path)
            if kind != "fit":
                raise BRDFValueError(
                    f"{what}: {Path(path).name} is a {kind} file; a model is a spec "
                    "(lambert+ggx:alpha=0.1), JSON, or a fit-result file")
            from ..fit.result import load_result

            return load_result(path, group or None).model
    return parse_model(spec, what)

