#!/usr/bin/env bash
# The render farm for real: a one-node SLURM cluster on localhost
# (scripts/slurm/local-cluster.sh), the museum walk submitted in chunks and
# a frame in tiles (scripts/slurm/submit.sh), each checked against a local
# run, bit for bit. Installs Debian's SLURM and munge (root) and starts
# their daemons, so it is opt-in locally (`bash tests/slurm.sh`); CI runs it.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$PWD
cargo build --quiet
retrace=$repo/target/debug/retrace
tmp=$(mktemp -d /tmp/retrace-slurm.XXXXXX)
bash scripts/slurm/local-cluster.sh install
trap 'bash scripts/slurm/local-cluster.sh stop "$tmp/cluster"' EXIT
bash scripts/slurm/local-cluster.sh start "$tmp/cluster"
export SLURM_CONF=$tmp/cluster/slurm.conf RETRACE=$retrace
passed=0 failed=0
check() { # name, then a command that must succeed
  local name=$1
  shift
  if "$@"; then
    passed=$((passed + 1))
    echo "ok: $name"
  else
    failed=$((failed + 1))
    echo "FAILED: $name" >&2
  fi
}
same() { "$retrace" compare "$1" "$2" --max-error 0 >/dev/null; }

# 1. The walk in chunks of 8 frames (2 tasks at a time on 2 cores, 1 thread
# each), against one local run of the whole path with the same span.
scene=scenes/museum.toml walk=scenes/museum_walk.toml
size=(--width 160 --height 120)
"$retrace" render "$scene" --camera-path "$walk" "${size[@]}" --interpolate --reuse-span 8 \
  --out-dir "$tmp/local" >/dev/null
n=$("$retrace" render "$scene" --camera-path "$walk" --dry-run)
bash scripts/slurm/submit.sh path "$scene" "$walk" --out-dir "$tmp/farm" --chunk 8 --cpus 1 --wait \
  -- "${size[@]}" --interpolate
frames_equal() {
  local f bad=0 count=0
  for f in "$tmp/local"/frame-*.exr; do
    count=$((count + 1))
    same "$f" "$tmp/farm/$(basename "$f")" || { echo "differs: $(basename "$f")" >&2; bad=1; }
  done
  ((count == n && bad == 0))
}
check "the walk's $n frames from $(((n + 7) / 8)) chunks equal the local run" frames_equal
check "every chunk kept its report" test "$(ls "$tmp"/farm/chunk-*/report.json | wc -l)" -eq $(((n + 7) / 8))

# 2. One frame as 3 × 2 tiles, merged by the last job, against a local frame.
"$retrace" render "$scene" --width 240 --height 180 -o "$tmp/frame.exr" >/dev/null
bash scripts/slurm/submit.sh tiles "$scene" --width 240 --height 180 --grid 3x2 --out-dir "$tmp/tiles" \
  --cpus 1 --wait
check "the merged tiles are the frame" same "$tmp/frame.exr" "$tmp/tiles/frame.exr"
check "six tiles" test "$(ls "$tmp"/tiles/tiles/tile-*.exr | wc -l)" -eq 6

# 3. Bad work is refused before anything is queued.
before=$(squeue -h | wc -l)
refused() { ! bash scripts/slurm/submit.sh "$@" 2>/dev/null; }
check "a bad option is refused at submission" refused path "$scene" "$walk" --out-dir "$tmp/bad" -- --epsilon 5
check "a bad chunk length is refused" refused path "$scene" "$walk" --out-dir "$tmp/bad" --chunk 0
check "tiles without a size are refused" refused tiles "$scene" --out-dir "$tmp/bad"
check "nothing was queued" test "$(squeue -h | wc -l)" -eq "$before"

rm -rf "$tmp/local" "$tmp/farm" "$tmp/tiles"
echo "slurm: $passed passed, $failed failed"
((failed == 0))
