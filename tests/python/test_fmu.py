"""The packed FMU (fmu/ConeCrusher.fmu, written by scripts/pack.sh) through fmpy and the
FMU Manipulation Toolbox: the checkers accept it, simulate_fmu runs a CSS step, and a direct
FMU3Slave goes through its lifecycle, errors, saved states and several instances."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from fmu_helpers import Log, make  # the fixtures fmu, md, unzipped, vr are in conftest.py


def started(md, unzipped, name="a", log=None, setup=None):
    s = make(md, unzipped, name, log)
    if setup:
        setup(s)
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    return s


def outputs(s, vr, n_sieves):
    scalars = s.getFloat64([vr[k] for k in ("power", "pressure", "throughput", "p80", "holdup")])
    psd = s.getFloat64([vr["psd"]], nValues=n_sieves)
    return scalars + psd


def test_fmpy_validation_finds_no_problems(fmu):
    assert validate_fmu(fmu) == []


def test_fmu_manipulation_toolbox_check_passes(fmu):
    tool = Path(sys.executable).with_name("fmutool")
    r = subprocess.run(
        [str(tool), "-input", fmu, "-check"], capture_output=True, text=True, timeout=120
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "compliant with FMI-3.0" in out, out
    assert "No semantic error" in out, out
    assert "ERROR" not in out, out


def test_archive_layout(fmu):
    import zipfile

    with zipfile.ZipFile(fmu) as z:
        names = z.namelist()
        assert "modelDescription.xml" in names
        assert "binaries/x86_64-linux/ConeCrusher.so" in names
        # The shipped FMU carries the Windows binary for Simulink on Windows (scripts/pack.sh).
        assert "binaries/x86_64-windows/ConeCrusher.dll" in names
        assert "resources/lab-crusher.json" in names
        assert all("\\" not in n for n in names)
        assert all(i.compress_type == zipfile.ZIP_DEFLATED for i in z.infolist())


def test_declared_units_and_arrays(md):
    v = {x.name: x for x in md.modelVariables}
    assert {u.name for u in md.unitDefinitions} >= {"mm", "rpm", "t/h", "kW", "MPa"}
    assert v["css"].declaredType.unit == "mm"
    assert v["eccentricSpeed"].declaredType.unit == "rpm"
    assert v["feedRate"].declaredType.unit == "t/h"
    assert v["power"].declaredType.unit == "kW"
    assert v["pressure"].declaredType.unit == "MPa"
    assert [int(d.start) for d in v["psd"].dimensions] == [len(v["sieveSizes"].start.split())]
    outs = {x.name for x in md.modelVariables if x.causality == "output"}
    assert {x.variable.name for x in md.outputs} == outs


def test_css_step_coarsens_the_product(fmu):
    """simulate_fmu with a CSS that opens from 5 to 10 mm at 1 s: the product discharged
    after the step is coarser (less of it passes the middle sieves) than before."""
    t_step, t_end = 1.0, 2.0
    rows = [(0.0, 5.0), (t_step, 5.0), (t_step, 10.0), (t_end, 10.0)]
    inp = np.array(
        [(t, c, 600.0, 0.2) for t, c in rows],
        dtype=[("time", "f8"), ("css", "f8"), ("eccentricSpeed", "f8"), ("feedRate", "f8")],
    )
    r = simulate_fmu(
        fmu,
        stop_time=t_end,
        output_interval=0.1,
        input=inp,
        output=["css", "throughput", "p80", "psd"],
    )
    assert np.all(np.isfinite(r["psd"]))
    before = (r["time"] > 0.55) & (r["time"] <= t_step + 1e-9) & (r["throughput"] > 0)
    after = (r["time"] > t_step + 0.45) & (r["throughput"] > 0)
    assert before.sum() >= 2 and after.sum() >= 2, r
    # Mass passing the 5.6 and 8 mm sieves (indices 5, 6 of the default series).
    fine_before = r["psd"][before][:, 5:7].mean()
    fine_after = r["psd"][after][:, 5:7].mean()
    assert fine_after < fine_before - 0.05, (fine_before, fine_after)
    assert r["p80"][after].mean() > r["p80"][before].mean()


def test_direct_lifecycle_reads_the_psd_array(md, unzipped, vr):
    n = len(md.modelVariables[[v.name for v in md.modelVariables].index("sieveSizes")].start.split())
    s = make(md, unzipped)
    s.setFloat64([vr["css"], vr["feedRate"]], [8.0, 0.15])
    s.enterInitializationMode(startTime=0.0)
    assert s.getFloat64([vr["sieveSizes"]], nValues=n)[0] == 1.0
    s.exitInitializationMode()
    t, h = 0.0, 0.05
    for _ in range(4):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    assert s.getFloat64([vr["time"]])[0] == pytest.approx(t)
    assert s.getFloat64([vr["css"]])[0] == 8.0
    out = outputs(s, vr, n)
    assert len(out) == 5 + n and all(np.isfinite(out))
    psd = out[5:]
    assert all(0.0 <= p <= 1.0 for p in psd)
    assert all(b >= a for a, b in zip(psd, psd[1:])), psd
    assert out[4] > 0.0, "rock is in the chamber after 0.2 s"
    # An empty machine turning draws its no-load power (0.05 kW in the lab scene).
    assert out[0] >= 0.05 * 0.99
    assert s.getBoolean([vr["choked"]]) == [False]
    s.terminate()
    s.freeInstance()


def test_motor_power_is_the_mantle_power_over_the_drive_plus_no_load(md, unzipped, vr):
    """power (the motor's) = mantlePower / drive efficiency + no-load power, with the two
    figures of the scene file the FMU carries, at every step; the mantle presses the rock
    (crushingForce > 0, mantlePower > 0) once rock reaches the gap, and the force is never
    negative."""
    import json

    scene = json.loads((Path(unzipped) / "resources" / "lab-crusher.json").read_text())
    eff = scene["machine"]["drive_efficiency"]
    no_load = scene["machine"]["no_load_power_kw"]
    v = {x.name: x for x in md.modelVariables}
    assert v["mantlePower"].declaredType.unit == "kW"
    assert v["crushingForce"].declaredType.unit == "kN"
    s = started(md, unzipped, setup=lambda s: s.setString([vr["backend"]], ["cpu"]))
    t, h = 0.0, 0.1
    seen = []
    for _ in range(5):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        motor, mantle, force = s.getFloat64([vr["power"], vr["mantlePower"], vr["crushingForce"]])
        assert motor == pytest.approx(mantle / eff + no_load, rel=1e-12, abs=1e-15)
        assert force >= 0.0
        seen.append((mantle, force))
    assert any(m > 0.0 and f > 0.0 for m, f in seen), seen
    s.terminate()
    s.freeInstance()


def test_bad_inputs_and_wrong_states_are_errors_and_the_instance_goes_on(md, unzipped, vr):
    log = Log()
    s = make(md, unzipped, log=log)
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
    assert "not allowed in Instantiated" in log.text()
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    for name, bad in [
        ("css", float("nan")),
        ("css", 50.0),
        ("css", -1.0),
        ("eccentricSpeed", float("inf")),
        ("eccentricSpeed", -10.0),
        ("feedRate", float("nan")),
        ("feedRate", -0.1),
    ]:
        before = s.getFloat64([vr[name]])[0]
        n = len(log.messages)
        with pytest.raises(FMICallException):
            s.setFloat64([vr[name]], [bad])
        msg = " ".join(m for _, _, m in log.messages[n:])
        assert name in msg, msg
        assert "range" in msg or " to " in msg, msg
        assert s.getFloat64([vr[name]])[0] == before
    with pytest.raises(FMICallException):
        s.setFloat64([vr["sieveSizes"]], [1.0] * 10)
    assert "fixed" in log.text()
    with pytest.raises(FMICallException):
        s.setFloat64([vr["power"]], [1.0])
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=5.0, communicationStepSize=0.1)
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=0.0, communicationStepSize=-0.1)
    with pytest.raises(FMICallException):
        s.getFloat64([9999])
    with pytest.raises(FMICallException):
        s.enterInitializationMode(startTime=0.0)
    # Still usable: a good input and a step work.
    s.setFloat64([vr["css"]], [6.0])
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.05)
    assert s.getFloat64([vr["css"]])[0] == 6.0
    assert all(np.isfinite(outputs(s, vr, 10)))
    s.terminate()
    with pytest.raises(FMICallException):
        s.doStep(currentCommunicationPoint=0.05, communicationStepSize=0.05)
    s.freeInstance()


def test_scene_parameter_errors_name_the_reason(md, unzipped, vr, tmp_path):
    log = Log()
    s = make(md, unzipped, log=log)
    with pytest.raises(FMICallException):
        s.setString([vr["scene"]], ["no-such-scene.json"])
    assert "no-such-scene.json" in log.text()
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x", "material": "granite", "unknown_field": 1}')
    with pytest.raises(FMICallException):
        s.setString([vr["scene"]], [str(bad)])
    assert "unknown" in log.text()
    with pytest.raises(FMICallException):
        s.setString([vr["bondLaw"]], ["glue"])
    assert "known:" in log.text()
    with pytest.raises(FMICallException):
        s.setString([vr["backend"]], ["quantum"])
    # The previous scene is still loaded; a good scene path (absolute) loads.
    s.setString([vr["scene"]], [os.path.join(unzipped, "resources", "lab-crusher.json")])
    s.enterInitializationMode(startTime=0.0)
    assert s.getString([vr["scene"]])[0].endswith("lab-crusher.json")
    s.exitInitializationMode()
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.02)
    s.terminate()
    s.freeInstance()


def test_fidelity_preset_is_its_three_fields_and_an_unknown_one_is_refused(md, unzipped, vr):
    """`fidelityPreset` sets the scene's preset: a preset with the scene's own softened-rock
    factor must step exactly as the same cells per rock and time-step safety set one by one
    (an independent path through the FMU's parameters), and differ from the scene's own
    fidelity. A name the scene does not have is an error listing the names it has."""
    import json

    scene = json.loads((Path(unzipped) / "resources" / "lab-crusher.json").read_text())
    fid = scene["fidelity"]
    name, p = next(
        (n, p)
        for n, p in scene["presets"].items()
        if p["material_scale"] == fid["material_scale"]
        and (p["cells_per_rock"], p["time_step_safety"])
        != (fid["cells_per_rock"], fid["time_step_safety"])
    )

    def by_preset(s):
        s.setString([vr["fidelityPreset"]], [name])

    def by_fields(s):
        s.setInt32([vr["cellsPerRock"]], [p["cells_per_rock"]])
        s.setFloat64([vr["timeStepSafety"]], [p["time_step_safety"]])

    keys = ("power", "pressure", "crushingForce", "mantlePower", "holdup", "productMass")
    runs = []
    for setup in (by_preset, by_fields, None):
        s = started(md, unzipped, setup=setup)
        t = 0.0
        rows = []
        for _ in range(6):
            s.doStep(currentCommunicationPoint=t, communicationStepSize=0.1)
            t += 0.1
            rows.append(s.getFloat64([vr[k] for k in keys]))
        if setup is by_preset:
            assert s.getString([vr["fidelityPreset"]]) == [name]
        s.terminate()
        s.freeInstance()
        runs.append(rows)
    assert runs[0] == runs[1]
    assert runs[0] != runs[2], f"preset {name} steps as the scene's own fidelity"

    log = Log()
    s = make(md, unzipped, log=log)
    with pytest.raises(FMICallException):
        s.setString([vr["fidelityPreset"]], ["ultra"])
    assert all(n in log.text() for n in scene["presets"]), log.text()
    s.freeInstance()


def test_backend_gpu_runs_the_crusher_on_the_device_and_says_so(md, unzipped, vr):
    """Asking for the GPU puts the crusher's engine on the device (lavapipe here); the FMU
    logs which backend runs, with the adapter, and the step works as on the CPU (an empty
    machine at first, so this stays short; the device-vs-CPU physics is tested in Rust)."""
    log = Log()
    s = make(md, unzipped, log=log)
    s.setDebugLogging(True, ["logEvents", "logStatusWarning"])
    s.setString([vr["backend"]], ["gpu"])
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    events = [m for st, _, m in log.messages if st == 0]
    assert any("backend gpu on" in m for m in events), log.text()
    s.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.02)
    assert s.getString([vr["backend"]]) == ["gpu"]
    s.terminate()
    s.freeInstance()


def test_backend_cpu_says_so(md, unzipped, vr):
    log = Log()
    s = make(md, unzipped, log=log)
    s.setDebugLogging(True, ["logEvents"])
    s.setString([vr["backend"]], ["cpu"])
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    events = [m for st, _, m in log.messages if st == 0]
    assert any(m.endswith("backend cpu") for m in events), log.text()
    s.terminate()
    s.freeInstance()


def test_missing_default_scene_makes_instantiate_fail_with_a_reason(md, unzipped, tmp_path):
    broken = tmp_path / "fmu"
    shutil.copytree(unzipped, broken)
    os.remove(broken / "resources" / "lab-crusher.json")
    log = Log()
    s = FMU3Slave(
        guid=md.guid,
        unzipDirectory=str(broken),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="broken",
    )
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.instantiate(logMessage=log)
    assert "lab-crusher.json" in log.text()
    (broken / "resources" / "lab-crusher.json").write_text("{ not json")
    log2 = Log()
    with pytest.raises(Exception, match="Failed to instantiate"):
        s.instantiate(logMessage=log2)
    assert "default scene" in log2.text()
    s.freeLibrary()


def test_saved_state_repeats_a_step_bit_for_bit(md, unzipped, vr):
    s = started(md, unzipped)
    t, h = 0.0, 0.1
    for _ in range(2):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    state = s.getFMUState()
    serialized = s.serializeFMUState(state)
    s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    first = outputs(s, vr, 10)
    s.setFMUState(state)
    assert s.getFloat64([vr["time"]])[0] == t
    s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    again = outputs(s, vr, 10)
    assert first == again
    # The serialized state restores into another instance and repeats the step too.
    other = started(md, unzipped, name="b")
    restored = other.deserializeFMUState(serialized)
    other.setFMUState(restored)
    other.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    assert outputs(other, vr, 10) == first
    other.freeFMUState(restored)
    s.freeFMUState(state)
    for x in (s, other):
        x.terminate()
        x.freeInstance()


def test_two_instances_are_independent(md, unzipped, vr):
    a = started(md, unzipped, "a", setup=lambda s: s.setFloat64([vr["feedRate"]], [0.3]))
    b = started(md, unzipped, "b", setup=lambda s: s.setFloat64([vr["feedRate"]], [0.05]))
    solo = started(md, unzipped, "solo", setup=lambda s: s.setFloat64([vr["feedRate"]], [0.3]))
    t, h = 0.0, 0.1
    for _ in range(3):
        a.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        b.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    oa, ob = outputs(a, vr, 10), outputs(b, vr, 10)
    assert oa[4] > ob[4], "three times the feed holds more rock"
    # Stepping b beside a changed nothing in a: a lone instance gives a's outputs.
    t = 0.0
    for _ in range(3):
        solo.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    assert outputs(solo, vr, 10) == oa
    for x in (a, b, solo):
        x.terminate()
        x.freeInstance()


def rss_kb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def test_hundred_instantiate_free_cycles_do_not_grow_memory(md, unzipped):
    log = Log()

    def cycle():
        # fmpy's freeInstance also unloads the library, so each cycle loads it anew.
        s = FMU3Slave(
            guid=md.guid,
            unzipDirectory=unzipped,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="cycle",
        )
        s.instantiate(logMessage=log)
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()
        s.freeInstance()

    for _ in range(10):
        cycle()
    base = rss_kb()
    for _ in range(100):
        cycle()
    grown = rss_kb() - base
    assert grown < 8 * 1024, f"RSS grew by {grown} kB over 100 cycles"
