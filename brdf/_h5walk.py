"""Checks of an untrusted HDF5 file, importable alone and runnable as a probe process.

This module imports only the standard library, numpy and h5py (never the ``brdf``
package), so :mod:`brdf._hdf5` can run it as a script in a short-lived child process
(``python -I _h5walk.py FILE BUDGET``) when libhdf5 might spin or crash on the file:
the child dies, the caller does not.  The same functions run in-process otherwise.

Two stages:

- :func:`superblock` reads the first bytes with plain Python: the signature (at 0, 512,
  1024, ... as the HDF5 specification allows), the superblock version and the
  end-of-file address, which must not lie beyond the real file size (a truncated file);
- :func:`walk` lists every link with h5py's low-level API (``H5Lvisit``: links are
  listed, never followed) and refuses external and soft links, external storage,
  virtual datasets, any dataset or attribute whose claimed size (shape x item
  size) exceeds the memory budget, datasets that exceed it together (the budget holds
  for the whole file) or, for data stored without compression, the file size.
  Nothing is read but metadata.

Every refusal is a :class:`Refusal` (a ``ValueError``) with one line that names what is
wrong; :mod:`brdf._hdf5` turns it into a ``BRDFFormatError`` naming the file.
"""

from __future__ import annotations

import json
import os
import struct
import sys

SIGNATURE = b"\x89HDF\r\n\x1a\n"
MAX_LINKS = 100_000
_UNDEFINED = 0xFFFFFFFFFFFFFFFF
# filters that do not change the stored size: fletcher32 (3) and shuffle (2)
_SIZE_KEEPING_FILTERS = {2, 3}


class Refusal(ValueError):
    """An untrusted file fails a check (the message is one line, without file contents)."""


def superblock(path: str | os.PathLike) -> dict:
    """Signature offset, superblock version and end-of-file address of an HDF5 file.

    Raises
    ------
    Refusal
        No HDF5 signature, an unknown superblock version, an undefined end-of-file
        address, or one beyond the file's size (the file is truncated).
    """
    size = os.path.getsize(path)
    with open(path, "rb") as fh:
        base = 0
        while True:
            fh.seek(base)
            head = fh.read(96)
            if head[:8] == SIGNATURE:
                break
            base = 512 if base == 0 else 2 * base
            if base >= size:
                raise Refusal("the file is not an HDF5 file (no HDF5 signature)")
    if len(head) < 12:
        raise Refusal(f"the file ends inside the HDF5 superblock ({size} bytes)")
    version = head[8]
    if version in (0, 1):
        size_off = head[13]
        at = 24 + (4 if version == 1 else 0)
    elif version in (2, 3):
        size_off = head[9]
        at = 12
    else:
        raise Refusal(f"unknown HDF5 superblock version {version} (known: 0 to 3)")
    if size_off not in (2, 4, 8):
        raise Refusal(f"HDF5 superblock gives {size_off}-byte addresses (expected 2, 4 or 8)")
    fmt = {2: "<H", 4: "<I", 8: "<Q"}[size_off]
    fields = []
    for k in range(3):  # base address, free-space (v0/1) or extension (v2/3) address, EOF
        chunk = head[at + k * size_off: at + (k + 1) * size_off]
        if len(chunk) < size_off:
            raise Refusal(f"the file ends inside the HDF5 superblock ({size} bytes)")
        fields.append(struct.unpack(fmt, chunk)[0])
    stored_base, _, eof = fields
    undefined = (1 << (8 * size_off)) - 1
    if eof == undefined:
        raise Refusal("the HDF5 superblock has no end-of-file address")
    end = (stored_base if stored_base != undefined else base) + eof
    if end > size:
        raise Refusal(
            f"the HDF5 superblock says the file ends at byte {end} but it has {size} bytes "
            "(truncated)")
    return {"offset": base, "version": version, "eof": end, "size": size}


def _nbytes(shape, itemsize: int) -> int:
    n = int(itemsize)
    for s in shape:
        n *= int(s)
    return n


# dimension-scale attributes libhdf5's H5DS reads itself (a wrong type crashes it):
# name -> (type class, "rank" if its length must equal the dataset's rank)
def _ds_attrs(h5t) -> dict:
    return {b"DIMENSION_LABELS": (h5t.STRING, "rank"), b"DIMENSION_LIST": (h5t.VLEN, "rank"),
            b"REFERENCE_LIST": (h5t.COMPOUND, None), b"CLASS": (h5t.STRING, None),
            b"NAME": (h5t.STRING, None)}


def _check_attrs(h5a, oid, where: str, budget: int, size: int, rank: int | None = None) -> None:
    from h5py import h5t

    special = _ds_attrs(h5t)
    for i in range(h5a.get_num_attrs(oid)):
        aid = h5a.open(oid, index=i)
        shape = aid.shape or ()
        claimed = _nbytes(shape, aid.get_type().get_size())
        if claimed > min(budget, max(size, 1 << 16)):
            raise Refusal(f"attribute {i} of {where} claims {claimed} bytes "
                          f"(the file has {size})")
        rule = special.get(aid.name)
        if rule is not None:
            cls, length = rule
            ok = aid.get_type().get_class() == cls and (
                length is None or (rank is not None and shape == (rank,)))
            if cls == h5t.STRING and length is None:
                ok = ok and shape == ()
            if not ok:
                raise Refusal(f"attribute {aid.name.decode('utf-8', 'replace')!r} of {where} "
                              "is not a valid dimension-scale attribute")


def walk(f, budget: int, size: int) -> dict:
    """Check every link, dataset and attribute of an open ``h5py.File`` (metadata only).

    Parameters
    ----------
    f : h5py.File
    budget : int
        Bytes a dataset may claim once read into memory.
    size : int
        The file's real size in bytes.

    Returns
    -------
    dict
        ``{"links": n, "datasets": n, "claimed": total bytes claimed by datasets}``.

    Raises
    ------
    Refusal
    """
    import h5py
    from h5py import h5a, h5d, h5l, h5o, h5t

    names: list[tuple[bytes, int]] = []

    def visit(name, info):
        names.append((name, info.type))
        if len(names) > MAX_LINKS:
            return True
        return None

    f.id.links.visit(visit, info=True)
    if len(names) > MAX_LINKS:
        raise Refusal(f"more than {MAX_LINKS} links (not a toolkit file)")
    kinds = {h5l.TYPE_SOFT: "a soft link", h5l.TYPE_EXTERNAL: "an external link"}
    _check_attrs(h5a, f.id, "the root group", budget, size)
    n_ds, claimed_total = 0, 0
    for name, ltype in names:
        where = repr(name.decode("utf-8", "replace"))
        if ltype != h5l.TYPE_HARD:
            raise Refusal(f"{where} is {kinds.get(ltype, 'a user-defined link')}; "
                          "the toolkit reads only objects inside the file")
        oid = h5o.open(f.id, name)
        try:
            is_ds = h5o.get_info(oid).type == h5o.TYPE_DATASET
            _check_attrs(h5a, oid, where, budget, size, oid.rank if is_ds else None)
            if not is_ds:
                continue
            dcpl = oid.get_create_plist()
            layout = dcpl.get_layout()
            if layout == h5d.VIRTUAL:
                raise Refusal(f"dataset {where} is virtual (its data lives in other files)")
            if dcpl.get_external_count() > 0:
                raise Refusal(f"dataset {where} uses external storage (its data lives in "
                              "another file)")
            tid = oid.get_type()
            itemsize = tid.get_size()
            shape = oid.shape or ()
            claimed = _nbytes(shape, itemsize)
            if claimed > budget:
                raise Refusal(f"dataset {where} claims {claimed} bytes ({shape} x {itemsize}), "
                              f"more than the memory budget of {budget} bytes")
            filters = {dcpl.get_filter(i)[0] for i in range(dcpl.get_nfilters())}
            if layout == h5d.CHUNKED:
                chunk = _nbytes(dcpl.get_chunk(), itemsize)
                if chunk > budget:
                    raise Refusal(f"dataset {where} has chunks of {chunk} bytes, more than the "
                                  f"memory budget of {budget} bytes")
            stored_plain = filters <= _SIZE_KEEPING_FILTERS and tid.get_class() != h5t.VLEN
            if stored_plain and not (tid.get_class() == h5t.STRING and tid.is_variable_str()):
                # raw data stored as is: it cannot claim more bytes than the file holds
                # (unwritten chunks of a resizable dataset are not allocated: storage size)
                stored = oid.get_storage_size()
                allocated = claimed if layout != h5d.CHUNKED else stored
                if allocated > size or stored > size:
                    raise Refusal(f"dataset {where} claims {claimed} bytes of raw data; the file "
                                  f"has {size}")
            n_ds += 1
            claimed_total += claimed
            if claimed_total > budget:
                raise Refusal(f"its datasets claim {claimed_total} bytes "
                              f"({claimed_total / 2**30:.3g} GiB) in all (counted up to {where}), "
                              f"more than the memory budget of {budget / 2**30:.3g} GiB "
                              "(BRDF_MEMORY_BUDGET)")
        finally:
            oid.close()
    del h5py
    return {"links": len(names), "datasets": n_ds, "claimed": claimed_total}


READ_ALL_BELOW = 32 << 20  # the probe also reads every dataset of files claiming less


def probe(path: str, budget: int) -> dict:
    """Both stages, then a read of every attribute and (small files) of every dataset."""
    import h5py

    sb = superblock(path)
    with h5py.File(path, "r", locking=False) as f:
        info = walk(f, budget, sb["size"])
        objs = [f]
        f.visit(lambda n: objs.append(f[n]))  # walk() refused every link but hard ones
        for o in objs:
            for k in o.attrs:
                o.attrs[k]
            if isinstance(o, h5py.Dataset) and info["claimed"] <= READ_ALL_BELOW:
                o[()]
    return {**sb, **info}


if __name__ == "__main__":  # the probe process: "ready", then one JSON line; exit 0, 3 or 4
    import h5py  # noqa: F401 - imported before "ready": the parent's time limit starts after

    print("ready", flush=True)
    try:
        out = probe(sys.argv[1], int(sys.argv[2]))
        print(json.dumps({"ok": True, **out}))
    except Refusal as exc:
        print(json.dumps({"ok": False, "refusal": str(exc)}))
        sys.exit(3)
    except Exception as exc:  # noqa: BLE001 - libhdf5's errors, told to the parent in one line
        msg = str(exc).splitlines()[0][:200] if str(exc) else type(exc).__name__
        print(json.dumps({"ok": False, "error": f"{type(exc).__name__}: {msg}"}))
        sys.exit(4)
