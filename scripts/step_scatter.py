"""The DEM's own scatter in step runs: for pairs of the same step run under two seeds, the
root-mean-square difference of their hold-up shapes (each run's hold-up over its mean in the
run's last quarter, as `conecrusher fit-transient` scores the surrogate), over sqrt(2): the
scatter of one run about the mean the seeds share, against which the surrogate's shape score
is read. Usage: python scripts/step_scatter.py RUN_A:RUN_B ..."""

import csv
import math
import sys


def holdup(run):
    with open(f"{run}/timeseries.csv", newline="") as f:
        return [float(r["holdup_kg"]) for r in csv.DictReader(f)]


def shape(x):
    tail = x[len(x) - len(x) // 4:]
    level = sum(tail) / len(tail)
    return [v / level for v in x]


def main():
    pairs = [p.split(":") for p in sys.argv[1:]]
    if not pairs or any(len(p) != 2 for p in pairs):
        sys.exit("usage: python scripts/step_scatter.py RUN_A:RUN_B ...")
    total, n = 0.0, 0
    for a, b in pairs:
        xa, xb = shape(holdup(a)), shape(holdup(b))
        m = min(len(xa), len(xb))
        d = [(xa[i] - xb[i]) ** 2 for i in range(m)]
        print(f"{a} against {b}: {math.sqrt(sum(d) / m / 2):.3f}")
        total += sum(d)
        n += m
    print(f"all: {math.sqrt(total / n / 2):.3f} (one run's hold-up shape about the seeds' mean)")


if __name__ == "__main__":
    main()
