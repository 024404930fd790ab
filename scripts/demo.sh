#!/usr/bin/env bash
# The main job on the embedded default scene (the laboratory cone crusher), through the FMU:
# build and pack fmu/ConeCrusher.fmu, then fmpy simulates a CSS step from 5 to 10 mm and
# writes out/fmu/scenario.csv and out/fmu/scenario.png. After it, the same scene through the
# CLI for half a second (out/run/: per-revolution CSV, product list, summary, chart, VTK
# snapshots for ParaView).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/pack.sh
.venv/bin/python scripts/fmu_scenario.py
./target/release/conecrusher run --time 0.5 --out out/run --snapshots 0.1
