"""What a plant FMU refuses, and what it keeps after a refusal, in the standalone C FMU and the
Python-hosted one alike (one FMI layer; the messages word for word): the FMI state machine, an
FMU state of another instance, a step that would take too long, an input that overflows the
plant, and a damaged model data file. Each reproduces a failure an adversarial review found."""

from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from armrobot.fmu.builder import build_fmu

from .test_fmu import Instance

H = 1e-3
RUNTIMES = ("c", "python")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """(FMI version, runtime) -> the 4-link robot with the passive arm."""
    folder = tmp_path_factory.mktemp("refusals")
    return {(fmi, r): build_fmu("kinarm-exo-4link+arm", folder / f"p{fmi}{r}.fmu", fmi=fmi, platforms="host", runtime=r)
            for fmi in (2, 3) for r in RUNTIMES}


def _errors(capfd) -> list[str]:
    return [line for line in capfd.readouterr().out.splitlines() if line.startswith("[ERROR]")]


def _bare(path):
    """An instantiated FMU (no mode entered), through fmpy."""
    md = read_model_description(path)
    cls = FMU3Slave if md.fmiVersion.startswith("3") else FMU2Slave
    fmu = cls(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="bare")
    fmu.instantiate(loggingOn=True)
    return fmu, md


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_fmi2_exit_initialization_without_entering_it_is_refused_naming_the_state(fmus, runtime, capfd):
    fmu, _ = _bare(fmus[2, runtime])
    with pytest.raises(FMICallException):
        fmu.exitInitializationMode()
    with pytest.raises(FMICallException):
        fmu.doStep(0.0, H)
    errors = _errors(capfd)
    assert "fmi2ExitInitializationMode refused: the instance is in Instantiated; it may be called in Initialization " \
           "Mode" in errors[0]
    assert "fmi2DoStep refused: the instance is in Instantiated; it may be called in Step Complete" in errors[1]
    fmu.setupExperiment(startTime=0.0)  # the refusals changed nothing: the proper order still works
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, H)
    fmu.freeInstance()


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_fmi3_enter_initialization_in_the_middle_of_a_run_is_refused_and_the_run_goes_on(fmus, runtime, capfd):
    f = Instance(fmus[3, runtime])
    f.fmu.doStep(0.0, H)
    with pytest.raises(FMICallException):
        f.fmu.enterInitializationMode(startTime=0.0)
    assert "fmi3EnterInitializationMode refused: the instance is in Step Mode; it may be called in Instantiated" \
        in _errors(capfd)[0]
    f.fmu.doStep(H, H)  # still stepping, from where it was
    f.close()


def test_the_messages_of_the_state_machine_are_the_same_in_c_and_python(fmus, capfd):
    logs = []
    for runtime in RUNTIMES:
        fmu, _ = _bare(fmus[3, runtime])
        for call in (fmu.exitInitializationMode, lambda: fmu.doStep(0.0, H), fmu.terminate):
            with pytest.raises(FMICallException):
                call()
        fmu.freeInstance()
        logs.append(_errors(capfd))
    assert logs[0] == logs[1] and len(logs[0]) == 3


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_an_fmu_state_of_a_left_instance_makes_a_right_one_move_as_the_left_one(fmus, runtime):
    """setFMUState of an instance built for the other side (or another stature) applies that state's
    parameters: the instance goes on as the one the state came from, not as its own plant."""
    def drive(f, start, steps):
        rows = []
        for k in range(start, start + steps):
            f.set("robot.motor1.tau", 0.3 * math.sin(9 * k * H))
            f.set("robot.motor2.tau", 0.2)
            f.fmu.doStep(k * H, H)
            rows.append(f.get("robot.motor1.phi", "robot.motor2.phi", "robot.hand.x", "interaction.force.y"))
        return np.array(rows)

    path = fmus[2, runtime]
    left = Instance(path, parameters={"side": "left", "arm.subject.height": 1.7})
    drive(left, 0, 10)
    state = left.fmu.serializeFMUstate(left.fmu.getFMUstate())
    expected = drive(left, 10, 20)
    right = Instance(path)
    drive(right, 0, 5)
    right.fmu.setFMUstate(right.fmu.deSerializeFMUstate(state))
    assert right.fmu.getString([right.vr["side"]]) in (["left"], [b"left"])
    np.testing.assert_array_equal(drive(right, 10, 20), expected)
    left.close(), right.close()


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_a_huge_communication_step_is_refused_at_once_naming_the_limit(fmus, runtime, capfd):
    f = Instance(fmus[2, runtime])
    for h in (1e5, 1e7, 1e300):
        with pytest.raises(FMICallException):
            f.fmu.doStep(0.0, h)
        error = _errors(capfd)[0]
        assert f"doStep over {h!r} s needs" in error and "more than this FMU takes in one step (1e+06)" in error
    f.fmu.doStep(0.0, H)  # nothing changed
    f.close()


@pytest.mark.parametrize("runtime", RUNTIMES)
def test_a_step_refused_by_an_overflowing_input_keeps_the_last_good_state_inputs_and_outputs(fmus, runtime, capfd):
    f = Instance(fmus[2, runtime])
    names = [v.name for v in f.md.modelVariables if v.causality == "output"]
    f.set("robot.motor1.tau", 0.5)
    f.fmu.doStep(0.0, H)
    before = f.get(*names, "robot.motor1.tau")
    f.set("robot.motor1.tau", 1e9)
    with pytest.raises(FMICallException):
        f.fmu.doStep(H, H)
    error = _errors(capfd)[0]
    assert "forward dynamics:" in error and "robot.motor1.tau = 1000000000.0" in error
    assert f"the step from t = {H!r} s with" in error and f"stay those at t = {H!r} s" in error
    np.testing.assert_array_equal(f.get(*names, "robot.motor1.tau"), before)  # the weld force too, and the input
    assert abs(f.get("interaction.force.x")[0]) < 1e3
    f.close()


def test_an_overflow_is_refused_with_the_same_message_in_c_and_python(fmus, capfd):
    logs = []
    for runtime in RUNTIMES:
        f = Instance(fmus[3, runtime])
        f.set("robot.motor2.tau", 1e12)
        with pytest.raises(FMICallException):
            f.fmu.doStep(0.0, 0.05)
        logs.append(_errors(capfd))
        f.close()
    assert logs[0] == logs[1] and len(logs[0]) == 1


@pytest.mark.parametrize("damage", ["truncated", "flipped", "empty"])
def test_a_damaged_model_data_file_is_refused_at_instantiation_with_its_reason(fmus, tmp_path, damage, capfd):
    folder = tmp_path / "fmu"
    zipfile.ZipFile(fmus[2, "c"]).extractall(folder)
    data = folder / "resources" / "armrobot_plant.bin"
    raw = bytearray(data.read_bytes())
    raw = raw[: len(raw) // 3] if damage == "truncated" else raw
    if damage == "flipped":
        raw[len(raw) // 2] ^= 0x10
    data.write_bytes(b"" if damage == "empty" else bytes(raw))
    md = read_model_description(fmus[2, "c"])
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=md.coSimulation.modelIdentifier)
    with pytest.raises(Exception):
        fmu.instantiate(loggingOn=True)
    out = capfd.readouterr().out
    reason = {"truncated": "truncated or damaged", "flipped": "is damaged (its checksum does not match)",
              "empty": "is not an armrobot plant model of this format"}[damage]
    assert "cannot instantiate:" in out and "armrobot_plant.bin" in out and reason in out, out


def test_a_python_hosted_fmu_leaves_sys_path_as_it_found_it(fmus):
    """Each instance put its extraction folder's resources/ first on sys.path and left it there: 300
    runs left 305 entries to deleted folders in /tmp, and a colorsys.py re-created in one was imported
    by a later `import colorsys`. The folder is now on the path only while the FMU's package imports."""
    import sys

    before = list(sys.path)
    for k in range(5):
        f = Instance(fmus[2, "python"], name=f"i{k}")
        f.fmu.doStep(0.0, H)
        f.close()
    assert sys.path == before
