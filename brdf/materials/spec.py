"""One way to name an analytic model: the spec grammar every command and the API share.

A model spec is one of

- text: lobes joined by ``+``, each ``name[:key=value,key=value...]``, e.g.
  ``lambert:albedo=0.5+ggx:alpha=0.1,fresnel=schlick,f0=0.04``.  A value is a number,
  ``rgb(r, g, b)`` (a value per channel of a linear RGB space), JSON (``[0.2, 0.5, 0.3]``
  one value per band, ``{"wavelengths": [...], "values": [...]}``), the path of a CSV
  spectrum, or a word (an option such as ``fresnel=dielectric``);
- JSON text (``'{"type": "ggx", "alpha": 0.1}'``) or the path of a ``.json`` file holding
  such a dict (``{"type": "sum", "components": [...]}`` for sums: ``Model.to_dict()``);
- a dict of that form, or a model object (returned as it is).

Fresnel defaults (the rule a user expects, applied to specs, not to model objects): a
microfacet lobe (``ggx``, ``beckmann``) **alone** is a conductor (``eta``, ``k``); in a
sum **with a diffuse lobe** (``lambert``, ``oren_nayar``) it is a dielectric coat
(``eta`` = 1.5: plastic, paint, vinyl).  Giving ``f0`` means Schlick, ``k`` a conductor;
``fresnel=...`` always wins.  The fitted result and its JSON name the Fresnel used.

RGB values.  ``lambert:albedo=rgb(0.5,0.3,0.2)+ggx:alpha=0.1,eta=rgb(1.6,1.5,1.45)`` names an
RGB material (:func:`parse_material`): the model evaluated per channel, as an RGB fit is,
in the colour space given by ``colour_space`` (the CLI's ``--colour-space``; default
linear sRGB), upsampled to spectra under spectral lights (Mallett-Yuksel 2019,
:mod:`brdf.materials.rgb`).  Every other parameter of such a spec is then a number (a list
per band or a spectrum would mix two kinds of colour and is refused).  A bare 3-list stays
what any list is, one value per band.  :func:`spec_text` writes a model or an RGB material
back as spec text (``spec -> material -> spec`` is the identity on the material).
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Any

from .._paths import require_file
from ..errors import BRDFKeyError, BRDFTypeError, BRDFValueError

__all__ = ["parse_model", "parse_material", "model_dict", "split_terms", "model_of",
           "spec_text", "RGBValue"]

_TERM = re.compile(r"\+(?=\s*[A-Za-z_])")  # '+' before a name; '1e+3' stays a number
_RGB = re.compile(r"rgb\s*\((?P<body>.*)\)", re.IGNORECASE | re.DOTALL)


class RGBValue(list):
    """The three channel values of an ``rgb(r, g, b)`` spec value (a list of floats)."""


def split_terms(text: str) -> list[str]:
    """``"lambert:albedo=0.5+ggx:alpha=1e+0"`` -> ``["lambert:albedo=0.5", "ggx:alpha=1e+0"]``."""
    return [t.strip() for t in _TERM.split(text)]


def _split_items(rest: str, what: str, spec: str) -> list[str]:
    items, depth, cur = [], 0, ""
    for ch in rest:
        if ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
        else:
            cur += ch
    if depth != 0:
        raise BRDFValueError(f"{what}: unbalanced brackets in {spec!r}; expected every "
                             "'(', '[' and '{' closed")
    items.append(cur)
    items = [i.strip() for i in items]
    if len(items) > 1 and not all(items):
        raise BRDFValueError(f"{what}: empty parameter (',,' or a trailing ',') in "
                             f"{_short(spec)}; expected key=value,key=value")
    return [i for i in items if i]


def _short(text: str, limit: int = 80) -> str:
    """``repr(text)``, cut to ``limit`` characters (an error never quotes more)."""
    shown = repr(text)
    return shown if len(shown) <= limit else shown[: limit - 4] + "...'"


def _finite_json(value: Any, text: str, what: str) -> Any:
    """A JSON value with every number a finite float-representable one (1e400, 400 digits)."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, list):
        return [_finite_json(v, text, what) for v in value]
    if isinstance(value, dict):
        return {k: _finite_json(v, text, what) for k, v in value.items()}
    try:
        ok = math.isfinite(float(value))
    except OverflowError:
        ok = False
    if not ok:
        raise BRDFValueError(f"{what}: value {_short(text)} must be a finite number "
                             "(within +-1.8e308)")
    return value


def _rgb_value(text: str, what: str) -> RGBValue | None:
    """``rgb(r, g, b)`` -> RGBValue; None when ``text`` is not an rgb(...) form."""
    head = text.strip()
    if not re.match(r"rgb\s*\(", head, re.IGNORECASE):
        return None
    m = _RGB.fullmatch(head)
    parts = m.group("body").split(",") if m else []
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise BRDFValueError(f"{what}: {text!r} must be rgb(R, G, B) with three finite "
                             "numbers (linear channel values)")
    return RGBValue(vals)


def _value(text: str, what: str) -> Any:
    rgb = _rgb_value(text, what)
    if rgb is not None:
        return rgb
    try:
        return _finite_json(json.loads(text), text, what)
    except ValueError as exc:  # JSONDecodeError, or more digits than int() takes
        if isinstance(exc, BRDFValueError):
            raise
    if text.lower() in ("nan", "inf", "-inf", "+inf", "infinity"):
        raise BRDFValueError(f"{what}: value {_short(text)} must be a finite number")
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
        key = key.strip()
        if key in d:
            raise BRDFValueError(f"{what}: parameter {key!r} is given twice in {_short(spec)}; "
                                 "give each parameter once")
        d[key] = _value(value.strip(), f"{what} {key}")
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
            p = require_file(text, what)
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


def _terms(d: dict) -> list[dict]:
    return list(d.get("components", [])) if d.get("type") == "sum" else [d]


def parse_material(spec: Any, what: str = "material", colour_space: str | None = None):
    """The material a model spec names: the model, or an RGB material for ``rgb(...)`` values.

    Parameters
    ----------
    spec : str, os.PathLike, dict or model
        See the module docstring.
    what : str
        How error messages name the argument.
    colour_space : str, optional
        The linear RGB space of ``rgb(...)`` values (a ``colour.RGB_COLOURSPACES`` name;
        default sRGB).  Ignored by specs without ``rgb(...)``.

    Returns
    -------
    brdf.models.Model or brdf.materials.adapters.FittedMaterial
        A spec with ``rgb(...)`` values gives the model on the R, G, B channels (traits
        ``rgb`` in ``colour_space``), as an RGB fit's material is.

    Raises
    ------
    BRDFValueError
        As :func:`parse_model`; a malformed ``rgb(...)``; an array or spectrum value beside
        ``rgb(...)`` values; an unknown colour space.

    Examples
    --------
    >>> m = parse_material("lambert:albedo=rgb(0.5,0.3,0.2)")
    >>> m.traits.colour, m.traits.colour_space, m.eval([0, 0, 1.0], [0, 0, 1.0]).round(4).tolist()
    ('rgb', 'sRGB', [0.1592, 0.0955, 0.0637])
    """
    from .. import models

    if isinstance(spec, models.Model):
        return spec
    d = model_dict(spec, what)
    terms = _terms(d)
    if not any(isinstance(v, RGBValue) for t in terms for v in t.values()):
        return parse_model(d, what)
    for t in terms:
        for key, v in t.items():
            if not (isinstance(v, (RGBValue, str, bool, int, float))):
                raise BRDFValueError(
                    f"{what}: {t.get('type')}.{key} must be a number or rgb(R, G, B) in a "
                    f"spec with rgb(...) values (an RGB material); got {str(v)[:40]!r}")
    from .adapters import FittedMaterial
    from .rgb import CHANNELS, DEFAULT_SPACE, check_space

    space = check_space(DEFAULT_SPACE if colour_space is None else colour_space)
    name = str(spec) if isinstance(spec, (str, os.PathLike)) else None
    return FittedMaterial(parse_model(d, what), channels=CHANNELS, colour_space=space,
                          name=name)


def _number_text(v: float) -> str:
    return repr(float(v))


def _value_text(v: Any, rgb: bool, label: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return v
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return _number_text(v)
    if isinstance(v, (list, tuple)) and rgb and len(v) == 3:
        return f"rgb({','.join(_number_text(x) for x in v)})"
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v, separators=(",", ":"))
    raise BRDFTypeError(f"{label} has no spec text form; got {type(v).__name__}")


def spec_text(material) -> str:
    """The model spec text of a model or of an RGB material (the inverse of :func:`parse_material`).

    Channel values of an RGB material are written ``rgb(r,g,b)`` (its colour space is
    ``material.traits.colour_space``, given again as ``colour_space=`` when parsing);
    numbers as Python's shortest round-trip ``repr``; per-band lists and sampled spectra as
    compact JSON; options as words.

    Raises
    ------
    BRDFTypeError
        Anything but a model or a model-backed grey / RGB material (a spectral fit's
        bands, a table or a measured file have no spec text); a callable parameter.

    Examples
    --------
    >>> spec_text(parse_material("lambert:albedo=rgb(0.5,0.3,0.2)"))
    'lambert:albedo=rgb(0.5,0.3,0.2)'
    """
    from .. import models

    rgb = False
    model = material
    if not isinstance(material, models.Model):
        model = getattr(material, "model", None)
        traits = getattr(material, "traits", None)
        if (not isinstance(model, models.Model) or traits is None
                or traits.colour not in ("rgb", "grey")):
            raise BRDFTypeError(
                f"material must be a model or an RGB material of a model to have a spec "
                f"text; got {type(material).__name__}")
        rgb = traits.is_rgb
    terms = []
    for t in _terms(model.to_dict()):
        name = t["type"]
        items = [f"{k}={_value_text(v, rgb, f'{name}.{k}')}" for k, v in t.items()
                 if k != "type"]
        terms.append(name + (":" + ",".join(items) if items else ""))
    return "+".join(terms)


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
            from .. import formats

            kind = formats.detect(path)
            if formats.FORMATS[kind].opens_to != "fit":
                raise BRDFValueError(
                    f"{what}: {Path(path).name} is a {kind} file; a model is a spec "
                    "(lambert+ggx:alpha=0.1), JSON, or a fit-result file")
            return formats.open_file(path, kind, group or None).model
    return parse_model(spec, what)

