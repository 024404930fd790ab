#!/usr/bin/env python3
"""Charts steady runs' responses against their cost: one panel per response (power, pressure,
crushing force, throughput, P80, fines share, hold-up), the work on the horizontal axis
(cell-steps per simulated second, which shared cores do not move), one line per variant
(neither option, whole rocks, refinement) through its resolutions (cells per rock). A point is
the mean over the variant's seeds at that resolution, its bar one standard error over them
(s/sqrt(n), n - 1 degrees of freedom), or the runs' own errors' share of the mean,
sqrt(sum of e_i^2)/n, where that is larger (two seeds can agree by chance, and s/sqrt(n) with
one degree of freedom is poorly known); where there is one seed the point is hollow and its
bar is that run's own standard error (of its revolutions), which does not see the seed
scatter.

    python3 scripts/steady_chart.py docs/data/ch660-steady.csv [out/steady/RUN/summary.json ..]
        --out docs/img/ch660-steady.png [--feed-tph 199] [--p80-band 38,40] [--title T]

Each input is a CSV of runs (the columns of docs/data/ch660-steady.csv, one row per run) or a
run's `summary.json` (`conecrusher run --json` writes it). The pooled points are printed as a
Markdown table too. `--feed-tph` draws the feed rate on the throughput panel (a steady
chamber's throughput is the feed's); `--p80-band LO,HI` draws a band on the P80 panel (mm).
"""
import argparse
import csv
import json
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
# The variants' names, the work and the fines share, as its table gives them.
from resolution_table import fines_share, variant, work  # noqa: E402

# (column, its standard error's column or None, panel title, unit)
RESPONSES = [
    ("power_kw", "power_kw_se", "power draw", "kW"),
    ("pressure_mpa", "pressure_mpa_se", "hydrostatic pressure", "MPa"),
    ("crushing_force_kn", "crushing_force_kn_se", "crushing force", "kN"),
    ("throughput_tph", "throughput_tph_se", "throughput", "t/h"),
    ("p80_mm", "p80_mm_se", "P80 of the product", "mm"),
    ("fines_share", None, "fines share of the product", "mass fraction"),
    ("holdup_kg", None, "hold-up at the end", "kg"),
]
COST = "cell_steps_per_sim_s"
NUMERIC = [COST, "cells_max"] + [c for r in RESPONSES for c in r[:2] if c]
STYLE = {"neither": "C0", "whole": "C2"}


def from_summary(s):
    """One run's row from its summary.json."""
    row = {
        "variant": variant(s),
        "cells_per_rock": int(s["cells_per_rock"]),
        "seed": int(s["seed"]),
        COST: work(s),
        "cells_max": float(s["cells_max"]),
        "fines_share": fines_share(s),
    }
    for col, se, _, _ in RESPONSES:
        if col in s:
            row[col] = float(s[col])
        if se and se in s and s[se] is not None:
            row[se] = float(s[se])
    return row


def read(path):
    """The runs in a CSV or a summary.json."""
    p = Path(path)
    if p.suffix == ".json":
        with open(p) as f:
            data = json.load(f)
        return [from_summary(s) for s in (data if isinstance(data, list) else [data])]
    with open(p, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"error: {path} has no rows")
    out = []
    for i, r in enumerate(rows, start=2):
        try:
            row = {"variant": r["variant"], "cells_per_rock": int(r["cells_per_rock"]),
                   "seed": int(r["seed"])}
            for c in NUMERIC:
                if r.get(c, "") != "":
                    row[c] = float(r[c])
        except (KeyError, ValueError) as e:
            raise SystemExit(f"error: {path} line {i}: {e}")
        out.append(row)
    return out


def pool(rows):
    """Groups runs by (variant, cells per rock) and gives each group's mean, standard error and
    count per column: over the seeds (s/sqrt(n)) where n >= 2, floored at the runs' own errors
    carried into the mean (sqrt(sum e_i^2)/n) where each run has one, else the run's own error.
    A run given twice (the same variant, cells and seed) is refused."""
    groups = {}
    for r in rows:
        groups.setdefault((r["variant"], r["cells_per_rock"]), []).append(r)
    pooled = {}
    for key, rs in groups.items():
        seeds = [r["seed"] for r in rs]
        if len(set(seeds)) != len(seeds):
            raise SystemExit(f"error: {key[0]} at {key[1]} cells has a seed twice: {seeds}")
        point = {"n": len(rs), "seeds": sorted(seeds)}
        for col, se in [(COST, None), ("cells_max", None)] + [(c, s) for c, s, _, _ in RESPONSES]:
            xs = [r[col] for r in rs if col in r]
            if not xs:
                continue
            m = sum(xs) / len(xs)
            if len(xs) >= 2:
                var = sum((x - m) ** 2 for x in xs) / (len(xs) - 1)
                e = math.sqrt(var / len(xs))
                own = [r[se] for r in rs if se in r] if se else []
                if own and len(own) == len(xs):
                    e = max(e, math.sqrt(sum(v * v for v in own)) / len(xs))
            else:
                e = rs[0].get(se) if se else None
            point[col] = (m, e)
        pooled[key] = point
    return pooled


def colour(name, i):
    return STYLE.get(name, "C3" if name.startswith("refine") else f"C{4 + i}")


def chart(pooled, out, feed_tph=None, p80_band=None, title=None):
    """Draws the pooled points, one panel per response, and writes `out` (PNG)."""
    fig, axes = plt.subplots(2, 4, figsize=(17, 8.4))
    names = sorted({k[0] for k in pooled}, key=lambda v: (v != "neither", v))
    for ax, (col, _, head, unit) in zip(axes.flat, RESPONSES):
        for i, name in enumerate(names):
            keys = sorted(k for k in pooled if k[0] == name)
            pts = [(k[1], pooled[k]) for k in keys if col in pooled[k]]
            if not pts:
                continue
            c = colour(name, i)
            xs = [p[COST][0] for _, p in pts]
            ys = [p[col][0] for _, p in pts]
            ax.plot(xs, ys, "-", color=c, lw=1.6, label=name)
            for (cells, p), x, y in zip(pts, xs, ys):
                e = p[col][1]
                ax.errorbar(x, y, yerr=e if e is not None else None, fmt="o", ms=6, color=c,
                            mfc=c if p["n"] >= 2 else "white", capsize=3, lw=1.2)
                ax.annotate(f"{cells}" + (f" ×{p['n']}" if p["n"] >= 2 else ""), (x, y),
                            textcoords="offset points", xytext=(5, 4), fontsize=8, color=c)
        if col == "throughput_tph" and feed_tph:
            ax.axhline(feed_tph, color="0.4", ls="--", lw=1, label=f"feed, {feed_tph:g} t/h")
        if col == "p80_mm" and p80_band:
            ax.axhspan(p80_band[0], p80_band[1], color="0.85", label="rule of thumb")
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(matplotlib.ticker.LogLocator(subs=(1, 2, 5), numticks=30))
        ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:.0e}"))
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_title(head)
        ax.set_ylabel(unit)
        ax.set_xlabel("cell-steps per simulated s")
        ax.grid(alpha=0.3, which="both")
    handles, labels = [], []
    for ax in axes.flat[: len(RESPONSES)]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    key = axes.flat[len(RESPONSES)]
    key.axis("off")
    key.legend(handles, labels, loc="upper left", fontsize=10, frameon=False)
    key.text(0.0, 0.35, "label: cells per rock, ×n seeds\n"
             "filled: mean of n seeds, bar s/√n (at least\n"
             "the runs' own errors carried, √Σe²/n)\n"
             "hollow: one seed, bar its run's own\n"
             "standard error (blind to the seed scatter)",
             fontsize=9, va="top", transform=key.transAxes)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)


def table(pooled):
    """The pooled points as Markdown, one row per variant and resolution."""
    head = ["variant", "cells/rock", "seeds", "cell-steps / sim s"] + [r[2] for r in RESPONSES]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (name, cells), p in sorted(pooled.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        cols = [name, str(cells), ",".join(map(str, p["seeds"])), f"{p[COST][0]:.3g}"]
        for col, _, _, _ in RESPONSES:
            if col not in p:
                cols.append("")
                continue
            m, e = p[col]
            d = 3 if abs(m) < 1 else (1 if abs(m) < 100 else 0)
            cols.append(f"{m:.{d}f}" + (f" ± {e:.{d}f}" if e is not None else ""))
        lines.append("| " + " | ".join(cols) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("inputs", nargs="+", help="CSV files of runs or runs' summary.json files")
    ap.add_argument("--out", required=True, help="the chart, PNG")
    ap.add_argument("--feed-tph", type=float, help="the feed rate, t/h, drawn on the throughput panel")
    ap.add_argument("--p80-band", help="LO,HI in mm, drawn on the P80 panel")
    ap.add_argument("--title")
    a = ap.parse_args(argv)
    band = None
    if a.p80_band:
        try:
            band = tuple(float(v) for v in a.p80_band.split(","))
        except ValueError:
            band = ()
        if len(band) != 2 or not band[0] < band[1]:
            ap.error(f"--p80-band takes LO,HI in mm with LO < HI, not {a.p80_band!r}")
    rows = [r for p in a.inputs for r in read(p)]
    pooled = pool(rows)
    chart(pooled, a.out, a.feed_tph, band, a.title)
    print(table(pooled))
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
