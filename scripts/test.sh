#!/usr/bin/env bash
# Runs every test of the project on a fresh machine: installs what the suite needs
# (scripts/setup.sh), checks formatting and lints, builds, cross-builds the Windows DLL, packs
# the FMU with both binaries, runs the Rust tests (the FMU importers among them, and the DLL
# under wine) and, beside them, the Python suite (fmpy, FMU checkers, VTK). Used by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

cargo fmt --check
cargo clippy --release --all-targets -- -D warnings
# One build for the library, the CLI and every test: with --all-targets the features that the
# dev-dependencies ask of shared crates are unified into it, so `cargo test` below reuses it.
# (scripts/pack.sh builds without them, and cargo test would then build wgpu and the rest a
# second time: 6 min 15 s for this build against 3 min 44 s + 4 min 13 s, BENCHMARKS.md.)
cargo build --release --all-targets
# The FMU with both binaries, stripped, from the build above: the one packing path.
bash scripts/pack.sh --built
# The Rust tests and the Python suite run side by side: each keeps about one of the two cores
# busy (BENCHMARKS.md). The Python suite writes only under pytest's tmp_path and reads the FMU
# packed above, the CLI, scripts/ and resources/, none of which cargo test writes. Its report
# is printed when both are done; either one failing fails the run.
py_log=$(mktemp)
.venv/bin/python -m pytest -q tests/python >"$py_log" 2>&1 &
py_pid=$!
trap 'kill "$py_pid" 2>/dev/null || true; rm -f "$py_log"' EXIT
rust_rc=0
cargo test --release || rust_rc=$?
py_rc=0
wait "$py_pid" || py_rc=$?
echo "--- the Python suite (pytest tests/python) ---"
cat "$py_log"
[ "$rust_rc" -eq 0 ] || echo "the Rust tests failed (exit $rust_rc)" >&2
[ "$py_rc" -eq 0 ] || echo "the Python suite failed (exit $py_rc)" >&2
[ "$rust_rc" -eq 0 ] && [ "$py_rc" -eq 0 ]
