"""Benchmark of the FMU (prints figures; record them in BENCHMARKS.md): wall time per
simulated second through fmi3DoStep against the same run through the CLI, and the cost and
size of getting, serializing and deserializing an FMU state. Usage:
python scripts/fmu_bench.py [--time S] [--step S]."""

import argparse
import json
import shutil
import subprocess
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--time", type=float, default=0.6, help="simulated time, s")
    ap.add_argument("--step", type=float, default=0.1, help="communication step, s")
    a = ap.parse_args()
    fmu = str(ROOT / "fmu" / "ConeCrusher.fmu")
    md = read_model_description(fmu)
    d = extract(fmu)
    s = FMU3Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="ConeCrusher", instanceName="bench")
    t0 = time.perf_counter()
    s.instantiate()
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    t_init = time.perf_counter() - t0
    t, n = 0.0, round(a.time / a.step)
    t0 = time.perf_counter()
    for _ in range(n):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=a.step)
        t += a.step
    t_steps = time.perf_counter() - t0
    t0 = time.perf_counter()
    state = s.getFMUState()
    t_get = time.perf_counter() - t0
    t0 = time.perf_counter()
    blob = s.serializeFMUState(state)
    t_ser = time.perf_counter() - t0
    t0 = time.perf_counter()
    back = s.deserializeFMUState(blob)
    t_de = time.perf_counter() - t0
    s.freeFMUState(back)
    s.freeFMUState(state)
    s.terminate()
    s.freeInstance()
    shutil.rmtree(d, ignore_errors=True)
    t0 = time.perf_counter()
    cli = subprocess.run(
        [str(ROOT / "target" / "release" / "conecrusher"), "run", "--time", str(a.time), "--out",
         str(ROOT / "out" / "bench-cli"), "--json"],
        capture_output=True, text=True, check=True,
    )
    t_cli = time.perf_counter() - t0
    summary = json.loads(cli.stdout)
    print(json.dumps({
        "sim_s": a.time,
        "communication_step_s": a.step,
        "instantiate_and_initialize_s": round(t_init, 3),
        "fmu_wall_s": round(t_steps, 2),
        "cli_wall_s": round(t_cli, 2),
        "fmu_over_cli": round(t_steps / t_cli, 3),
        "cells_max": summary["cells_max"],
        "get_state_ms": round(1e3 * t_get, 2),
        "serialize_ms": round(1e3 * t_ser, 1),
        "deserialize_ms": round(1e3 * t_de, 1),
        "state_bytes": len(blob),
    }, indent=1))


if __name__ == "__main__":
    main()
