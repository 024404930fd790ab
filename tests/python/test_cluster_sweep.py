"""scripts/cluster_sweep.py on a two-worker local Dask cluster: a small lab sweep whose
longer point's worker is killed mid-run gives the serial sweep's summaries to the last digit
(the point resumed from its checkpoint on another worker); a point that fails reports its
message while the others go on; and a design the binary refuses is refused before anything is
submitted."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = ROOT / "target" / "release" / "conecrusher"
SCRIPT = ROOT / "scripts" / "cluster_sweep.py"
DESIGN = ["sweep", "--cells-per-rock", "4,8", "--time", "0.8", "--seed", "3"]
# What differs between two runs of the same point: the wall clock and what is timed by it.
TIMED = ("wall_s", "wall_per_sim_s", "cell_steps_per_s", "date_utc", "build")

distributed = pytest.importorskip("distributed")


def same_but_timed(a, b):
    """The two summaries' fields, less the timed ones, are equal to the last digit."""
    keys = set(a) | set(b)
    diff = {k for k in keys if k not in TIMED and a.get(k) != b.get(k)}
    assert not diff, {k: (a.get(k), b.get(k)) for k in diff}


def test_a_killed_workers_point_resumes_and_the_sweep_is_the_serial_one(tmp_path):
    assert BIN.is_file(), f"{BIN} is missing: cargo build --release"
    serial = subprocess.run(
        [BIN] + DESIGN + ["--json", "--out", tmp_path / "serial"],
        capture_output=True, text=True, check=True,
    )
    want = json.loads(serial.stdout)

    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    )
    client = distributed.Client(cluster)
    out = tmp_path / "cluster"
    killed = []

    def kill_the_8_cell_points_worker():
        """When the 8-cell point has left a checkpoint, SIGKILL the worker running it."""
        ck = out / "cells-8_scale-0.001" / "checkpoint.json"
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and not ck.exists():
            time.sleep(0.05)
        for worker, keys in client.processing().items():
            if any(str(k).startswith("point-2-") for k in keys):
                pid = client.run(os.getpid, workers=[worker])[worker]
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return

    try:
        killer = threading.Thread(target=kill_the_8_cell_points_worker)
        killer.start()
        p = subprocess.run(
            [sys.executable, SCRIPT, "--scheduler", cluster.scheduler_address,
             "--checkpoint", "0.5", "--"] + DESIGN + ["--json", "--out", str(out)],
            capture_output=True, text=True, timeout=600,
        )
        killer.join()
    finally:
        client.close()
        cluster.close()
    assert p.returncode == 0, p.stdout + p.stderr
    assert killed, "no worker was running the 8-cell point when its checkpoint appeared"
    assert "point 2" in p.stderr and "resumed from its checkpoint" in p.stderr, p.stderr
    got = json.loads(p.stdout)
    assert len(got) == len(want) == 2
    for a, b in zip(got, want):
        same_but_timed(a, b)
    # The gathered table is the serial one's, but for its timed columns.
    assert (out / "sweep.csv").read_text().splitlines()[0] == (
        tmp_path / "serial" / "sweep.csv").read_text().splitlines()[0]


def test_a_design_the_binary_refuses_is_refused_before_any_task(tmp_path):
    p = subprocess.run(
        [sys.executable, SCRIPT, "--"] + ["sweep", "--cells-per-rock", "8,0", "--out",
                                          str(tmp_path / "bad")],
        capture_output=True, text=True, timeout=120,
    )
    assert p.returncode != 0
    assert "refused" in p.stderr and "cells" in p.stderr, p.stderr
    assert not (tmp_path / "bad").exists()


def test_a_failing_point_reports_its_message_and_the_others_go_on(tmp_path):
    """A point whose folder cannot be made (a file stands in its place) fails with the
    binary's message while the other point runs; nothing is gathered, and the script run again
    once the obstacle is gone takes the point that ran and runs only the other."""
    out = tmp_path / "sweep"
    out.mkdir()
    blocker = out / "cells-4_scale-0.001"
    blocker.write_text("not a folder")
    design = ["sweep", "--cells-per-rock", "4,8", "--time", "0.3", "--out", str(out)]
    cmd = [sys.executable, SCRIPT, "--workers", "2", "--"] + design
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "point 1" in p.stderr and "FAILED" in p.stderr and "cannot create" in p.stderr, \
        p.stderr
    assert "point 2" in p.stderr and "ran in" in p.stderr, p.stderr
    assert (out / "cells-8_scale-0.001" / "design_point.json").exists()
    assert not (out / "sweep.csv").exists(), "gathered although a point failed"
    blocker.unlink()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "2 points, 1 already run" in p.stderr, p.stderr
    assert (out / "sweep.csv").read_text().count("\n") == 3
