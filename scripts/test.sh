#!/usr/bin/env bash
# The whole test suite: formatting, lints, unit, integration and C tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
if cargo fmt --version >/dev/null 2>&1; then cargo fmt --all -- --check; fi
if cargo clippy --version >/dev/null 2>&1; then cargo clippy --all-targets --quiet -- -D warnings; fi
cargo build --quiet   # the static library the C tests link
cargo test --quiet
