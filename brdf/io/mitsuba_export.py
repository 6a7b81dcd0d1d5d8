"""Export a (fitted) analytic model to a Mitsuba 3 BSDF: a ``load_dict`` dict or XML.

Mappings (our model -> Mitsuba 3 plugin), exact unless marked:

================================================  ===========================================
``lambert(albedo)``                               ``diffuse`` (reflectance = albedo)
``ggx`` / ``beckmann``, fresnel ``conductor``,    ``roughconductor`` (distribution, alpha or
shadowing ``separable``                           alpha_u/alpha_v, eta, k)
same with fresnel ``none``                        ``roughconductor`` with ``material = none``
same with fresnel ``dielectric`` (eta >= 1)       ``roughconductor`` with ``k = 0`` (the
                                                  conductor Fresnel at k = 0 is the
                                                  dielectric one for outside incidence)
``a + b + ...`` of the above                       nested ``blendbsdf``: weights w and the
                                                  lobes scaled by 1/w (diffuse at most 1,
                                                  ``specular_reflectance`` free): exact
================================================  ===========================================

Mitsuba's ``roughplastic`` (internal scattering between coat and base) and
``principled`` (a layered Disney model) match none of our models and are not used
(``roughplastic`` differed from a fitted Lambert + dielectric GGX by a median 74 %);
Schlick Fresnel, Oren-Nayar and the Phong-family lobes have no Mitsuba 3 counterpart
and raise.

Mitsuba's rough conductors use the separable Smith term G1(wi) G1(wo); a model
fitted with the height-correlated term (our default) is *approximately*
exported.  Approximate mappings raise unless ``strict=False``, which warns
(:class:`~brdf.errors.BRDFWarning`) and records the reason under
``"_approximations"`` in the returned dict (removed before ``load_dict``-use
by :func:`to_mitsuba_dict` unless ``keep_notes=True``).

Spectral parameters: a float stays a float; a 3-vector becomes an ``rgb``
texture; a sampled spectrum (``{"wavelengths", "values"}``) or an array with
``wavelengths=`` given becomes a ``spectrum`` texture (Mitsuba converts it in
RGB variants).
"""

from __future__ import annotations

import os
import warnings
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from .._atomic import atomic_path
from ..errors import BRDFTypeError, BRDFValueError, BRDFWarning

__all__ = ["to_mitsuba_dict", "to_mitsuba_xml", "write_mitsuba_xml", "material_model",
           "export_notes"]


def material_model(material) -> tuple[dict, Any]:
    """(model dict, wavelengths) of a material the exporter maps: an analytic model, or a
    fit result's model on its bands (None for RGB channels: 3-vectors become ``rgb``)."""
    if isinstance(material, dict):
        return material, None
    model = getattr(material, "model", None)
    traits = getattr(material, "traits", None)
    if model is not None and hasattr(model, "to_dict") and traits is not None:  # a fit
        wl = np.asarray(traits.wavelengths, float) if traits.is_spectral else None
        return model.to_dict(), wl
    if hasattr(material, "to_dict") and hasattr(material, "params"):  # a model
        return material.to_dict(), None
    raise BRDFTypeError(
        f"the Mitsuba export maps analytic models and fit results; got "
        f"{type(material).__name__} (tabulated data have no Mitsuba plugin here; an RGL "
        ".bsdf file is used as it is by Mitsuba's 'measured' plugin)")


def _spectral_values(value):
    return value["values"] if isinstance(value, dict) else value


def _texture(value: Any, name: str, wavelengths, scale: float = 1.0):
    if isinstance(value, (int, float)):
        return float(value) * scale
    if isinstance(value, dict) and "wavelengths" in value:
        lam, vals = value["wavelengths"], value["values"]
    else:
        vals = np.asarray(value, dtype=float).ravel()
        if vals.size == 1:
            return float(vals[0]) * scale
        if vals.size == 3 and wavelengths is None:
            return {"type": "rgb", "value": [float(v) * scale for v in vals]}
        if wavelengths is None or np.size(wavelengths) != vals.size:
            raise BRDFValueError(
                f"parameter {name!r} has {vals.size} spectral values; pass wavelengths= "
                f"(nm, {vals.size} of them) to export it as a Mitsuba spectrum"
            )
        lam = np.asarray(wavelengths, dtype=float).ravel()
    pairs = ", ".join(
        f"{float(w):g}:{float(v) * scale:.9g}" for w, v in zip(lam, vals, strict=True)
    )
    return {"type": "spectrum", "value": [(float(w), float(v) * scale)
                                          for w, v in zip(lam, vals, strict=True)],
            "_xml": pairs}


class _Exporter:
    def __init__(self, strict: bool, wavelengths):
        self.strict = strict
        self.wavelengths = wavelengths
        self.notes: list[str] = []

    def approx(self, why: str) -> None:
        if self.strict:
            raise BRDFValueError(
                f"no exact Mitsuba 3 equivalent: {why}; allow an approximation (API: "
                "strict=False; `brdf convert` does unless --strict is given)"
            )
        warnings.warn(f"Mitsuba export is approximate: {why}", BRDFWarning, stacklevel=4)
        self.notes.append(why)

    def lobe(self, d: dict, scale: float = 1.0) -> dict:
        kind = d.get("type")
        if kind == "lambert":
            return {"type": "diffuse",
                    "reflectance": self._reflectance(d["albedo"], "albedo", scale)}
        if kind in ("ggx", "beckmann"):
            return self._microfacet(d, scale)
        if kind == "sum":
            return self._sum(d["components"], scale)
        raise BRDFValueError(
            f"model type {kind!r} has no Mitsuba 3 export; supported: lambert, ggx, beckmann "
            "and sums of them"
        )

    def _reflectance(self, value, name, scale):
        tex = _texture(value, name, self.wavelengths, scale)
        if isinstance(tex, float):
            return {"type": "rgb", "value": [tex, tex, tex]}
        return tex

    def _microfacet(self, d: dict, scale: float) -> dict:
        out: dict[str, Any] = {"type": "roughconductor", "distribution": d["type"]}
        if d.get("shadowing", "correlated") != "separable":
            self.approx(f"{d['type']} uses the height-correlated Smith term; Mitsuba's "
                        "roughconductor uses the separable G1(wi) G1(wo)")
        if d.get("anisotropic"):
            out["alpha_u"], out["alpha_v"] = float(d["alpha_x"]), float(d["alpha_y"])
        else:
            out["alpha"] = float(d["alpha"])
        fresnel = d.get("fresnel", "conductor")
        if fresnel == "conductor":
            out["eta"] = _texture(d["eta"], "eta", self.wavelengths)
            out["k"] = _texture(d["k"], "k", self.wavelengths)
        elif fresnel == "dielectric":
            # the conductor Fresnel with k = 0 is the unpolarised dielectric Fresnel for
            # light arriving from outside (eta > 1): exact for a reflection-only coat
            eta = d["eta"]
            if not isinstance(eta, (int, float)) and np.min(_spectral_values(eta)) < 1.0:
                raise BRDFValueError("a dielectric eta below 1 (total internal reflection "
                                     "from outside) has no roughconductor equivalent")
            if isinstance(eta, (int, float)) and eta < 1.0:
                raise BRDFValueError("a dielectric eta below 1 (total internal reflection "
                                     "from outside) has no roughconductor equivalent")
            out["eta"] = _texture(eta, "eta", self.wavelengths)
            out["k"] = 0.0
        elif fresnel == "none":
            out["material"] = "none"
        else:
            raise BRDFValueError(
                f"{d['type']} with fresnel={fresnel!r} has no Mitsuba 3 roughconductor "
                "equivalent (conductor, dielectric and none only)"
            )
        if scale != 1.0:
            out["specular_reflectance"] = scale
        return out

    def _sum(self, comps: list[dict], scale: float) -> dict:
        diffuse = [c for c in comps if c.get("type") == "lambert"]
        rest = [c for c in comps if c.get("type") != "lambert"]
        if not diffuse:
            return self._mean(rest, scale * len(rest))
        albedo = sum(np.asarray(_spectral_values(c["albedo"]), dtype=float) for c in diffuse)
        if len(diffuse) > 1 and any(isinstance(c["albedo"], dict) for c in diffuse):
            raise BRDFValueError("a sum of several lambert lobes with sampled spectra "
                                 "cannot be exported; merge them first")
        merged = {"type": "lambert", "albedo": albedo if albedo.size > 1 else float(albedo)}
        if len(diffuse) == 1:
            merged = diffuse[0]
        if not rest:
            return self.lobe(merged, scale)
        # D + R = (1 - w) [D / (1 - w)] + w [R / w]; Mitsuba rejects reflectances > 1, so
        # w <= 1 - max(albedo * scale) keeps the diffuse texture valid.
        amax = float(np.max(albedo)) * scale
        if amax >= 1.0:
            raise BRDFValueError(
                f"the diffuse albedo reaches {amax:.6g} >= 1; Mitsuba's diffuse cannot hold it "
                "inside a blend (export the lobes separately)"
            )
        w = min(0.5, 0.9 * (1.0 - amax))
        return {"type": "blendbsdf", "weight": w,
                "bsdf_0": self.lobe(merged, scale / (1.0 - w)),
                "bsdf_1": self._mean(rest, scale * len(rest) / w)}

    def _mean(self, comps: list[dict], scale: float) -> dict:
        """Nested blends averaging the lobes, each scaled by ``scale``."""
        lobes = [self.lobe(c, scale) for c in comps]
        node = lobes[-1]
        n = len(lobes)
        for k in range(n - 2, -1, -1):
            m = n - k  # lobes k..n-1 are being averaged
            node = {"type": "blendbsdf", "weight": (m - 1) / m, "bsdf_0": lobes[k],
                    "bsdf_1": node}
        return node


def export_notes(model, *, wavelengths=None) -> list[str]:
    """The approximations a (non-strict) export of ``model`` makes; [] when exact."""
    if callable(getattr(model, "to_mitsuba", None)):
        return []
    d, wl = material_model(model)
    ex = _Exporter(False, wl if wavelengths is None else wavelengths)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BRDFWarning)
        ex.lobe(d)
    return ex.notes


def _strip(node):
    if isinstance(node, dict):
        return {k: _strip(v) for k, v in node.items() if k != "_xml"}
    return node


def to_mitsuba_dict(model, *, strict: bool = True, wavelengths=None,
                    keep_notes: bool = False) -> dict:
    """A Mitsuba 3 BSDF dict (for ``mitsuba.load_dict``) equivalent to ``model``.

    Parameters
    ----------
    model : brdf.models.Model, fit result (material), RGL material or dict
        A model or its ``to_dict()``; a fit's material exports its fitted model (RGB
        channels as ``rgb`` values, bands as spectra); an RGL file becomes Mitsuba's
        own ``measured`` plugin reading that file (exact).
    strict : bool
        Raise on approximate mappings (default) or warn and go on.
    wavelengths : array (L,), optional
        nm of array-valued spectral parameters (not needed for floats, RGB
        3-vectors or sampled spectra).
    keep_notes : bool
        Keep ``"_approximations"`` (a list of reasons) in the dict.

    Returns
    -------
    dict

    Raises
    ------
    BRDFTypeError, BRDFValueError

    Examples
    --------
    >>> to_mitsuba_dict({"type": "lambert", "albedo": 0.5})
    {'type': 'diffuse', 'reflectance': {'type': 'rgb', 'value': [0.5, 0.5, 0.5]}}
    """
    own = getattr(model, "to_mitsuba", None)  # a material Mitsuba reads as it is (RGL)
    if callable(own):
        return own()
    d, wl = material_model(model)
    ex = _Exporter(strict, wl if wavelengths is None else wavelengths)
    out = _strip(ex.lobe(d))
    if keep_notes and ex.notes:
        out["_approximations"] = ex.notes
    return out


def _xml_node(tag: str, name: str | None, node: Any, indent: str) -> list[str]:
    attr = f" name={quoteattr(name)}" if name else ""
    if isinstance(node, bool):
        return [f'{indent}<boolean{attr} value="{str(node).lower()}"/>']
    if isinstance(node, (int, float)):
        return [f'{indent}<float{attr} value="{float(node):.9g}"/>']
    if isinstance(node, str):
        return [f"{indent}<string{attr} value={quoteattr(node)}/>"]
    kind = node["type"]
    if kind == "rgb":
        v = ", ".join(f"{x:.9g}" for x in node["value"])
        return [f'{indent}<rgb{attr} value="{v}"/>']
    if kind == "spectrum":
        pairs = node.get("_xml") or ", ".join(f"{w:g}:{v:.9g}" for w, v in node["value"])
        return [f'{indent}<spectrum{attr} value="{pairs}"/>']
    lines = [f'{indent}<{tag} type="{kind}"{attr}>']
    for key, val in node.items():
        if key in ("type", "_approximations"):
            continue
        child_tag = "bsdf" if isinstance(val, dict) and val.get("type") not in (
            "rgb", "spectrum") else tag
        child_name = None if key.startswith("bsdf_") else key
        lines += _xml_node(child_tag, child_name, val, indent + "    ")
    lines.append(f"{indent}</{tag}>")
    return lines


def to_mitsuba_xml(model, *, strict: bool = True, wavelengths=None, bsdf_id: str | None = None,
                   scene: bool = False) -> str:
    """The same BSDF as Mitsuba 3 XML (a ``<bsdf>`` element, or a whole ``<scene>``).

    Parameters
    ----------
    model, strict, wavelengths
        As for :func:`to_mitsuba_dict`.
    bsdf_id : str, optional
        ``id`` attribute of the top ``<bsdf>`` (to reference it from shapes).
    scene : bool
        Wrap it in ``<scene version="3.0.0">`` so that ``mitsuba.load_file``
        accepts the file on its own.
    """
    own = getattr(model, "to_mitsuba", None)
    if callable(own):
        ex, node = _Exporter(strict, None), own()
    else:
        d, wl = material_model(model)
        ex = _Exporter(strict, wl if wavelengths is None else wavelengths)
        node = ex.lobe(d)
    lines = _xml_node("bsdf", None, node, "    " if scene else "")
    if bsdf_id:
        lines[0] = lines[0].replace("<bsdf ", f"<bsdf id={quoteattr(bsdf_id)} ", 1)
    if ex.notes:
        lines.insert(0, f"{'    ' if scene else ''}<!-- approximate: {'; '.join(ex.notes)} -->")
    if scene:
        lines = ['<scene version="3.0.0">'] + lines + ["</scene>"]
    return "\n".join(lines) + "\n"


def write_mitsuba_xml(path: str | os.PathLike, model, **kwargs) -> None:
    """Write :func:`to_mitsuba_xml` (``scene=True`` by default) to ``path`` atomically."""
    kwargs.setdefault("scene", True)
    text = to_mitsuba_xml(model, **kwargs)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
