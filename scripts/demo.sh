#!/usr/bin/env bash
# The main job on the embedded default scene. Until the crusher scene lands, that scene is the
# impact bench: a 200-cell granite rock dropped onto a plate, with VTK snapshots written to
# out/impact/ (open them in ParaView) and the summary printed as JSON.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release
mkdir -p out/impact
./target/release/conecrusher bench impact --cells 200 --speed 20 --out out/impact --json | tee out/impact/summary.json
./target/release/conecrusher bench tension --cells 200 --csv out/tension.csv --json | tee out/tension.json
