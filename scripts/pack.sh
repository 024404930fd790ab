#!/usr/bin/env bash
# Builds the FMU's shared libraries and writes fmu/ConeCrusher.fmu: modelDescription.xml,
# binaries/x86_64-linux/ConeCrusher.so (stripped), binaries/x86_64-windows/ConeCrusher.dll
# (cross-built, stripped and checked by scripts/windows_dll.sh) and resources/. fmi-sys
# generates its bindings with bindgen, which needs libclang (Debian: libclang-dev);
# scripts/setup.sh installs what both builds need.
# `--built`: the library and the CLI are built already (scripts/test.sh builds them with the
# tests), so only the DLL is built here.
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-}" in
  --built) ;;
  "") cargo build --release --lib --bin conecrusher ;;
  *) echo "usage: bash scripts/pack.sh [--built]" >&2; exit 2 ;;
esac
bash scripts/windows_dll.sh
# The release profile keeps line tables for profiling (Cargo.toml); the FMU ships without them.
strip -o target/release/ConeCrusher.so target/release/libconecrusher.so
./target/release/conecrusher pack --lib target/release/ConeCrusher.so \
    --windows-dll target/x86_64-pc-windows-gnu/release/ConeCrusher.dll
