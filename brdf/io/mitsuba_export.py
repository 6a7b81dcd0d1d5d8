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

Spectral parameters and the target variant.  A float stays a float.  A sampled spectrum
(``{"wavelengths", "values"}``, a fit's bands, an array with ``wavelengths=`` given)
becomes a ``spectrum`` texture held at its end values out to :data:`MITSUBA_RANGE`
(the toolkit holds a sampled material's end bands outside them, a Mitsuba irregular
spectrum is 0 there: a 450/550/650 nm fit under the Cornell light read 1.6 % low in Y
in Mitsuba without this, within the noise with it; Mitsuba converts spectra to RGB in RGB
variants).  RGB channel values
(an RGB material's, or a bare 3-vector of a model without wavelengths) depend on the
``variant`` the export is for:

- RGB variants (``scalar_rgb``, ...; the default): ``rgb`` values, exact (Mitsuba
  evaluates per channel as the toolkit does);
- spectral variants (``variant="scalar_spectral"``, ...): a
  reflectance stays an ``rgb`` colour (Mitsuba upsamples it, Jakob-Hanika 2019, the
  toolkit Mallett-Yuksel 2019), but an index of refraction (``eta``, ``k``) is not a
  colour: it becomes a spectrum through the channels' nominal wavelengths
  (:data:`brdf.materials.rgb.CHANNEL_WAVELENGTHS`, where an RGB fit evaluates its model),
  held at the ends.  As ``rgb`` Mitsuba would upsample 1.8-2.0 as if it were a colour:
  measured on the satin_rosaline lambert+ggx fit under the Cornell light, Y rms 8.7 %
  from the toolkit's render (noise 0.37 %) as ``rgb``, 0.60 % (noise 0.41 %) as spectra.

These hand-overs are listed under ``"_conversions"`` (``keep_notes=True``) and in an XML
comment.  They keep the model's own values where the toolkit evaluates it (an RGB fit at
its channels' wavelengths: 1e-6 in ``scalar_spectral``, tests/integration/test_io_mitsuba.py);
between those wavelengths Mitsuba interpolates eta(λ) where the toolkit upsamples f_r.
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
           "export_notes", "MITSUBA_RANGE", "is_spectral_variant"]

#: the wavelength range (nm) Mitsuba's spectral variants sample
MITSUBA_RANGE = (360.0, 830.0)

#: BSDF parameters that are indices of refraction, not reflectances
_IOR_KEYS = ("eta", "k")


def is_spectral_variant(variant: str) -> bool:
    """True for a Mitsuba spectral variant name (``scalar_spectral``, ``llvm_ad_spectral``,
    or the bare word ``spectral``), False for an RGB or monochrome one."""
    if not isinstance(variant, str) or not any(w in variant for w in ("spectral", "rgb",
                                                                      "mono")):
        raise BRDFValueError(f"variant must name a Mitsuba 3 variant (scalar_rgb, "
                             f"scalar_spectral, ...); got {variant!r}")
    return "spectral" in variant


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


def _held(pairs: list) -> list:
    """(nm, value) pairs extended with their end values out to :data:`MITSUBA_RANGE`."""
    lo, hi = MITSUBA_RANGE
    if pairs[0][0] > lo:
        pairs = [(lo, pairs[0][1])] + pairs
    if pairs[-1][0] < hi:
        pairs = pairs + [(hi, pairs[-1][1])]
    return pairs


def _spectrum(lam, vals, scale: float = 1.0) -> dict:
    """A Mitsuba irregular ``spectrum`` node, held at its ends (see the module doc)."""
    pairs = sorted((float(w), float(v) * scale) for w, v in zip(lam, vals, strict=True))
    return {"type": "spectrum", "value": _held(pairs)}


def _texture(value: Any, name: str, wavelengths, scale: float = 1.0, *,
             channels_as_spectrum: bool = False):
    if isinstance(value, (int, float)):
        return float(value) * scale
    if isinstance(value, dict) and "wavelengths" in value:
        return _spectrum(value["wavelengths"], value["values"], scale)
    vals = np.asarray(value, dtype=float).ravel()
    if vals.size == 1:
        return float(vals[0]) * scale
    if vals.size == 3 and wavelengths is None:  # RGB channel values
        if channels_as_spectrum:
            from ..materials.rgb import CHANNEL_WAVELENGTHS

            return _spectrum(CHANNEL_WAVELENGTHS, vals, scale)
        return {"type": "rgb", "value": [float(v) * scale for v in vals]}
    if wavelengths is None or np.size(wavelengths) != vals.size:
        raise BRDFValueError(
            f"parameter {name!r} has {vals.size} spectral values; pass wavelengths= "
            f"(nm, {vals.size} of them) to export it as a Mitsuba spectrum"
        )
    return _spectrum(np.asarray(wavelengths, dtype=float).ravel(), vals, scale)


class _Exporter:
    def __init__(self, strict: bool, wavelengths, spectral: bool = False):
        self.strict = strict
        self.wavelengths = wavelengths
        self.spectral = spectral  # the target is a spectral variant
        self.notes: list[str] = []  # approximations
        self.conversions: list[str] = []  # exact-in-their-variant hand-overs

    def convert(self, why: str) -> None:
        if why not in self.conversions:
            self.conversions.append(why)

    def texture(self, value, name: str, scale: float = 1.0):
        """A parameter's Mitsuba value, noting the hand-overs (see the module doc)."""
        ior = name in _IOR_KEYS
        tex = _texture(value, name, self.wavelengths, scale,
                       channels_as_spectrum=ior and self.spectral)
        channels = (self.wavelengths is None and not isinstance(value, (int, float, dict))
                    and np.size(value) == 3)
        if isinstance(tex, dict) and tex["type"] == "spectrum":
            lo, hi = MITSUBA_RANGE
            self.convert(f"sampled spectra held at their end values out to {lo:g}-{hi:g} nm "
                         "(Mitsuba's irregular spectra are 0 outside their samples)")
            if channels:
                self.convert("per-channel eta/k handed over as spectra through the "
                             "channels' wavelengths (not as rgb colours)")
        elif isinstance(tex, dict) and channels and self.spectral:
            self.convert("RGB parameters: Mitsuba upsamples them with its own method "
                         "(Jakob-Hanika 2019), the toolkit with Mallett-Yuksel 2019")
        elif isinstance(tex, dict) and channels and ior:
            self.convert("per-channel eta/k as rgb: exact in Mitsuba's RGB variants; a "
                         "spectral variant needs them as spectra (variant='scalar_spectral')")
        return tex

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
        tex = self.texture(value, name, scale)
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
            out["eta"] = self.texture(d["eta"], "eta")
            out["k"] = self.texture(d["k"], "k")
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
            out["eta"] = self.texture(eta, "eta")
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


def _exporter(model, strict: bool, wavelengths, variant) -> tuple[_Exporter, dict]:
    """The exporter for ``model`` and ``variant`` (None: the material's own kind) and the
    model dict it maps."""
    d, wl = material_model(model)
    # only RGB channel values depend on the variant; by default they stay rgb (exact in
    # RGB variants), as a bare 3-vector of a model without wavelengths always has
    spectral = False if variant is None else is_spectral_variant(variant)
    return _Exporter(strict, wl if wavelengths is None else wavelengths, spectral), d


def export_notes(model, *, wavelengths=None, variant: str | None = None) -> list[str]:
    """The approximations a (non-strict) export of ``model`` makes; [] when exact."""
    if callable(getattr(model, "to_mitsuba", None)):
        return []
    ex, d = _exporter(model, False, wavelengths, variant)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BRDFWarning)
        ex.lobe(d)
    return ex.notes


def to_mitsuba_dict(model, *, strict: bool = True, wavelengths=None,
                    keep_notes: bool = False, variant: str | None = None) -> dict:
    """A Mitsuba 3 BSDF dict (for ``mitsuba.load_dict``) equivalent to ``model``.

    Parameters
    ----------
    model : brdf.models.Model, fit result (material), RGL material or dict
        A model or its ``to_dict()``; a fit's material exports its fitted model (RGB
        channels per ``variant``, bands as spectra); an RGL file becomes Mitsuba's own
        ``measured`` plugin reading that file (exact).
    strict : bool
        Raise on approximate mappings (default) or warn and go on.
    wavelengths : array (L,), optional
        nm of array-valued spectral parameters (not needed for floats, RGB
        3-vectors or sampled spectra).
    keep_notes : bool
        Keep ``"_approximations"`` (a list of reasons) and ``"_conversions"`` (the
        hand-overs of the module doc) in the dict.
    variant : str, optional
        The Mitsuba 3 variant the dict is for (``"scalar_rgb"``, ``"scalar_spectral"``,
        ... or ``"rgb"`` / ``"spectral"``): a spectral one gets eta/k of RGB channels as
        spectra.  Default: RGB channel values as ``rgb`` (an RGB variant); everything
        else is the same in both.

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
    ex, d = _exporter(model, strict, wavelengths, variant)
    out = ex.lobe(d)
    if keep_notes and ex.notes:
        out["_approximations"] = ex.notes
    if keep_notes and ex.conversions:
        out["_conversions"] = ex.conversions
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
        pairs = ", ".join(f"{w:g}:{v:.9g}" for w, v in node["value"])
        return [f'{indent}<spectrum{attr} value="{pairs}"/>']
    lines = [f'{indent}<{tag} type="{kind}"{attr}>']
    for key, val in node.items():
        if key in ("type", "_approximations", "_conversions"):
            continue
        child_tag = "bsdf" if isinstance(val, dict) and val.get("type") not in (
            "rgb", "spectrum") else tag
        child_name = None if key.startswith("bsdf_") else key
        lines += _xml_node(child_tag, child_name, val, indent + "    ")
    lines.append(f"{indent}</{tag}>")
    return lines


#: the renderable scene around the material (:func:`to_mitsuba_xml` ``render=True``): a unit
#: sphere at the origin seen from +z by a 30 degree perspective camera (the sphere fills
#: 75 % of the frame), a directional light from (1, 1, 1) of irradiance pi (a white
#: diffuser facing it has radiance 1, the toolkit's intensity 1) and a uniform sky of
#: radiance SKY (the background's value; it also lights the sphere's shadowed side).
#: ``mitsuba -m scalar_rgb -D spp=16 -D res=64 scene.xml`` renders it with 16 samples a
#: pixel at 64 x 64 (Mitsuba's default variant may be an LLVM one, which needs libLLVM).
SKY = 0.05
_SCENE_HEAD = """\
    <default name="spp" value="64"/>
    <default name="res" value="256"/>
    <integrator type="path">
        <integer name="max_depth" value="4"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <emitter type="directional">
        <vector name="direction" value="-1, -1, -1"/>
        <rgb name="irradiance" value="3.14159265"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="{sky}"/>
    </emitter>"""
_SCENE_TAIL = """\
    <shape type="sphere">
        <ref id={ref}/>
    </shape>"""


def to_mitsuba_xml(model, *, strict: bool = True, wavelengths=None, bsdf_id: str | None = None,
                   scene: bool = False, render: bool = False,
                   variant: str | None = None) -> str:
    """The same BSDF as Mitsuba 3 XML: a ``<bsdf>`` element, or a whole ``<scene>``.

    Parameters
    ----------
    model, strict, wavelengths, variant
        As for :func:`to_mitsuba_dict`; the variant is named in a comment.
    bsdf_id : str, optional
        ``id`` attribute of the top ``<bsdf>`` (to reference it from shapes; a
        renderable scene names it ``"material"`` unless given).
    scene : bool
        Wrap it in ``<scene version="3.0.0">`` so that ``mitsuba.load_file``
        accepts the file on its own.
    render : bool
        With ``scene``: a scene Mitsuba renders as it is (``mitsuba -m scalar_rgb
        scene.xml``): the
        material on a unit sphere, a directional light, a uniform sky of radiance
        :data:`SKY`, a perspective camera with an ``hdrfilm`` and a ``path`` integrator
        (see :data:`SKY`); ``False``: the ``<bsdf>`` alone in the scene.

    Examples
    --------
    >>> print(to_mitsuba_xml({"type": "lambert", "albedo": 0.5}))
    <bsdf type="diffuse">
        <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
    </bsdf>
    <BLANKLINE>
    """
    if render and not scene:
        raise BRDFValueError("render=True needs scene=True (a renderable scene is a <scene>)")
    own = getattr(model, "to_mitsuba", None)
    if callable(own):
        ex, node = _Exporter(strict, None), own()
    else:
        ex, d = _exporter(model, strict, wavelengths, variant)
        node = ex.lobe(d)
    pad = "    " if scene else ""
    lines = _xml_node("bsdf", None, node, pad)
    if render and not bsdf_id:
        bsdf_id = "material"
    if bsdf_id:
        lines[0] = lines[0].replace("<bsdf ", f"<bsdf id={quoteattr(bsdf_id)} ", 1)
    if ex.conversions:
        lines.insert(0, f"{pad}<!-- hand-over: {'; '.join(ex.conversions)} -->")
    if ex.notes:
        lines.insert(0, f"{pad}<!-- approximate: {'; '.join(ex.notes)} -->")
    if render:
        what = (f"{pad}<!-- the material on a unit sphere under a directional light and a "
                f"uniform sky ({SKY:g}); render with `mitsuba -m {variant or 'scalar_rgb'} "
                "scene.xml` -->")
        lines = ([what] + _SCENE_HEAD.format(sky=f"{SKY:g}").splitlines() + lines
                 + _SCENE_TAIL.format(ref=quoteattr(bsdf_id)).splitlines())
    if scene:
        lines = ['<scene version="3.0.0">'] + lines + ["</scene>"]
    return "\n".join(lines) + "\n"


def write_mitsuba_xml(path: str | os.PathLike, model, **kwargs) -> None:
    """Write :func:`to_mitsuba_xml` to ``path`` atomically: a renderable scene by default
    (``scene=True, render=True``); ``render=False`` for the ``<bsdf>`` alone in a scene."""
    kwargs.setdefault("scene", True)
    kwargs.setdefault("render", kwargs["scene"])
    text = to_mitsuba_xml(model, **kwargs)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
