"""The ``tensor_file`` container of Mitsuba 3 and the RGL material database.

Layout (little-endian)::

    12 bytes   magic  b"tensor_file\\0"
    uint8      major version (1)
    uint8      minor version (0)
    uint32     number of fields
    per field:
        uint16     name length, then the UTF-8 name
        uint16     ndim
        uint8      dtype code (1 u8, 2 i8, 3 u16, 4 i16, 5 u32, 6 i32,
                               7 u64, 8 i64, 9 f16, 10 f32, 11 f64)
        uint64     absolute offset of the payload
        ndim x uint64  shape
    payloads, C-ordered, at their offsets

The reader never trusts the header: every length, count, shape and offset is
checked against the file size *before* anything is allocated, so a corrupt or
malicious header raises :class:`~brdf.errors.BRDFFormatError` instead of
allocating a huge array or reading garbage.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._atomic import atomic_path
from .._checks import describe
from .._paths import require_file
from ..errors import BRDFFormatError, BRDFTypeError, BRDFValueError

__all__ = [
    "MAGIC",
    "DTYPE_CODES",
    "FieldInfo",
    "read_header",
    "read_tensor_file",
    "write_tensor_file",
    "is_tensor_file",
]

MAGIC = b"tensor_file\0"

#: dtype code -> numpy dtype (little-endian)
DTYPE_CODES: dict[int, np.dtype] = {
    1: np.dtype("u1"),
    2: np.dtype("i1"),
    3: np.dtype("<u2"),
    4: np.dtype("<i2"),
    5: np.dtype("<u4"),
    6: np.dtype("<i4"),
    7: np.dtype("<u8"),
    8: np.dtype("<i8"),
    9: np.dtype("<f2"),
    10: np.dtype("<f4"),
    11: np.dtype("<f8"),
}
_CODE_OF = {dt.newbyteorder("<"): code for code, dt in DTYPE_CODES.items()}

_MAX_NDIM = 32  # numpy's own limit is 64; no real file has more than 5
_MAX_HEADER = 1 << 20  # bytes of header read at most


@dataclass(frozen=True)
class FieldInfo:
    """One field of a tensor file as its header describes it."""

    name: str
    dtype: np.dtype
    shape: tuple[int, ...]
    offset: int

    @property
    def nbytes(self) -> int:
        n = 1
        for s in self.shape:
            n *= s
        return n * self.dtype.itemsize


class _Cursor:
    """Bounds-checked reads from the header bytes."""

    def __init__(self, data: bytes, path: Path, file_size: int):
        self.data = data
        self.pos = 0
        self.path = path
        self.file_size = file_size

    def _fail(self, what: str, n: int) -> BRDFFormatError:
        if len(self.data) < self.file_size:
            return BRDFFormatError(
                f"tensor file {self.path}: the header runs past {_MAX_HEADER} bytes while "
                f"reading {what}; headers longer than that are refused (corrupt file?)"
            )
        return BRDFFormatError(
            f"tensor file {self.path}: truncated header while reading {what} ({n} bytes at "
            f"byte {self.pos}; the file has {self.file_size} bytes)"
        )

    def take(self, fmt: str, what: str):
        size = struct.calcsize(fmt)
        if self.pos + size > len(self.data):
            raise self._fail(what, size)
        values = struct.unpack_from(fmt, self.data, self.pos)
        self.pos += size
        return values

    def take_bytes(self, n: int, what: str) -> bytes:
        if self.pos + n > len(self.data):
            raise self._fail(what, n)
        out = self.data[self.pos : self.pos + n]
        self.pos += n
        return out


def _check_path(path: str | os.PathLike) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise BRDFTypeError(f"path must be a str or os.PathLike; got {type(path).__name__}")
    return require_file(path)


def is_tensor_file(path: str | os.PathLike) -> bool:
    """True when the file starts with the tensor_file magic."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def read_header(path: str | os.PathLike) -> tuple[tuple[int, int], dict[str, FieldInfo]]:
    """Parse and validate the header of a tensor file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    version : (int, int)
        Major and minor format version.
    fields : dict of str to FieldInfo
        The fields in file order; every payload is known to lie inside the file.

    Raises
    ------
    BRDFFileNotFoundError
        The file does not exist.
    BRDFFormatError
        Wrong magic, unsupported version, truncated header, unknown dtype code,
        duplicate names, or a payload that does not fit inside the file.
    """
    p = _check_path(path)
    size = p.stat().st_size
    with open(p, "rb") as fh:
        head = fh.read(min(size, _MAX_HEADER))  # real headers are < 1 KiB
        if head[: len(MAGIC)] != MAGIC:
            raise BRDFFormatError(
                f"tensor file {p}: wrong magic {head[: len(MAGIC)]!r}; expected {MAGIC!r} "
                "(is this an RGL .bsdf file?)"
            )
        cur = _Cursor(head, p, size)
        cur.pos = len(MAGIC)
        major, minor, count = cur.take("<BBI", "version and field count")
        if major != 1:
            raise BRDFFormatError(
                f"tensor file {p}: unsupported format version {major}.{minor}; expected 1.x"
            )
        # Each field needs at least 13 header bytes: a lying count fails here.
        if count * 13 > size - cur.pos:
            raise BRDFFormatError(
                f"tensor file {p}: header claims {count} fields, which cannot fit in "
                f"{size} bytes"
            )
        fields: dict[str, FieldInfo] = {}
        for k in range(count):
            (name_len,) = cur.take("<H", f"the name length of field {k}")
            raw = cur.take_bytes(name_len, f"the name of field {k}")
            try:
                name = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise BRDFFormatError(
                    f"tensor file {p}: field {k} has a name that is not UTF-8: {describe(raw)}"
                ) from exc
            ndim, code, offset = cur.take("<HBQ", f"the descriptor of field {describe(name)}")
            if code not in DTYPE_CODES:
                raise BRDFFormatError(
                    f"tensor file {p}: field {describe(name)} has unknown dtype code {code}; "
                    f"expected one of {sorted(DTYPE_CODES)}"
                )
            if ndim > _MAX_NDIM:
                raise BRDFFormatError(
                    f"tensor file {p}: field {describe(name)} claims {ndim} dimensions; "
                    f"expected at most {_MAX_NDIM}"
                )
            shape = cur.take(f"<{ndim}Q", f"the shape of field {describe(name)}") if ndim else ()
            if name in fields:
                raise BRDFFormatError(f"tensor file {p}: duplicate field name {describe(name)}")
            info = FieldInfo(name, DTYPE_CODES[code], tuple(int(s) for s in shape), int(offset))
            fields[name] = info
        header_end = cur.pos
    for info in fields.values():
        nbytes = info.nbytes  # exact Python integer: no overflow
        if nbytes == 0:
            continue
        if info.offset < header_end or info.offset + nbytes > size:
            raise BRDFFormatError(
                f"tensor file {p}: field {describe(info.name)} (shape {info.shape}, "
                f"{info.dtype.name}) needs bytes [{info.offset}, {info.offset + nbytes}) but "
                f"the payload area is [{header_end}, {size}): truncated file or corrupt header"
            )
    return (major, minor), fields


def read_tensor_file(
    path: str | os.PathLike, names: Iterable[str] | None = None
) -> dict[str, np.ndarray]:
    """Read the fields of a tensor file into numpy arrays.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    names : iterable of str, optional
        Read only these fields (all by default).

    Returns
    -------
    dict of str to numpy.ndarray
        Arrays in native byte order with the stored dtype and shape.

    Raises
    ------
    BRDFFormatError
        See :func:`read_header`; also when a requested field is absent.

    Examples
    --------
    >>> import tempfile, pathlib, numpy as np
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "t.bsdf"
    >>> write_tensor_file(f, {"a": np.arange(6, dtype=np.float32).reshape(2, 3)})
    >>> read_tensor_file(f)["a"].shape
    (2, 3)
    """
    _, fields = read_header(path)
    wanted = list(fields) if names is None else list(names)
    missing = [n for n in wanted if n not in fields]
    if missing:
        raise BRDFFormatError(
            f"tensor file {path}: missing field(s) {missing}; it holds {describe(list(fields), 80)}"
        )
    out: dict[str, np.ndarray] = {}
    with open(path, "rb") as fh:
        for name in wanted:
            info = fields[name]
            arr = np.empty(info.shape, dtype=info.dtype)
            if arr.nbytes:
                fh.seek(info.offset)
                got = fh.readinto(memoryview(arr.reshape(-1)).cast("B"))
                if got != arr.nbytes:  # the file shrank between stat and read
                    raise BRDFFormatError(
                        f"tensor file {path}: field {describe(name)} truncated ({got} of "
                        f"{arr.nbytes} bytes)"
                    )
            out[name] = arr.astype(arr.dtype.newbyteorder("="), copy=False)
    return out


def write_tensor_file(
    path: str | os.PathLike,
    fields: Mapping[str, object],
    *,
    version: tuple[int, int] = (1, 0),
    align: int = 8,
) -> None:
    """Write arrays to a tensor file (atomically).

    Parameters
    ----------
    path : str or os.PathLike
        Target file; replaced atomically.
    fields : mapping of str to array-like
        Field name -> array. ``bytes``/``str`` values become uint8 arrays.
        Supported dtypes: the eleven of :data:`DTYPE_CODES`.
    version : (int, int)
        Format version written in the header.
    align : int
        Payloads start at multiples of ``align`` bytes.

    Raises
    ------
    BRDFTypeError
        A value has a dtype the format cannot store.
    """
    arrays: list[tuple[bytes, int, np.ndarray]] = []
    for name, value in fields.items():
        if isinstance(value, str):
            value = value.encode("utf-8")
        if isinstance(value, bytes):
            value = np.frombuffer(value, dtype=np.uint8)
        arr = np.asarray(value, order="C")
        key = arr.dtype.newbyteorder("<") if arr.dtype.itemsize > 1 else arr.dtype
        code = _CODE_OF.get(key)
        if code is None:
            raise BRDFTypeError(
                f"fields[{describe(name)}] has dtype {arr.dtype}, which a tensor file cannot "
                "store; "
                "expected one of u8 i8 u16 i16 u32 i32 u64 i64 f16 f32 f64"
            )
        encoded = name.encode("utf-8")
        if len(encoded) > 0xFFFF:
            raise BRDFValueError(f"field name {name[:40]!r}... is longer than 65535 bytes")
        arrays.append((encoded, code, arr.astype(DTYPE_CODES[code], copy=False)))
    header_size = len(MAGIC) + 6 + sum(2 + len(n) + 2 + 1 + 8 + 8 * a.ndim for n, _, a in arrays)
    offsets, pos = [], header_size
    for _, _, arr in arrays:
        pos = -(-pos // align) * align
        offsets.append(pos)
        pos += arr.nbytes
    header = bytearray(MAGIC)
    header += struct.pack("<BBI", version[0], version[1], len(arrays))
    for (encoded, code, arr), off in zip(arrays, offsets, strict=True):
        header += struct.pack("<H", len(encoded)) + encoded
        header += struct.pack("<HBQ", arr.ndim, code, off)
        header += struct.pack(f"<{arr.ndim}Q", *arr.shape)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(header)
        for (_, _, arr), off in zip(arrays, offsets, strict=True):
            fh.write(b"\0" * (off - fh.tell()))
            fh.write(arr.tobytes(order="C"))
