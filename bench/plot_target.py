#!/usr/bin/env python3
# Draws bench_target's CSV as time against error, one panel per scene: every rung the oracle
# rendered (grey), its front (the cheapest setting for each accuracy, a line), and the stills
# target::draw made per method at each target (coloured), as an SVG (no plotting library
# needed). Depends on: Python 3 alone.
"""usage: plot_target.py target.csv out.svg"""
import csv
import math
import sys
from collections import defaultdict

COLOURS = {"slices2d": "#1f77b4", "shearwarp": "#d62728", "raycast": "#2ca02c",
           "slices3d": "#9467bd", "auto": "#000000"}
PANEL_W, PANEL_H, MARGIN = 360, 260, 48


def front(points):
    """The grid points no cheaper point beats in PSNR, by time."""
    out, best = [], -math.inf
    for ms, db in sorted(points):
        if db > best:
            out.append((ms, db))
            best = db
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    scenes = defaultdict(lambda: {"grid": [], "target": [], "auto": []})
    with open(sys.argv[1]) as f:
        for row in csv.DictReader(f):
            kind = row["kind"]
            point = (float(row["ms"]), min(float(row["psnr"]), 99.0))
            entry = scenes[row["scene"]]
            if kind == "grid":
                entry["grid"].append(point)
            else:
                entry["target" if kind == "target" else "auto"].append(
                    (row["method"], float(row["target"]), *point))
    cols = 3
    rows = (len(scenes) + cols - 1) // cols
    width, height = cols * (PANEL_W + MARGIN) + MARGIN, rows * (PANEL_H + 2 * MARGIN) + MARGIN
    svg = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="11">',
           f'<rect width="{width}" height="{height}" fill="white"/>']
    for i, (name, data) in enumerate(sorted(scenes.items())):
        ox = MARGIN + (i % cols) * (PANEL_W + MARGIN)
        oy = MARGIN + (i // cols) * (PANEL_H + 2 * MARGIN)
        pts = data["grid"] + [(t[2], t[3]) for t in data["target"] + data["auto"]]
        lo_ms = min(p[0] for p in pts) / 1.5
        hi_ms = max(p[0] for p in pts) * 1.5
        lo_db, hi_db = 20.0, max(60.0, min(100.0, max(p[1] for p in pts) + 2))

        def x(ms):
            return ox + PANEL_W * math.log(ms / lo_ms) / math.log(hi_ms / lo_ms)

        def y(db):
            return oy + PANEL_H * (1 - (min(db, hi_db) - lo_db) / (hi_db - lo_db))

        svg.append(f'<rect x="{ox}" y="{oy}" width="{PANEL_W}" height="{PANEL_H}" fill="none" '
                   f'stroke="#888"/>')
        svg.append(f'<text x="{ox}" y="{oy - 8}" font-weight="bold">{name}</text>')
        for db in range(int(lo_db), int(hi_db) + 1, 10):
            svg.append(f'<line x1="{ox}" x2="{ox + PANEL_W}" y1="{y(db):.1f}" y2="{y(db):.1f}" '
                       f'stroke="#eee"/><text x="{ox - 4}" y="{y(db) + 4:.1f}" '
                       f'text-anchor="end">{db}</text>')
        decade = 10 ** math.floor(math.log10(lo_ms))
        while decade <= hi_ms:
            for m in (1, 2, 5):
                ms = decade * m
                if lo_ms <= ms <= hi_ms:
                    svg.append(f'<text x="{x(ms):.1f}" y="{oy + PANEL_H + 14}" '
                               f'text-anchor="middle">{ms:g}</text>')
            decade *= 10
        svg.append(f'<text x="{ox + PANEL_W / 2}" y="{oy + PANEL_H + 28}" '
                   f'text-anchor="middle">ms per still (log)</text>')
        for ms, db in data["grid"]:
            svg.append(f'<circle cx="{x(ms):.1f}" cy="{y(db):.1f}" r="2" fill="#bbb"/>')
        line = " ".join(f"{x(ms):.1f},{y(db):.1f}" for ms, db in front(data["grid"]))
        svg.append(f'<polyline points="{line}" fill="none" stroke="#555" stroke-width="1.5"/>')
        for method, target, ms, db in data["target"] + [("auto", *t[1:]) for t in data["auto"]]:
            c = COLOURS.get(method, "#ff7f0e")
            r = 6 if method == "auto" else 4
            svg.append(f'<circle cx="{x(ms):.1f}" cy="{y(db):.1f}" r="{r}" fill="none" '
                       f'stroke="{c}" stroke-width="1.5"><title>{method} at {target:g} dB: '
                       f'{ms:.1f} ms, {db:.1f} dB</title></circle>')
        for target in sorted({t[1] for t in data["target"]}):
            svg.append(f'<line x1="{ox}" x2="{ox + PANEL_W}" y1="{y(target):.1f}" '
                       f'y2="{y(target):.1f}" stroke="#f4a" stroke-dasharray="3,3"/>')
    lx = MARGIN
    for method, c in COLOURS.items():
        svg.append(f'<circle cx="{lx}" cy="{height - 14}" r="4" fill="none" stroke="{c}" '
                   f'stroke-width="1.5"/><text x="{lx + 8}" y="{height - 10}">{method}</text>')
        lx += 90
    svg.append(f'<text x="{lx}" y="{height - 10}">grey: every rung (oracle), line: its front, '
               f'dashed: the targets</text>')
    svg.append("</svg>")
    with open(sys.argv[2], "w") as f:
        f.write("\n".join(svg) + "\n")


if __name__ == "__main__":
    main()
