"""The standalone C plant FMU (fmu/native/plant over plant/native/reduced.c) against the same
model's FMU hosted by armrobot's Python (its reference, runtime="python"): the motion bit for
bit, every output (the hand position from the tree's kinematics, the weld wrench from the arm's
inverse dynamics against the DAE's exact multipliers), FMU states, retuned friction, and the
refusals with their messages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from armrobot.fmu.builder import build_fmu

from .test_fmu import Instance

H = 1e-3
CASES = {  # id: (model, arm, FMI version, side)
    "4link-left": ("kinarm-exo-4link", "none", 2, "left"),
    "12link+passive-arm-fmi3": ("kinarm-exo", "passive", 3, "right"),
    "4link+active-arm": ("kinarm-exo-4link", "active", 2, "right"),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request, tmp_path_factory):
    """(standalone FMU, Python-hosted FMU, side) of one case."""
    model, arm, fmi, side = CASES[request.param]
    folder = tmp_path_factory.mktemp("standalone")
    c, hosted = (build_fmu(model, folder / f"{request.param}-{runtime}.fmu", arm=arm, fmi=fmi, side=side,
                           platforms="host", runtime=runtime) for runtime in ("c", "python"))
    return c, hosted, side


def _start(path, side: str) -> Instance:
    return Instance(path, parameters={"robot.shoulder.phi_start": 0.3, "robot.elbow.phi_start": 1.4,
                                      "robot.shoulder.w_start": 0.5, "robot.friction.enabled": True})


def _outputs(f: Instance) -> list[str]:
    return [v.name for v in f.md.modelVariables if v.causality == "output"]


def _inputs(f: Instance, k: int) -> None:
    """Torques that change every step (N·m), the arm's too when it has inputs."""
    for n, name in enumerate(v.name for v in f.md.modelVariables if v.causality == "input"):
        f.set(name, 0.4 * math.sin(7.0 * k * H + n) * (0.25 if name.startswith("arm.") else 1.0))


def _run(f: Instance, steps: int, start: int = 0) -> np.ndarray:
    """All outputs after each 1 ms step; friction retuned at step 40."""
    names, rows = _outputs(f), []
    for k in range(start, start + steps):
        if k == 40:
            f.set("robot.motor1.friction.viscous", 0.2)
        _inputs(f, k)
        f.fmu.doStep(k * H, H)
        rows.append(f.get(*names))
    return np.array(rows)


def _both(c, hosted, side, steps: int) -> tuple[np.ndarray, np.ndarray, list[str]]:
    out = []
    for path in (c, hosted):
        f = _start(path, side)
        out.append(_run(f, steps))
        names = _outputs(f)
        f.fmu.terminate()
        f.fmu.freeInstance()
    return out[0], out[1], names


def test_the_standalone_fmu_steps_bit_for_bit_as_python_and_agrees_on_every_output(case, capfd):
    native, python, names = _both(*case, 120)
    log = capfd.readouterr().out
    assert "standalone C: no Python" in log and "refused" not in log
    motors = [names.index(f"robot.motor{m}.{x}") for m in (1, 2) for x in ("phi", "w")]
    assert np.array_equal(native[:, motors], python[:, motors])  # the same RK4, operation for operation
    for j, name in enumerate(names):
        scale = max(1.0, float(np.abs(python[:, j]).max()))
        tolerance = 1e-9 if name.startswith("interaction.") else 1e-12
        assert np.abs(native[:, j] - python[:, j]).max() <= tolerance * scale, name
    assert np.ptp(python[:, motors[0]]) > 1e-3  # it moved


def test_fmu_state_rolls_back_exactly_in_c(case):
    c, _, side = case
    f = _start(c, side)
    _run(f, 30)
    state = f.fmu.getFMUState()
    first = _run(f, 20, start=30)
    f.fmu.setFMUState(state)
    again = _run(f, 20, start=30)
    assert np.array_equal(first, again)
    if not f.fmi3:  # serialised, into a fresh instance
        data = f.fmu.serializeFMUstate(state)
        g = _start(c, side)
        g.fmu.setFMUState(g.fmu.deSerializeFMUstate(data))
        assert np.array_equal(_run(g, 20, start=30), first)
        g.fmu.freeInstance()
    f.fmu.freeFMUState(state)
    f.fmu.reset()  # and back to instantiation: the plant goes and comes back with initialisation
    f.fmu.setupExperiment(startTime=0.0) if not f.fmi3 else None
    f.fmu.enterInitializationMode()
    f.fmu.exitInitializationMode()
    after_reset = _run(f, 5)
    f.fmu.freeInstance()
    fresh = Instance(c)  # a new instance with the defaults: what the reset one must be, bit for bit
    assert np.array_equal(after_reset, _run(fresh, 5))
    fresh.fmu.freeInstance()
    started = _start(c, side)  # the parameters set before the reset went with it
    assert not np.array_equal(after_reset, _run(started, 5))
    started.fmu.freeInstance()


def _drive_out_of_range(f: Instance) -> tuple[int, float]:
    """Full motor torques until a step is refused; (steps taken, time before the refused step)."""
    for k in range(3000):
        f.set("robot.motor1.tau", 0.0)
        f.set("robot.motor2.tau", 30.0)
        try:
            f.fmu.doStep(k * H, H)
        except FMICallException:
            return k, f.get("robot.motor1.phi")[0]
    raise AssertionError("the elbow never left its range")


def _last_good(path, side: str, steps: int) -> list[float]:
    """Every output of a fresh instance after `steps` of _drive_out_of_range's steps."""
    f = _start(path, side)
    for k in range(steps):
        f.set("robot.motor1.tau", 0.0)
        f.set("robot.motor2.tau", 30.0)
        f.fmu.doStep(k * H, H)
    out = f.get(*_outputs(f))
    f.fmu.freeInstance()
    return out


def test_refusals_are_those_of_python_with_the_same_messages_and_the_state_kept(case, capfd):
    runs, logs = [], []
    for path in case[:2]:
        f = _start(path, case[2])
        with pytest.raises(FMICallException):
            f.set("robot.motor1.tau", float("nan"))
        steps, phi = _drive_out_of_range(f)
        assert steps > 10  # it moved first: the state kept is not the start
        outputs = _outputs(f)
        kept = f.get(*outputs)
        assert kept == _last_good(path, case[2], steps)  # the state after the last good step, bit for bit
        with pytest.raises(FMICallException):  # a doStep from the wrong time
            f.fmu.doStep(0.5 * H, H)
        assert f.get(*outputs) == kept  # a refused call changes nothing
        f.set("robot.motor2.tau", -30.0)
        f.fmu.doStep(steps * H, 1e-5)  # still usable after the refusal, from where it was (braking)
        runs.append((steps, phi, f.get("robot.motor1.phi")[0]))
        f.fmu.freeInstance()
        log = capfd.readouterr().out
        assert "is not a finite number" in log and "outside its range" in log and "doStep from t =" in log
        logs.append([line for line in log.splitlines() if line.startswith("[ERROR]")])
    assert runs[0] == runs[1]
    assert logs[0] == logs[1]  # word for word
