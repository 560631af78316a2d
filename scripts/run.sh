#!/usr/bin/env bash
# The main job: renders the built-in default scene with both backends,
# compares them, renders it again with radiance interpolants, runs an edit
# session of it (scenes/three_spheres_edits.toml), renders a camera path
# about it with interpolants carried from frame to frame
# (scenes/three_spheres_walk.toml), renders the museum, and writes images
# and a report to out/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cargo build --release --quiet
bin=target/release/retrace
mkdir -p out
$bin render -o out/default.png --stats out/default.embree.json
$bin render -o out/default.exr --backend embree --stats out/default.embree.json
$bin render -o out/default.bvh.exr --backend bvh --stats out/default.bvh.json
$bin render -o out/default.interp.exr --interpolate --error-image out/default.error.png --stats out/default.interp.json
$bin session --edits scenes/three_spheres_edits.toml --out-dir out/session --save-scenes
$bin render --camera-path scenes/three_spheres_walk.toml --interpolate --baseline --out-dir out/walk --format png --width 320 --height 240
$bin render scenes/museum.toml -o out/museum.png --stats out/museum.json
{
  echo "# retrace report ($(date -u +%Y-%m-%dT%H:%M:%SZ), $(nproc) cores)"
  echo
  echo "## Default scene, Embree against the pure-Rust BVH"
  echo '```'
  $bin compare out/default.exr out/default.bvh.exr --epsilon 1e-3
  echo '```'
  echo
  echo "## Default scene, radiance interpolants (epsilon 0.05) against the base tracer"
  echo "Error-coded image: out/default.error.png"
  echo '```'
  $bin compare out/default.exr out/default.interp.exr --epsilon 0.05
  echo '```'
  echo
  echo "## Default scene, an edit session (frames and error-coded images in out/session)"
  echo
  sed -n '/^| step/,/^$/p' out/session/report.md
  echo
  echo "## Default scene, a camera path with interpolants carried over (frames in out/walk)"
  echo
  tail -n 1 out/walk/report.md
  for f in out/default.embree.json out/default.bvh.json out/default.interp.json out/museum.json; do
    echo "### $f"; echo '```json'; cat "$f"; echo '```'
  done
} > out/report.md
echo "wrote out/report.md"
