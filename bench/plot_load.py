#!/usr/bin/env python3
# Draws ivie-load reports as frames/s per session against the number of sessions (mean with the
# min-max band: the band's width is the unfairness), one line per volume, pattern and target URL, and the
# aggregate frames/s beside it. Depends on: python3-matplotlib (Debian).
"""usage: plot_load.py OUT.png REPORT.json [REPORT.json ...]   (reports of ivie-load --json)"""
import json
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def series(reports):
    """(volume, pattern, size, url) -> sorted [(sessions, mean, min, max, total)]."""
    out = defaultdict(list)
    for r in reports:
        c = r["config"]
        out[(c["volume"], c["pattern"], c["size"], c["url"])].append(
            (c["sessions"], r["fps_mean"], r["fps_min"], r["fps_max"], r["fps_total"]))
    return {k: sorted(v) for k, v in out.items()}


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    reports = [json.load(open(p)) for p in sys.argv[2:]]
    fig, (per, agg) = plt.subplots(1, 2, figsize=(11, 4.2))
    for (volume, pattern, size, url), rows in series(reports).items():
        n = [r[0] for r in rows]
        label = f"{volume} ({pattern}, {size}) {url}"
        line, = per.plot(n, [r[1] for r in rows], marker="o", label=label)
        per.fill_between(n, [r[2] for r in rows], [r[3] for r in rows], color=line.get_color(),
                         alpha=0.2)
        agg.plot(n, [r[4] for r in rows], marker="o", color=line.get_color(), label=label)
    for ax, title in ((per, "frames/s per session (band: min..max)"),
                      (agg, "frames/s, all sessions")):
        ax.set_xscale("log", base=2)
        ax.set_yscale("log")
        ax.set_xlabel("concurrent sessions")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
    per.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(sys.argv[1], dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
