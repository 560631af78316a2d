#!/usr/bin/env bash
# Scaling benchmarks: frame time and peak memory against resolution (the
# museum, 300×225 to 2400×1800) and against primitive count (the SPD's
# sphereflake "balls" at size factors 1 to 5: 10 to 66 430 spheres), for
# both backends, base tracer and interpolated (ε 0.05). One process per
# frame, so that its peak resident memory is the frame's own.
#   bash scripts/bench.sh [OUT_DIR]     (default out/scaling; ~30 minutes)
# Writes OUT_DIR/scaling.csv, and from it (scripts/scaling_report.py)
# OUT_DIR/scaling.md (the tables README shows, with each series' growth
# rate: the slope of log time and log memory against log work between its
# first and last row) and the log-log plots OUT_DIR/scaling-*.svg. First
# it runs the ray benchmark (`cargo bench --bench rays`: Embree against
# the BVH on the museum and the SPD scenes) into OUT_DIR/rays.md, and the
# time-against-error sweep (`retrace bench`) into OUT_DIR/bench/; last,
# the lights benchmark (scripts/lights.sh) into OUT_DIR/lights/.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-out/scaling}
if [ ! -x /usr/bin/time ]; then
  echo "error: /usr/bin/time is needed for peak memory: apt-get install time" >&2
  exit 1
fi
cargo build --release --quiet
cargo build --release --quiet --example spd
mkdir -p "$out/scenes"
bin=target/release/retrace
echo "rays (cargo bench --bench rays):"
cargo bench --quiet --bench rays > "$out/rays.log" 2>&1
python3 scripts/rays_report.py target/criterion > "$out/rays.md"
cat "$out/rays.md"
echo "time against error (retrace bench scenes/museum.toml):"
"$bin" bench scenes/museum.toml --out-dir "$out/bench" | tail -n 12
csv="$out/scaling.csv"
echo "series,scene,backend,mode,width,height,primitives,seconds,peak_mb,interpolated_fraction" > "$csv"

# One frame: its seconds and interpolated fraction from --stats, its peak
# resident memory from time(1).
frame() { # series scene backend mode width height
  local series=$1 scene=$2 backend=$3 mode=$4 w=$5 h=$6 flags=()
  [ "$mode" = interpolated ] && flags=(--interpolate --epsilon 0.05)
  /usr/bin/time -f "%M" -o "$out/rss.txt" "$bin" render "$scene" --backend "$backend" \
    --width "$w" --height "$h" "${flags[@]}" -o "$out/frame.exr" --stats "$out/stats.json" > /dev/null 2>&1
  python3 - "$out/stats.json" "$out/rss.txt" "$series" "$scene" "$backend" "$mode" "$w" "$h" >> "$csv" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
rss = int(open(sys.argv[2]).read().split()[-1]) / 1024
f = s.get("interpolated_fraction", 0.0)
print(",".join(sys.argv[3:9] + [str(s["primitives"]), f"{s['seconds']:.4f}", f"{rss:.1f}", f"{f:.4f}"]))
EOF
  echo "  $series $backend $mode ${w}x$h: $(tail -1 "$csv" | cut -d, -f8-)"
}

echo "resolution (museum):"
for r in 300x225 600x450 1200x900 2400x1800; do
  for b in embree bvh; do
    for m in base interpolated; do
      frame resolution scenes/museum.toml "$b" "$m" "${r%x*}" "${r#*x}"
    done
  done
done
echo "primitives (sphereflakes, 600x600):"
for n in 1 2 3 4 5; do
  target/release/examples/spd balls "$n" "$out/scenes/balls$n.nff" > /dev/null
  for b in embree bvh; do
    for m in base interpolated; do
      frame primitives "$out/scenes/balls$n.nff" "$b" "$m" 600 600
    done
  done
done

python3 scripts/scaling_report.py "$csv" "$out" > "$out/scaling.md"
cat "$out/scaling.md"

echo "interpolants against the number of lights (scripts/lights.sh):"
bash scripts/lights.sh "$out/lights"
