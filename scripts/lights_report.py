#!/usr/bin/env python3
"""The lights benchmark's report (scripts/lights.sh): from lights.csv, the
table on stdout and the plot of speed-up per kind of frame against the
number of lights (the museum rows), as SVG.
   python3 scripts/lights_report.py CSV SVG"""
import csv
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reports  # noqa: E402

rows = list(csv.DictReader(open(sys.argv[1])))
print(f"Machine: {reports.machine()}; ε = 0.05; speed-ups against the base frame of the same view, same run.\n")
kinds = [("first frame", "speedup_first"), ("same view again", "speedup_reuse"),
         ("step (0.2 ft in the museum)", "speedup_step"), ("2.5° pan", "speedup_pan")]
print("| scene | lights | base frame (s) | " + " | ".join(k for k, _ in kinds)
      + " | interpolated | eye rays skipped | pixels over the bound |")
print("|---" * (len(kinds) + 6) + "|")
for r in rows:
    over = max(float(r[f]) for f in ["fraction_over_bound", "step_fraction_over_bound", "pan_fraction_over_bound"])
    print(f"| {r['scene']} | {r['lights']} | {float(r['base_s']):.3f} | "
          + " | ".join(f"{float(r[f]):.2f}×" for _, f in kinds)
          + f" | {float(r['interpolated_fraction']):.1%} | {float(r['reuse_eye_rays_skipped']):.1%} | {over:.4%} |")

museum = sorted((r for r in rows if r["scene"] == "museum"), key=lambda r: int(r["lights"]))
W, H, L, R, T, B = 700, 400, 60, 190, 40, 50
xs = [int(r["lights"]) for r in museum]
ys = [float(r[f]) for r in museum for _, f in kinds]
x0, x1 = math.log2(min(xs)), math.log2(max(xs))
y1 = max(1.0, math.ceil(max(ys) * 2) / 2)
sx = lambda x: L + (math.log2(x) - x0) / max(x1 - x0, 1) * (W - L - R)
sy = lambda y: H - B - y / y1 * (H - T - B)
out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" font-family="sans-serif" font-size="12">',
       f'<rect width="{W}" height="{H}" fill="white"/>',
       f'<text x="{W / 2}" y="20" text-anchor="middle" font-size="14">Museum 1200×900: speed-up over the base frame against lights</text>']
for x in xs:
    out.append(f'<line x1="{sx(x)}" y1="{T}" x2="{sx(x)}" y2="{H - B}" stroke="#ddd"/>')
    out.append(f'<text x="{sx(x)}" y="{H - B + 16}" text-anchor="middle">{x}</text>')
steps = int(y1 / 0.5)
for i in range(steps + 1):
    y = i * 0.5
    out.append(f'<line x1="{L}" y1="{sy(y)}" x2="{W - R}" y2="{sy(y)}" stroke="{"#999" if y == 1 else "#ddd"}"/>')
    out.append(f'<text x="{L - 6}" y="{sy(y) + 4}" text-anchor="end">{y:.1f}×</text>')
out.append(f'<text x="{(L + W - R) / 2}" y="{H - 12}" text-anchor="middle">ceiling lights (same total power)</text>')
colours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728"]
lines = [(label, c, "", [(int(r["lights"]), float(r[f])) for r in museum]) for (label, f), c in zip(kinds, colours)]
reports.series(out, lines, sx, sy, W - R, T)
out.append("</svg>")
open(sys.argv[2], "w").write("\n".join(out) + "\n")
