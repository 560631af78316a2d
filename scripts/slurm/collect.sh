#!/usr/bin/env bash
# After every chunk of a path job: moves the chunks' frames into OUT_DIR
# (each chunk keeps its report.md and report.json in OUT_DIR/chunk-KKKK/)
# and checks that no frame is missing. Run by submit.sh as the job that
# waits for the array (afterok).
#   collect.sh OUT_DIR FRAMES
set -euo pipefail
out_dir=$1 frames=$2
shopt -s nullglob
for f in "$out_dir"/chunk-*/frame-*; do
  mv -f "$f" "$out_dir/"
done
have=$(find "$out_dir" -maxdepth 1 -name 'frame-*' | wc -l)
if ((have != frames)); then
  echo "collect: $have of $frames frames in $out_dir" >&2
  exit 1
fi
echo "collect: $frames frames in $out_dir"
