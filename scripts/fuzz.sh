#!/usr/bin/env bash
# Bounded fuzzing of every target in fuzz/ (cargo-fuzz on the stable
# toolchain: coverage-guided, without sanitizers, which would need nightly).
# Usage: scripts/fuzz.sh [seconds per target, default 20] [targets...]
# A crash leaves its input in fuzz/artifacts/<target>/ and fails the run:
# turn it into a regression test.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
secs=${1:-20}
shift || true
targets=("$@")
((${#targets[@]})) || targets=(toml_scene nff_scene obj_mesh edit_script capi_calls)
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked --quiet
cargo fuzz build -s none -O
for t in "${targets[@]}"; do
  corpus="fuzz/corpus/$t"   # grows run by run; ignored by git
  mkdir -p "$corpus"
  echo "fuzzing $t for ${secs}s"
  cargo fuzz run -s none -O "$t" "$corpus" "fuzz/seeds/$t" -- \
    -max_total_time="$secs" -rss_limit_mb=4096 -timeout=20 -print_final_stats=1 2>&1 | grep -E "^(Done|stat::number_of_executed_units)|SUMMARY|panicked|ERROR" || true
  # A failing run exits non-zero through pipefail only via grep; check for
  # crash artifacts instead.
  if compgen -G "fuzz/artifacts/$t/*" >/dev/null; then
    echo "fuzz target $t crashed: see fuzz/artifacts/$t/" >&2
    exit 1
  fi
done
