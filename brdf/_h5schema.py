"""Declarative schemas of the toolkit's HDF5 files, checked by one function.

A reader opens a file through :func:`brdf._hdf5.open_untrusted` (the file is sound
HDF5 and of the right kind), then calls :func:`check` with the schema of each group
it reads: what every attribute and dataset must hold (type, dtype, shape, value range,
JSON structure) *before* the reader indexes anything.  Shapes are written with named
dimensions (``("nx", "ny", "P")``): a name is bound by its first use, by an integer
attribute (``Attr(int, dim="nwalkers")``) or by a JSON list's length
(``J(list, dim="P")``), and every later use must agree.  A value range may name a
dimension (``range=(0, "steps")``: an iteration count cannot pass the stored length).

Every violation is one :class:`~brdf.errors.BRDFFormatError` naming the file, the
field, what it holds and what was expected; it quotes at most 60 characters of the
file's content.

Examples
--------
>>> spec = Group(attrs={"n": Attr(int, dim="n")},
...              datasets={"x": Array("f", ("n",))})
>>> # check(h5group, spec, "'f.h5'") -> Checked(dims={"n": ...}, attrs=..., arrays=...)
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._hdf5 import require_memory
from .errors import BRDFFormatError

__all__ = ["J", "Attr", "Array", "Group", "Checked", "check", "show", "MAX_BANDS"]

MAX_BANDS = 100_000  # a wavelength axis longer than this is not a toolkit file's

_NONE = type(None)
_NAMES = {dict: "an object", list: "a list", str: "a string", int: "an integer",
          float: "a number", bool: "true/false", _NONE: "null"}
_KINDS = {"f": "float", "i": "integer", "u": "unsigned integer", "b": "boolean",
          "iu": "integer", "biu": "integer or boolean", "fiu": "number", "str": "string"}


@dataclass(frozen=True)
class J:
    """A JSON value: its Python types, and for an object its keys, for a list its items.

    ``float`` admits integers too and only finite values; ``int`` excludes booleans.
    ``dim`` binds (or checks) a named dimension to a list's length.
    """

    types: tuple | type
    keys: dict = field(default_factory=dict)
    items: J | None = None
    dim: str | None = None
    optional: bool = False  # as a key: may be absent

    def names(self) -> str:
        types = self.types if isinstance(self.types, tuple) else (self.types,)
        return " or ".join(_NAMES.get(t, t.__name__) for t in types)


@dataclass(frozen=True)
class Attr:
    """An attribute: ``int``, ``float``, ``bool``, ``str``, ``"json"`` (a JSON text whose
    value matches ``json``) or ``"array"`` (numeric, ``kinds`` and ``shape``)."""

    type: Any
    optional: bool = False
    dim: str | None = None
    range: tuple | None = None  # (lo, hi) inclusive; each a number or a dimension name
    choices: tuple | None = None
    json: J | None = None
    kinds: str = "fiu"
    shape: tuple | None = None


@dataclass(frozen=True)
class Array:
    """A dataset: dtype kinds (``"f"``, ``"iu"``, ``"biu"``, ``"str"``...), shape (one tuple
    or a list of alternatives), and checks on its values, which read it."""

    kinds: str
    shape: tuple | list
    optional: bool = False
    range: tuple | None = None
    finite: bool = False
    increasing: bool = False  # strictly, along the only axis
    resizable: bool = False  # chunked, first axis unlimited (appended to in place)
    read: bool = False  # return the values in Checked.arrays
    like: str | None = None  # the same shape as this sibling dataset
    min_size: int = 0
    max_size: int | None = None  # e.g. a band axis: far fewer values than any budget allows


@dataclass(frozen=True)
class Group:
    attrs: dict = field(default_factory=dict)
    datasets: dict = field(default_factory=dict)
    optional: bool = False


@dataclass
class Checked:
    """What :func:`check` found: bound dimensions, attribute values (JSON decoded) and the
    datasets it read."""

    dims: dict
    attrs: dict
    arrays: dict


def show(value: Any) -> str:
    """A value described for an error message: at most 60 characters of any content."""
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    if isinstance(value, str):
        return repr(value[:60]) + ("..." if len(value) > 60 else "")
    if isinstance(value, np.ndarray) and value.shape != ():
        return f"an array of {value.dtype} of shape {value.shape}"
    if isinstance(value, np.generic | np.ndarray):
        value = value.item() if value.dtype.kind in "biufc" else value
    if isinstance(value, bool | int | float | _NONE):
        return repr(value)[:60]
    return f"a {type(value).__name__}"


class _Fail(Exception):
    def __init__(self, where: str, held: str | None, expected: str):  # held None: missing
        super().__init__(where)
        self.where, self.held, self.expected = where, held, expected


def _bind(dims: dict, name: str, n: int, where: str) -> None:
    if name in dims and dims[name] != n:
        raise _Fail(where, f"length {n}", f"length {dims[name]} (dimension {name!r}, as "
                    f"{_origin(dims, name)})")
    dims[name] = n
    dims.setdefault("__from__", {}).setdefault(name, where)


def _origin(dims: dict, name: str) -> str:
    return dims.get("__from__", {}).get(name, "elsewhere in the file")


def _json(value: Any, spec: J, where: str, dims: dict) -> None:
    types = spec.types if isinstance(spec.types, tuple) else (spec.types,)
    ok = False
    for t in types:
        if t is float:
            ok = (isinstance(value, int | float) and not isinstance(value, bool)
                  and math.isfinite(value))
        elif t is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        else:
            ok = isinstance(value, t)
        if ok:
            break
    if not ok:
        raise _Fail(where, show(value) if not isinstance(value, dict | list) else
                    _NAMES[type(value)], spec.names())
    if isinstance(value, dict):
        for key, sub in spec.keys.items():
            if key not in value:
                if sub.optional:
                    continue
                raise _Fail(f"{where}[{key!r}]", None, sub.names())
            _json(value[key], sub, f"{where}[{key!r}]", dims)
    if isinstance(value, list):
        if spec.dim is not None:
            _bind(dims, spec.dim, len(value), where)
        if spec.items is not None:
            for i, item in enumerate(value):
                _json(item, spec.items, f"{where}[{i}]", dims)


def _text(value: Any, where: str) -> str:
    if isinstance(value, np.bytes_ | bytes):
        try:
            return bytes(value).decode("utf-8")
        except UnicodeDecodeError:
            raise _Fail(where, "bytes that are not UTF-8", "a text") from None
    if isinstance(value, str):
        return value
    raise _Fail(where, show(value), "a text")


def _attr(obj, name: str, spec: Attr, dims: dict, deferred: list) -> Any:
    where = f"attribute {name!r} of {obj.name!r}"
    try:
        present = name in obj.attrs
        value = obj.attrs[name] if present else None
    except (OSError, RuntimeError, KeyError, TypeError, ValueError) as exc:
        raise _Fail(where, f"unreadable data ({type(exc).__name__})", "a readable value") \
            from None
    if not present:
        if spec.optional:
            return None
        raise _Fail(where, None, _attr_expected(spec))
    t = spec.type
    if t in (int, float, bool):
        arr = np.asarray(value)
        kinds = {int: "iu", float: "fiu", bool: "b"}[t]
        if arr.shape != () or arr.dtype.kind not in kinds:
            raise _Fail(where, show(value), _attr_expected(spec))
        value = arr.item()
        if t is float and not math.isfinite(value):
            raise _Fail(where, show(value), "a finite number")
        if t is int:
            value = int(value)
    elif t is str:
        value = _text(value, where)
    elif t == "json":
        text = _text(value, where)
        try:
            value = json.loads(text)
        except (ValueError, RecursionError):
            raise _Fail(where, "text that is not valid JSON", _attr_expected(spec)) from None
        _json(value, spec.json or J((dict, list, str, int, float, bool, _NONE)), where, dims)
    elif t == "array":
        arr = np.asarray(value)
        if arr.dtype.kind not in spec.kinds or (spec.shape is not None
                                                and len(arr.shape) != len(spec.shape)):
            raise _Fail(where, show(value), _attr_expected(spec))
        for k, s in enumerate(spec.shape or ()):
            if isinstance(s, int) and arr.shape[k] != s:
                raise _Fail(where, show(value), _attr_expected(spec))
            if isinstance(s, str):
                _bind(dims, s, arr.shape[k], where)
        value = arr
    if spec.choices is not None and value not in spec.choices:
        raise _Fail(where, show(value), f"one of {spec.choices}")
    if spec.dim is not None:
        if not isinstance(value, int) or value < 0:
            raise _Fail(where, show(value), "a length (an integer >= 0)")
        _bind(dims, spec.dim, value, where)
    if spec.range is not None:
        arr = np.asarray(value)
        if arr.dtype.kind in "biuf" and arr.size:
            deferred.append((where, (arr.min().item(), arr.max().item()) if arr.shape else
                             arr.item(), spec.range))
    return value


def _attr_expected(spec: Attr) -> str:
    t = spec.type
    if t == "json":
        return f"a JSON text of {(spec.json.names() if spec.json else 'a value')}"
    if t == "array":
        return f"an array of {_KINDS.get(spec.kinds, spec.kinds)} of shape {spec.shape}"
    return {int: "an integer scalar", float: "a finite number", bool: "a boolean scalar",
            str: "a text"}[t]


def _dtype_ok(ds, kinds: str) -> bool:
    import h5py

    if kinds == "str":
        return h5py.check_string_dtype(ds.dtype) is not None
    return ds.dtype.kind in kinds and ds.dtype.names is None and ds.dtype.subdtype is None


def _shape_ok(shape: tuple, want: tuple, dims: dict) -> bool:
    if len(shape) != len(want):
        return False
    for n, w in zip(shape, want, strict=True):
        if isinstance(w, int) and n != w:
            return False
        if isinstance(w, str) and w in dims and dims[w] != n:
            return False
    return True


def _shape_text(want: tuple, dims: dict) -> str:
    parts = [str(dims[w]) if isinstance(w, str) and w in dims else
             (w if isinstance(w, str) else str(w)) for w in want]
    return "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"


def _dataset(obj, name: str, spec: Array, dims: dict, arrays: dict):
    """Check a dataset's dtype and shape (metadata only); the dataset if its values are
    needed, else None."""
    import h5py

    where = f"dataset {(obj.name.rstrip('/') + '/' + name)!r}"
    try:
        ds = obj.get(name)
    except (OSError, RuntimeError, KeyError, ValueError) as exc:
        raise _Fail(where, f"an unreadable object ({type(exc).__name__})", "a dataset") \
            from None
    if ds is None:
        if spec.optional:
            return None
        raise _Fail(where, None, "a dataset")
    if not isinstance(ds, h5py.Dataset):
        raise _Fail(where, "a group", "a dataset")
    if not _dtype_ok(ds, spec.kinds):
        raise _Fail(where, f"{ds.dtype}", f"{_KINDS.get(spec.kinds, spec.kinds)} values")
    wants = spec.shape if isinstance(spec.shape, list) else [spec.shape]
    if spec.like is not None and spec.like in arrays.get("__shapes__", {}):
        wants = [arrays["__shapes__"][spec.like]]
    shape = tuple(int(n) for n in (ds.shape or ()))
    match = next((w for w in wants if _shape_ok(shape, w, dims)), None)
    if match is None:
        named = dict.fromkeys(w for want in wants if len(want) == len(shape)
                              for n, w in zip(shape, want, strict=True)
                              if isinstance(w, str) and w in dims and dims[w] != n)
        why = "".join(f"; {w} = {dims[w]} from {_origin(dims, w)}" for w in named)
        raise _Fail(where, f"shape {shape}", " or ".join(
            "shape " + _shape_text(w, dims) for w in wants) + why)
    for n, w in zip(shape, match, strict=True):
        if isinstance(w, str):
            _bind(dims, w, n, where)
    arrays.setdefault("__shapes__", {})[name] = shape
    if int(np.prod(shape)) < spec.min_size:
        raise _Fail(where, f"shape {shape}", f"at least {spec.min_size} values")
    if spec.max_size is not None and int(np.prod(shape)) > spec.max_size:
        raise _Fail(where, f"shape {shape}", f"at most {spec.max_size} values")
    if spec.resizable and (ds.chunks is None or not ds.maxshape or ds.maxshape[0] is not None):
        raise _Fail(where, "a fixed-size dataset", "a resizable (chunked) dataset")
    return ds if (spec.read or spec.range or spec.finite or spec.increasing) else None


def _values(ds, name: str, spec: Array, deferred: list, arrays: dict, label: str) -> None:
    from ._hdf5 import read

    where = f"dataset {ds.name!r}"
    values = read(ds, label)
    if spec.kinds == "str":
        values = np.array([v.decode("utf-8", "replace") if isinstance(v, bytes) else str(v)
                           for v in np.ravel(values)], dtype=object).reshape(np.shape(values))
    elif spec.finite and not np.all(np.isfinite(values)):
        raise _Fail(where, "non-finite values (NaN or infinity)", "finite values")
    if spec.increasing and values.size > 1 and not np.all(np.diff(values) > 0):
        raise _Fail(where, "values that are not increasing", "strictly increasing values")
    if spec.range is not None and values.size:
        deferred.append((where, (values.min().item(), values.max().item()), spec.range))
    arrays[name] = values


def _bound(b: Any, dims: dict) -> float:
    return dims[b] if isinstance(b, str) else b


def check(obj, spec: Group, label: str, dims: dict | None = None) -> Checked:
    """Check an open HDF5 group (or file) against ``spec``; see the module docstring.

    Parameters
    ----------
    obj : h5py.Group
    spec : Group
    label : str
        The file's name as messages show it (quoted).
    dims : dict, optional
        Dimensions already known (bound by an enclosing group); updated in place.

    Returns
    -------
    Checked

    Raises
    ------
    BRDFFormatError
        The first field that does not hold what the schema says.
    BRDFValueError
        The datasets to read claim more memory than :func:`brdf._hdf5.memory_budget`
        (every shape is checked first: a bomb of inconsistent shape is a format error).
    """
    dims = {} if dims is None else dims
    deferred: list = []
    attrs: dict = {}
    arrays: dict = {}
    try:
        for name, a in spec.attrs.items():
            attrs[name] = _attr(obj, name, a, dims, deferred)
        todo = []  # every shape is checked before any value is read
        for name, d in spec.datasets.items():
            ds = _dataset(obj, name, d, dims, arrays)
            if ds is not None:
                todo.append((ds, name, d))
        total = sum(int(np.prod(ds.shape or ())) * ds.dtype.itemsize for ds, _, _ in todo)
        require_memory(total, "file", label.strip("'\""))
        for ds, name, d in todo:
            _values(ds, name, d, deferred, arrays, label)
        for where, value, (lo, hi) in deferred:
            lo_v, hi_v = _bound(lo, dims), _bound(hi, dims)
            vals = value if isinstance(value, tuple) else (value, value)
            if not all(isinstance(v, int | float | np.number) for v in vals):
                continue  # a type error was reported already
            if vals[0] < lo_v or vals[1] > hi_v:
                held = show(vals[0]) if vals[0] == vals[1] else \
                    f"values from {show(vals[0])} to {show(vals[1])}"
                names = [b for b in (lo, hi) if isinstance(b, str)]
                why = f" (dimension {', '.join(map(repr, names))})" if names else ""
                raise _Fail(where, held, f"a value from {lo_v} to {hi_v}{why}")
    except _Fail as exc:
        if exc.held is None:
            raise BRDFFormatError(f"file {label} is incomplete: missing {exc.where}; expected "
                                  f"{exc.expected}") from None
        raise BRDFFormatError(f"file {label}: {exc.where} holds {exc.held}; expected "
                              f"{exc.expected}") from None
    arrays.pop("__shapes__", None)
    return Checked({k: v for k, v in dims.items() if k != "__from__"}, attrs, arrays)
