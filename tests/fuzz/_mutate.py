"""Mutations of seed files: bit flips, byte runs, truncation, HDF5 attribute and structure edits.

HDF5 files also get ``shape`` edits (a dataset emptied, made scalar, reshaped, transposed,
stored as bytes or text), ``bomb`` edits (gzip datasets of a few KiB claiming up to the
memory budget each, several of them) and, for chain files, ``chainattr`` edits of emcee's
ensemble attributes (``iteration`` past the stored length or 2**64 - 1, the random state,
``has_blobs``, ``nwalkers``) and ``chainshape`` edits (a chain that cannot grow).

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
    **{k: BYTE_KINDS + ("attr", "attr", "hostile", "shape", "shape", "bomb") for k in HDF5},
    "scan": BYTE_KINDS + ("text", "text"),
    "merl": BYTE_KINDS + ("nonfinite", "nonfinite"),
    "rgl": BYTE_KINDS,
    # what a resumed `brdf sample` reads: emcee's ensemble groups
    "resume": ("truncate", "flips", "attr", "chainattr", "chainattr", "chainattr",
               "chainshape", "shape", "bomb"),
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
    if kind == "shape":
        return _shape_edit(dst, rng)
    if kind == "bomb":
        return _bomb_edit(dst, rng)
    if kind == "chainattr":
        return _chain_attr_edit(dst, rng)
    if kind == "chainshape":
        return _chain_shape_edit(dst, rng)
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


def _datasets(f) -> list[str]:
    import h5py

    out: list[str] = []
    f.visititems(lambda n, o: out.append(n) if isinstance(o, h5py.Dataset) else None)
    return out


def _replace(f, name: str, **kw) -> None:
    parent, leaf = name.rsplit("/", 1) if "/" in name else ("", name)
    g = f[parent] if parent else f
    del g[leaf]
    g.create_dataset(leaf, **kw)


def _shape_edit(path: Path, rng) -> str:
    """A dataset of another shape or dtype than its reader expects (values kept plausible)."""
    import h5py

    with h5py.File(path, "r+") as f:
        dsets = _datasets(f)
        if not dsets:
            return "no dataset"
        name = dsets[int(rng.integers(len(dsets)))]
        old = f[name][()]
        arr = np.asarray(old)
        choice = int(rng.integers(8))
        if choice == 0:
            new, what = np.zeros((0,) + arr.shape[1:], arr.dtype if arr.dtype.kind in "biuf"
                                 else "f8"), "emptied"
        elif choice == 1:
            new, what = (arr.ravel()[0] if arr.size else np.float64(0)), "scalar"
        elif choice == 2:
            new, what = arr.reshape(-1), "flattened"
        elif choice == 3:
            new, what = (arr.T if arr.ndim > 1 else arr.reshape(-1, 1)), "transposed"
        elif choice == 4:
            new, what = np.array([b"\x00\xffbytes"] * max(1, arr.size)).reshape(
                arr.shape or ()), "bytes"
        elif choice == 5:
            new, what = np.concatenate([arr.reshape(-1), arr.reshape(-1)[:1]]) \
                if arr.size else np.zeros(3), "one value more"
        elif choice == 6:
            new, what = (arr.astype("f8") * 1.5 - 7 if arr.dtype.kind in "biuf"
                         else np.zeros(arr.shape)), "values out of range"
        else:
            new, what = np.broadcast_to(arr.reshape(arr.shape + (1,)),
                                        arr.shape + (2,)).copy(), "an extra axis"
        _replace(f, name, data=new)
        return f"{name}: {what} ({arr.shape} -> {np.shape(new)})"


def _bomb_edit(path: Path, rng) -> str:
    """Decompression bombs: gzip datasets of a few KiB claiming huge shapes.

    One dataset claiming 0.6 to 1.9 GiB, or several of 0.4 to 0.9 GiB each (each under the
    default 2 GiB budget per dataset, together far over it).
    """
    import h5py

    with h5py.File(path, "r+") as f:
        dsets = _datasets(f)
        if not dsets:
            return "no dataset"
        k = 1 if rng.random() < 0.4 else int(rng.integers(2, 6))
        names = [dsets[int(i)] for i in rng.choice(len(dsets), min(k, len(dsets)),
                                                    replace=False)]
        sizes = []
        for name in names:
            old = f[name]
            ndim = max(1, len(old.shape))
            gib = float(rng.uniform(0.6, 1.9) if k == 1 else rng.uniform(0.4, 0.9))
            n = int(gib * 2**30 / 8)
            shape = (n,) if ndim == 1 else (int(n ** 0.5),) * 2 + (1,) * (ndim - 2)
            chunks = (1 << 17,) if ndim == 1 else (256, 256) + (1,) * (ndim - 2)
            _replace(f, name, shape=shape, dtype="f8", compression="gzip", chunks=chunks,
                     fillvalue=0.5)
            f[name][(0,) * ndim] = 0.25  # one chunk stored; the rest read as the fill value
            sizes.append(shape)
        return f"bomb {len(names)} datasets {names[:3]} claiming {sizes[:3]}"


def _chain_groups(f) -> list:
    import h5py

    out = []
    f.visititems(lambda n, o: out.append(o) if isinstance(o, h5py.Group)
                 and "chain" in o and "iteration" in o.attrs else None)
    return out


def _chain_attr_edit(path: Path, rng) -> str:
    """emcee's ensemble attributes edited (what the resumed sampler reads)."""
    import h5py

    with h5py.File(path, "r+") as f:
        groups = _chain_groups(f)
        if not groups:
            return "no chain group"
        g = groups[int(rng.integers(len(groups)))]
        steps = g["chain"].shape[0]
        edits = [
            ("iteration", np.uint64(2**64 - 1)), ("iteration", np.int64(steps + 1)),
            ("iteration", np.int64(-1)), ("iteration", np.float64(3.5)),
            ("has_blobs", np.bool_(True)), ("has_blobs", "yes"),
            ("nwalkers", np.int64(3)), ("ndim", np.int64(0)),
            ("random_state_0", "PCG64"), ("random_state_1", np.arange(10)),
            ("random_state_1", np.full(624, -1, np.int64)), ("random_state_2", np.int64(10**6)),
            ("random_state_3", "x"), ("random_state_4", np.float64(np.nan)),
            ("random_state_9", np.int64(1)), ("random_state_2", None),
        ]
        key, value = edits[int(rng.integers(len(edits)))]
        if value is None:
            del g.attrs[key]
            return f"{g.name}: delete {key}"
        g.attrs[key] = value
        return f"{g.name}: {key} = {str(value)[:40]}"


def _chain_shape_edit(path: Path, rng) -> str:
    """A chain or log_prob that is not emcee's: fixed-size, another walker count, NaN last."""
    import h5py

    with h5py.File(path, "r+") as f:
        groups = _chain_groups(f)
        if not groups:
            return "no chain group"
        g = groups[int(rng.integers(len(groups)))]
        name = ("chain", "log_prob", "accepted")[int(rng.integers(3))]
        arr = g[name][()]
        choice = int(rng.integers(3))
        full = f"{g.name}/{name}"
        if choice == 0:
            _replace(f, full.lstrip("/"), data=arr)  # contiguous: cannot grow on resume
            return f"{full}: not resizable"
        if choice == 1:
            _replace(f, full.lstrip("/"), data=arr[..., :1] if arr.ndim > 1 else arr[:1],
                     maxshape=(None,) + arr.shape[1:-1] + ((1,) if arr.ndim > 1 else ()))
            return f"{full}: one walker or dimension"
        it = int(g.attrs["iteration"])
        if it > 0 and name != "accepted":
            g[name][it - 1] = np.nan
        return f"{full}: NaN at the last step"
