#!/usr/bin/env bash
# The main job on the embedded default scene: the laboratory cone crusher for half a second
# (responses in out/run/), then the impact bench (a 200-cell granite rock dropped onto a plate,
# VTK snapshots in out/impact/ for ParaView) and the direct tension test.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
./target/release/conecrusher run --time 0.5 --out out/run --snapshots 0.1
mkdir -p out/impact
./target/release/conecrusher bench impact --cells 200 --speed 20 --out out/impact --json | tee out/impact/summary.json
./target/release/conecrusher bench tension --cells 200 --csv out/tension.csv --json | tee out/tension.json
