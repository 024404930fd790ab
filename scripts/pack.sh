#!/usr/bin/env bash
# Builds the FMU's shared library and writes fmu/ConeCrusher.fmu (modelDescription.xml,
# binaries/x86_64-linux/ConeCrusher.so, resources/). fmi-sys generates its bindings with
# bindgen, which needs libclang (Debian: libclang-dev).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --lib --bin conecrusher
./target/release/conecrusher pack
