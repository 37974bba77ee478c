"""A run that diverges says where, in one format on every in-process route (reduced and full
plant, CLI and API): the coordinate, its value and the time; and it is reported under the name of
the file at fault: a description that cannot move (no mass) under the description's name, not the
torque file's."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import armrobot
from armrobot.cli import main
from armrobot.data import csvfile
from armrobot.errors import ArmrobotError, DescriptionError

WHERE = re.compile(r"forward dynamics: coordinate '(\w+)' = (\S+) deg at sample \d+ \(t = (\S+) s\)")


def _torques(path, motor1: float):
    t = np.linspace(0.0, 0.5, 501)
    csvfile.write(path, {"time": t, "motor1_torque": motor1 + 0 * t, "motor2_torque": 0 * t})
    return path


def _error(capsys) -> str:
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("armrobot: error: ")]
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize("torque", [1e3, 1e9])
def test_forward_says_which_coordinate_left_at_what_value_and_when_on_both_plants(tmp_path, capsys, torque):
    torques = _torques(tmp_path / "torques.csv", torque)
    found = {}
    for plant in ("reduced", "full"):
        assert main(["forward", "--model", "kinarm-exo-4link", "--torques", str(torques), "--plant", plant,
                     "--out", str(tmp_path / "o.csv")]) == 2
        line = _error(capsys)
        match = WHERE.search(line)
        assert match and line.startswith(f"armrobot: error: {torques}: "), line
        found[plant] = (match[1], float(match[3]))
    # the coordinate that leaves its range first, the same on both plants
    assert found["reduced"][0] == found["full"][0] in ("shoulder", "elbow")
    assert found["reduced"][1] == pytest.approx(found["full"][1], abs=2e-3)  # the same step, or the next


def _described(tmp_path, change) -> str:
    path = tmp_path / "edited.json"
    assert main(["describe", "kinarm-exo-4link", "--out", str(path)]) == 0
    data = json.loads(path.read_text())
    change(data)
    path.write_text(json.dumps(data))
    return str(path)


def _massless(data: dict) -> None:
    for body in data["bodies"]:
        body["mass"], body["inertia"] = 0.0, [[0.0] * 3 for _ in range(3)]
    for actuator in data["actuators"]:
        actuator["rotor_inertia"] = 0.0


@pytest.mark.parametrize("plant", ["reduced", "full"])
def test_a_massless_description_is_refused_under_its_own_name_not_the_torque_files(tmp_path, capsys, plant):
    model = _described(tmp_path, _massless)
    torques = _torques(tmp_path / "torques.csv", 0.1)
    assert main(["forward", "--model", model, "--torques", str(torques), "--plant", plant,
                 "--out", str(tmp_path / "o.csv")]) == 2
    line = _error(capsys)
    assert line.startswith(f"armrobot: error: {model}") or f"({model})" in line.split(": ")[2], line
    assert str(torques) not in line and "mass" in line


def test_a_massless_description_gives_no_nan_torques(tmp_path, capsys):
    model = _described(tmp_path, _massless)
    t = np.linspace(0.0, 1.0, 1001)
    trial = tmp_path / "reach.csv"
    csvfile.write(trial, {"time": t, "Right_L1Ang": 0.2 * t, "Right_L2Ang": 1.6 + 0.3 * t})
    out = tmp_path / "torques.csv"
    assert main(["inverse", "--model", model, "--trial", str(trial), "--out", str(out)]) == 2
    assert "mass" in _error(capsys) and not out.exists()
    with pytest.raises(DescriptionError, match="mass"):
        armrobot.inverse(armrobot.model(model), t, {"L1Ang": 0.2 * t, "L2Ang": 1.6 + 0.3 * t})


def test_a_coordinate_without_a_range_that_diverges_is_named_with_its_time(tmp_path):
    def no_ranges(data):
        for joint in data["joints"]:
            for c in joint["coordinates"]:
                c.pop("range", None)

    desc = armrobot.model(_described(tmp_path, no_ranges))
    t = np.linspace(0.0, 0.5, 501)
    for plant in ("reduced", "full"):
        with pytest.raises(ArmrobotError) as refused:
            armrobot.forward(desc, t, {"motor1": 1e12 + 0 * t, "motor2": 0 * t}, plant=plant)
        message = str(refused.value)
        assert re.search(r"coordinate '\w+' = \S+( deg| m)? at sample \d+ \(t = \S+ s\)", message), message
