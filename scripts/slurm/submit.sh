#!/usr/bin/env bash
# Submits retrace work to a SLURM cluster as job arrays.
#
#   submit.sh path  SCENE CAMERA_PATH --out-dir DIR [--chunk N] [resources] [-- retrace args]
#       a camera path in chunks of N frames (default 10), one array task
#       each, then a job that gathers the frames into DIR (collect.sh);
#   submit.sh tiles SCENE --width W --height H --out-dir DIR [--grid CxR] [--format EXT]
#                   [resources] [-- retrace args]
#       one large frame as a C × R grid of tiles (default 4x4), then a job
#       that merges them into DIR/frame.EXT (default exr).
#
# resources: --cpus C (per task, default 2), --mem MB, --time T,
#   --partition P, --account A, --max-parallel K (at most K tasks at once),
#   --wait (block until the last job ends; its exit code is the script's).
# retrace args go to every `retrace render`, e.g. -- --interpolate --epsilon 0.05.
# RETRACE names the binary (default: retrace on PATH, else this checkout's
# target/release/retrace); it, the scene and DIR must be at the same path on
# every node (a shared file system). Prints the job ids.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
die() { echo "submit.sh: $*" >&2; exit 2; }

mode=${1:-}
[[ $mode == path || $mode == tiles ]] || die "first argument: path or tiles (see the top of $0)"
shift
scene=${1:?submit.sh $mode SCENE ...}
shift
camera_path=
if [[ $mode == path ]]; then
  camera_path=${1:?submit.sh path SCENE CAMERA_PATH ...}
  shift
fi
out_dir= chunk=10 grid=4x4 format=exr width= height= wait=
sb=(--cpus-per-task=2)
while (($#)); do
  case $1 in
    --out-dir) out_dir=$2; shift 2 ;;
    --chunk) chunk=$2; shift 2 ;;
    --grid) grid=$2; shift 2 ;;
    --format) format=$2; shift 2 ;;
    --width) width=$2; shift 2 ;;
    --height) height=$2; shift 2 ;;
    --cpus) sb+=(--cpus-per-task="$2"); shift 2 ;;
    --mem) sb+=(--mem="$2"); shift 2 ;;
    --time) sb+=(--time="$2"); shift 2 ;;
    --partition) sb+=(--partition="$2"); shift 2 ;;
    --account) sb+=(--account="$2"); shift 2 ;;
    --max-parallel) max_parallel=$2; shift 2 ;;
    --wait) wait=1; shift ;;
    --) shift; break ;;
    *) die "unknown option $1" ;;
  esac
done
[[ -n $out_dir ]] || die "--out-dir is required"
retrace=${RETRACE:-$(command -v retrace || echo "$here/../../target/release/retrace")}
[[ -x $retrace ]] || die "no retrace binary at $retrace (set RETRACE)"
abs() { [[ $1 = /* ]] && echo "$1" || echo "$PWD/$1"; }
retrace=$(abs "$retrace") scene=$(abs "$scene") out_dir=$(abs "$out_dir")
mkdir -p "$out_dir/logs"
last=()
[[ -n $wait ]] && last=(--wait)
# The job that runs once every task of array $job succeeded (never, if one
# failed); with --wait, the script ends with it and takes its exit code.
finish() {
  local id
  if ! id=$(sbatch --parsable "${last[@]}" --dependency="afterok:${job%%;*}" --kill-on-invalid-dep=yes "$@"); then
    echo "submit.sh: the last job ${id:-} did not succeed: see $out_dir/logs/" >&2
    exit 1
  fi
  echo "last job: $id${wait:+ (done)}"
}

if [[ $mode == path ]]; then
  camera_path=$(abs "$camera_path")
  [[ $chunk =~ ^[1-9][0-9]*$ ]] || die "--chunk must be a positive number of frames"
  # Checks the scene and path here, before anything is queued.
  frames=$("$retrace" render "$scene" --camera-path "$camera_path" --dry-run "$@") || die "retrace refused the scene or path"
  tasks=$(((frames + chunk - 1) / chunk))
  array="0-$((tasks - 1))${max_parallel:+%$max_parallel}"
  job=$(sbatch --parsable "${sb[@]}" --array="$array" -o "$out_dir/logs/chunk-%a.out" \
    "$here/path.sbatch" "$retrace" "$scene" "$camera_path" "$out_dir" "$chunk" "$@")
  echo "path: $frames frames in $tasks chunks of $chunk: array job $job"
  finish --job-name=retrace-collect -o "$out_dir/logs/collect.out" "$here/collect.sh" "$out_dir" "$frames"
else
  [[ $width =~ ^[1-9][0-9]*$ && $height =~ ^[1-9][0-9]*$ ]] || die "tiles need --width and --height"
  [[ $grid =~ ^([1-9][0-9]*)x([1-9][0-9]*)$ ]] || die "--grid must be CxR, e.g. 4x4"
  cols=${BASH_REMATCH[1]} rows=${BASH_REMATCH[2]}
  ((cols <= width && rows <= height)) || die "a $grid grid has empty tiles in a $width × $height frame"
  "$retrace" render "$scene" --width "$width" --height "$height" --region "0,0,1,1" \
    -o "$out_dir/logs/.check.exr" --threads 1 "$@" >/dev/null || die "retrace refused the scene or options"
  rm -f "$out_dir/logs/.check.exr"
  rm -f "$out_dir"/tiles/tile-*.exr
  array="0-$((cols * rows - 1))${max_parallel:+%$max_parallel}"
  job=$(sbatch --parsable "${sb[@]}" --array="$array" -o "$out_dir/logs/tile-%a.out" \
    "$here/tiles.sbatch" "$retrace" "$scene" "$out_dir" "$width" "$height" "$cols" "$rows" "$@")
  echo "tiles: $cols × $rows tiles of a $width × $height frame: array job $job"
  finish --job-name=retrace-merge -o "$out_dir/logs/merge.out" \
    --wrap="\"$retrace\" merge \"$out_dir\"/tiles/tile-*.exr -o \"$out_dir/frame.$format\""
fi
