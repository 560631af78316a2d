#!/usr/bin/env python3
"""The scaling benchmark's report (scripts/bench.sh): from scaling.csv, the
tables with each series' growth rate on stdout (scaling.md), and one log-log
plot per series, time and peak memory against work, as SVG.
   python3 scripts/scaling_report.py CSV OUT_DIR"""
import csv
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reports  # noqa: E402

rows = list(csv.DictReader(open(sys.argv[1])))
print(f"Machine: {reports.machine()}; one process per frame.\n")
for series, work, label in [("resolution", lambda r: int(r["width"]) * int(r["height"]), "pixels"),
                            ("primitives", lambda r: int(r["primitives"]), "primitives")]:
    rs = [r for r in rows if r["series"] == series]
    keys = sorted({(r["backend"], r["mode"]) for r in rs})
    sizes = sorted({work(r) for r in rs})
    print(f"| {label} | " + " | ".join(f"{b} {m} (s / MB)" for b, m in keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for n in sizes:
        cells = []
        for k in keys:
            r = next(r for r in rs if work(r) == n and (r["backend"], r["mode"]) == k)
            extra = f", {float(r['interpolated_fraction']):.0%} interp." if k[1] == "interpolated" else ""
            cells.append(f"{float(r['seconds']):.3f} / {float(r['peak_mb']):.0f}{extra}")
        print(f"| {n} | " + " | ".join(cells) + " |")
    slopes = []
    for k in keys:
        a = next(r for r in rs if work(r) == sizes[0] and (r["backend"], r["mode"]) == k)
        b = next(r for r in rs if work(r) == sizes[-1] and (r["backend"], r["mode"]) == k)
        x = math.log(sizes[-1] / sizes[0])
        slope = lambda f: math.log(max(float(b[f]), 1e-9) / max(float(a[f]), 1e-9)) / x
        slopes.append(f"time ∝ {label}^{slope('seconds'):.2f}, memory ∝ {label}^{slope('peak_mb'):.2f}")
    print("| growth | " + " | ".join(slopes) + " |\n")


def plot(path, title, xlabel, series):
    """series: [(label, colour, dash, [(x, y)])], drawn on log-log axes."""
    W, H, L, R, T, B = 700, 400, 70, 230, 40, 50
    pts = [p for _, _, _, ps in series for p in ps]
    lx = [math.log10(x) for x, _ in pts]
    ly = [math.log10(max(y, 1e-9)) for _, y in pts]
    x0, x1 = math.floor(min(lx)), math.ceil(max(lx))
    y0, y1 = math.floor(min(ly)), math.ceil(max(ly))
    sx = lambda x: L + (math.log10(x) - x0) / (x1 - x0) * (W - L - R)
    sy = lambda y: H - B - (math.log10(max(y, 1e-9)) - y0) / max(y1 - y0, 1) * (H - T - B)
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>',
           f'<text x="{W / 2}" y="20" text-anchor="middle" font-size="14">{title}</text>']
    for d in range(x0, x1 + 1):
        x = L + (d - x0) / (x1 - x0) * (W - L - R)
        out.append(f'<line x1="{x}" y1="{T}" x2="{x}" y2="{H - B}" stroke="#ddd"/>')
        out.append(f'<text x="{x}" y="{H - B + 16}" text-anchor="middle">1e{d}</text>')
    for d in range(y0, y1 + 1):
        y = H - B - (d - y0) / max(y1 - y0, 1) * (H - T - B)
        out.append(f'<line x1="{L}" y1="{y}" x2="{W - R}" y2="{y}" stroke="#ddd"/>')
        out.append(f'<text x="{L - 6}" y="{y + 4}" text-anchor="end">1e{d}</text>')
    out.append(f'<text x="{(L + W - R) / 2}" y="{H - 12}" text-anchor="middle">{xlabel}</text>')
    reports.series(out, series, sx, sy, W - R, T)
    out.append("</svg>")
    open(path, "w").write("\n".join(out) + "\n")


colours = {("embree", "base"): "#1f77b4", ("embree", "interpolated"): "#ff7f0e",
           ("bvh", "base"): "#2ca02c", ("bvh", "interpolated"): "#d62728"}
for series, work, label in [("resolution", lambda r: int(r["width"]) * int(r["height"]), "pixels"),
                            ("primitives", lambda r: int(r["primitives"]), "primitives")]:
    rs = [r for r in rows if r["series"] == series]
    if not rs:
        continue
    lines = []
    for (b, m), c in colours.items():
        for field, unit, dash in [("seconds", "s", ""), ("peak_mb", "MB", "5,3")]:
            ps = sorted((work(r), float(r[field])) for r in rs if (r["backend"], r["mode"]) == (b, m))
            if ps:
                lines.append((f"{b} {m} ({unit})", c, dash, ps))
    plot(f"{sys.argv[2]}/scaling-{series}.svg",
         f"Frame time (solid, s) and peak memory (dashed, MB) against {label}", label, lines)
