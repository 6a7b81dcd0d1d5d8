"""Measurement datasets and the synthetic gonioreflectometer.

Data flow: a *source* (model, store table, spatially varying material or
function) is measured over a :class:`~brdf.measure.plans.Plan` by an
:class:`Instrument` with a :class:`NoiseModel`; :func:`simulate` returns a
:class:`Dataset` (scattered samples with standard uncertainties and
provenance), :func:`generate` also writes it to HDF5.

- :mod:`brdf.measure.dataset`      the Dataset type, :func:`open`
- :mod:`brdf.measure.hdf5`         its HDF5 format (``brdf-measurement``, schema 1)
- :mod:`brdf.measure.plans`        in-plane, grid, Fibonacci, 4-axis goniometer, pairs
- :mod:`brdf.measure.goniometer`   arm positions, reach, limits
- :mod:`brdf.measure.sources`      model / table / SVBRDF / function ground truths
- :mod:`brdf.measure.instrument`   light, responsivity, apertures, alignment
- :mod:`brdf.measure.optics`       cone quadrature, frames, rotations
- :mod:`brdf.measure.spectrometer` band integration
- :mod:`brdf.measure.noise`        shot/read/dark/gain/stray/saturation
- :mod:`brdf.measure.campaign`     :func:`simulate`, :func:`generate`
- :mod:`brdf.measure.specs`        text specs (degrees) for the CLI and scripts
- :mod:`brdf.measure.truth`        ground truth for recovery tests and benchmarks (MERL-fit
                                   materials, lobe-dense pair plans, Gaussian noise)
"""

from . import plans
from .campaign import DEFAULT_FOLDER, generate, simulate
from .dataset import FLAG_BELOW_HORIZON, FLAG_SATURATED, Dataset, open
from .instrument import Instrument
from .noise import NoiseModel
from .plans import GoniometerLimits, Plan
from .sources import SpatiallyVarying, as_source
from .spectrometer import Bands

__all__ = [
    "Dataset", "open", "FLAG_SATURATED", "FLAG_BELOW_HORIZON",
    "plans", "Plan", "GoniometerLimits",
    "Instrument", "Bands", "NoiseModel",
    "SpatiallyVarying", "as_source",
    "simulate", "generate", "DEFAULT_FOLDER",
]
