"""The main job through the FMU: fmpy simulates fmu/ConeCrusher.fmu (the embedded lab scene)
for a CSS step, writes the outputs to out/fmu/scenario.csv and plots them in
out/fmu/scenario.png. Usage: python scripts/fmu_scenario.py [--stop S] [--step-at S]
[--css-before MM] [--css-after MM] [--out DIR]."""

import argparse
import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import read_model_description, simulate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--fmu", default=str(ROOT / "fmu" / "ConeCrusher.fmu"))
    ap.add_argument("--stop", type=float, default=1.6, help="simulated time, s")
    ap.add_argument("--step-at", type=float, default=0.8, help="time of the CSS step, s")
    ap.add_argument("--css-before", type=float, default=5.0, help="CSS before the step, mm")
    ap.add_argument("--css-after", type=float, default=10.0, help="CSS after the step, mm")
    ap.add_argument("--speed", type=float, default=600.0, help="eccentric speed, rpm")
    ap.add_argument("--feed", type=float, default=0.2, help="feed rate, t/h")
    ap.add_argument("--interval", type=float, default=0.1, help="communication step, s")
    ap.add_argument("--out", default=str(ROOT / "out" / "fmu"))
    a = ap.parse_args()
    if not (0 < a.step_at < a.stop):
        sys.exit("error: --step-at must lie inside (0, --stop)")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)

    md = read_model_description(a.fmu)
    sieves = [float(x) for x in next(v for v in md.modelVariables if v.name == "sieveSizes").start.split()]
    rows = [(0.0, a.css_before), (a.step_at, a.css_before), (a.step_at, a.css_after), (a.stop, a.css_after)]
    signal = np.array(
        [(t, c, a.speed, a.feed) for t, c in rows],
        dtype=[("time", "f8"), ("css", "f8"), ("eccentricSpeed", "f8"), ("feedRate", "f8")],
    )
    names = ["css", "power", "pressure", "throughput", "p80", "holdup", "psd", "choked"]
    r = simulate_fmu(a.fmu, stop_time=a.stop, output_interval=a.interval, input=signal, output=names)

    csv_path = out / "scenario.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            ["time_s", "css_mm", "power_kw", "pressure_mpa", "throughput_tph", "p80_mm", "holdup_kg", "choked"]
            + [f"passing_{s:g}mm" for s in sieves]
        )
        for row in r:
            w.writerow(
                [f"{row['time']:.6g}", row["css"], row["power"], row["pressure"], row["throughput"],
                 row["p80"], row["holdup"], int(row["choked"])]
                + list(row["psd"])
            )

    fig, ax = plt.subplots(2, 3, figsize=(15, 8.5))
    t = r["time"]
    panels = [
        ("css", "CSS (mm)"), ("power", "power draw (kW)"), ("pressure", "hydrostatic pressure (MPa)"),
        ("throughput", "throughput (t/h)"), ("p80", "P80 of the product (mm)"),
    ]
    for k, (name, label) in enumerate(panels):
        axk = ax.flat[k]
        axk.step(t, r[name], where="post")
        axk.axvline(a.step_at, color="grey", ls=":")
        axk.set_xlabel("time (s)")
        axk.set_ylabel(label)
        axk.grid(alpha=0.3)
    psd_ax = ax.flat[5]
    for label, sel in [
        (f"before the step (CSS {a.css_before:g} mm)", (t > a.step_at / 2) & (t <= a.step_at) & (r["throughput"] > 0)),
        (f"after the step (CSS {a.css_after:g} mm)", (t > a.step_at + (a.stop - a.step_at) / 2) & (r["throughput"] > 0)),
    ]:
        if sel.any():
            psd_ax.semilogx(sieves, r["psd"][sel].mean(axis=0), marker="o", label=label)
    psd_ax.set_xlabel("sieve (mm)")
    psd_ax.set_ylabel("cumulative passing")
    psd_ax.set_ylim(0, 1.05)
    psd_ax.grid(alpha=0.3, which="both")
    psd_ax.legend()
    fig.suptitle(
        f"ConeCrusher.fmu, lab scene: CSS step {a.css_before:g} → {a.css_after:g} mm at {a.step_at:g} s "
        f"({a.speed:g} rpm, {a.feed:g} t/h); outputs averaged over the last whole revolution"
    )
    fig.tight_layout()
    png_path = out / "scenario.png"
    fig.savefig(png_path, dpi=100)
    print(f"wrote {csv_path} and {png_path}")
    for row in r:
        print(
            f"t {row['time']:5.2f} s  css {row['css']:5.2f} mm  power {row['power']:.4f} kW  "
            f"throughput {row['throughput']:.3f} t/h  P80 {row['p80']:.2f} mm  hold-up {row['holdup']:.4f} kg"
        )


if __name__ == "__main__":
    main()
