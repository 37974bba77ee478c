"""The standalone C plant FMU of every bundled model, FMI 2.0 and 3.0, against its Python-hosted
reference (the same RK4 in Python: the motion bit for bit, every output within 1e-12), against
the full closed-chain plant at a converged step (1e-7 rad), and with the parameters that give
another plant: the side (derived at build time for both) and the subject's stature and mass
(the model data's polynomial in them, against a plant derived afresh)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armrobot.fmu.builder import build_fmu, runtime_of

from .test_fmu import Instance

H = 1e-3
MODELS = {"kinarm-exo": "none", "kinarm-exo-4link": "none", "kinarm-exo+arm": "passive",
          "kinarm-exo-4link+arm": "passive"}
START = {"robot.shoulder.phi_start": 0.3, "robot.elbow.phi_start": 1.4, "robot.shoulder.w_start": 0.5}


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    """(standalone, Python-hosted) FMU of every bundled model and FMI version."""
    folder = tmp_path_factory.mktemp("models")
    return {(model, fmi): tuple(build_fmu(model, folder / f"{model}-{fmi}-{r}.fmu", fmi=fmi, platforms="host", runtime=r)
                                for r in ("c", "python"))
            for model in MODELS for fmi in (2, 3)}


def _run(path, steps: int = 150, parameters: dict | None = None) -> tuple[np.ndarray, list[str]]:
    """Every output after each 1 ms step under torques that change every step."""
    f = Instance(path, parameters={**START, **(parameters or {})})
    names = [v.name for v in f.md.modelVariables if v.causality == "output"]
    inputs = [v.name for v in f.md.modelVariables if v.causality == "input"]
    rows = []
    for k in range(steps):
        for n, name in enumerate(inputs):
            f.set(name, 0.4 * math.sin(7.0 * k * H + n))
        f.fmu.doStep(k * H, H)
        rows.append(f.get(*names))
    f.close()
    return np.array(rows), names


def _agree(native: np.ndarray, python: np.ndarray, names: list[str], tolerance: float = 1e-12) -> None:
    """Every output within `tolerance` of the reference, relative to its size (at least 1 rad, m, N or
    N·m; the weld's force and torque relative to the vector's: its components share one solve)."""
    for j, name in enumerate(names):
        group = [k for k, n in enumerate(names) if n.rsplit(".", 1)[0] == name.rsplit(".", 1)[0]] \
            if name.startswith("interaction.") else [j]
        scale = max(1.0, float(np.linalg.norm(python[:, group], axis=1).max()))
        assert np.abs(native[:, j] - python[:, j]).max() <= tolerance * scale, name


@pytest.mark.parametrize("model", list(MODELS))
@pytest.mark.parametrize("fmi", [2, 3])
def test_every_bundled_model_steps_bit_for_bit_as_its_python_hosted_fmu(pairs, model, fmi):
    c, hosted = pairs[model, fmi]
    assert runtime_of(c).startswith("standalone C") and runtime_of(hosted).startswith("Python-hosted")
    native, names = _run(c)
    python, _ = _run(hosted)
    motion = [j for j, n in enumerate(names) if n.startswith(("robot.motor", "robot.shoulder", "robot.elbow", "arm."))]
    assert np.array_equal(native[:, motion], python[:, motion])  # the same RK4, operation for operation
    _agree(native, python, names)  # hand position and weld wrench: C's tree against Exudyn's plant
    assert np.ptp(python[:, names.index("robot.motor1.phi")]) > 1e-3  # it moved


def test_the_standalone_fmu_agrees_with_the_full_closed_chain_plant_at_a_converged_step(pairs, tmp_path):
    """The FMU of the full plant (Exudyn's closed chain, its DAE; Python-hosted), inputs held alike,
    at internal steps small enough that halving them changes the motion by less than 1e-8 rad."""
    full = build_fmu("kinarm-exo-4link", tmp_path / "full.fmu", plant="full", platforms="host")

    def motion(path, step_size=None):
        f = Instance(path, parameters={**START, **({"solver.step_size": step_size} if step_size else {})})
        rows = []
        for k in range(100):
            f.set("robot.motor1.tau", 0.3 * math.sin(7.0 * k * H))
            f.set("robot.motor2.tau", 0.2 * math.cos(5.0 * k * H))
            f.fmu.doStep(k * H, H)
            rows.append(f.get("robot.motor1.phi", "robot.motor2.phi"))
        f.close()
        return np.array(rows)

    fine, finer = motion(full, H / 40), motion(full, H / 80)
    assert np.abs(fine - finer).max() <= 1e-8  # converged
    ours = motion(pairs["kinarm-exo-4link", 2][0])
    assert np.abs(ours - finer).max() <= 1e-7
    assert np.ptp(ours[:, 1]) > 1e-3  # it moved


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_other_side_is_the_python_hosted_fmus_rederived_plant_bit_for_bit(pairs, fmi):
    c, hosted = pairs["kinarm-exo+arm", fmi]
    native, names = _run(c, 80, {"side": "left"})
    python, _ = _run(hosted, 80, {"side": "left"})
    motion = [j for j, n in enumerate(names) if not n.startswith(("robot.hand", "interaction"))]
    assert np.array_equal(native[:, motion], python[:, motion])
    _agree(native, python, names)


@pytest.mark.parametrize("subject", [{"arm.subject.height": 1.62, "arm.subject.mass": 58.0},
                                     {"arm.subject.height": 2.05, "arm.subject.mass": 110.0, "side": "left"}])
def test_another_subject_moves_as_a_plant_derived_for_it(pairs, subject):
    """The model data's polynomial in stature and mass against the Python-hosted FMU, which derives
    the reduced plant of that subject afresh: within 1e-10 (measured ~5e-13), and not the built subject's motion."""
    c, hosted = pairs["kinarm-exo-4link+arm", 2]
    native, names = _run(c, 100, subject)
    python, _ = _run(hosted, 100, subject)
    built, _ = _run(c, 100)
    _agree(native, python, names, 1e-10)
    assert np.abs(native - built).max() > 1e-4  # the subject changes the motion


@pytest.mark.parametrize("height", [1.0, 2.5])
def test_the_shortest_and_tallest_subjects_move_as_plants_derived_for_them(pairs, height):
    """The ends of arm.subject.height's range, the farthest from the built subject (1.82 m)."""
    c, hosted = pairs["kinarm-exo+arm", 3]
    native, names = _run(c, 60, {"arm.subject.height": height})
    python, _ = _run(hosted, 60, {"arm.subject.height": height})
    _agree(native, python, names, 1e-10)
