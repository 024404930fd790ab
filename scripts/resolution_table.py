#!/usr/bin/env python3
"""Tabulate sweeps run with and without whole rocks and refinement (resources/README.md,
"Whole rocks and refinement") as a Markdown table: one row per run, its fidelity, cost and
responses with their standard errors, the tramp relief (its entries, time and the peak
pressure, blank for summaries written before the last two were kept), and what the two
options did. The cost is given twice:
wall seconds per simulated second (the machine's, noisy where runs share cores) and
cell-steps per simulated second (the work itself, the same on any machine).

    python3 scripts/resolution_table.py out/res/ch660-off/sweep.json out/res/ch660-both/sweep.json ..

Each argument is a `sweep.json` (a list of run summaries) or a run's `summary.json`.
"""
import json
import sys


def pm(value, se, digits):
    if value is None:
        return ""
    if se is None:
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} ± {se:.{digits}f}"


def variant(s):
    words = []
    if s.get("whole_rocks"):
        words.append("whole")
    if s.get("refine_into", 0) > 0:
        words.append(f"refine {s['refine_into']}")
    return " + ".join(words) or "neither"


def work(s):
    """Cell-steps per simulated second: cell-steps per wall second times wall seconds per
    simulated second."""
    return s["cell_steps_per_s"] * s["wall_s"] / s["sim_s"]


def fines_share(s):
    """The fines' share of the product's mass (0 before any product)."""
    return s["fines_kg"] / s["product_kg"] if s["product_kg"] > 0 else 0.0


def rows(paths):
    for p in paths:
        with open(p) as f:
            data = json.load(f)
        for s in data if isinstance(data, list) else [data]:
            yield s


def main(paths):
    if not paths:
        print(__doc__, file=sys.stderr)
        return 2
    head = [
        "variant", "cells/rock", "wall s / sim s", "cell-steps / sim s", "cells max", "fines share", "P80 mm",
        "power kW", "pressure MPa", "crushing force kN", "throughput t/h", "hold-up kg", "steady",
        "relief events", "relief s", "peak pressure MPa",
        "swapped", "refined", "refused", "swap energy / (power × time)",
    ]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for s in rows(paths):
        energy = s["power_kw"] * 1e3 * s["sim_s"]
        share = fines_share(s)
        swap = s.get("swap_energy_j", 0.0)
        cells = [
            variant(s),
            str(s["cells_per_rock"]),
            f"{s['wall_s'] / s['sim_s']:.0f}",
            f"{work(s):.3g}",
            str(s["cells_max"]),
            f"{share:.2f}",
            pm(s["p80_mm"], s.get("p80_mm_se"), 1),
            pm(s["power_kw"], s.get("power_kw_se"), 3 if s["power_kw"] < 1 else 1),
            pm(s["pressure_mpa"], s.get("pressure_mpa_se"), 4 if s["pressure_mpa"] < 0.1 else 3),
            pm(s["crushing_force_kn"], s.get("crushing_force_kn_se"), 0),
            pm(s["throughput_tph"], s.get("throughput_tph_se"), 3 if s["throughput_tph"] < 1 else 0),
            f"{s['holdup_kg']:.3g}",
            "yes" if s.get("steady") else "no",
            str(s.get("relief_events", 0)),
            f"{s['relief_s']:.4f}" if "relief_s" in s else "",
            f"{s['pressure_peak_mpa']:.2f}" if "pressure_peak_mpa" in s else "",
            str(s.get("rocks_swapped", 0)),
            str(s.get("cells_refined", 0)),
            str(s.get("refinements_refused", 0)),
            f"{swap / energy:.3f}" if energy > 0 else "",
        ]
        print("| " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
