"""Light sources: CIE illuminants, daylight at any CCT, blackbodies, LEDs, lasers, files.

Every light is a :class:`~spectra.spectrum.Spectrum` of relative spectral power
(the CIE tables as colour-science ships them; generated lights normalised to a peak
of 1) unless scaled with ``illuminance=`` (lux, the spectrum then is spectral
irradiance in W m^-2 nm^-1) or ``Y=`` (the light's own tristimulus Y,
``∫ S(λ) ȳ(λ) dλ`` with λ in nm, CIE 1931 2°).
"""

from __future__ import annotations

import functools
import os
import re
from pathlib import Path
from typing import Any

import colour
import numpy as np

from brdf.checks import as_float_array, check_in_range, did_you_mean
from brdf.errors import BRDFKeyError, BRDFTypeError, BRDFValueError

from ._cache import bound_colour_caches, register
from .spectrum import Spectrum

__all__ = ["light", "light_names", "check_light"]

_K_M = 683.002  # lm/W, luminous efficacy at 555 nm (colour-science's constant)
_GENERATED_SHAPE = colour.SpectralShape(360, 830, 1)
_FILE_SUFFIXES = (".csv", ".txt", ".tsv", ".dat", ".spd")
_D_CCT = re.compile(r"^d\s*(\d{4,5})\s*k?$")


def _table() -> dict[str, tuple[str, str]]:
    """lower-case name -> (dataset, exact key) for every shipped illuminant/light source."""
    out: dict[str, tuple[str, str]] = {}
    for key in colour.SDS_LIGHT_SOURCES:
        out[key.lower()] = ("light source", key)
    for key in colour.SDS_ILLUMINANTS:  # illuminants win on a name clash
        out[key.lower()] = ("illuminant", key)
    return out


_NAMES = _table()


def light_names() -> list[str]:
    """Every name :func:`light` accepts besides the generators and file paths."""
    return sorted({key for _, key in _NAMES.values()}) + [
        "D<cct> (e.g. D5000)", "daylight (cct=)", "blackbody (T=)", "led (peak=, width=)",
        "laser (peak=, width=)",
    ]


def check_light(spd: Spectrum, name: str = "light") -> Spectrum:
    """Raise unless ``spd`` is a Spectrum with no negative power."""
    if not isinstance(spd, Spectrum):
        raise BRDFTypeError(f"{name} must be a spectra.Spectrum; got {type(spd).__name__}")
    neg = spd.values < 0
    if neg.any():
        i = int(np.argmax(neg))
        raise BRDFValueError(
            f"{name} {spd.name!r} has negative spectral power: {int(neg.sum())} sample(s), "
            f"the first {spd.values[i]!r} at {spd.wavelengths[i]:g} nm; expected values >= 0"
        )
    return spd


def _take(kw: dict, *names: str, default: Any = None) -> Any:
    for n in names:
        if n in kw:
            return kw.pop(n)
    return default


@register
@functools.lru_cache(maxsize=128)
def _shipped(dataset: str, key: str) -> Spectrum:
    table = colour.SDS_ILLUMINANTS if dataset == "illuminant" else colour.SDS_LIGHT_SOURCES
    return Spectrum.from_sd(table[key], name=key)  # copies: never aligns the shipped object


@register
@functools.lru_cache(maxsize=128)
def _daylight(cct: float) -> Spectrum:
    check_in_range(cct, "cct", 4000, 25000)
    xy = colour.temperature.CCT_to_xy_CIE_D(float(cct))
    sd = colour.sd_CIE_illuminant_D_series(xy)
    return Spectrum.from_sd(sd, name=f"D{float(cct):g}")


@register
@functools.lru_cache(maxsize=128)
def _blackbody(temperature: float) -> Spectrum:
    check_in_range(temperature, "T", 0, None, lo_open=True)
    with np.errstate(over="ignore"):  # exp(hc/λkT) overflows for T below ~50 K: power 0
        sd = colour.sd_blackbody(float(temperature), _GENERATED_SHAPE)
    vals = np.array(sd.values)
    peak = vals.max()
    if not np.isfinite(peak) or peak <= 0:
        raise BRDFValueError(
            f"T={temperature!r} K gives no finite power at 360-830 nm; expected T >~ 100 K"
        )
    return Spectrum(sd.wavelengths, vals / peak, name=f"blackbody {float(temperature):g} K")


def _led(peaks: Any, widths: Any, ratios: Any) -> Spectrum:
    peaks = np.atleast_1d(as_float_array(peaks, "peak"))
    widths = np.broadcast_to(np.atleast_1d(as_float_array(widths, "width")), peaks.shape)
    check_in_range(peaks, "peak", 0, None, lo_open=True)
    check_in_range(widths, "width", 0.01, 200.0)
    ratios = np.ones_like(peaks) if ratios is None else np.broadcast_to(
        np.atleast_1d(as_float_array(ratios, "ratios")), peaks.shape)
    check_in_range(ratios, "ratios", 0, None)
    step = min(1.0, float(widths.min()) / 10)
    shape = colour.SpectralShape(360, 830, step)
    # Sum single LEDs ourselves: colour 0.4.7's sd_multi_leds_Ohno2005 drops the shape
    # for the single peaks and returns NaN for any non-default shape.
    vals = np.zeros(len(shape.wavelengths))
    for p, w, r in zip(peaks, widths, ratios, strict=True):
        vals += r * np.array(
            colour.colorimetry.sd_single_led_Ohno2005(float(p), float(w), shape=shape).values
        )
    vals[0] = vals[-1] = 0.0  # exact zeros at 360 and 830 nm: held constant beyond them
    peak = vals.max()
    if peak <= 0:
        raise BRDFValueError(f"LED peaks {peaks.tolist()} nm carry no power at 360-830 nm")
    label = "LED " + "+".join(f"{p:g}" for p in peaks)
    return Spectrum(shape.wavelengths, vals / peak, name=label,
                    interpolation="linear" if step < 1 else "auto")


def _laser(peaks: Any, widths: Any, ratios: Any) -> Spectrum:
    peaks = np.atleast_1d(as_float_array(peaks, "peak"))
    widths = np.broadcast_to(np.atleast_1d(as_float_array(widths, "width")), peaks.shape)
    check_in_range(peaks, "peak", 0, None, lo_open=True)
    check_in_range(widths, "width", 1e-3, 100.0)
    ratios = np.ones_like(peaks) if ratios is None else np.broadcast_to(
        np.atleast_1d(as_float_array(ratios, "ratios")), peaks.shape)
    check_in_range(ratios, "ratios", 0, None)
    lo = float(np.min(peaks - 4 * widths))
    if lo <= 0:
        raise BRDFValueError(
            f"laser peak {peaks.min():g} nm with width {widths.max():g} nm reaches "
            f"{lo:g} nm; expected peak > 4 x width"
        )
    # Each line sampled at width/20 over +-4 FWHM; between lines the power is 0.
    wl = np.unique(np.concatenate(
        [p + w * np.linspace(-4.0, 4.0, 161) for p, w in zip(peaks, widths, strict=True)]))
    sigma = widths / (2 * np.sqrt(2 * np.log(2)))
    vals = np.sum(
        ratios * np.exp(-0.5 * ((wl[:, None] - peaks) / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi)),
        axis=1,
    )
    if not vals.max() > 0:
        raise BRDFValueError(f"laser ratios must not all be 0; got {ratios.tolist()}")
    vals /= vals.max()
    vals[0] = vals[-1] = 0.0  # exact zeros at the ends: held constant beyond them
    label = "laser " + "+".join(f"{p:g}" for p in peaks)
    return Spectrum(wl, vals, name=label, interpolation="linear")


def _scale(spd: Spectrum, illuminance: Any, y: Any, scale: Any) -> Spectrum:
    given = [v is not None for v in (illuminance, y, scale)]
    if sum(given) > 1:
        raise BRDFValueError("pass at most one of illuminance=, Y=, scale=")
    if scale is not None:
        check_in_range(scale, "scale", 0, None)
        return spd.scaled(float(scale))
    if illuminance is None and y is None:
        return spd
    from .weights import light_tristimulus  # late: weights imports lights' checks

    target = illuminance if illuminance is not None else y
    label = "illuminance" if illuminance is not None else "Y"
    check_in_range(target, label, 0, None)
    current = light_tristimulus(spd)[1] * (_K_M if illuminance is not None else 1.0)
    if current <= 0:
        raise BRDFValueError(
            f"cannot scale light {spd.name!r} to {label}={target!r}: it has no visible power"
        )
    return spd.scaled(float(target) / current)


def _looks_like_path(text: str) -> bool:
    return (os.sep in text or "/" in text or text.lower().endswith(_FILE_SUFFIXES)
            or Path(text).is_file())


def light(name_or_path: str | os.PathLike | Spectrum, **kw: Any) -> Spectrum:
    """A light source's relative spectral power distribution.

    Parameters
    ----------
    name_or_path : str, path or Spectrum
        Case-insensitive: any CIE illuminant colour-science ships (``"A"``,
        ``"D65"``, ``"FL3.15"``, ``"HP1"``, ``"LED-B3"``, ...) and its other light
        sources; ``"D5000"`` or ``"daylight"`` with ``cct=`` (CIE daylight,
        4000-25000 K); ``"blackbody"`` with ``T=`` (K); ``"led"`` with ``peak=``
        (nm), ``width=`` (Ohno's half spectral width Δλ0.5 in nm, default 20) and
        optional ``ratios=`` (Ohno 2005 model as in colour-science; several peaks
        allowed); ``"laser"`` with ``peak=``, ``width=`` (FWHM, nm, default 1,
        Gaussian profile sampled at width/20, several lines allowed); a CSV path
        (``column=`` picks a column; linear interpolation between its samples, as
        colour-science's shipped illuminants and Mitsuba's spectra use, unless
        ``interpolation=`` says otherwise); or a Spectrum (checked, optionally scaled).
    illuminance : float, optional
        Scale to this illuminance in lux (E_v = 683 ∫ S ȳ dλ).
    Y : float, optional
        Scale so that ∫ S(λ) ȳ(λ) dλ = Y (λ in nm).
    scale : float, optional
        Multiply by this factor.

    Returns
    -------
    Spectrum

    Raises
    ------
    BRDFKeyError
        Unknown name (the message suggests the closest names).
    BRDFValueError
        Negative power, parameters out of range.
    BRDFTypeError
        Unexpected keyword arguments.

    Examples
    --------
    >>> light("fl2").name
    'FL2'
    >>> round(float(light("d5000").interp(560.0)), 1)
    100.0
    """
    illuminance = _take(kw, "illuminance", "lux")
    y = _take(kw, "Y", "y")
    scale = _take(kw, "scale")
    if isinstance(name_or_path, colour.SpectralDistribution):
        spd = Spectrum.from_sd(name_or_path)
    elif isinstance(name_or_path, Spectrum):
        spd = name_or_path
    elif isinstance(name_or_path, os.PathLike) or (
        isinstance(name_or_path, str) and _looks_like_path(name_or_path)
        and name_or_path.lower() not in _NAMES
    ):
        spd = Spectrum.from_csv(name_or_path, column=_take(kw, "column"),
                                interpolation=_take(kw, "interpolation", default="linear"))
    elif isinstance(name_or_path, str):
        spd = _by_name(name_or_path, kw)
    else:
        raise BRDFTypeError(
            f"name_or_path must be a light name, a file path or a Spectrum; "
            f"got {type(name_or_path).__name__}"
        )
    if kw:
        raise BRDFTypeError(
            f"light({name_or_path!r}) got unexpected keyword argument(s) {sorted(kw)}"
        )
    bound_colour_caches()
    return check_light(_scale(check_light(spd), illuminance, y, scale))


def _by_name(name: str, kw: dict) -> Spectrum:
    key = name.strip().lower()
    if key in ("daylight", "d", "d series", "cie d"):
        cct = _take(kw, "cct", "CCT")
        if cct is None:
            raise BRDFValueError(f"light({name!r}) needs cct= (K, 4000-25000)")
        return _daylight(float(as_float_array(cct, "cct")))
    if key in ("blackbody", "planck", "planckian"):
        t = _take(kw, "T", "temperature", "cct")
        if t is None:
            raise BRDFValueError(f"light({name!r}) needs T= (temperature in K)")
        return _blackbody(float(as_float_array(t, "T")))
    if key == "led":
        peak = _take(kw, "peak", "peaks")
        if peak is None:
            raise BRDFValueError("light('led') needs peak= (nm)")
        return _led(peak, _take(kw, "width", "half_spectral_width", default=20.0),
                    _take(kw, "ratios"))
    if key == "laser":
        peak = _take(kw, "peak", "peaks")
        if peak is None:
            raise BRDFValueError("light('laser') needs peak= (nm)")
        return _laser(peak, _take(kw, "width", "fwhm", default=1.0), _take(kw, "ratios"))
    if key in _NAMES:
        return _shipped(*_NAMES[key])
    match = _D_CCT.match(key)
    if match:
        return _daylight(float(match.group(1)))
    candidates = sorted({k for _, k in _NAMES.values()}) + ["daylight", "blackbody", "led",
                                                             "laser"]
    hint = did_you_mean(key, candidates, n=4, cutoff=0.4, ignore_case=True)
    hint = f"; {hint}" if hint else ""
    raise BRDFKeyError(
        f"light {name!r} is unknown{hint} (light_names() lists all; a file path needs a "
        f"'/' or a suffix such as .csv)"
    )
