"""Spectral BRDF toolkit: measure -> store -> fit -> render.

Sub-packages, in data-flow order:

- :mod:`brdf.geometry`  frames, angles <-> vectors, half/difference coordinates
- :mod:`brdf.store`     tabulated BRDFs over named axes, symmetry reductions, HDF5
- :mod:`brdf.models`    analytic reflectance models with spectral parameters
- :mod:`brdf.measure`   measurement datasets and the synthetic goniometer
- :mod:`brdf.fit`       least squares and Bayesian estimation
- :mod:`brdf.render`    spectral rendering under non-white lights
- :mod:`brdf.io`        foreign formats (RGL .bsdf, MERL .binary, Mitsuba export)

Spectral quantities (lights, observers, colour) live in the sibling package
:mod:`spectra`.

Importing :mod:`brdf` imports none of them (``brdf --version`` stays instant):
``brdf.fit`` and the others load on first attribute access (PEP 562), and
``brdf.__version__`` is read from the installed metadata when first asked for.
"""

from __future__ import annotations

from ._jit import configure_cache

configure_cache()  # before any sub-module imports numba: the kernels' on-disk cache

_SUBMODULES = ("atomic", "bench", "checks", "cli", "demo", "errors", "fit", "formats",
               "geometry", "io", "jit", "materials", "measure", "models", "plots", "render",
               "store", "timestamps", "traits", "verdict")

__all__ = ["__version__"]  # the sub-modules load on first access; `import *` stays light


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("brdf-toolkit")
    except PackageNotFoundError:  # running from a source tree that is not installed
        return "0.0.0+unknown"


def __getattr__(name: str):
    if name == "__version__":
        value = globals()["__version__"] = _version()
        return value
    if name in _SUBMODULES:
        from importlib import import_module

        return import_module(f"{__name__}.{name}")  # binds the attribute as a side effect
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__) | set(_SUBMODULES))
