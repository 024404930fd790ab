"""The steady runs' chart (scripts/steady_chart.py): its pooling over seeds against the figures
`conecrusher replicates` (the Rust implementation) printed for the same five CH660 seeds
(VALIDATION.md, "Over the five seeds"), its reading of a run's summary.json, and its refusals."""

import json
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import steady_chart as sc  # noqa: E402

CSV = ROOT / "docs" / "data" / "ch660-steady.csv"


def test_pooling_five_seeds_gives_what_replicates_printed():
    pooled = sc.pool(sc.read(CSV))
    # `conecrusher replicates` over seeds 1 to 5 at 8 cells, from the runs' unrounded
    # summaries: (mean, standard error over the seeds, tolerance of each). The CSV holds the
    # tables' rounded figures, so a figure may differ by half the reference's last digit and
    # a little more from the inputs' rounding (a population deviation, s * sqrt(4/5), would
    # miss every error here by more than its tolerance).
    replicates = {
        ("neither", "power_kw"): (18.71, 0.72, 0.1, 0.015),
        ("whole", "power_kw"): (18.94, 0.60, 0.1, 0.015),
        ("neither", "pressure_mpa"): (0.801, 0.010, 0.001, 0.0007),
        ("whole", "pressure_mpa"): (0.840, 0.014, 0.001, 0.0007),
        ("neither", "throughput_tph"): (194, 5, 1, 0.7),
        ("whole", "throughput_tph"): (187, 6, 1, 0.7),
        ("neither", "p80_mm"): (48.1, 1.2, 0.1, 0.07),
        ("whole", "p80_mm"): (48.4, 1.5, 0.1, 0.07),
        ("neither", "crushing_force_kn"): (130, 7, 1, 0.7),
        ("whole", "crushing_force_kn"): (146, 7, 1, 0.7),
    }
    for (variant, col), (mean, se, tol, se_tol) in replicates.items():
        p = pooled[(variant, 8)]
        assert p["n"] == 5 and p["seeds"] == [1, 2, 3, 4, 5]
        m, e = p[col]
        assert m == pytest.approx(mean, abs=tol), (variant, col)
        assert e == pytest.approx(se, abs=se_tol), (variant, col)


def test_one_seed_keeps_its_runs_own_error_and_two_that_agree_keep_theirs_carried():
    rows = [
        {"variant": "neither", "cells_per_rock": 16, "seed": 1, "power_kw": 12.0, "power_kw_se": 0.3,
         "cell_steps_per_sim_s": 1e8},
        {"variant": "neither", "cells_per_rock": 16, "seed": 2, "power_kw": 12.0, "power_kw_se": 0.4,
         "cell_steps_per_sim_s": 1.2e8},
        {"variant": "whole", "cells_per_rock": 16, "seed": 1, "power_kw": 13.0, "power_kw_se": 0.5,
         "cell_steps_per_sim_s": 8e7},
    ]
    pooled = sc.pool(rows)
    # Two seeds that agree exactly scatter by nothing; the mean is still as uncertain as the
    # runs' own errors carried into it: sqrt(0.3^2 + 0.4^2) / 2 = 0.25.
    assert pooled[("neither", 16)]["power_kw"] == pytest.approx((12.0, 0.25))
    assert pooled[("neither", 16)]["cell_steps_per_sim_s"][0] == pytest.approx(1.1e8)
    assert pooled[("whole", 16)]["power_kw"] == (13.0, 0.5)
    assert pooled[("whole", 16)]["n"] == 1


def test_a_runs_summary_reads_as_a_row(tmp_path):
    summary = {
        "cells_per_rock": 24, "seed": 3, "whole_rocks": True, "refine_into": 8,
        "cell_steps_per_s": 2.0e5, "wall_s": 6000.0, "sim_s": 12.0, "cells_max": 2400,
        "fines_kg": 30.0, "product_kg": 120.0, "holdup_kg": 110.0,
        "power_kw": 11.0, "power_kw_se": 0.6, "pressure_mpa": 0.71, "pressure_mpa_se": 0.007,
        "crushing_force_kn": 52.0, "crushing_force_kn_se": 4.0, "throughput_tph": 199.0,
        "throughput_tph_se": 5.0, "p80_mm": 48.0, "p80_mm_se": 0.8,
    }
    one = tmp_path / "summary.json"
    one.write_text(json.dumps(summary))
    [row] = sc.read(one)
    assert row["variant"] == "whole + refine 8"
    # cell-steps per wall s times wall s per simulated s: 2e5 * 6000 / 12 = 1e8.
    assert row["cell_steps_per_sim_s"] == pytest.approx(1.0e8)
    assert row["fines_share"] == pytest.approx(0.25)
    assert row["p80_mm_se"] == 0.8 and row["holdup_kg"] == 110.0
    sweep = tmp_path / "sweep.json"
    sweep.write_text(json.dumps([summary, dict(summary, seed=4, whole_rocks=False, refine_into=0)]))
    assert [r["variant"] for r in sc.read(sweep)] == ["whole + refine 8", "neither"]


def test_a_run_given_twice_and_a_bad_band_are_refused(tmp_path):
    rows = sc.read(CSV)
    with pytest.raises(SystemExit, match="seed twice"):
        sc.pool(rows + rows[:1])
    with pytest.raises(SystemExit):
        sc.main([str(CSV), "--out", str(tmp_path / "c.png"), "--p80-band", "40,38"])
    bad = tmp_path / "bad.csv"
    bad.write_text("variant,cells_per_rock,seed\nneither,eight,1\n")
    with pytest.raises(SystemExit, match="line 2"):
        sc.read(bad)


def test_the_chart_is_drawn_and_the_table_printed(tmp_path, capsys):
    out = tmp_path / "chart.png"
    assert sc.main([str(CSV), "--out", str(out), "--feed-tph", "199", "--p80-band", "38,40"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = capsys.readouterr().out
    lines = [ln for ln in text.splitlines() if ln.startswith("| ")]
    # A header and one row per variant and resolution of the CSV.
    keys = {(r["variant"], r["cells_per_rock"]) for r in sc.read(CSV)}
    assert len(lines) == 1 + len(keys)
    assert all(math.isfinite(float(ln.split("|")[4])) for ln in lines[1:])
