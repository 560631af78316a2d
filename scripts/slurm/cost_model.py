#!/usr/bin/env python3
"""The render farm's cost model, from measured runs.

A camera path of F frames cut into chunks of L frames runs one chunk per
array task. With interpolation, each chunk starts afresh (--reuse-span L):
its first frame builds every interpolant it uses, the later ones reuse
them. Short chunks spread over more nodes but pay that first frame more
often; long chunks keep reuse but leave nodes idle.

Each argument is the output folder of one run of the whole path with
`--reuse-span L --baseline` (its report.json): the seconds of every frame
of a run with span L are exactly the seconds chunks of length L would take,
and base_seconds are the base tracer's for the same frames. For N nodes
the chunks (or, for the base tracer, single frames) go in order to the
first free node, as a job array's tasks do; `--overhead S` adds S seconds
per task (start-up, scene load, acceleration build); the base tracer's
frames go ceil(F / N) to a task. Prints, per N, the
makespan of each chunk length and of the base tracer (by frames, and
past N = F by tiles of frames), and the best.

  cost_model.py [--overhead S] [--nodes 1,2,...] RUN_DIR...
"""
import argparse
import heapq
import json
import math
import os


def makespan(tasks, nodes, overhead):
    free = [0.0] * min(nodes, len(tasks))
    heapq.heapify(free)
    for t in tasks:
        heapq.heappush(free, heapq.heappop(free) + t + overhead)
    return max(free)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--overhead", type=float, default=0.0)
    ap.add_argument("--nodes", default="1,2,5,10,20,50,100,200,500,1000")
    a = ap.parse_args()
    nodes = [int(n) for n in a.nodes.split(",")]
    runs = []
    base = None
    for d in a.runs:
        r = json.load(open(os.path.join(d, "report.json")))
        secs = [f["seconds"] for f in r["frames"]]
        span = r["span"] or len(secs)
        chunks = [sum(secs[i:i + span]) for i in range(0, len(secs), span)]
        runs.append((span, chunks, sum(secs)))
        if all(f.get("base_seconds") is not None for f in r["frames"]):
            b = [f["base_seconds"] for f in r["frames"]]
            base = b if base is None else [min(x, y) for x, y in zip(base, b)]
        size = f'{r["width"]}×{r["height"]}'
        frames = len(secs)
    runs.sort()
    print(f"{frames} frames at {size}; per-task overhead {a.overhead:g} s")
    print()
    print("| chunk L | chunks | CPU s | " + " | ".join(f"N={n}" for n in nodes) + " |")
    print("|---|---|---|" + "---|" * len(nodes))
    best = {n: (math.inf, "") for n in nodes}
    for span, chunks, total in runs:
        cells = []
        for n in nodes:
            t = makespan(chunks, n, a.overhead)
            best[n] = min(best[n], (t, f"L={span}"))
            cells.append(f"{t:.1f}")
        print(f"| {span} | {len(chunks)} | {total:.1f} | " + " | ".join(cells) + " |")
    if base:
        cells = []
        for n in nodes:
            # Frames do not depend on each other: ceil(F / N) a task, so
            # that each node pays the start-up once.
            k = math.ceil(len(base) / n)
            t = makespan([sum(base[i:i + k]) for i in range(0, len(base), k)], n, a.overhead)
            best[n] = min(best[n], (t, "base"))
            cells.append(f"{t:.1f}")
        print(f"| base tracer | {len(base)} | {sum(base):.1f} | " + " | ".join(cells) + " |")
        # Past one node per frame, frames split into k = N div F tiles
        # (--region), each taken at 1/k of its frame's time: the ideal
        # split, uneven in practice since tiles differ in cost.
        cells = []
        for n in nodes:
            k = max(1, n // len(base))
            t = makespan([b / k for b in base for _ in range(k)], n, a.overhead)
            best[n] = min(best[n], (t, "base, tiles"))
            cells.append(f"{t:.2f}" if k > 1 else "")
        print(f"| base tracer, N div F tiles a frame | | | " + " | ".join(cells) + " |")
    print("| best | | | " + " | ".join(b[1] for b in best.values()) + " |")


if __name__ == "__main__":
    main()
