"""A crusher-screen closed circuit around fmu/ConeCrusher.fmu, co-simulated through fmpy's
FMI 3.0 API.

Fresh feed enters a surge bin; a feeder draws it into the crusher together with the screen's
oversize, which a conveyor brings back after a transport delay. The crusher's product goes to
a screen (Whiten's partition curve); its undersize is the circuit's final product. Two
controllers of the kind crusher plants run:

- `--control power`: a PI controller on the CSS holds the crusher's motor power (through a
  first-order measurement filter) at a set point (power above it opens the setting), within
  CSS limits, with anti-windup;
- `--control level`: a PI controller on the feeder's rate holds the chamber's hold-up at a
  set point (choke-feed level), between 0 and the feeder's top rate, with anti-windup;
- `--control none`: the CSS and the feeder stay at their settings.

Every communication step routes the crusher's product of that step by size (the differences
of the FMU's cumulative `productMass` and `productPassingMass`), so the circuit's mass balance
closes at every step: fresh feed in = final product out + the change of what the bin, the
crusher (hold-up and queued feed), the conveyor and the lost count hold. The loop knows the
FMU only through modelDescription.xml's variables, whichever fidelity the FMU runs.

Units are the FMU's: mm, t/h, kW; masses in kg in the CSV. Writes CSV and PNG to `--out`.
"""

from __future__ import annotations

import argparse
import csv
import math
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import circuit_units as cu  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HOUR = 3600.0
# Sieves that hold the lab scene's feed bounds (10, 13, 16 mm) and reach its feed opening.
LAB_SIEVES = [1.0, 2.0, 4.0, 6.0, 8.0, 10.0, 13.0, 16.0, 20.0, 25.0]
# The lab scene's feed: half in [10, 13) mm, half in [13, 16) mm.
LAB_FEED = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0]


class PI:
    """A PI controller u = u0 + kp e + ki ∫e dt, held to [u_min, u_max]. Anti-windup by
    conditional integration: the integral stops while the output is saturated and the error
    would drive it further into the limit."""

    def __init__(self, kp: float, ki: float, u0: float, u_min: float, u_max: float):
        if not (u_min <= u0 <= u_max):
            raise ValueError(f"the start {u0} lies outside the limits [{u_min}, {u_max}]")
        self.kp, self.ki, self.u0 = kp, ki, u0
        self.u_min, self.u_max = u_min, u_max
        self.integral = 0.0

    def update(self, error: float, h: float) -> float:
        """The output after a step of `h` s with `error` (set point − measurement, or the
        reverse for a reverse-acting loop)."""
        trial = self.u0 + self.kp * error + self.ki * (self.integral + error * h)
        saturated_high = trial > self.u_max and error * self.ki > 0.0
        saturated_low = trial < self.u_min and error * self.ki < 0.0
        if not (saturated_high or saturated_low):
            self.integral += error * h
        u = self.u0 + self.kp * error + self.ki * self.integral
        return min(max(u, self.u_min), self.u_max)


@dataclass
class Config:
    """A circuit study: durations in s, rates in t/h, sizes in mm, power in kW, hold-up in kg."""

    time_s: float = 6.0
    step_s: float = 0.05
    control: str = "none"
    fresh_tph: float = 0.1
    feeder_tph: float = 0.1
    feeder_max_tph: float = 0.4
    css_mm: float = 7.0
    css_min_mm: float = 5.0
    css_max_mm: float = 10.0
    aperture_mm: float = 8.0
    alpha: float = 4.0
    screen_bypass: float = 0.0
    conveyor_s: float = 0.3
    bin_t: float = 0.001
    bin_start_t: float = 0.0002
    power_setpoint_kw: float = 0.053
    level_setpoint_kg: float = 0.015
    setpoint_step: tuple[float, float] | None = None
    power_gains: tuple[float, float] = (60.0, 120.0)
    power_filter_s: float = 0.3
    level_gains: tuple[float, float] = (20.0, 60.0)
    seed: int = 1
    sieves: list[float] = field(default_factory=lambda: list(LAB_SIEVES))
    fresh_psd: list[float] = field(default_factory=lambda: list(LAB_FEED))
    # A feed-size disturbance: from this time on (s) the fresh feed has this passing curve.
    fresh_psd_step: tuple[float, list[float]] | None = None
    scene: str = ""
    # The FMU's fidelity: "dem" (the DEM crusher) or "surrogate" (its reduced-order crusher).
    fidelity: str = "dem"

    def check(self) -> None:
        """Refuse settings that no circuit runs on, naming the setting."""
        for name in ("time_s", "step_s", "feeder_max_tph", "aperture_mm", "alpha", "bin_t"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be a positive number, got {v}")
        for name in ("fresh_tph", "feeder_tph", "conveyor_s", "bin_start_t", "power_filter_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v}")
        if self.control not in ("none", "power", "level"):
            raise ValueError(f"control must be none, power or level, got {self.control!r}")
        if not (0.0 < self.css_min_mm <= self.css_mm <= self.css_max_mm):
            raise ValueError("need 0 < css_min_mm <= css_mm <= css_max_mm")
        if self.feeder_tph > self.feeder_max_tph:
            raise ValueError("the feeder's start rate is above its top rate")
        cu.check_psd(np.asarray(self.sieves, float), np.asarray(self.fresh_psd, float))
        if self.fresh_psd_step is not None:
            cu.check_psd(np.asarray(self.sieves, float), np.asarray(self.fresh_psd_step[1], float))
        if self.fidelity not in ("dem", "surrogate"):
            raise ValueError(f"fidelity must be dem or surrogate, got {self.fidelity!r}")


@dataclass
class Row:
    """One communication point of the circuit (masses in kg, rates in t/h)."""

    time_s: float
    fresh_tph: float
    feeder_tph: float
    crusher_feed_tph: float
    recirculating_tph: float
    product_tph: float
    crusher_product_tph: float
    css_mm: float
    power_kw: float
    power_filtered_kw: float
    holdup_kg: float
    crusher_inventory_kg: float
    bin_kg: float
    setpoint: float
    fresh_in_kg: float
    final_out_kg: float
    inventory_kg: float
    balance_error_kg: float
    final_psd: list[float]


class Crusher:
    """The FMU as the circuit sees it: inputs set, a step, the cumulative outputs read."""

    def __init__(self, fmu: str, cfg: Config):
        from fmpy import extract, read_model_description
        from fmpy.fmi3 import FMU3Slave

        self.md = read_model_description(fmu)
        self.dir = extract(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        n = [int(d.start) for v in self.md.modelVariables if v.name == "sieveSizes" for d in v.dimensions]
        if n != [len(cfg.sieves)]:
            raise ValueError(f"the FMU's sieveSizes holds {n} values, the circuit {len(cfg.sieves)}")
        self.n = len(cfg.sieves)
        self.messages: list[str] = []
        self.s = FMU3Slave(
            guid=self.md.guid,
            unzipDirectory=self.dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName="circuit",
        )
        self.s.instantiate(logMessage=lambda env, status, cat, msg: self.messages.append(msg.decode()))
        if cfg.scene:
            self.s.setString([self.vr["scene"]], [cfg.scene])
        if cfg.fidelity != "dem":
            self.s.setString([self.vr["fidelity"]], [cfg.fidelity])
        self.s.setFloat64([self.vr["sieveSizes"]], list(cfg.sieves))
        self.s.setUInt64([self.vr["seed"]], [cfg.seed])
        self.s.setFloat64([self.vr["css"]], [cfg.css_mm])
        self.s.setFloat64([self.vr["feedRate"]], [0.0])
        self.s.enterInitializationMode(startTime=0.0)
        self.s.exitInitializationMode()
        self.product_kg = 0.0
        self.passing_kg = np.zeros(self.n)

    def get(self, name: str) -> float:
        return self.s.getFloat64([self.vr[name]])[0]

    def set_inputs(self, css_mm: float, feed: cu.Stream) -> None:
        self.s.setFloat64([self.vr["css"]], [css_mm])
        self.s.setFloat64([self.vr["feedRate"]], [feed.rate_tph])
        if feed.rate_tph > 0.0:
            self.s.setFloat64([self.vr["feedPsd"]], list(feed.passing))

    def step(self, t: float, h: float) -> tuple[float, np.ndarray]:
        """Advance over [t, t + h) and return the product of the step, kg, in all and per
        size class."""
        self.s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        total = self.get("productMass")
        passing = np.array(self.s.getFloat64([self.vr["productPassingMass"]], nValues=self.n))
        d_total, d_passing = total - self.product_kg, passing - self.passing_kg
        self.product_kg, self.passing_kg = total, passing
        classes = np.diff(np.concatenate(([0.0], d_passing)))
        # Mass above the top sieve (none where the sieves reach the feed's top size) rides
        # in the top class, so that nothing is dropped; differences of separately rounded
        # sums can dip below zero by a rounding error, which is cleared.
        classes[-1] += d_total - d_passing[-1]
        return d_total, np.maximum(classes, 0.0)

    def inventory_kg(self) -> float:
        """What the crusher holds or has lost: hold-up, queued feed, true escapes, kg."""
        return self.get("holdup") + self.get("feedQueued") + self.get("lostMass")

    def close(self) -> None:
        self.s.terminate()
        self.s.freeInstance()
        shutil.rmtree(self.dir, ignore_errors=True)


def run(cfg: Config, fmu: str = str(ROOT / "fmu" / "ConeCrusher.fmu"), progress=None) -> list[Row]:
    """Co-simulate the circuit of `cfg` and return a row per communication point."""
    cfg.check()
    sieves = np.asarray(cfg.sieves, float)
    crusher = Crusher(fmu, cfg)
    fresh = cu.Stream(cfg.fresh_tph, sieves, cfg.fresh_psd)
    screen = cu.Screen(cfg.aperture_mm, cfg.alpha, cfg.screen_bypass)
    conveyor = cu.Conveyor(cfg.conveyor_s, sieves)
    surge = cu.SurgeBin(cfg.bin_t, sieves, cfg.bin_start_t, cfg.fresh_psd)
    power_pi = PI(-cfg.power_gains[0], -cfg.power_gains[1], cfg.css_mm, cfg.css_min_mm, cfg.css_max_mm)
    level_pi = PI(cfg.level_gains[0], cfg.level_gains[1], cfg.feeder_tph, 0.0, cfg.feeder_max_tph)
    t, h = 0.0, cfg.step_s
    steps = int(round(cfg.time_s / h))
    size_step = cfg.fresh_psd_step
    # The power loop acts on a first-order filter of the measured power: the revolution
    # means of a chamber that holds a few rocks jump from one revolution to the next.
    filtered = None
    css, feeder = cfg.css_mm, cfg.feeder_tph
    returning = cu.Stream(0.0, sieves, np.ones_like(sieves))
    fresh_in = final_out = 0.0
    start_inventory = surge.held_t * 1e3
    rows: list[Row] = []
    try:
        for k in range(steps):
            sp = setpoint(cfg, t)
            if size_step and t >= size_step[0]:
                fresh = cu.Stream(cfg.fresh_tph, sieves, size_step[1])
                size_step = None
            # The feeder draws from the bin; the conveyor's return joins it at the crusher.
            drawn = surge.step(h, fresh, feeder)
            fresh_in += fresh.rate_tph * h / HOUR * 1e3
            feed = cu.mix([drawn, returning])
            crusher.set_inputs(css, feed)
            made, classes = crusher.step(t, h)
            product = cu.from_class_rates(made / 1e3 * HOUR / h, sieves, classes / 1e3 * HOUR / h)
            under, over = screen.split(product)
            returning = conveyor.step(t + h, h, over)
            final_out += under.rate_tph * h / HOUR * 1e3
            t = (k + 1) * h
            power, holdup = crusher.get("power"), crusher.get("holdup")
            in_crusher = crusher.inventory_kg()
            inventory = (
                surge.held_t * 1e3
                + in_crusher
                + conveyor.held_t() * 1e3
                + returning.rate_tph * h / HOUR * 1e3
            )
            error = fresh_in + start_inventory - final_out - inventory
            a = h / (cfg.power_filter_s + h)
            filtered = power if filtered is None else filtered + a * (power - filtered)
            if cfg.control == "power":
                css = power_pi.update(sp - filtered, h)
            elif cfg.control == "level":
                feeder = level_pi.update(sp - holdup, h)
            rows.append(
                Row(
                    time_s=t,
                    fresh_tph=fresh.rate_tph,
                    feeder_tph=drawn.rate_tph,
                    crusher_feed_tph=feed.rate_tph,
                    recirculating_tph=over.rate_tph,
                    product_tph=under.rate_tph,
                    crusher_product_tph=product.rate_tph,
                    css_mm=crusher.get("css"),
                    power_kw=power,
                    power_filtered_kw=filtered,
                    holdup_kg=holdup,
                    crusher_inventory_kg=in_crusher,
                    bin_kg=surge.held_t * 1e3,
                    setpoint=sp,
                    fresh_in_kg=fresh_in,
                    final_out_kg=final_out,
                    inventory_kg=inventory,
                    balance_error_kg=error,
                    final_psd=list(under.passing),
                )
            )
            if progress:
                progress(rows[-1])
    finally:
        crusher.close()
    return rows


def setpoint(cfg: Config, t: float) -> float:
    """The active controller's set point at `t` (kW or kg; 0 without control), stepped to
    `setpoint_step`'s value from its time on."""
    base = {"power": cfg.power_setpoint_kw, "level": cfg.level_setpoint_kg}.get(cfg.control, 0.0)
    if cfg.setpoint_step and t >= cfg.setpoint_step[0]:
        return cfg.setpoint_step[1]
    return base


def write_csv(rows: list[Row], sieves: list[float], path: Path) -> None:
    """One line per communication point; the final product's PSD in the last columns."""
    path.parent.mkdir(parents=True, exist_ok=True)
    names = [f for f in Row.__dataclass_fields__ if f != "final_psd"]
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names + [f"product_passing_{s:g}mm" for s in sieves])
        for r in rows:
            w.writerow([f"{getattr(r, n):.9g}" for n in names] + [f"{p:.6g}" for p in r.final_psd])


def write_png(rows: list[Row], cfg: Config, path: Path) -> None:
    """Rates, CSS, power and hold-up with the set point, and the final product's PSD."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.array([r.time_s for r in rows])
    col = lambda name: np.array([getattr(r, name) for r in rows])  # noqa: E731
    fig, ax = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True)
    a = ax[0, 0]
    a.plot(t, col("fresh_tph"), label="fresh feed into the bin")
    a.plot(t, col("feeder_tph"), label="feeder (drawn from the bin)")
    a.plot(t, col("crusher_feed_tph"), lw=0.8, label="crusher feed (feeder + return)")
    a.plot(t, smooth(col("recirculating_tph")), label="recirculating load (screen oversize)")
    a.plot(t, smooth(col("product_tph")), label="final product (screen undersize)")
    a.set_xlabel("time (s)")
    a.set_ylabel("rate (t/h)")
    a.set_title("Mass flows (product and recirculation averaged over 0.5 s)")
    a.legend(fontsize=8)
    a = ax[0, 1]
    a.plot(t, col("css_mm"), color="tab:blue")
    a.set_xlabel("time (s)")
    a.set_ylabel("CSS (mm)", color="tab:blue")
    b = a.twinx()
    b.plot(t, col("power_kw"), color="tab:red", lw=0.7, label="power (revolution mean)")
    b.plot(t, col("power_filtered_kw"), color="darkred", label="power, filtered")
    if cfg.control == "power":
        b.plot(t, col("setpoint"), "--", color="tab:red", label="power set point")
    b.set_ylabel("motor power (kW)", color="tab:red")
    b.legend(fontsize=8, loc="upper left")
    a.set_title("Setting and power")
    a = ax[1, 0]
    a.plot(t, col("holdup_kg") * 1e3, label="hold-up")
    if cfg.control == "level":
        a.plot(t, col("setpoint") * 1e3, "--", label="hold-up set point")
    a.set_xlabel("time (s)")
    a.set_ylabel("chamber hold-up (g)")
    a.set_title("Chamber level and surge bin")
    a.legend(fontsize=8, loc="upper left")
    b = a.twinx()
    b.plot(t, col("bin_kg") * 1e3, color="tab:green", lw=0.8, label="surge bin")
    b.set_ylabel("surge bin (g)", color="tab:green")
    b.legend(fontsize=8, loc="lower right")
    a = ax[1, 1]
    half = [r for r in rows if r.time_s > 0.5 * rows[-1].time_s and r.product_tph > 0]
    if half:
        m = np.array([r.product_tph for r in half])
        psd = np.array([r.final_psd for r in half])
        mean = (m[:, None] * psd).sum(axis=0) / m.sum()
        a.semilogx(cfg.sieves, mean * 100, "o-", label="final product, last half")
    a.semilogx(cfg.sieves, np.array(cfg.fresh_psd) * 100, "s--", label="fresh feed")
    a.axvline(cfg.aperture_mm, color="grey", lw=0.8, label="screen cut d50c")
    a.set_xlabel("sieve (mm)")
    a.set_ylabel("passing (%)")
    a.set_title("Size distributions")
    a.legend(fontsize=8)
    fig.suptitle(
        f"ConeCrusher closed circuit: control {cfg.control}, screen cut {cfg.aperture_mm} mm, "
        f"conveyor {cfg.conveyor_s} s, step {cfg.step_s} s"
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def smooth(x: np.ndarray, n: int = 10) -> np.ndarray:
    """A trailing mean over `n` points (the product arrives fragment by fragment)."""
    c = np.cumsum(np.concatenate(([0.0], x)))
    end = np.arange(1, len(x) + 1)
    start = np.maximum(0, end - n)
    return (c[end] - c[start]) / (end - start)


def parse(argv: list[str]) -> tuple[Config, str, Path]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--fmu", default=str(ROOT / "fmu" / "ConeCrusher.fmu"))
    p.add_argument("--out", default=str(ROOT / "out" / "circuit"))
    p.add_argument("--time", type=float, default=6.0, help="simulated time, s")
    p.add_argument("--step", type=float, default=0.05, help="communication step, s")
    p.add_argument("--control", choices=["none", "power", "level"], default="none")
    p.add_argument("--fresh-feed", type=float, default=0.1, help="fresh feed into the bin, t/h")
    p.add_argument("--feeder", type=float, default=0.1, help="feeder rate (the level loop's start), t/h")
    p.add_argument("--feeder-max", type=float, default=0.4, help="feeder's top rate, t/h")
    p.add_argument("--css", type=float, default=7.0, help="CSS (the power loop's start), mm")
    p.add_argument("--css-min", type=float, default=5.0, help="the power loop's lowest CSS, mm")
    p.add_argument("--css-max", type=float, default=10.0, help="the power loop's highest CSS, mm")
    p.add_argument("--aperture", type=float, default=8.0, help="screen cut size d50c, mm")
    p.add_argument("--alpha", type=float, default=4.0, help="screen sharpness (Whiten's alpha)")
    p.add_argument("--conveyor", type=float, default=0.3, help="conveyor delay, s")
    p.add_argument("--power-setpoint", type=float, default=0.053, help="kW")
    p.add_argument("--power-filter", type=float, default=0.3, help="the power loop's measurement filter, s")
    p.add_argument("--level-setpoint", type=float, default=0.015, help="hold-up set point, kg")
    p.add_argument("--level-gains", default="20:60",
                   help="KP:KI of the level loop, t/h per kg and t/h per kg s (tuned for the "
                   "DEM at a 0.05 s step; a step longer than the chamber's residence time needs "
                   "smaller ones)")
    p.add_argument("--setpoint-step", default=None, help="T:VALUE, the set point from T s on")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--scene", default="", help="the FMU's scene parameter (default: its own)")
    p.add_argument("--fidelity", choices=["dem", "surrogate"], default="dem",
                   help="the FMU's fidelity: the DEM or its reduced-order crusher")
    p.add_argument("--feed-size-step", default=None,
                   help="T:P1,..,P10, the fresh feed's passing at the sieves from T s on")
    a = p.parse_args(argv)
    step = None
    if a.setpoint_step:
        when, value = a.setpoint_step.split(":")
        step = (float(when), float(value))
    size_step = None
    if a.feed_size_step:
        when, curve = a.feed_size_step.split(":")
        size_step = (float(when), [float(x) for x in curve.split(",")])
    cfg = Config(
        time_s=a.time,
        step_s=a.step,
        control=a.control,
        fresh_tph=a.fresh_feed,
        feeder_tph=a.feeder,
        feeder_max_tph=a.feeder_max,
        css_mm=a.css,
        css_min_mm=a.css_min,
        css_max_mm=a.css_max,
        aperture_mm=a.aperture,
        alpha=a.alpha,
        conveyor_s=a.conveyor,
        power_setpoint_kw=a.power_setpoint,
        power_filter_s=a.power_filter,
        level_setpoint_kg=a.level_setpoint,
        setpoint_step=step,
        seed=a.seed,
        scene=a.scene,
        fidelity=a.fidelity,
        fresh_psd_step=size_step,
        level_gains=tuple(float(x) for x in a.level_gains.split(":")),
    )
    return cfg, a.fmu, Path(a.out)


def main(argv: list[str]) -> int:
    import time

    cfg, fmu, out = parse(argv)
    started = time.time()

    def progress(r: Row) -> None:
        if abs(r.time_s / 0.5 - round(r.time_s / 0.5)) < 1e-9:
            print(
                f"t = {r.time_s:5.2f} s  feed {r.crusher_feed_tph:.3f} t/h  recirculating "
                f"{r.recirculating_tph:.3f} t/h  product {r.product_tph:.3f} t/h  css "
                f"{r.css_mm:.2f} mm  power {r.power_kw:.4f} kW  hold-up {r.holdup_kg * 1e3:.1f} g"
                f"  ({time.time() - started:.0f} s wall)",
                flush=True,
            )

    try:
        rows = run(cfg, fmu, progress)
    except Exception as e:  # the FMU's own message is in its log
        print(f"circuit: {e}", file=sys.stderr)
        return 1
    out.mkdir(parents=True, exist_ok=True)
    write_csv(rows, cfg.sieves, out / "circuit.csv")
    write_png(rows, cfg, out / "circuit.png")
    worst = max(abs(r.balance_error_kg) / max(r.fresh_in_kg, 1e-12) for r in rows)
    print(
        f"{len(rows)} steps in {time.time() - started:.0f} s wall; mass balance closes to "
        f"{worst:.1e} of the fresh feed; wrote {out / 'circuit.csv'} and {out / 'circuit.png'}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
