#!/usr/bin/env python3
"""The reduced-order crusher against DEM runs it was not fitted to.

    python3 scripts/surrogate_holdout.py CALIBRATION.json SUMMARY.json [SUMMARY.json ..]

Each SUMMARY.json is a `conecrusher run --json` summary (or a run's summary.json) at an
operating point outside the calibration's design. The surrogate (`conecrusher surrogate`) is run
from empty at the same CSS, speed and feed for 600 simulated seconds, well past its residence
time, and its steady responses are printed against the DEM's mean ± standard error: the
difference in per cent and in standard errors. Uses the release binary of this checkout.
"""

import json
import subprocess
import sys
from pathlib import Path

EXE = Path(__file__).resolve().parents[1] / "target" / "release" / "conecrusher"
# (summary key, surrogate key, name)
RESPONSES = [
    ("power_kw", "mantle_power_kw", "power kW"),
    ("pressure_mpa", "pressure_mpa", "pressure MPa"),
    ("crushing_force_kn", "crushing_force_kn", "force kN"),
    ("throughput_tph", "throughput_tph", "throughput t/h"),
    ("p80_mm", "p80_mm", "P80 mm"),
    ("holdup_kg", "holdup_kg", "hold-up kg"),
]


def surrogate(cal, s):
    out = subprocess.run(
        [str(EXE), "surrogate", cal, "--css", str(s["css_mm"]), "--speed", str(s["speed_rpm"]),
         "--feed", str(s["feed_tph"]), "--time", "600", "--step", "0.1", "--json"],
        check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    cal = sys.argv[1]
    print("| CSS mm | rpm | t/h | response | DEM | surrogate | difference | in standard errors |")
    print("|---|---|---|---|---|---|---|---|")
    for path in sys.argv[2:]:
        s = json.loads(Path(path).read_text())
        r = surrogate(cal, s)
        for key, skey, name in RESPONSES:
            dem, se, got = s[key], s.get(key + "_se"), r[skey]
            rel = (got - dem) / dem * 100 if dem else float("nan")
            z = f"{(got - dem) / se:+.1f}" if se else "–"
            err = f" ± {se:.3g}" if se else ""
            print(f"| {s['css_mm']} | {s['speed_rpm']} | {s['feed_tph']} | {name} | "
                  f"{dem:.4g}{err} | {got:.4g} | {rel:+.0f} % | {z} |")


if __name__ == "__main__":
    main()
