#!/usr/bin/env python3
# A large synthetic microscopy-like NRRD for ivie-convert's speed and memory (docs/zarr.md):
# uint16, raw, attached header, 0.1 x 0.1 x 0.5 µm, smooth structure under shot-like noise, written
# plane by plane so the file may be larger than memory. Depends on: Python 3, numpy.
"""Usage: make_stack.py OUT.nrrd NX NY NZ   (2048 2048 512 makes 4 GiB)"""
import sys

import numpy as np


def main():
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    out, nx, ny, nz = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
    rng = np.random.default_rng(1)
    x = np.arange(nx)[None, :]
    y = np.arange(ny)[:, None]
    base = (np.sin(x / 37.0) * np.cos(y / 53.0) + 1) * 400
    with open(out, "wb") as f:
        f.write((f"NRRD0004\ntype: uint16\ndimension: 3\nsizes: {nx} {ny} {nz}\n"
                 f"spacings: 0.1 0.1 0.5\nspace units: \"microns\" \"microns\" \"microns\"\n"
                 f"endian: little\nencoding: raw\n\n").encode())
        for z in range(nz):
            plane = 100 + base * (0.5 + 0.5 * np.sin(z / 17.0))
            plane = plane + rng.normal(0, 1, plane.shape) * np.sqrt(plane)
            f.write(np.clip(plane, 0, 65535).astype("<u2").tobytes())


if __name__ == "__main__":
    main()
