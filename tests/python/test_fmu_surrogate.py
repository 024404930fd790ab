"""The FMU's fast fidelity (`fidelity` = surrogate, the reduced-order crusher of the scene's
shipped calibration) through fmpy: the same variables and state functions as the DEM; an hour
of plant time in hundreds of steps with fed = product + hold-up + queue at every step; one
warning per excursion of an input outside the calibrated range, naming it with the range; a
saved state that repeats its steps bit for bit; and bad settings that are errors with the
reason."""

import json
import math
from pathlib import Path

import pytest
from fmpy.fmi1 import FMICallException

from fmu_helpers import Log, make  # the fixtures md, unzipped, vr are in conftest.py


def started(md, unzipped, vr, log=None, calibration=None):
    s = make(md, unzipped, "fast", log)
    s.setDebugLogging(True, ["logStatusWarning"])
    s.setString([vr["fidelity"]], ["surrogate"])
    if calibration is not None:
        s.setString([vr["calibration"]], [calibration])
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    return s


def ranges(unzipped):
    c = json.loads((Path(unzipped) / "resources" / "lab-crusher.calibration.json").read_text())
    return c["model"]["ranges"]


def test_an_hour_of_plant_time_keeps_every_kilogram(md, unzipped, vr):
    s = started(md, unzipped, vr)
    r = ranges(unzipped)
    feed = 0.5 * (r["feed_kg_s"]["min"] + r["feed_kg_s"]["max"]) * 3.6
    s.setFloat64([vr["feedRate"]], [feed])
    t, h = 0.0, 10.0
    fed = 0.0
    for k in range(360):
        # A CSS step inside the calibrated range half way.
        if k == 180:
            s.setFloat64([vr["css"]], [r["css_m"]["min"] * 1e3])
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        fed += feed / 3.6 * h
        product, holdup, queued, lost = s.getFloat64(
            [vr["productMass"], vr["holdup"], vr["feedQueued"], vr["lostMass"]]
        )
        assert abs(fed - (product + holdup + queued + lost)) <= 1e-9 * fed, k
        outs = s.getFloat64([vr[n] for n in ("power", "pressure", "throughput", "p80")])
        assert all(math.isfinite(x) for x in outs)
    # Steady: what leaves is what comes in, and the motor draws at least its no-load power.
    throughput, power, mantle = s.getFloat64([vr["throughput"], vr["power"], vr["mantlePower"]])
    assert abs(throughput - feed) < 1e-9 * feed
    assert power > mantle > 0.0
    psd = s.getFloat64([vr["psd"]], nValues=10)
    assert all(b >= a for a, b in zip(psd, psd[1:])) and abs(psd[-1] - 1.0) < 1e-12
    s.terminate()
    s.freeInstance()


def test_an_input_outside_the_calibration_warns_once_per_excursion(md, unzipped, vr):
    log = Log()
    s = started(md, unzipped, vr, log=log)
    hi = ranges(unzipped)["css_m"]["max"] * 1e3
    t = 0.0

    def steps(n):
        nonlocal t
        for _ in range(n):
            s.doStep(currentCommunicationPoint=t, communicationStepSize=1.0)
            t += 1.0

    def warnings():
        return [m for st, _, m in log.messages if st == 1 and "calibrated" in m]

    steps(3)
    assert warnings() == []
    s.setFloat64([vr["css"]], [hi + 1.0])
    steps(3)
    assert len(warnings()) == 1, log.text()
    assert "css" in warnings()[0] and f"{hi:.4f}" in warnings()[0]
    s.setFloat64([vr["css"]], [hi])
    steps(2)
    s.setFloat64([vr["css"]], [hi + 1.0])
    steps(2)
    assert len(warnings()) == 2, log.text()
    s.terminate()
    s.freeInstance()


def test_a_saved_state_repeats_the_surrogates_steps_bit_for_bit(md, unzipped, vr):
    s = started(md, unzipped, vr)
    for k in range(5):
        s.doStep(currentCommunicationPoint=k * 2.0, communicationStepSize=2.0)
    state = s.getFMUState()
    names = ("power", "pressure", "throughput", "p80", "holdup", "productMass")

    def run():
        rows = []
        for k in range(5, 10):
            s.doStep(currentCommunicationPoint=k * 2.0, communicationStepSize=2.0)
            rows.append(s.getFloat64([vr[n] for n in names]))
        return rows

    first = run()
    s.setFMUState(state)
    assert run() == first
    # Serialized and read back, the same.
    restored = s.deserializeFMUState(s.serializeFMUState(state))
    s.setFMUState(restored)
    assert run() == first
    s.freeFMUState(restored)
    s.freeFMUState(state)
    s.terminate()
    s.freeInstance()


def test_bad_fidelity_settings_are_errors_with_the_reason(md, unzipped, vr):
    log = Log()
    s = make(md, unzipped, "bad", log)
    with pytest.raises(FMICallException):
        s.setString([vr["fidelity"]], ["fast"])
    assert "dem, surrogate" in log.text()
    s.setString([vr["fidelity"]], ["surrogate"])
    s.setString([vr["calibration"]], ["no-such.calibration.json"])
    s.enterInitializationMode(startTime=0.0)
    with pytest.raises(FMICallException):
        s.exitInitializationMode()
    assert "no-such.calibration.json" in log.text()
    s.freeInstance()
