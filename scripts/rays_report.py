#!/usr/bin/env python3
"""README's Embree-against-BVH table from `cargo bench --bench rays`.

Reads criterion's records under target/criterion (benchmark.json: the
group, the function and its throughput; estimates.json: the mean time)
and prints, per scene, the build (Mprimitives/s and ms) and each kind of
ray in Mrays/s for both backends, with their ratio.

  cargo bench --bench rays && python3 scripts/rays_report.py [CRITERION_DIR]
"""
import json
import os
import sys

root = sys.argv[1] if len(sys.argv) > 1 else "target/criterion"
runs = {}
for d, _, files in os.walk(root):
    if os.path.basename(d) != "new" or "benchmark.json" not in files:
        continue
    b = json.load(open(os.path.join(d, "benchmark.json")))
    e = json.load(open(os.path.join(d, "estimates.json")))
    kind, _, backend = b["function_id"].partition("/")
    if not backend:
        kind, backend = b["function_id"], b.get("value_str") or ""
    n = (b.get("throughput") or {}).get("Elements", 0)
    runs[(b["group_id"], kind, backend)] = (e["mean"]["point_estimate"] * 1e-9, n)

what = {
    "build": "build",
    "primary_batched": "primary rays, 16-ray batches",
    "primary_single": "primary rays, one at a time",
    "shadow": "shadow rays (any hit)",
    "secondary": "mirror bounces (incoherent, closest hit)",
}
scenes = ["museum", "balls", "gears", "tetra", "rings", "teapot"]
print("| scene | what | Embree | pure-Rust BVH | Embree / BVH |")
print("|---|---|---|---|---|")
for s in scenes:
    for k, label in what.items():
        e, b = runs.get((s, k, "embree")), runs.get((s, k, "bvh"))
        if not (e and b):
            continue
        if k == "build":
            name, cell = f"{s} ({e[1]} primitives)", lambda r: f"{r[0] * 1e3:.2f} ms"
        else:
            name, cell = s, lambda r: f"{r[1] / r[0] / 1e6:.1f} Mrays/s"
        # Embree / BVH as speed: > 1 where Embree is faster.
        print(f"| {name} | {label} | {cell(e)} | {cell(b)} | {b[0] / e[0]:.2f}× |")
