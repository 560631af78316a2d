#!/usr/bin/env bash
# Where interpolants pay: `retrace bench` (ε 0.05) of the museum lit by 1,
# 2, 4 and 8 ceiling lights of one total power (examples/museum.rs
# --lights N; 1200×900) and of two scenes of the Standard Procedural
# Databases (scenes/balls.nff, scenes/gears.nff, at their own size). Each
# bench row times the base frame and, in the same run, the first
# interpolated frame, the same view again, a 0.2 ft step and a 2.5° pan.
#   bash scripts/lights.sh [OUT_DIR]     (default out/lights; ~6 minutes)
# Writes OUT_DIR/lights.csv, OUT_DIR/lights.md (the table README shows)
# and OUT_DIR/lights.svg (speed-up per kind of frame against lights).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/lights}
mkdir -p "$out"
cargo build --release --quiet
cargo build --release --quiet --example museum
bin=target/release/retrace
runs=()
for n in 1 2 4 8; do
  target/release/examples/museum --lights "$n" --out "$out/museum-$n.toml" >/dev/null
  runs+=("museum,$n,$out/museum-$n.toml")
done
runs+=("balls,,scenes/balls.nff" "gears,,scenes/gears.nff")
csv="$out/lights.csv"
first=1
for r in "${runs[@]}"; do
  IFS=, read -r name lights scene <<<"$r"
  echo "bench $scene" >&2
  "$bin" bench "$scene" --epsilons 0.05 --out-dir "$out/$name$lights" >/dev/null
  if [ $first = 1 ]; then
    echo "scene,lights,$(head -1 "$out/$name$lights/bench.csv")" > "$csv"
    first=0
  fi
  n=${lights:-$(grep -c '^l ' "$scene" || true)}
  echo "$name,$n,$(sed -n 2p "$out/$name$lights/bench.csv")" >> "$csv"
done
python3 scripts/lights_report.py "$csv" "$out/lights.svg" | tee "$out/lights.md"
