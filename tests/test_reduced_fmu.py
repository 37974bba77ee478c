"""The reduced plant inside the plant FMU: the default where its check passes, said in the build
log and the description; state get/set and reset; the full plant on request or when refused."""

from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description

from armrobot import cli
from armrobot.fmu.builder import build_fmu, plant_inside
from armrobot.models import library
from armrobot.plant.control import loads_from_outputs
from armrobot.plant.reduced import NotReducible
from armrobot.plant.reduced_plant import ReducedPlant, ReducedStepper
from armrobot.plant.replay import initial_state
from armrobot.plant.system import Plant

from .test_fmu import H, Instance, torque
from .test_reduced import _five_bar


@pytest.fixture(scope="module")
def passive(tmp_path_factory):
    """The 4-link with the passive arm, built with the default plant choice."""
    return build_fmu("kinarm-exo-4link", tmp_path_factory.mktemp("reduced") / "passive.fmu", arm="passive")


def test_the_default_fmu_holds_the_reduced_plant_and_says_so(passive, capsys):
    line = plant_inside(passive)
    assert "plant: reduced (exact; worst relative residual" in line
    residual = float(line.split("residual ")[1].split()[0])
    assert residual <= 1e-9
    assert line in read_model_description(passive).description
    with zipfile.ZipFile(passive) as z:
        build = json.loads(z.read("resources/armrobot_build.json"))
        equations = json.loads(z.read("resources/armrobot_reduced.json"))
    assert build["plant"] == "reduced" and equations["worst_residual"] == pytest.approx(residual, rel=0.1)
    out = passive.parent / "cli.fmu"
    assert cli.main(["build-fmu", "--model", "kinarm-exo-4link", "--plant", "full", "--out", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[1].endswith("plant: full (as requested)")
    assert printed[2].startswith("Python-hosted: its importer needs a Python")  # the full plant is not standalone
    assert "plant: full" in read_model_description(out).description


def test_a_refused_linkage_gets_the_full_plant_unless_the_reduced_one_is_required(tmp_path):
    description = tmp_path / "five-bar.json"
    description.write_text(json.dumps(_five_bar().to_dict()))
    fmu = build_fmu(str(description), tmp_path / "five.fmu")
    assert "plant: full (" in plant_inside(fmu) and "refused" in plant_inside(fmu)
    with pytest.raises(NotReducible, match="refused"):
        build_fmu(str(description), tmp_path / "five_reduced.fmu", plant="reduced")
    assert not (tmp_path / "five_reduced.fmu").exists()


def _in_process(name: str, steps: int, side: str = "right") -> np.ndarray:
    """Motor and elbow angles of the in-process reduced plant stepped as the FMU steps (1 ms RK4)."""
    plant = Plant(library.model(name, side, passive_moments=name.endswith("+arm")))
    q, v = initial_state(plant, {"L1Ang": 0.0, "L2Ang": np.pi / 2} if side == "right" else
                         {"L1Ang": np.pi, "L2Ang": np.pi / 2})
    stepper = ReducedStepper(ReducedPlant.of(plant))
    stepper.set_state(q, v)
    pre = "robot." if name.endswith("+arm") else ""
    motor = []
    for k in range(steps):
        t1, t2 = torque(k * H)
        stepper.set_loads(loads_from_outputs(plant, {"robot.motor1.tau": t1, "robot.motor2.tau": t2}))
        stepper.advance(H)
        q, _ = stepper.state()
        values = dict(zip(plant.names, q))
        motor.append([plant.description.output(pre + o).offset + sum(
            w * values[c] for c, w in plant.description.output(pre + o).terms.items()) for o in ("L1Ang", "L2Ang")])
    return np.array(motor)


def test_reduced_fmu_equals_the_in_process_reduced_plant_and_rolls_back_exactly(passive):
    f = Instance(passive)
    first = f.run(steps=30)
    assert np.abs(first[:, :2] - _in_process("kinarm-exo-4link+arm", 30)).max() <= 1e-12
    state = f.fmu.getFMUstate()
    ahead = f.run(steps=20, start=30)
    hand = f.get("robot.hand.x", "robot.hand.y", "interaction.force.x")
    f.fmu.setFMUstate(state)
    np.testing.assert_array_equal(f.run(steps=20, start=30), ahead)
    assert f.get("robot.hand.x", "robot.hand.y", "interaction.force.x") == hand
    blob = f.fmu.serializeFMUstate(state)
    f.fmu.setFMUstate(f.fmu.deSerializeFMUstate(blob))
    np.testing.assert_array_equal(f.run(steps=20, start=30), ahead)
    f.fmu.freeFMUstate(state)
    f.fmu.reset()
    f.fmu.setupExperiment(startTime=0.0)
    f.fmu.enterInitializationMode()
    f.fmu.exitInitializationMode()
    np.testing.assert_array_equal(f.run(steps=30), first)
    f.close()


def test_reduced_fmu_rederives_for_another_side(passive):
    f = Instance(passive, parameters={"side": "left", "robot.shoulder.phi_start": 0.0})
    ours = f.run(steps=10)
    f.close()
    assert np.abs(ours[:, :2] - _in_process("kinarm-exo-4link+arm", 10, "left")).max() <= 1e-12
