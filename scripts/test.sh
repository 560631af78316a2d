#!/usr/bin/env bash
# The whole test suite: formatting, lints, unit, integration and C tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
# Lints are part of the suite: a machine without them gets them, or fails.
for c in fmt:rustfmt clippy:clippy; do
  if ! cargo "${c%%:*}" --version >/dev/null 2>&1; then
    rustup component add "${c##*:}" || { echo "cargo ${c%%:*} is missing and cannot be installed" >&2; exit 1; }
  fi
done
cargo fmt --all -- --check
cargo clippy --all-targets --quiet -- -D warnings
cargo build --quiet   # the static library the C tests link
cargo test --quiet
# The pure-Rust build (BVH backend, `image` crate): no Embree, no OpenImageIO.
cargo clippy --all-targets --quiet --no-default-features -- -D warnings
cargo test --quiet --no-default-features
