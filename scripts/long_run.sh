#!/usr/bin/env bash
# A long run in legs: `bash scripts/long_run.sh [SCENE.json] [TIME_S] [OUT] [FROM_S]` runs the scene
# (default resources/ch660.json, the default CH660: 24 cells per rock, real granite) until the
# run has simulated TIME_S seconds (default 4), writing a checkpoint into OUT (default
# out/ch660-default) every 10 minutes of wall time. Run it again after it was stopped (or to
# go further, with a larger TIME_S) and it resumes from OUT/checkpoint.json. With FROM_S the
# summary averages the revolutions that begin at or after FROM_S simulated seconds (once the
# chamber is full; `--average-from`), else the last half of them.
set -euo pipefail
cd "$(dirname "$0")/.."
scene=${1:-resources/ch660.json}
time=${2:-4}
out=${3:-out/ch660-default}
window=()
[ -n "${4:-}" ] && window=(--average-from "$4")
bin=target/release/conecrusher
[ -x "$bin" ] || cargo build --release
if [ -f "$out/checkpoint.json" ]; then
    echo "resuming from $out/checkpoint.json (the scene is the checkpoint's)" >&2
    exec "$bin" run --resume "$out/checkpoint.json" --time "$time" --checkpoint 600 --out "$out" "${window[@]}" --json
else
    exec "$bin" run "$scene" --time "$time" --checkpoint 600 --out "$out" "${window[@]}" --json
fi
