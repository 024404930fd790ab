"""The closed circuit of scripts/circuit.py around the packed FMU, in short runs of the lab
scene: the mass balance closes at every communication step; a screen cut far above the
product's top size recirculates (almost) nothing; the recirculating load near steady state is
the fixed point of the crusher's own measured split; the level controller follows a set-point
step. The long study is documented in the README (python scripts/circuit.py)."""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import circuit  # noqa: E402
import circuit_units as cu  # noqa: E402

FMU = ROOT / "fmu" / "ConeCrusher.fmu"


def masses(rows, h, t0, t1, name):
    """Mass (kg) carried by the rate column `name` (t/h) over the steps ending in (t0, t1]."""
    return sum(getattr(r, name) * h / 3.6 for r in rows if t0 < r.time_s <= t1 + 1e-9)


@pytest.fixture(scope="module")
def open_loop():
    """3 s of the loop without control: screen cut 8 mm, conveyor 0.1 s, seed 4."""
    assert FMU.is_file(), f"{FMU} is missing: run scripts/pack.sh"
    cfg = circuit.Config(time_s=3.0, conveyor_s=0.1, seed=4)
    return cfg, circuit.run(cfg, str(FMU))


def test_the_mass_balance_closes_at_every_communication_step(open_loop):
    """Fresh feed in = final product out + the change of what the bin, the crusher (hold-up,
    queued feed, escapes) and the conveyor hold, to 1e-9 of the fresh feed, at every step;
    and the circuit really recirculates and discharges."""
    _, rows = open_loop
    for r in rows:
        assert abs(r.balance_error_kg) <= 1e-9 * r.fresh_in_kg, r
    assert rows[-1].final_out_kg > 0.0
    assert sum(r.recirculating_tph for r in rows) > 0.0


def test_the_recirculating_load_is_the_fixed_point_of_the_crushers_split(open_loop):
    """Over the last second: the screen sends a share s of the crusher's product back, and
    fresh feed F enters the crusher. At steady state the recirculating load is R* = s F /
    (1 − s). Exactly, R = R* − (s ΔI_crusher + ΔI_conveyor) / (1 − s), where ΔI are the
    changes of what the crusher (as the FMU reports it) and the belt hold over the window:
    the relation, which holds only if the FMU's account of what it holds matches the flows in
    and out of it, is checked to 1e-9, and near steady state R is within 25 % of R*, the crusher's hold-up (a few rocks of
    2 to 4 g each, against about 40 g through the window) still swinging by a rock or two."""
    cfg, rows = open_loop
    h = cfg.step_s
    t0, t1 = 2.0, 3.0
    product = masses(rows, h, t0, t1, "crusher_product_tph")
    over = masses(rows, h, t0, t1, "recirculating_tph")
    fresh = masses(rows, h, t0, t1, "feeder_tph")
    s = over / product
    fixed = s * fresh / (1.0 - s)
    # What the crusher was fed from the belt over the window: the crusher's feed less the
    # feeder's share.
    back = masses(rows, h, t0, t1, "crusher_feed_tph") - fresh
    r0 = next(r for r in rows if abs(r.time_s - t0) < 1e-9)
    r1 = rows[-1]
    # What the crusher holds as the FMU reports it (hold-up, queued feed, escapes), and the
    # belt's share of the circuit's inventory (the total less the bin's and the crusher's).
    d_crusher = r1.crusher_inventory_kg - r0.crusher_inventory_kg
    d_bin = (r1.fresh_in_kg - r0.fresh_in_kg) - fresh
    d_belt = (r1.inventory_kg - r0.inventory_kg) - d_bin - d_crusher
    assert back == pytest.approx(fixed - (s * d_crusher + d_belt) / (1.0 - s), rel=1e-9, abs=1e-12)
    assert 0.1 < s < 0.9, s
    assert back == pytest.approx(fixed, rel=0.25), (back, fixed, s, d_crusher, d_belt)


def test_a_screen_cut_above_the_top_size_recirculates_next_to_nothing():
    """d50c = 60 mm, α = 20: Whiten's curve sends at most E(22.4 mm) = 3.6e-6 of any class of
    the product (all finer than 25 mm, the lab's feed opening) to the oversize, so the
    recirculating load is at most that share of the crusher's product."""
    cfg = circuit.Config(time_s=0.8, aperture_mm=60.0, alpha=20.0, conveyor_s=0.1, seed=4)
    rows = circuit.run(cfg, str(FMU))
    h = cfg.step_s
    product = masses(rows, h, 0.0, cfg.time_s, "crusher_product_tph")
    over = masses(rows, h, 0.0, cfg.time_s, "recirculating_tph")
    top = cu.class_sizes(np.array(cfg.sieves))[-1]
    bound = float(cu.whiten_efficiency(top, 60.0, 20.0))
    assert product > 0.0
    assert bound < 1e-5
    assert over <= bound * product * (1 + 1e-9)


def test_the_level_controller_follows_a_set_point_step():
    """Hold-up set point 10 g, stepped to 20 g at 0.8 s: within 0.4 s the hold-up is within
    ±7 g of the new set point (two of the largest feed rocks, 16 mm, 3.6 g each: the hold-up
    moves a rock at a time) and stays there, with a mean within 3 g; before the step it sat
    below 15 g. The feeder stays within its limits."""
    cfg = circuit.Config(
        time_s=1.6,
        control="level",
        level_setpoint_kg=0.010,
        setpoint_step=(0.8, 0.020),
        conveyor_s=0.1,
        seed=4,
    )
    rows = circuit.run(cfg, str(FMU))
    before = [r.holdup_kg for r in rows if 0.5 < r.time_s <= 0.8]
    after = [r.holdup_kg for r in rows if r.time_s >= 1.2]
    assert np.mean(before) < 0.015, before
    assert all(abs(x - 0.020) <= 0.007 for x in after), after
    assert abs(np.mean(after) - 0.020) <= 0.003, after
    assert all(0.0 <= r.feeder_tph <= cfg.feeder_max_tph + 1e-12 for r in rows)


def test_a_half_hour_loop_study_on_the_surrogate_follows_its_set_point_and_keeps_the_mass():
    """The FMU's fast fidelity in the loop: 30 minutes of plant time in steps of 1 s with a
    30 s conveyor, a level set point stepped from 20 to 30 g at 600 s and a coarser fresh feed
    from 1200 s (all of it 13-16 mm). The balance closes at every step to 1e-9 of the fresh
    feed; 150 s after the step the hold-up is at the new set point within 0.1 g (the
    surrogate's hold-up moves continuously, unlike the DEM's rock by rock), and it held the
    old one as closely before the step."""
    cfg = circuit.Config(
        time_s=1800.0,
        step_s=1.0,
        control="level",
        level_setpoint_kg=0.020,
        setpoint_step=(600.0, 0.030),
        level_gains=(1.0, 1.0),
        conveyor_s=30.0,
        fidelity="surrogate",
        fresh_psd_step=(1200.0, [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]),
    )
    rows = circuit.run(cfg, str(FMU))
    assert len(rows) == 1800
    for r in rows:
        assert abs(r.balance_error_kg) <= 1e-9 * max(r.fresh_in_kg, 1e-12), r.time_s
    before = [r.holdup_kg for r in rows if 450.0 < r.time_s <= 600.0]
    after = [r.holdup_kg for r in rows if 750.0 <= r.time_s <= 1200.0]
    assert all(abs(x - 0.020) <= 1e-4 for x in before), before[:5]
    assert all(abs(x - 0.030) <= 1e-4 for x in after), after[:5]
    assert all(0.0 <= r.feeder_tph <= cfg.feeder_max_tph + 1e-12 for r in rows)
