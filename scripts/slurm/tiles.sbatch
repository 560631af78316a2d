#!/usr/bin/env bash
# One tile of a large frame per array task: the frame (W × H) cut into a
# COLS × ROWS grid, task k rendering cell (k mod COLS, k div COLS) with
# --region into OUT_DIR/tiles/tile-KKKK.exr (an EXR that keeps its place).
# Submitted by submit.sh:
#   sbatch --array=0-K tiles.sbatch RETRACE SCENE OUT_DIR W H COLS ROWS [retrace args...]
# then `retrace merge OUT_DIR/tiles/tile-*.exr -o FRAME` puts them together.
#SBATCH --job-name=retrace-tiles
set -euo pipefail
retrace=$1 scene=$2 out_dir=$3 w=$4 h=$5 cols=$6 rows=$7
shift 7
k=${SLURM_ARRAY_TASK_ID:?run as an array job (sbatch --array)}
((k < cols * rows)) || { echo "task $k is past the $cols × $rows grid"; exit 0; }
c=$((k % cols)) r=$((k / cols))
x0=$((c * w / cols)) x1=$(((c + 1) * w / cols))
y0=$((r * h / rows)) y1=$(((r + 1) * h / rows))
mkdir -p "$out_dir/tiles"
tile=$(printf '%s/tiles/tile-%04d.exr' "$out_dir" "$k")
echo "tile $k: pixels $x0..$x1 × $y0..$y1 of $w × $h on $(hostname)"
exec "$retrace" render "$scene" --width "$w" --height "$h" --region "$x0,$y0,$x1,$y1" -o "$tile" \
  --threads "${SLURM_CPUS_PER_TASK:-0}" "$@"
