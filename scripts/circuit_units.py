"""Unit models of a crusher-screen circuit, for loops around fmu/ConeCrusher.fmu in fmpy.

A stream is a mass rate (t/h) and a product size distribution: the cumulative passing
fraction at increasing sieve apertures (mm), the last value 1 (the FMU's `sieveSizes` and
`psd`). Every unit conserves mass exactly: what leaves plus what it holds is what came in.

- `Stream`: a mass rate and its PSD; `mix` adds streams.
- `whiten_efficiency`: Whiten's partition curve, the fraction of each size to the oversize.
- `Screen`: splits a stream into undersize and oversize by that curve.
- `Conveyor`: a pure transport delay.
- `SurgeBin`: a well-mixed bin drawn at a set rate, as far as it holds material.

Sizes are in mm, rates in t/h, masses in t, times in s: the FMU's units.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

HOUR = 3600.0


@dataclass
class Stream:
    """A mass rate (t/h) with its cumulative passing fraction at `sieves` (mm, increasing)."""

    rate_tph: float
    sieves: np.ndarray
    passing: np.ndarray

    def __post_init__(self):
        self.sieves = np.asarray(self.sieves, dtype=float)
        self.passing = np.asarray(self.passing, dtype=float)
        check_psd(self.sieves, self.passing)
        if not (math.isfinite(self.rate_tph) and self.rate_tph >= 0.0):
            raise ValueError(f"rate must be a finite number >= 0 t/h, got {self.rate_tph}")

    def class_fractions(self) -> np.ndarray:
        """Mass fraction in each size class: below the first sieve, then between sieves."""
        return np.diff(np.concatenate(([0.0], self.passing)))

    def class_rates(self) -> np.ndarray:
        """Mass rate in each size class, t/h."""
        return self.rate_tph * self.class_fractions()


def check_psd(sieves: np.ndarray, passing: np.ndarray) -> None:
    """Refuse a PSD that is not one: the error names the element and the rule."""
    if sieves.ndim != 1 or sieves.shape != passing.shape or len(sieves) == 0:
        raise ValueError("sieves and passing must be 1-D arrays of the same, non-zero length")
    for i, s in enumerate(sieves):
        if not (math.isfinite(s) and s > 0.0):
            raise ValueError(f"sieves[{i}] must be a positive number of mm, got {s}")
        if i > 0 and s <= sieves[i - 1]:
            raise ValueError(f"sieves[{i}] = {s} must exceed sieves[{i - 1}] = {sieves[i - 1]}")
    for i, p in enumerate(passing):
        if not (math.isfinite(p) and 0.0 <= p <= 1.0):
            raise ValueError(f"passing[{i}] must be in [0, 1], got {p}")
        if i > 0 and p < passing[i - 1]:
            raise ValueError(f"passing[{i}] = {p} is below passing[{i - 1}] = {passing[i - 1]}")
    if abs(passing[-1] - 1.0) > 1e-12:
        raise ValueError(f"passing[{len(passing) - 1}] must be 1 (all passes the top sieve), got {passing[-1]}")


def class_sizes(sieves: np.ndarray) -> np.ndarray:
    """A representative size of each class (mm): the geometric mean of its sieves, and for the
    class below the first sieve that sieve over the first sieves' ratio (or over √2 with one
    sieve). An approximation: the curve is evaluated at one size per class."""
    sieves = np.asarray(sieves, dtype=float)
    ratio = sieves[1] / sieves[0] if len(sieves) > 1 else math.sqrt(2.0)
    lower = np.concatenate(([sieves[0] / ratio], sieves[:-1]))
    return np.sqrt(lower * sieves)


def mix(streams: list[Stream]) -> Stream:
    """The streams joined (the same sieves): rates add, PSDs mix by mass."""
    if not streams:
        raise ValueError("mix needs at least one stream")
    sieves = streams[0].sieves
    for s in streams[1:]:
        if not np.array_equal(s.sieves, sieves):
            raise ValueError("streams to mix must share their sieves")
    rates = sum(s.class_rates() for s in streams)
    total = float(sum(s.rate_tph for s in streams))
    return from_class_rates(total, sieves, rates)


def from_class_rates(total: float, sieves: np.ndarray, rates: np.ndarray) -> Stream:
    """The stream whose classes carry `rates` (t/h); `total` is their sum, kept as given so
    that a split's two parts add up to the feed exactly. A stream of no mass gets the PSD
    of everything passing the first sieve."""
    if total <= 0.0:
        return Stream(0.0, sieves, np.ones_like(sieves))
    passing = np.minimum(np.cumsum(rates) / total, 1.0)
    passing[-1] = 1.0
    return Stream(total, sieves, np.maximum.accumulate(passing))


def whiten_efficiency(d, d50c: float, alpha: float, bypass: float = 0.0):
    """Whiten's partition curve: the fraction of particles of size `d` (mm) that report to the
    oversize, E = b + (1 − b) (e^{αx} − 1) / (e^{αx} + e^α − 2), x = d / d50c; `alpha` the
    sharpness, `bypass` b the fraction of the fines misplaced to the oversize. E(d50c) is
    b + (1 − b)/2, E → b for fine and E → 1 for coarse particles."""
    if not (d50c > 0.0 and 0.0 < alpha <= 100.0 and 0.0 <= bypass < 1.0):
        raise ValueError(
            f"need d50c > 0 mm, 0 < alpha <= 100 and 0 <= bypass < 1, got {d50c}, {alpha}, {bypass}"
        )
    x = np.asarray(d, dtype=float) / d50c
    # e^{αx} + e^α − 2 = (e^{αx} − 1) + (e^α − 1); for large αx the same ratio is formed
    # with e^{−αx}, which does not overflow (np.where forms both, hence the errstate).
    ax = alpha * x
    with np.errstate(over="ignore", invalid="ignore"):
        e = np.where(
            ax > 50.0,
            -np.expm1(-ax) / (1.0 + (math.exp(alpha) - 2.0) * np.exp(-ax)),
            np.expm1(ax) / (np.expm1(ax) + math.expm1(alpha)),
        )
    return bypass + (1.0 - bypass) * e


@dataclass
class Screen:
    """A screen whose cut d50c (mm, corrected) and sharpness α follow Whiten's curve, with a
    fines bypass to the oversize."""

    d50c_mm: float
    alpha: float = 4.0
    bypass: float = 0.0

    def split(self, feed: Stream) -> tuple[Stream, Stream]:
        """(undersize, oversize) of `feed`; their rates add up to the feed's exactly."""
        e = whiten_efficiency(class_sizes(feed.sieves), self.d50c_mm, self.alpha, self.bypass)
        rates = feed.class_rates()
        over = rates * e
        under = rates - over
        over_total = float(np.sum(over))
        under_total = feed.rate_tph - over_total
        return (
            from_class_rates(max(under_total, 0.0), feed.sieves, under),
            from_class_rates(over_total, feed.sieves, over),
        )


class Conveyor:
    """A belt of transport delay `delay_s` (s): what enters at t leaves at t + delay, unchanged.
    It is fed in steps; each step's material rides as one parcel."""

    def __init__(self, delay_s: float, sieves):
        if not (math.isfinite(delay_s) and delay_s >= 0.0):
            raise ValueError(f"delay must be a finite number >= 0 s, got {delay_s}")
        self.delay_s = delay_s
        self.sieves = np.asarray(sieves, dtype=float)
        self.parcels: deque = deque()  # (time it leaves, mass t, class fractions)

    def held_t(self) -> float:
        """Mass on the belt, t."""
        return float(sum(m for _, m, _ in self.parcels))

    def step(self, t: float, h: float, inflow: Stream) -> Stream:
        """Load what enters over [t, t + h) and return what leaves over it (as a mean rate)."""
        if not np.array_equal(inflow.sieves, self.sieves):
            raise ValueError("the conveyor's inflow must have its sieves")
        mass = inflow.rate_tph * h / HOUR
        if mass > 0.0:
            self.parcels.append((t + self.delay_s, mass, inflow.class_fractions()))
        out = np.zeros_like(self.sieves)
        total = 0.0
        while self.parcels and self.parcels[0][0] < t + h - 1e-9 * max(1.0, abs(t)):
            _, m, f = self.parcels.popleft()
            out += m * f
            total += m
        return from_class_rates(total * HOUR / h, self.sieves, out * HOUR / h)


class SurgeBin:
    """A well-mixed bin of `capacity_t` (t) drawn at a set rate as far as it holds material.
    Material above the capacity stays in the bin (nothing is lost) and `overfull` says so."""

    def __init__(self, capacity_t: float, sieves, held_t: float = 0.0, passing=None):
        if not (capacity_t > 0.0 and held_t >= 0.0):
            raise ValueError(f"need capacity > 0 t and held >= 0 t, got {capacity_t}, {held_t}")
        self.capacity_t = capacity_t
        self.sieves = np.asarray(sieves, dtype=float)
        self.held_t = held_t
        p = np.ones_like(self.sieves) if passing is None else np.asarray(passing, dtype=float)
        check_psd(self.sieves, p)
        self.classes = held_t * np.diff(np.concatenate(([0.0], p)))  # t per class

    @property
    def overfull(self) -> bool:
        """Whether the bin holds more than its capacity."""
        return self.held_t > self.capacity_t

    def step(self, h: float, inflow: Stream, draw_tph: float) -> Stream:
        """Take in `inflow` over a step of `h` s and give out `draw_tph`, or what there is."""
        if not (math.isfinite(draw_tph) and draw_tph >= 0.0):
            raise ValueError(f"draw must be a finite number >= 0 t/h, got {draw_tph}")
        self.classes = self.classes + inflow.class_rates() * h / HOUR
        self.held_t += inflow.rate_tph * h / HOUR
        out_t = min(draw_tph * h / HOUR, self.held_t)
        share = out_t / self.held_t if self.held_t > 0.0 else 0.0
        out_classes = self.classes * share
        self.classes = self.classes - out_classes
        self.held_t -= out_t
        return from_class_rates(out_t * HOUR / h, self.sieves, out_classes * HOUR / h)
