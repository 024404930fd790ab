#!/usr/bin/env bash
# Runs every test of the project on a fresh machine: installs what the suite needs, checks
# formatting and lints, builds, runs the Rust tests and the Python suite. Used by .ci/run.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install the Rust toolchain (rustup) first" >&2
  exit 1
fi

# Charts draw their text with a system TrueType font (Debian: fonts-dejavu-core).
if [ ! -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] && command -v apt-get >/dev/null 2>&1; then
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
  $SUDO apt-get install -y --no-install-recommends fonts-dejavu-core
fi

# Python suite: a venv with pinned packages (tests/python/requirements.txt).
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check -r tests/python/requirements.txt

cargo fmt --check
cargo clippy --release --all-targets -- -D warnings
cargo build --release
cargo test --release
.venv/bin/python -m pytest -q tests/python
