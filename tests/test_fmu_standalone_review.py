"""Adversarial review of the standalone C plant FMU: what importers do that
tests/test_fmu_standalone.py does not, each checked against the same model's Python-hosted FMU
(runtime="python", the reference) or against itself read another way."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from armrobot.fmu.builder import build_fmu

from .test_fmu import Instance

H = 1e-3
START = {"robot.shoulder.phi_start": 0.3, "robot.elbow.phi_start": 1.4, "robot.shoulder.w_start": 0.5,
         "robot.friction.enabled": True}
BUILDS = {  # id: (model, arm, FMI version, side)
    "4link": ("kinarm-exo-4link", "none", 2, "right"),
    "4link+arm-left-fmi3": ("kinarm-exo-4link", "passive", 3, "left"),
    "12link+active-arm": ("kinarm-exo", "active", 2, "right"),
}


RUNTIMES = ("c", "python")  # the standalone FMU and its Python-hosted reference


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, dict[str, Path]]:
    """Per build: its standalone ('c') and its Python-hosted ('python') FMU."""
    folder = tmp_path_factory.mktemp("review")
    return {key: {r: build_fmu(model, folder / f"{key}-{r}.fmu", arm=arm, fmi=fmi, side=side, platforms="host",
                               runtime=r) for r in RUNTIMES}
            for key, (model, arm, fmi, side) in BUILDS.items()}


def _names(f: Instance, causality: str) -> list[str]:
    return [v.name for v in f.md.modelVariables if v.causality == causality]


def _drive(f: Instance, k: int) -> None:
    """Torques that change every step (N·m)."""
    for n, name in enumerate(_names(f, "input")):
        f.set(name, 0.4 * math.sin(7.0 * k * H + n) * (0.25 if name.startswith("arm.") else 1.0))


def _step(f: Instance, k: int, t: float | None = None, h: float = H) -> list[float]:
    """Step k (from t, default k H, over h s) under _drive's torques; every output after it."""
    _drive(f, k)
    f.fmu.doStep(k * H if t is None else t, h)
    return f.get(*_names(f, "output"))


def _reals(f: Instance, vrs: list[int]) -> np.ndarray:
    return np.array((f.fmu.getFloat64 if f.fmi3 else f.fmu.getReal)(vrs))


def test_a_get_mixing_outputs_with_parameters_and_time_answers_the_outputs_as_alone(fmus):
    """libcosim reads every variable each step (and FMI 3 importers the time): the outputs in a
    read of reals mixed with others were all Python's, a few 1e-12 N (wrench) and, right after initialisation, up to 1e-10
    rad (arm coordinates, assembled q instead of the map of θ) off the same outputs read alone."""
    for key in ("4link+arm-left-fmi3", "12link+active-arm"):
        f = Instance(fmus[key]["c"], parameters=START)
        outputs = [f.vr[n] for n in _names(f, "output")]
        expected = {v.valueReference: START.get(v.name, float(v.start)) for v in f.md.modelVariables
                    if v.causality == "parameter" and v.type in ("Real", "Float64")}
        parameters = list(expected)
        mixed = [*parameters[:2], *outputs[:5], *([0] if f.fmi3 else []), *outputs[5:], *parameters[2:]]
        for k in range(12):
            alone = _reals(f, outputs)
            both = _reals(f, mixed)
            got = dict(zip(mixed, both))
            assert np.array_equal([got[vr] for vr in outputs], alone), (key, k)
            assert all(got[vr] == value for vr, value in expected.items())
            if f.fmi3:
                assert got[0] == pytest.approx(k * H, abs=1e-15)
            side, = f.fmu.getString([f.vr["side"]])  # as libcosim: strings and booleans each step too
            assert (side.decode() if isinstance(side, bytes) else side) == BUILDS[key][3]
            assert list(f.fmu.getBoolean([f.vr["robot.friction.enabled"]])) == [True]
            _drive(f, k)
            f.fmu.doStep(k * H, H)
        f.fmu.freeInstance()


def _trajectory(path: Path, steps: int = 20, step_size: float = 1e-3, h: float = H) -> np.ndarray:
    f = Instance(path, parameters={**START, "solver.step_size": step_size})
    rows = [_step(f, k, k * h, h) for k in range(steps)]
    f.fmu.freeInstance()
    return np.array(rows)


@pytest.mark.parametrize("step_size, h, steps", [(1e-3, 1e-6, 30), (1e-5, 0.05, 2), (1e-3, 0.0105, 4),
                                                 (0.1, 0.003, 4), (1e-6, 1e-3, 2)])
def test_tiny_and_large_communication_steps_bit_for_bit(fmus, step_size, h, steps):
    native = _trajectory(fmus["4link"]["c"], steps, step_size, h)
    python = _trajectory(fmus["4link"]["python"], steps, step_size, h)
    assert np.array_equal(native, python)
    assert np.ptp(native[:, 0]) > 0 or steps == 2  # it moved


def test_interleaved_instances_of_two_builds_and_states_across_runtimes(fmus):
    """Two instances of one standalone FMU and one of another build stepped in turn equal the same
    instances alone in the Python-hosted FMUs; a state of the standalone FMU resumes exactly after
    a round trip through serialisation, in a fresh instance."""
    a_path, c_path = fmus["4link"]["c"], fmus["4link+arm-left-fmi3"]["c"]
    other = {**START, "robot.elbow.phi_start": 1.1}
    a, b = Instance(a_path, "a", parameters=START), Instance(a_path, "b", parameters=other)
    c = Instance(c_path, "c", parameters=START)
    rows = {x: [] for x in "abc"}
    for k in range(15):
        for name, f in zip("abc", (a, b, c)):
            rows[name].append(_step(f, k))
    state = a.fmu.getFMUstate()
    data = a.fmu.serializeFMUstate(state)
    after = a.get(*_names(a, "output"))
    for f in (a, b, c):
        f.fmu.freeInstance()
    assert np.array_equal(np.array(rows["a"]), _trajectory(fmus["4link"]["python"], 15))
    alone_b = Instance(fmus["4link"]["python"], parameters=other)
    alone_c = Instance(fmus["4link+arm-left-fmi3"]["python"], parameters=START)
    for name, f in (("b", alone_b), ("c", alone_c)):
        out = [_step(f, k) for k in range(15)]
        tolerance = 1e-9 * max(1.0, np.abs(out).max())  # the weld wrench: tree inverse dynamics vs the DAE
        assert np.abs(np.array(rows[name]) - np.array(out)).max() <= tolerance, name
    g = Instance(a_path, parameters=other)  # the state sets its own start angles too
    g.fmu.setFMUstate(g.fmu.deSerializeFMUstate(data))
    assert np.array_equal(g.get(*_names(g, "output")), after)
    on = [_step(g, k) for k in range(15, 25)]
    alone_a = Instance(fmus["4link"]["python"], parameters=START)
    expected = [_step(alone_a, k) for k in range(25)][15:]
    assert np.array_equal(on, expected)
    for f in (alone_b, alone_c, g, alone_a):
        f.fmu.freeInstance()


def _life_cycle(path: Path, side: str) -> list:
    """Inputs set in Initialization Mode only, an infinite input, terminate then read, reset and
    initialise again on the other side; every value read on the way."""
    f = Instance(path, parameters=START, initialize=False)
    outputs, inputs, seen = _names(f, "output"), _names(f, "input"), []
    for n, name in enumerate(inputs):
        f.set(name, 0.3 + 0.1 * n)
    f.fmu.exitInitializationMode()
    for k in range(8):
        f.fmu.doStep(k * H, H)
        seen.append(f.get(*outputs))
    with pytest.raises(FMICallException):
        f.set(inputs[0], float("inf"))
    f.fmu.doStep(8 * H, H)  # with the value before the refused one
    seen.append(f.get(*outputs))
    f.fmu.terminate()
    seen.append(f.get(*outputs))
    with pytest.raises(FMICallException):
        f.fmu.doStep(9 * H, H)
    f.fmu.reset()
    side = "right" if side == "left" else "left"
    if f.fmi3:
        f.fmu.enterInitializationMode(startTime=0.5)
    else:
        f.fmu.setupExperiment(startTime=0.5)
        f.fmu.enterInitializationMode()
    f.set("side", side)
    for name, value in START.items():
        f.set(name, value)
    f.fmu.exitInitializationMode()
    seen += [_step(f, k, 0.5 + k * H) for k in range(8)]
    f.fmu.freeInstance()
    return seen


def test_life_cycle_in_c_equals_python(fmus):
    native = np.array(_life_cycle(fmus["4link"]["c"], BUILDS["4link"][3]))
    python = np.array(_life_cycle(fmus["4link"]["python"], BUILDS["4link"][3]))
    assert np.array_equal(native, python)
    assert not np.array_equal(native[9], native[10])  # the other side moves otherwise


def test_outputs_after_a_refused_step_are_those_before_it(fmus):
    runs = []
    for runtime in RUNTIMES:
        f = Instance(fmus["4link+arm-left-fmi3"][runtime], parameters=START)
        names, last = _names(f, "output"), None
        for k in range(3000):  # alternating torques: the refused step's differ from the last good one's
            f.set("robot.motor2.tau", -(30.0 if k % 2 else 20.0))
            try:
                f.fmu.doStep(k * H, H)
            except FMICallException:
                break
            last = f.get(*names)
        else:
            raise AssertionError("no step was refused")
        assert k > 10 and last is not None  # refused after good steps, not at the first one
        runs.append((last, f.get(*names)))
        f.fmu.freeInstance()
    for before, after in runs:
        assert np.array_equal(before, after)


def _retuned(path: Path) -> np.ndarray:
    """Outputs read after each step and again right after retuning friction between steps."""
    f = Instance(path, parameters=START)
    names, rows = _names(f, "output"), []
    for k in range(12):
        rows.append(_step(f, k))
        if k % 4 == 1:
            f.set("robot.motor1.friction.viscous", 0.5 + 0.1 * k)
            f.set("robot.motor2.friction.coulomb", 0.3)
            rows.append(f.get(*names))
    f.fmu.freeInstance()
    return np.array(rows)


def test_friction_retuned_between_steps_acts_from_the_next_step_as_in_python(fmus):
    """A tunable parameter set between steps changes nothing until the next doStep: the weld
    wrench read right after it (it depends on the friction through the accelerations) was the
    new friction's in the old native kernel, the last step's in Python (0.7 N apart on the 12-link arm)."""
    native, python = (_retuned(fmus["4link+arm-left-fmi3"][r]) for r in RUNTIMES)
    assert np.array_equal(native[:, :4], python[:, :4])
    scale = np.maximum(1.0, np.abs(python).max(axis=0))
    assert (np.abs(native - python) <= 1e-9 * scale).all()


def test_outputs_right_after_initialisation_equal_in_c_and_python(fmus):
    for key in ("4link", "4link+arm-left-fmi3"):
        first = []
        for runtime in RUNTIMES:
            f = Instance(fmus[key][runtime], parameters=START)
            names = [n for n in _names(f, "output") if not n.startswith("interaction.")]
            first.append(f.get(*names))
            f.fmu.freeInstance()
        assert np.array_equal(*first), key


def test_fmpy_simulate_fmu_validated_in_c_equals_python(fmus):
    """fmpy's own master (validate=True), an input signal and a tunable start value."""
    from fmpy import simulate_fmu

    signal = np.array([(0.0, 0.2), (0.05, -0.3), (0.1, 0.1)], dtype=[("time", float), ("robot.motor1.tau", float)])
    runs = []
    for runtime in RUNTIMES:
        runs.append(simulate_fmu(str(fmus["12link+active-arm"][runtime]), validate=True, stop_time=0.1, output_interval=1e-3,
                                 input=signal, start_values={"robot.friction.enabled": True,
                                                             "robot.motor2.friction.viscous": 0.4}))
    native, python = runs
    assert native.dtype.names == python.dtype.names and len(native) == 101
    for name in native.dtype.names:
        if name.startswith("robot.motor"):  # the motion bit for bit
            assert np.array_equal(native[name], python[name]), name
        scale = max(1.0, float(np.abs(python[name]).max()))
        assert np.abs(native[name] - python[name]).max() <= 1e-9 * scale, name
