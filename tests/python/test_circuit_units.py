"""The circuit's unit models (scripts/circuit_units.py) against closed forms and mass balances:
Whiten's partition curve, the screen's split, the conveyor's delay and the surge bin."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import circuit_units as cu  # noqa: E402

SIEVES = np.array([1, 1.4, 2, 2.8, 4, 5.6, 8, 11.2, 16, 22.4])
PASSING = np.array([0.02, 0.04, 0.07, 0.12, 0.2, 0.32, 0.5, 0.7, 0.9, 1.0])


def whiten_closed_form(d, d50c, alpha, b):
    x = d / d50c
    return b + (1 - b) * (math.exp(alpha * x) - 1) / (math.exp(alpha * x) + math.exp(alpha) - 2)


def test_whiten_curve_is_the_closed_form_with_half_at_the_cut():
    for d, d50c, alpha, b in [(1.0, 2.0, 4.0, 0.0), (3.0, 2.0, 2.5, 0.1), (0.2, 5.0, 8.0, 0.05)]:
        assert cu.whiten_efficiency(d, d50c, alpha, b) == pytest.approx(
            whiten_closed_form(d, d50c, alpha, b), rel=1e-12
        )
    assert cu.whiten_efficiency(2.0, 2.0, 4.0) == pytest.approx(0.5, abs=1e-15)
    assert cu.whiten_efficiency(2.0, 2.0, 4.0, 0.2) == pytest.approx(0.2 + 0.8 / 2, abs=1e-15)
    d = np.geomspace(1e-3, 1e4, 200)
    e = cu.whiten_efficiency(d, 4.0, 5.0, 0.1)
    assert np.all(np.diff(e) >= 0.0), "the curve rises with size"
    assert e[0] == pytest.approx(0.1, abs=1e-3) and e[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.isfinite(cu.whiten_efficiency(1e9, 1.0, 50.0))), "no overflow"
    with pytest.raises(ValueError):
        cu.whiten_efficiency(1.0, 0.0, 4.0)


def test_a_screen_splits_each_size_by_the_curve_and_keeps_the_mass():
    feed = cu.Stream(120.0, SIEVES, PASSING)
    screen = cu.Screen(d50c_mm=5.0, alpha=4.0, bypass=0.05)
    under, over = screen.split(feed)
    assert under.rate_tph + over.rate_tph == pytest.approx(feed.rate_tph, rel=1e-15)
    np.testing.assert_allclose(
        under.class_rates() + over.class_rates(), feed.class_rates(), rtol=0, atol=1e-12
    )
    sizes = cu.class_sizes(SIEVES)
    expected = [f * whiten_closed_form(d, 5.0, 4.0, 0.05) for f, d in zip(feed.class_rates(), sizes)]
    np.testing.assert_allclose(over.class_rates(), expected, rtol=1e-12, atol=1e-12)
    assert over.passing[4] < feed.passing[4] < under.passing[4], "the oversize is the coarser"


def test_a_cut_far_above_the_top_size_sends_next_to_nothing_to_the_oversize():
    feed = cu.Stream(50.0, SIEVES, PASSING)
    _, over = cu.Screen(d50c_mm=200.0, alpha=6.0).split(feed)
    top = cu.class_sizes(SIEVES)[-1]
    bound = feed.rate_tph * whiten_closed_form(top, 200.0, 6.0, 0.0)
    assert over.rate_tph <= bound and over.rate_tph < 1e-3 * feed.rate_tph


def test_a_conveyor_delays_what_it_carries_and_holds_the_rest():
    belt = cu.Conveyor(delay_s=3.0, sieves=SIEVES)
    h, fed, out = 0.5, 0.0, 0.0
    rates_out = []
    for k in range(40):
        t = k * h
        rate = 100.0 if 2.0 <= t < 6.0 else 0.0
        s = belt.step(t, h, cu.Stream(rate, SIEVES, PASSING))
        fed += rate * h / cu.HOUR
        out += s.rate_tph * h / cu.HOUR
        rates_out.append(s.rate_tph)
        assert fed == pytest.approx(out + belt.held_t(), rel=1e-12, abs=1e-15)
    expected = [100.0 if 5.0 <= k * h < 9.0 else 0.0 for k in range(40)]
    np.testing.assert_allclose(rates_out, expected, atol=1e-9)
    assert belt.held_t() == 0.0


def test_a_surge_bin_mixes_what_it_holds_and_gives_no_more_than_it_has():
    coarse = cu.Stream(30.0, SIEVES, np.where(SIEVES < 10, 0.0, 1.0))
    fine = cu.Stream(30.0, SIEVES, np.ones_like(SIEVES))
    b = cu.SurgeBin(capacity_t=0.02, sieves=SIEVES)
    h = 1.0
    out = b.step(h, cu.mix([coarse, fine]), draw_tph=0.0)
    assert out.rate_tph == 0.0 and b.held_t == pytest.approx(60.0 / cu.HOUR)
    assert b.overfull is False
    # Drawn at twice what it holds per step: it gives what it has, well mixed (half fine).
    out = b.step(h, cu.Stream(0.0, SIEVES, PASSING), draw_tph=2 * 60.0)
    assert out.rate_tph == pytest.approx(60.0, rel=1e-12)
    assert out.passing[0] == pytest.approx(0.5, rel=1e-12)
    assert b.held_t == pytest.approx(0.0, abs=1e-18)
    big = cu.SurgeBin(capacity_t=0.001, sieves=SIEVES)
    big.step(h, cu.Stream(10.0, SIEVES, PASSING), draw_tph=0.0)
    assert big.overfull and big.held_t == pytest.approx(10.0 / cu.HOUR), "kept, flagged"


@pytest.mark.parametrize(
    "passing, words",
    [
        (np.r_[PASSING[:-1], 0.99], "passing[9] must be 1"),
        (np.r_[0.5, 0.4, PASSING[2:]], "passing[1] = 0.4 is below passing[0]"),
        (np.r_[np.nan, PASSING[1:]], "passing[0] must be in [0, 1]"),
    ],
)
def test_a_bad_psd_is_refused_naming_the_element_and_the_rule(passing, words):
    with pytest.raises(ValueError, match=words.replace("[", r"\[").replace("]", r"\]")):
        cu.Stream(1.0, SIEVES, passing)
