"""Sums of lobes: ``create("lambert") + create("ggx")``.

Parameter names stay unique by prefixing each with its component's label: the
model name, with ``_2``, ``_3``... appended to repeated names, e.g.
``"lambert.albedo"``, ``"ggx.alpha"``, ``"ggx_2.alpha"``.  Options stay per
component.  ``to_dict()`` gives ``{"type": "sum", "components": [...]}``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import BRDFTypeError, BRDFValueError
from .base import Model
from .registry import from_dict, register

__all__ = ["Sum"]


@register
class Sum(Model):
    """A sum of component models; f_r is the sum of the components' f_r.

    Parameters
    ----------
    components : sequence of Model or dict
        At least one component; nested sums are flattened.
    **values
        Prefixed parameter values overriding the components' (``"ggx.alpha"``).

    Examples
    --------
    >>> from brdf.models import create
    >>> m = create("lambert", albedo=0.3) + create("ggx", alpha=0.1)
    >>> [p.name for p in m.params][:2]
    ['lambert.albedo', 'ggx.alpha']
    """

    name = "sum"
    _ZERO_BELOW = True  # every component's value is already masked below the horizon

    def __init__(self, components=(), **values) -> None:
        comps: list[Model] = []
        for c in components:
            c = from_dict(c) if isinstance(c, dict) else c
            if not isinstance(c, Model):
                raise BRDFTypeError(
                    f"sum components must be models or dicts; got {type(c).__name__}"
                )
            comps += c.components if isinstance(c, Sum) else [c]
        if not comps:
            raise BRDFValueError("a sum needs at least one component; got none")
        labels, seen = [], {}
        for c in comps:
            seen[c.name] = seen.get(c.name, 0) + 1
            labels.append(c.name if seen[c.name] == 1 else f"{c.name}_{seen[c.name]}")
        self._components = comps
        self._labels = labels
        self._options = {}
        self._params = tuple(
            dataclasses.replace(p, name=f"{lab}.{p.name}")
            for lab, c in zip(labels, comps, strict=True) for p in c.params
        )
        self._values = {
            f"{lab}.{k}": v for lab, c in zip(labels, comps, strict=True)
            for k, v in c.values.items()
        }
        if values:
            new = self.with_values(**values)
            self._values, self._components = new._values, new._components

    @property
    def components(self) -> list[Model]:
        """The component models (with the current values)."""
        return list(self._components)

    @property
    def labels(self) -> list[str]:
        """The parameter-name prefixes of the components, in order."""
        return list(self._labels)

    def _label(self, pname: str) -> str:
        return pname

    def _rebind(self) -> None:
        comps = []
        for lab, c in zip(self._labels, self._components, strict=True):
            vals = {k: self._values[f"{lab}.{k}"] for k in c.values}
            changed = {k: v for k, v in vals.items() if v is not c.values[k]}
            comps.append(c.with_values(**changed) if changed else c)
        self._components = comps

    def _lobe_scale(self) -> float:
        return min(c._lobe_scale() for c in self._components)

    def _anisotropy(self) -> float:
        return min(c._anisotropy() for c in self._components)

    def _lobe_kinds(self) -> tuple[str, ...]:
        kinds = {k for c in self._components for k in c._lobe_kinds()}
        return tuple(k for k in ("diffuse", "glossy", "specular") if k in kinds)

    def _evaluate(self, wi, wo, p, mode, out=None):
        total = None
        for lab, c in zip(self._labels, self._components, strict=True):
            sub = {k: p[f"{lab}.{k}"] for k in c.values}
            f = c._finish(c._evaluate(wi, wo, sub, mode), wi, wo,
                          _shape(wi, sub, mode), wi.dtype)
            total = f if total is None else total + f
        return total

    @property
    def can_sample(self) -> bool:
        """True when every component can sample (the sum samples their mixture)."""
        return all(c.can_sample for c in self._components)

    def _sampling_lobes(self, v):
        """The lobes of every component (see :mod:`brdf.models.sampling_mixture`)."""
        lobes = []
        for lab, c in zip(self._labels, self._components, strict=True):
            lobes += c._sampling_lobes({k: v[f"{lab}.{k}"] for k in c.values})
        return lobes

    def to_dict(self) -> dict:
        return {"type": "sum", "components": [c.to_dict() for c in self._components]}

    def __repr__(self) -> str:
        return " + ".join(repr(c) for c in self._components)


def _shape(wi, p, mode):
    if mode != "spectral":
        return (wi.shape[0],)
    sizes = [np.size(v) for v in p.values() if not isinstance(v, float)]
    return (wi.shape[0], max(sizes) if sizes else 1)
