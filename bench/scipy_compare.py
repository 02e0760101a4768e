#!/usr/bin/python3
"""scipy_compare: the chain operators with scipy.ndimage on the same data as bench_filters
(256x256x64 and 512x512x64 cut from the shared embryo volume), printing scipy's median time and
the ratio to IVIE's, read from bench_filters' Google Benchmark JSON output; with --check, also runs
ivie-filter on the embryo and prints the largest difference from scipy for the operators both
define the same way.
Usage:
  build-X/bench/bench_filters --benchmark_filter='^filters/' \
      --benchmark_out=bench_filters.json --benchmark_out_format=json
  /usr/bin/python3 bench/scipy_compare.py --json bench_filters.json [--check build-X/tools/ivie-filter]
Run it with /usr/bin/python3 (Debian's): the pyenv python3 first on PATH lacks Debian's scipy.
Depends on: Debian's python3-numpy, python3-scipy, python3-pil (for --check)."""
import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy import ndimage

SHARED = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data")


def read_nrrd(path):
    with open(path, "rb") as f:
        data = f.read()
    header, raw = data.split(b"\n\n", 1)
    fields = dict(l.split(": ", 1) for l in header.decode().splitlines()[1:] if ": " in l and not l.startswith("#"))
    nx, ny, nz = map(int, fields["sizes"].split())
    assert fields["type"] == "uint8" and fields["encoding"] == "raw"
    return np.frombuffer(raw[: nx * ny * nz], dtype=np.uint8).reshape(nz, ny, nx)


def bench_input(embryo, size):
    """The slab z 96..159, mirrored-tiled to size x size like bench_filters.cpp."""
    a = embryo[96:160].astype(np.float32)
    if size == 512:
        a = np.concatenate([a, a[:, :, ::-1]], axis=2)
        a = np.concatenate([a, a[:, ::-1, :]], axis=1)
    return np.ascontiguousarray(a)


def gaussian(a, s):
    # IVIE's radius is ceil(4 sigma); scipy's default int(4 sigma + 0.5) can differ, so pass it.
    return ndimage.gaussian_filter(a, s, mode="nearest", radius=int(math.ceil(4 * s)))


def gradient_magnitude(a, spacing=(1.0, 1.0, 1.0)):
    g = np.zeros_like(a)
    for axis in range(3):  # numpy axis 0 is z
        d = ndimage.correlate1d(a, [-0.5, 0.0, 0.5], axis=axis, mode="nearest") / spacing[2 - axis]
        g += d * d
    return np.sqrt(g)


def diffusion(a, kappa, iterations, step):
    g = a.copy()
    for _ in range(iterations):
        p = np.pad(g, 1, mode="edge")
        flux = np.zeros_like(g)
        for sl in [(slice(0, -2), slice(1, -1), slice(1, -1)), (slice(2, None), slice(1, -1), slice(1, -1)),
                   (slice(1, -1), slice(0, -2), slice(1, -1)), (slice(1, -1), slice(2, None), slice(1, -1)),
                   (slice(1, -1), slice(1, -1), slice(0, -2)), (slice(1, -1), slice(1, -1), slice(2, None))]:
            d = p[sl] - g
            flux += d * np.exp(-(d / kappa) ** 2)
        g = g + step * flux
    return g


def equalize(a, bins):
    lo, hi = float(a.min()), float(a.max())
    hist, edges = np.histogram(a, bins=bins, range=(lo, hi))
    cdf = np.concatenate([[0.0], np.cumsum(hist) / a.size])
    return (lo + (hi - lo) * np.interp(a, edges, cdf)).astype(np.float32)


CONV3 = np.array([1, 2, 1, 2, 4, 2, 1, 2, 1, 2, 4, 2, 4, 8, 4, 2, 4, 2, 1, 2, 1, 2, 4, 2, 1, 2, 1],
                 dtype=np.float32).reshape(3, 3, 3)

# label -> (function, IVIE stage for --check or None when the definitions differ)
OPS = {
    "intensity_table": (lambda a: np.interp(a, [0, 50, 120, 255], [0, 10, 200, 255]).astype(np.float32), None),
    "window": (lambda a: np.clip((a - 30) / 100, 0, 1), None),
    "gamma 0.5": (lambda a: a.min() + (a.max() - a.min()) * ((a - a.min()) / (a.max() - a.min())) ** 0.5, None),
    "equalize 256": (lambda a: equalize(a, 256), None),
    "convolve 3": (lambda a: ndimage.convolve(a, CONV3, mode="nearest"),
                   {"op": "convolve", "size": 3, "mask": CONV3.ravel().tolist()}),
    "mean 3": (lambda a: ndimage.uniform_filter(a, 3, mode="nearest"), {"op": "mean", "size": 3}),
    "mean 7": (lambda a: ndimage.uniform_filter(a, 7, mode="nearest"), None),
    "gaussian 1": (lambda a: gaussian(a, 1.0), None),
    "gaussian 2": (lambda a: gaussian(a, 2.0), {"op": "gaussian", "sigma": 2}),
    "median 3": (lambda a: ndimage.median_filter(a, 3, mode="nearest"), {"op": "median", "size": 3}),
    "median 5": (lambda a: ndimage.median_filter(a, 5, mode="nearest"), None),
    "median 7": (lambda a: ndimage.median_filter(a, 7, mode="nearest"), None),
    "laplacian": (lambda a: ndimage.laplace(a, mode="nearest"), {"op": "laplacian"}),
    "sharpen": (lambda a: a - ndimage.laplace(a, mode="nearest"), None),
    "unsharp 2 1": (lambda a: a + 2 * (a - gaussian(a, 1.0)), None),
    "gradient_magnitude": (gradient_magnitude, {"op": "gradient_magnitude"}),
    "gradient_threshold": (lambda a: np.where(gradient_magnitude(a) > 10, a, 0), None),
    "dilate 3": (lambda a: ndimage.grey_dilation(a, size=(3, 3, 3), mode="nearest"), {"op": "dilate", "size": 3}),
    "erode 3": (lambda a: ndimage.grey_erosion(a, size=(3, 3, 3), mode="nearest"), None),
    "diffusion 5": (lambda a: diffusion(a, 20.0, 5, 0.15), {"op": "diffusion", "kappa": 20, "iterations": 5, "step": 0.15}),
}


def timed(fn, a, repeats):
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn(a)
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return float(np.median(wall)), float(np.median(cpu))


def read_tiff_stack(path):
    from PIL import Image
    img = Image.open(path)
    pages = []
    for i in range(img.n_frames):
        img.seek(i)
        pages.append(np.array(img, dtype=np.float32))
    return np.stack(pages)


def check(ivie_filter, embryo):
    print("\ncheck: ivie-filter vs scipy.ndimage on embryo.nrrd (256^3), max |difference|")
    a = embryo.astype(np.float32)
    with tempfile.TemporaryDirectory() as d:
        for label, (fn, stage) in OPS.items():
            if stage is None:
                continue
            chain = os.path.join(d, "chain.json")
            with open(chain, "w") as f:
                json.dump([stage], f)
            out = os.path.join(d, "out.tif")
            subprocess.run([ivie_filter, "--volume", os.path.join(SHARED, "embryo.nrrd"), "--chain", chain, "--out", out],
                           check=True)
            diff = float(np.max(np.abs(read_tiff_stack(out) - fn(a))))
            print(f"  {label:<20} {diff:.3g}")


TIME_UNIT_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


def read_ivie(path):
    """(label, size) -> (median wall ms, median process CPU ms) of bench_filters' "filters/" cases:
    Google Benchmark's median aggregate, or the single run when there was one repetition."""
    with open(path) as f:
        runs = json.load(f)["benchmarks"]
    out = {}
    for run in runs:
        m = re.fullmatch(r"filters/([^/]+)/(\d+)x\d+x\d+(?:/.*)?", run["run_name"])  # ".../real_time"
        if not m or run.get("error_occurred"):
            continue
        median = run["run_type"] == "aggregate" and run["aggregate_name"] == "median"
        if median or run.get("repetitions", 1) == 1:
            unit = TIME_UNIT_MS[run["time_unit"]]
            out[(m.group(1), int(m.group(2)))] = (run["real_time"] * unit, run["cpu_time"] * unit)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default="bench_filters.json",
                    help="bench_filters' --benchmark_out=FILE --benchmark_out_format=json (for the ratios)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sizes", default="256,512")
    ap.add_argument("--check", metavar="IVIE_FILTER", help="path of ivie-filter: compare outputs too")
    args = ap.parse_args()
    embryo = read_nrrd(os.path.join(SHARED, "embryo.nrrd"))
    ivie = read_ivie(args.json) if os.path.exists(args.json) else {}
    if not ivie:
        print(f"no IVIE times in {args.json}: ratios left out", file=sys.stderr)
    print(f"{'op':<20} {'volume':<12} {'scipy ms':>10} {'scipy cpu':>10} {'ivie ms':>10} {'ivie cpu':>10} "
          f"{'ratio':>7} {'cpu ratio':>9}")
    for size in map(int, args.sizes.split(",")):
        a = bench_input(embryo, size)
        for label, (fn, _) in OPS.items():
            if size == 512 and label == "median 7":
                continue
            ms, cpu = timed(fn, a, 1 if label.startswith("median 7") or label.startswith("median 5") else args.repeats)
            iv = ivie.get((label, size))
            ratio = f"{ms / iv[0]:7.1f}" if iv else f"{'-':>7}"
            cpu_ratio = f"{cpu / iv[1]:9.1f}" if iv else f"{'-':>9}"
            ivs = f"{iv[0]:10.1f} {iv[1]:10.1f}" if iv else f"{'-':>10} {'-':>10}"
            print(f"{label:<20} {size}x{size}x64 {ms:10.1f} {cpu:10.1f} {ivs} {ratio} {cpu_ratio}", flush=True)
    if args.check:
        check(args.check, embryo)
    return 0


if __name__ == "__main__":
    sys.exit(main())
