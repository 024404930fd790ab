#!/usr/bin/env bash
# Runs every test of the project on a fresh machine: installs what the suite needs, checks
# formatting and lints, builds and tests. Used by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."

# The CPU engine needs only the Rust toolchain. Later parts (FMU bindings, GPU on lavapipe,
# fmpy suite) add their packages here, so this one command stays the whole test run.
if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install the Rust toolchain (rustup) first" >&2
  exit 1
fi

cargo fmt --check
cargo clippy --release --all-targets -- -D warnings
cargo test --release
