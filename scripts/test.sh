#!/usr/bin/env bash
# Runs every test of the project on a fresh machine: installs what the suite needs
# (scripts/setup.sh), checks formatting and lints, builds, packs the FMU, runs the Rust tests
# (the FMU importers among them) and the Python suite (fmpy, FMU checkers, VTK). Used by
# .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

cargo fmt --check
cargo clippy --release --all-targets -- -D warnings
bash scripts/pack.sh
cargo test --release
.venv/bin/python -m pytest -q tests/python
