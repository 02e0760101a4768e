#!/usr/bin/env python3
# Draws bench_methods' CSV as time against error (PSNR vs the reference), one panel per scene and
# colour map, with each method's Pareto front. Depends on: python3-matplotlib (Debian).
"""usage: plot_methods.py methods.csv out.png [--view NAME]"""
import csv
import math
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def pareto(points):
    """The points no other point beats in both time (lower) and PSNR (higher), by time."""
    front, best = [], -math.inf
    for t, q, label in sorted(points):
        if q > best:
            front.append((t, q, label))
            best = q
    return front


def main():
    args = sys.argv[1:]
    if len(args) < 2:
        print(__doc__)
        return 2
    view = None
    if "--view" in args:
        view = args[args.index("--view") + 1]
    rows = list(csv.DictReader(open(args[0])))
    panels = defaultdict(lambda: defaultdict(list))  # (scene, look) -> method -> points
    for r in rows:
        if view and r["view"] != view:
            continue
        psnr = float(r["psnr"])
        psnr = min(psnr, 80.0)  # identical images plot at the top
        panels[(r["scene"], r["look"])][r["method"]].append(
            (float(r["render_ms"]), psnr, r["quality"] + " " + r["view"]))
    keys = sorted(panels)
    cols = min(2, len(keys))
    nrows = (len(keys) + cols - 1) // cols
    fig, axes = plt.subplots(nrows, cols, figsize=(7 * cols, 4.5 * nrows), squeeze=False)
    for ax, key in zip(axes.flat, keys):
        for method, pts in sorted(panels[key].items()):
            t, q, _ = zip(*pts)
            line = ax.scatter(t, q, s=14, alpha=0.5, label=method)
            front = pareto(pts)
            ax.plot([p[0] for p in front], [p[1] for p in front], "-", color=line.get_facecolor()[0])
        ax.set_xscale("log")
        ax.axhline(40, color="grey", lw=0.6, ls="--")
        ax.axhline(30, color="grey", lw=0.6, ls=":")
        ax.axvline(10, color="grey", lw=0.6, ls=":")
        ax.set_title(f"{key[0]}, {key[1]} colour map")
        ax.set_xlabel("median render time (ms, log)")
        ax.set_ylabel("PSNR vs reference (dB)")
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[len(keys):]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(args[1], dpi=110)
    print("wrote", args[1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
