#!/usr/bin/env python3
# Writes the OME-Zarr stores tests/zarr reads back: Zarr v2 stores by Debian's python3-zarr (an
# independent writer), Zarr v3 / NGFF 0.5 stores (sharded or not) by the small writer below, and
# beside each store the samples it holds as raw bytes. Depends on: numpy, zarr 2.x, numcodecs.
"""Usage: write_stores.py OUT_DIR

For each store OUT_DIR/NAME.zarr, OUT_DIR/NAME.expected/L_T_C.raw holds level L, time point T,
channel C as a z-y-x block in the machine's byte order. Exits 77 when zarr or numcodecs is missing.
"""
import json
import os
import sys

try:
    import numpy as np
    import numcodecs
    import zarr
except ImportError as e:  # the C++ test skips on 77
    print(f"write_stores.py: {e}", file=sys.stderr)
    sys.exit(77)

OUT = sys.argv[1]
AXES = {"t": "time", "c": "channel", "z": "space", "y": "space", "x": "space"}


def axes_of(names, unit="micrometer"):
    return [
        {"name": n, "type": AXES[n], **({"unit": unit} if AXES[n] == "space" else {})}
        for n in names
    ]


def sample(shape, dtype, seed):
    """Structured, distinct samples (each a different value where the type allows)."""
    rng = np.random.default_rng(seed)
    if np.dtype(dtype).kind == "f":
        return rng.normal(10.0, 3.0, shape).astype(dtype)
    info = np.iinfo(dtype)
    return rng.integers(info.min, info.max, shape, endpoint=True).astype(dtype)


def write_expected(name, level, arr, names):
    """Every (t, c) block of `arr` (axes `names`) as z-y-x raw bytes in native order."""
    d = os.path.join(OUT, name + ".expected")
    os.makedirs(d, exist_ok=True)
    a = arr
    if "t" not in names:
        a = a[np.newaxis]
    if "c" not in names:
        a = a[:, np.newaxis]
    if "z" not in names:
        a = a[:, :, np.newaxis]
    for t in range(a.shape[0]):
        for c in range(a.shape[1]):
            block = np.ascontiguousarray(a[t, c]).astype(a.dtype.newbyteorder("="))
            block.tofile(os.path.join(d, f"{level}_{t}_{c}.raw"))


def multiscale(names, scales, paths, version="0.4"):
    return {
        "version": version,
        "name": "test",
        "axes": axes_of(names),
        "datasets": [
            {"path": p, "coordinateTransformations": [{"type": "scale", "scale": s}]}
            for p, s in zip(paths, scales)
        ],
    }


OMERO = {
    "channels": [
        {"label": "a", "color": "FF0000", "window": {"start": 10, "end": 200, "min": 0, "max": 255}},
        {"label": "b", "color": "00FF80", "window": {"start": 5, "end": 90, "min": 0, "max": 255}},
    ]
}


def v2_store(name, names, shape, chunks, dtype, compressor, sep, fill=0, partial=False, levels=1,
             omero=None):
    """A v0.4 store of `levels` levels (each halving x, y and z) written by zarr 2."""
    root = os.path.join(OUT, name + ".zarr")
    group = zarr.open_group(zarr.storage.DirectoryStore(root), mode="w")
    arr = sample(shape, dtype, len(name))
    scales, paths = [], []
    for level in range(levels):
        step = 2 ** level
        sl = tuple(slice(None, None, step) if AXES[n] == "space" else slice(None) for n in names)
        a = np.ascontiguousarray(arr[sl])
        store = zarr.storage.DirectoryStore(os.path.join(root, str(level)), dimension_separator=sep)
        z = zarr.create(shape=a.shape, chunks=chunks, dtype=dtype, compressor=compressor,
                        fill_value=fill, store=store, dimension_separator=sep, overwrite=True)
        if partial:
            # Only the first half along the last axis: the other chunks stay missing (fill).
            half = (a.shape[-1] // chunks[-1] // 2) * chunks[-1]
            z[..., :half] = a[..., :half]
            a = a.copy()
            a[..., half:] = fill
        else:
            z[...] = a
        write_expected(name, level, a, names)
        scales.append([float(step) * (0.5 if n == "x" else 1.0) if AXES[n] == "space" else 1.0
                       for n in names])
        paths.append(str(level))
    group.attrs["multiscales"] = [multiscale(names, scales, paths)]
    if omero:
        group.attrs["omero"] = omero


# ---- a Zarr v3 writer: just what the tests need ----

def crc32c(data):
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (0x82F63B78 ^ (c >> 1)) if c & 1 else c >> 1
        table.append(c)
    c = 0xFFFFFFFF
    for b in data:
        c = table[(c ^ b) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


V3_TYPES = {"uint8": "u1", "int8": "i1", "uint16": "u2", "int16": "i2", "float32": "f4"}


def encode(block, codecs):
    """Encodes one chunk with a v3 codec list (transpose, bytes, blosc, zstd, gzip, crc32c)."""
    data = block
    for c in codecs:
        n, cfg = c["name"], c.get("configuration", {})
        if n == "transpose":
            data = np.ascontiguousarray(np.transpose(data, cfg["order"]))
        elif n == "bytes":
            order = ">" if cfg.get("endian", "little") == "big" else "<"
            data = data.astype(data.dtype.newbyteorder(order)).tobytes()
        elif n == "blosc":
            shuffle = {"noshuffle": 0, "shuffle": 1, "bitshuffle": 2}[cfg["shuffle"]]
            data = numcodecs.Blosc(cname=cfg["cname"], clevel=cfg["clevel"], shuffle=shuffle).encode(data)
        elif n == "zstd":
            data = numcodecs.Zstd(level=cfg["level"]).encode(data)
        elif n == "gzip":
            data = numcodecs.GZip(level=cfg["level"]).encode(data)
        elif n == "crc32c":
            data = bytes(data) + crc32c(bytes(data)).to_bytes(4, "little")
        else:
            raise ValueError(n)
    return bytes(data)


def key_of(idx, encoding):
    sep = encoding.get("configuration", {}).get("separator", "/" if encoding["name"] == "default" else ".")
    parts = [str(i) for i in idx]
    return sep.join((["c"] if encoding["name"] == "default" else []) + parts)


def v3_array(path, a, chunks, codecs, fill=0, encoding=None, shard=None, skip=()):
    """Writes array `a` at `path`: chunks (or shards of `shard` with inner chunks `chunks`) as the
    codecs say; chunk grid indices in `skip` are not written (whole chunks or inner chunks)."""
    encoding = encoding or {"name": "default", "configuration": {"separator": "/"}}
    os.makedirs(path, exist_ok=True)
    outer = shard or chunks
    meta_codecs = codecs
    if shard:
        meta_codecs = [{
            "name": "sharding_indexed",
            "configuration": {
                "chunk_shape": list(chunks), "codecs": codecs,
                "index_codecs": [{"name": "bytes", "configuration": {"endian": "little"}},
                                 {"name": "crc32c"}],
                "index_location": shard_location,
            },
        }]
    meta = {
        "zarr_format": 3, "node_type": "array", "shape": list(a.shape),
        "data_type": next(k for k, v in V3_TYPES.items() if np.dtype(v) == a.dtype),
        "chunk_grid": {"name": "regular", "configuration": {"chunk_shape": list(outer)}},
        "chunk_key_encoding": encoding, "fill_value": fill, "codecs": meta_codecs,
        "attributes": {},
    }
    with open(os.path.join(path, "zarr.json"), "w") as f:
        json.dump(meta, f)

    def block_at(idx, shape):
        sl = tuple(slice(i * s, (i + 1) * s) for i, s in zip(idx, shape))
        out = np.full(shape, fill, dtype=a.dtype)  # edge chunks padded with the fill value
        part = a[sl]
        out[tuple(slice(0, n) for n in part.shape)] = part
        return out

    grid = [-(-n // s) for n, s in zip(a.shape, outer)]
    for idx in np.ndindex(*grid):
        file = os.path.join(path, key_of(idx, encoding))
        os.makedirs(os.path.dirname(file), exist_ok=True)
        if not shard:
            if idx in skip:
                continue
            with open(file, "wb") as f:
                f.write(encode(block_at(idx, chunks), codecs))
            continue
        per = [s // c for s, c in zip(shard, chunks)]
        if tuple(idx) in shard_skip:
            continue  # a whole shard missing
        body, index = b"", []
        n = int(np.prod(per))
        head = n * 16 + 4 if shard_location == "start" else 0
        for local in np.ndindex(*per):
            g = tuple(i * p + j for i, p, j in zip(idx, per, local))
            if g in skip or any(gi * c >= s for gi, c, s in zip(g, chunks, a.shape)):
                index += [2**64 - 1, 2**64 - 1]
                continue
            enc = encode(block_at(g, chunks), codecs)
            index += [head + len(body), len(enc)]
            body += enc
        raw = np.array(index, dtype="<u8").tobytes()
        raw += crc32c(raw).to_bytes(4, "little")
        with open(file, "wb") as f:
            f.write(raw + body if shard_location == "start" else body + raw)


shard_location = "end"
shard_skip = set()


def v3_store(name, names, shape, dtype, chunks, codecs, fill=0, encoding=None, shard=None,
             skip=(), levels=1, location="end", skip_shards=()):
    global shard_location, shard_skip
    shard_location, shard_skip = location, set(skip_shards)
    root = os.path.join(OUT, name + ".zarr")
    os.makedirs(root, exist_ok=True)
    arr = sample(shape, dtype, len(name) + 100)
    scales, paths = [], []
    for level in range(levels):
        step = 2 ** level
        sl = tuple(slice(None, None, step) if AXES[n] == "space" else slice(None) for n in names)
        a = np.ascontiguousarray(arr[sl])
        v3_array(os.path.join(root, f"s{level}"), a, chunks, codecs, fill, encoding, shard, skip)
        # What the reader must see: the skipped chunks (or inner chunks) as the fill value.
        e = a.copy()
        unit = chunks
        for g in skip:
            e[tuple(slice(i * s, (i + 1) * s) for i, s in zip(g, unit))] = fill
        if shard:
            for g in skip_shards:
                e[tuple(slice(i * s, (i + 1) * s) for i, s in zip(g, shard))] = fill
        write_expected(name, level, e, names)
        scales.append([float(step) if AXES[n] == "space" else 1.0 for n in names])
        paths.append(f"s{level}")
    ms = multiscale(names, scales, paths, "0.5")
    del ms["version"]
    group = {"zarr_format": 3, "node_type": "group",
             "attributes": {"ome": {"version": "0.5", "multiscales": [ms], "omero": OMERO}}}
    with open(os.path.join(root, "zarr.json"), "w") as f:
        json.dump(group, f)


os.makedirs(OUT, exist_ok=True)
B = numcodecs.Blosc
# Zarr v2 (NGFF 0.4) by python3-zarr: every compressor, both separators, byte orders, fill.
v2_store("v2_blosc_dot", "czyx", (2, 13, 17, 19), (1, 5, 6, 7), "<u2", B("lz4", 5, B.SHUFFLE), ".",
         omero=OMERO)
v2_store("v2_blosc_slash", "czyx", (2, 13, 17, 19), (2, 4, 8, 5), "<u2",
         B("zstd", 3, B.BITSHUFFLE), "/")
v2_store("v2_zstd_big", "zyx", (9, 10, 11), (4, 4, 4), ">u2", numcodecs.Zstd(3), "/")
v2_store("v2_zlib_tczyx", "tczyx", (2, 2, 5, 6, 7), (1, 1, 3, 4, 5), "|u1", numcodecs.Zlib(4), ".")
v2_store("v2_gzip_f4", "zyx", (6, 7, 8), (3, 3, 3), "<f4", numcodecs.GZip(5), "/")
v2_store("v2_none_i2", "zyx", (5, 6, 7), (2, 3, 4), "<i2", None, ".")
v2_store("v2_fill", "zyx", (4, 5, 16), (2, 5, 4), "<u2", numcodecs.Zlib(1), "/", fill=7,
         partial=True)
v2_store("v2_yx", "yx", (12, 10), (5, 4), "|u1", numcodecs.Zstd(1), ".")
v2_store("v2_pyramid", "czyx", (2, 16, 24, 32), (1, 8, 8, 8), "<u2", B("lz4", 5, B.SHUFFLE), "/",
         levels=3, omero=OMERO)

# Zarr v3 (NGFF 0.5) by the writer above: bytes+zstd, transpose+big endian+gzip with v2 keys,
# sharding (index at end and start, missing inner chunks and shards, crc32c), a pyramid.
little = {"name": "bytes", "configuration": {"endian": "little"}}
v3_store("v3_zstd", "zyx", (9, 10, 11), "uint16", (4, 4, 4),
         [little, {"name": "zstd", "configuration": {"level": 3, "checksum": False}}])
v3_store("v3_transpose_gzip", "czyx", (2, 5, 6, 7), "int16", (1, 3, 4, 5),
         [{"name": "transpose", "configuration": {"order": [3, 1, 2, 0]}},
          {"name": "bytes", "configuration": {"endian": "big"}},
          {"name": "gzip", "configuration": {"level": 5}}],
         encoding={"name": "v2", "configuration": {"separator": "."}})
v3_store("v3_shard_end", "czyx", (2, 12, 12, 16), "uint16", (1, 3, 4, 4),
         [little, {"name": "blosc", "configuration": {"cname": "lz4", "clevel": 5,
                                                      "shuffle": "shuffle", "typesize": 2,
                                                      "blocksize": 0}}],
         fill=3, shard=(1, 6, 8, 8), skip={(0, 0, 0, 1), (1, 2, 1, 3)},
         skip_shards={(0, 1, 1, 1)})
v3_store("v3_shard_start", "zyx", (7, 9, 10), "uint8", (2, 3, 4), [little, {"name": "crc32c"}],
         shard=(4, 6, 8), location="start", skip={(0, 0, 0)})
v3_store("v3_pyramid", "zyx", (16, 16, 16), "float32", (4, 4, 4),
         [little, {"name": "gzip", "configuration": {"level": 1}}], shard=(8, 8, 8), levels=2)
print("write_stores.py: stores written to", OUT)
