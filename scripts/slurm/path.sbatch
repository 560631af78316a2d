#!/usr/bin/env bash
# One chunk of a camera path per array task: frames k·N .. (k+1)·N - 1 of
# the path, with the interpolants starting afresh at each chunk
# (--reuse-span N, with --interpolate), so a chunk replays nothing and its frames equal those
# of one run of the whole path with the same span, bit for bit.
# Submitted by submit.sh:
#   sbatch --array=0-K path.sbatch RETRACE SCENE CAMERA_PATH OUT_DIR N [retrace args...]
# Frames and the chunk's report go to OUT_DIR/chunk-KKKK/; collect.sh
# gathers the frames.
#SBATCH --job-name=retrace-path
set -euo pipefail
retrace=$1 scene=$2 camera_path=$3 out_dir=$4 chunk=$5
shift 5
k=${SLURM_ARRAY_TASK_ID:?run as an array job (sbatch --array)}
n=$("$retrace" render "$scene" --camera-path "$camera_path" --dry-run "$@")
a=$((k * chunk))
b=$((a + chunk < n ? a + chunk : n))
if ((a >= n)); then
  echo "chunk $k starts past the path's $n frames: nothing to do"
  exit 0
fi
dir=$(printf '%s/chunk-%04d' "$out_dir" "$k")
# Without interpolants there is nothing to carry over, and no span.
span=()
for x in "$@"; do [[ $x == --interpolate ]] && span=(--reuse-span "$chunk"); done
echo "chunk $k: frames $a..$b of $n on $(hostname), ${SLURM_CPUS_PER_TASK:-all} cpus"
exec "$retrace" render "$scene" --camera-path "$camera_path" --frames "$a..$b" "${span[@]}" \
  --out-dir "$dir" --threads "${SLURM_CPUS_PER_TASK:-0}" "$@"
