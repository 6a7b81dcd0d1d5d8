"""Mutations of seed files: bit flips, byte runs, truncation, HDF5 attribute and structure edits.

Every mutation is a pure function of (seed file, kind, integer seed), so a failing case
is reproduced from its three values (the fuzz tests print them).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

HDF5 = ("store", "dataset", "fit", "maps", "chains")
BYTE_KINDS = ("flip", "flips", "bytes", "zero", "truncate")
KINDS = {
    **{k: BYTE_KINDS + ("attr", "attr", "hostile") for k in HDF5},
    "scan": BYTE_KINDS + ("text", "text"),
    "merl": BYTE_KINDS + ("nonfinite", "nonfinite"),
    "rgl": BYTE_KINDS,
    "exr": BYTE_KINDS,
    "spectral_exr": BYTE_KINDS,
}
JUNK = ["", "{bad", "[1, 2", "null", "1e999", "NaN", "brdf-toolkit/store", "brdf-fit",
        "brdf-measurement", "brdf-texel-maps", "x" * 5000]


def mutate(src: Path, dst: Path, kind: str, seed: int) -> str:
    """Write a mutated copy of ``src`` to ``dst``; returns a short description."""
    rng = np.random.default_rng(seed)
    data = bytearray(src.read_bytes())
    n = len(data)
    if kind in ("flip", "flips"):
        k = 1 if kind == "flip" else int(rng.integers(2, 64))
        # half of the flips land in the first 4 KiB, where HDF5 keeps its metadata
        hi = np.where(rng.random(k) < 0.5, min(n, 4096), n)
        pos = (rng.random(k) * hi).astype(int)
        for p in pos:
            data[p] ^= 1 << int(rng.integers(8))
        dst.write_bytes(bytes(data))
        return f"flip {k} bits at {pos[:4].tolist()}"
    if kind in ("bytes", "zero"):
        length = int(rng.integers(1, 65))
        p = int(rng.integers(0, max(1, min(n, 8192) if rng.random() < 0.5 else n)))
        run = bytes(length) if kind == "zero" else rng.bytes(length)
        data[p:p + length] = run[: max(0, n - p)]
        dst.write_bytes(bytes(data))
        return f"{kind} {length} bytes at {p}"
    if kind == "truncate":
        p = int(rng.integers(0, n))
        dst.write_bytes(bytes(data[:p]))
        return f"truncate to {p} of {n}"
    if kind == "nonfinite":
        vals = [np.nan, np.inf, -np.inf]
        arr = np.frombuffer(bytes(data[12:]), "<f8").copy()
        idx = rng.integers(0, arr.size, int(rng.integers(1, 4)))
        arr[idx] = [vals[int(rng.integers(3))] for _ in idx]
        dst.write_bytes(bytes(data[:12]) + arr.tobytes())
        return f"non-finite at {idx.tolist()}"
    if kind == "text":
        lines = bytes(data).decode("utf-8", "replace").splitlines()
        i = int(rng.integers(0, len(lines)))
        edit = ["nan", "inf", "-1e999", "1e308 1e308 1e308", "# theta_i nan", "# sigma -1",
                "# wavelengths 500,500", "# angle_units furlong", "0 0", "", "# quantity x",
                "0 0 0.3 0.2 0.1 0.9"][int(rng.integers(12))]
        if rng.random() < 0.5:
            lines[i] = edit
        else:
            lines.insert(i, edit)
        dst.write_text("\n".join(lines) + "\n")
        return f"line {i} -> {edit!r}"
    shutil.copyfile(src, dst)
    if kind == "attr":
        return _attr_edit(dst, rng)
    if kind == "hostile":
        return _hostile_edit(dst, rng)
    raise ValueError(kind)


def _objects(f) -> list[str]:
    names = ["/"]
    f.visit(lambda name: names.append("/" + name))
    return names


def _attr_edit(path: Path, rng) -> str:
    import h5py

    with h5py.File(path, "r+") as f:
        names = _objects(f)
        # the root's format and schema_version are the most interesting targets
        obj = f["/"] if rng.random() < 0.5 else f[names[int(rng.integers(len(names)))]]
        keys = list(obj.attrs)
        if not keys or rng.random() < 0.2:
            key = ["format", "schema_version", "quantity", "labels", "json"][int(rng.integers(5))]
        else:
            key = keys[int(rng.integers(len(keys)))]
        choice = int(rng.integers(9))
        if choice == 0:
            if key in obj.attrs:
                del obj.attrs[key]
            return f"delete attr {obj.name}:{key}"
        value = [
            JUNK[int(rng.integers(len(JUNK)))], np.int64(99), np.float64(1.5),
            np.array([1, 2]), np.float64(np.nan), np.int64(-1), "1",
            np.zeros((3, 3)),
        ][choice - 1]
        obj.attrs[key] = value
        return f"attr {obj.name}:{key} = {str(value)[:40]!r}"


def _hostile_edit(path: Path, rng) -> str:
    import h5py

    with h5py.File(path, "r+") as f:
        dsets = []
        f.visititems(lambda n, o: dsets.append(n) if isinstance(o, h5py.Dataset) else None)
        if not dsets:
            return "no dataset"
        name = dsets[int(rng.integers(len(dsets)))]
        old = f[name]
        shape, dtype = old.shape, old.dtype
        if dtype.kind not in "fiub":
            dtype = np.dtype("f8")
        choice = int(rng.integers(5))
        parent, leaf = name.rsplit("/", 1) if "/" in name else ("", name)
        g = f[parent] if parent else f
        del g[leaf]
        if choice == 0:
            g[leaf] = h5py.ExternalLink("/etc/passwd", "/values")
            return f"{name}: external link"
        if choice == 1:
            n = int(np.prod(shape or (1,)))
            g.create_dataset(leaf, shape=shape, dtype=dtype,
                             external=[("/etc/hostname", 0, n * dtype.itemsize)])
            return f"{name}: external storage"
        if choice == 2:
            layout = h5py.VirtualLayout(shape=shape or (1,), dtype=dtype)
            layout[...] = h5py.VirtualSource("/etc/passwd.h5", "values", shape=shape or (1,))
            g.create_virtual_dataset(leaf, layout)
            return f"{name}: virtual dataset"
        if choice == 3:
            big = (1 << 16,) * max(2, len(shape))
            g.create_dataset(leaf, shape=big, dtype="f8", chunks=(64,) * len(big))
            return f"{name}: claims {big}"
        g.create_dataset(leaf, shape=(1 << 31,), dtype="f8")
        return f"{name}: contiguous, claims 16 GiB"
