"""Charts DEM step runs against the reduced-order crusher: reads the CSV files that
`conecrusher fit-transient` writes beside its calibration (one per run, one row per eccentric
revolution) and draws, per run, the hold-up (DEM, the surrogate with the fitted transient, the
surrogate before the fit), the throughput (the DEM's per revolution and over a running window
of five) and the CSS. Usage: python scripts/step_chart.py CSV.. --out FILE.png [--title T]."""

import argparse
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"error: {path} has no rows")
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def running(x, n=5):
    """Mean over a centred window of n revolutions (shorter at the ends)."""
    out = np.empty_like(x)
    h = n // 2
    for i in range(len(x)):
        out[i] = x[max(0, i - h): i + h + 1].mean()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("csv", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="DEM step runs against the reduced-order crusher")
    a = ap.parse_args()
    runs = [(Path(p).stem, read(p)) for p in a.csv]
    fig, axes = plt.subplots(3, len(runs), figsize=(4.2 * len(runs), 8.2), sharex="col", squeeze=False)
    for j, (name, d) in enumerate(runs):
        t = 0.5 * (d["t_start_s"] + d["t_end_s"])
        ax = axes[0][j]
        ax.plot(d["t_end_s"], d["dem_holdup_kg"], "o", ms=3, color="0.35", label="DEM")
        ax.plot(d["t_end_s"], d["surrogate_holdup_kg"], "-", color="C0", lw=2, label="surrogate, fitted transient")
        ax.plot(d["t_end_s"], d["unfitted_holdup_kg"], "--", color="C1", lw=1.2, label="surrogate before the fit")
        ax.set_title(name)
        ax.set_ylabel("hold-up, kg")
        ax = axes[1][j]
        ax.plot(t, d["dem_throughput_tph"], ".", ms=3, color="0.6", label="DEM, per revolution")
        ax.plot(t, running(d["dem_throughput_tph"]), "-", color="0.25", lw=1.2, label="DEM, 5 revolutions")
        ax.plot(t, d["surrogate_throughput_tph"], "-", color="C0", lw=2, label="surrogate, fitted")
        ax.plot(t, d["unfitted_throughput_tph"], "--", color="C1", lw=1.2, label="before the fit")
        ax.set_ylabel("throughput, t/h")
        ax = axes[2][j]
        ax.plot(d["t_end_s"], d["dem_css_mm"], "o", ms=3, color="0.35", label="DEM")
        ax.plot(d["t_end_s"], d["surrogate_css_mm"], "-", color="C0", lw=2, label="surrogate")
        ax.set_ylabel("CSS, mm")
        ax.set_xlabel("simulated time, s")
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    for i in range(3):
        axes[i][0].legend(fontsize=7, loc="best")
    fig.suptitle(a.title)
    fig.tight_layout()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
