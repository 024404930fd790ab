#!/usr/bin/env python3
"""Run a `conecrusher sweep` or `calibrate-surrogate` design on a Dask cluster, a point a task.

    python scripts/cluster_sweep.py [--scheduler ADDRESS] [--workers N] [--binary PATH]
        [--checkpoint WALL_S] [--threads-per-task N] [--retries N]
        -- sweep|calibrate-surrogate [SCENE.json] FLAGS..

The design's flags are the command's own. The script asks the binary for the design's plan
(`--plan --json`: each point's folder, record and the command that runs it alone with
`--points K`), submits each point not yet run as a task that runs that command with
`--checkpoint`, shows the points as they end (on standard error), and then runs the command itself once, which
takes every point as already run and writes what one process writes: `sweep.csv`,
`sweep.json` and the chart, or `calibration.json`.

- The cluster: `--scheduler ADDRESS` (a running Dask scheduler, e.g. one that dask-jobqueue's
  SLURMCluster or PBSCluster started: docs/cluster.md), or by default a local cluster of
  `--workers` processes (default 2), one thread each.
- A worker that dies takes its task with it; the scheduler gives the task to another worker,
  whose run resumes from the checkpoint the first left in the point's folder (the folders must
  be on storage every worker sees). The point's run is then the run taken in one go, to the
  last digit.
- A point whose command fails reports its message, the other points go on, nothing is
  gathered, and the script exits 1.
- Each task runs the binary with `RAYON_NUM_THREADS` set to `--threads-per-task` (default 1:
  one core a task), and its run is killed if the worker process running it dies.
"""

import argparse
import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_BINARY = HERE.parent / "target" / "release" / "conecrusher"
COMMANDS = ("sweep", "calibrate-surrogate")


def _die_with_parent():
    """A function for the child before exec: the kernel kills the child when the thread that
    started it ends (Linux's PR_SET_PDEATHSIG; a Dask worker's task threads live as long as
    the worker), so a killed worker leaves no run writing to the folder that the rescheduled
    task resumes in. Made on the worker (a ctypes handle does not pickle); None elsewhere."""
    if not sys.platform.startswith("linux"):
        return None
    libc = ctypes.CDLL(None, use_errno=True)
    PR_SET_PDEATHSIG = 1
    return lambda: libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL)


def run_point(binary, command, cwd, threads):
    """One task: run a point's command; return its number's outcome as a dict (never raises for
    a failed run, so the other points go on)."""
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    start = time.monotonic()
    p = subprocess.run(
        [binary] + command[1:],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        preexec_fn=_die_with_parent(),
    )
    lines = [l for l in p.stderr.splitlines() if l.strip() and not l.startswith("[")]
    return {
        "rc": p.returncode,
        "wall_s": time.monotonic() - start,
        "message": "\n".join(lines[-5:]),
        "resumed": any("resumed from" in l for l in lines),
    }


def plan(binary, design, cwd):
    """The design's points (`--plan --json`), or the command's own error."""
    p = subprocess.run(
        [binary] + design + ["--plan", "--json"], cwd=cwd, capture_output=True, text=True
    )
    if p.returncode != 0:
        sys.exit(f"cluster_sweep: the design is refused: {p.stderr.strip()}")
    return json.loads(p.stdout)


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        usage="%(prog)s [options] -- sweep|calibrate-surrogate [SCENE.json] FLAGS..",
    )
    ap.add_argument("--scheduler", help="a Dask scheduler's address (default: a local cluster)")
    ap.add_argument("--workers", type=int, default=2, help="local cluster's workers (default 2)")
    ap.add_argument("--binary", default=str(DEFAULT_BINARY), help="the conecrusher binary")
    ap.add_argument(
        "--checkpoint", type=float, default=60.0, help="wall s between a point's checkpoints"
    )
    ap.add_argument("--threads-per-task", type=int, default=1, help="cores a task uses")
    ap.add_argument(
        "--retries", type=int, default=0, help="reruns of a point whose command failed"
    )
    ap.add_argument("design", nargs=argparse.REMAINDER)
    a = ap.parse_args(argv)
    design = a.design[1:] if a.design[:1] == ["--"] else a.design
    if not design or design[0] not in COMMANDS:
        ap.error(f"give the design after --: one of {', '.join(COMMANDS)} and its flags")
    if a.checkpoint <= 0 or a.workers < 1 or a.threads_per_task < 1 or a.retries < 0:
        ap.error("--checkpoint must be positive, --workers and --threads-per-task at least 1")
    binary = str(Path(a.binary).resolve())
    if not os.access(binary, os.X_OK):
        ap.error(f"no conecrusher binary at {binary}: build it (cargo build --release) or "
                 "give --binary")
    cwd = os.getcwd()
    rows = plan(binary, design, cwd)
    todo = [r for r in rows if not r["run"]]
    print(f"cluster_sweep: {len(rows)} points, {len(rows) - len(todo)} already run",
          file=sys.stderr, flush=True)

    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if a.scheduler:
        client = Client(a.scheduler)
    else:
        cluster = LocalCluster(
            n_workers=a.workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    failed = []
    try:
        futures = {}
        for r in todo:
            command = r["command"] + ["--checkpoint", str(a.checkpoint)]
            fut = client.submit(
                run_point, binary, command, cwd, a.threads_per_task,
                key=f"point-{r['point']}-{os.getpid()}", pure=False, retries=a.retries,
            )
            futures[fut] = r
        done = len(rows) - len(todo)
        for fut in as_completed(futures):
            r = futures[fut]
            try:
                out = fut.result()
            except Exception as e:  # the task itself was lost (its workers kept dying)
                out = {"rc": None, "wall_s": 0.0, "message": repr(e), "resumed": False}
            done += 1
            how = " (resumed from its checkpoint)" if out["resumed"] else ""
            if out["rc"] == 0:
                print(f"[{done}/{len(rows)}] point {r['point']} ({r['dir']}) ran in "
                      f"{out['wall_s']:.0f} s{how}", file=sys.stderr, flush=True)
            else:
                failed.append((r, out))
                print(f"[{done}/{len(rows)}] point {r['point']} ({r['dir']}) FAILED: "
                      f"{out['message']}", file=sys.stderr, flush=True)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    if failed:
        print(f"cluster_sweep: {len(failed)} point(s) failed; nothing gathered (run again to "
              "take the points that ran and retry the rest)", file=sys.stderr)
        return 1
    # The gather: the command itself, every point already run.
    p = subprocess.run([binary] + design, cwd=cwd)
    return p.returncode


if __name__ == "__main__":
    sys.exit(main())
