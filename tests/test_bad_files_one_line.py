"""Bad files and bad arguments get one clear line (an ArmrobotError; exit 2 on the command line),
never a traceback: a joint tree with a self-parent or a cycle, JSON nested too deep, a number of
5000 digits (description, parameter set and sweep files alike), a PositionController asked for a
variable that does not exist."""

from __future__ import annotations

import json

import numpy as np
import pytest

import armrobot
from armrobot import PositionController, Reference
from armrobot.cli import main
from armrobot.errors import ArmrobotError, DescriptionError


@pytest.fixture(scope="module")
def description() -> dict:
    return armrobot.model("kinarm-exo-4link").to_dict()


def _joint(data: dict, child: str) -> dict:
    return next(j for j in data["joints"] if j["child"] == child)


def _self_parent(data: dict) -> None:
    _joint(data, "L1")["parent"] = "L1"


def _cycle(data: dict) -> None:
    _joint(data, "L1")["parent"] = "L2"  # L1 hangs from L2, which hangs from L1 (elbow): no path to ground


def _two_parents(data: dict) -> None:
    _joint(data, "L3")["child"] = "L2"  # L2 is the child of the elbow and of the crank


@pytest.mark.parametrize("change, words", [(_self_parent, "its own parent"), (_cycle, "cycle"),
                                           (_two_parents, "child of two joints")],
                         ids=["self-parent", "cycle", "two-parents"])
def test_a_joint_tree_that_is_no_tree_is_one_line(tmp_path, capsys, description, change, words):
    data = json.loads(json.dumps(description))
    change(data)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(data))
    with pytest.raises(DescriptionError, match=words):
        armrobot.model(str(path))
    assert main(["dof", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"armrobot: error: {path}: field joints") and words in err[0], err


def _deep(text: str) -> str:
    return text.replace('"intended_dof": 2', '"intended_dof": 2, "_deep": ' + "[" * 100_000 + "]" * 100_000, 1)


def _digits(text: str) -> str:
    return text.replace('"intended_dof": 2', '"intended_dof": ' + "9" * 5000, 1)


@pytest.mark.parametrize("spoil, words", [(_deep, "nested"), (_digits, "digits")], ids=["deep", "digits"])
def test_a_json_file_too_deep_or_with_a_huge_number_is_one_line(tmp_path, capsys, description, spoil, words):
    text = json.dumps(description)
    files = {"description": (tmp_path / "d.json", spoil(text), ["dof"]),
             "parameters": (tmp_path / "p.json", spoil('{"intended_dof": 2, "L1": 0.3}'),
                            ["dof", "kinarm-exo-4link", "--params"]),
             "sweep": (tmp_path / "s.json", spoil('{"intended_dof": 2, "trials": []}'), ["sweep"])}
    for name, (path, content, command) in files.items():
        path.write_text(content)
        assert main([*command, str(path)]) == 2, name
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"armrobot: error: {path}: not valid JSON") and words in err[0], err


def test_a_position_controller_with_an_unknown_variable_is_an_armrobot_error():
    desc = armrobot.model("kinarm-exo-4link")
    t = np.linspace(0.0, 0.1, 101)
    reference = Reference(t, 0 * t, 0 * t)
    with pytest.raises(ArmrobotError, match="'robot.motor3.phi' is not a variable of kinarm-exo-4link; did you mean"):
        armrobot.forward(desc, t, controllers=[PositionController({"robot.motor3": reference}, 10.0, 1.0)])
    with pytest.raises(ArmrobotError, match="outputs: expected one output prefix per channel"):
        PositionController({"robot.motor1": reference}, 10.0, 1.0, outputs={"robot.motorX": "robot.motor1"})
    with pytest.raises(ArmrobotError, match="input 'robot.motor1.phi' was not given"):
        PositionController({"robot.motor1": reference}, 10.0, 1.0).step(0.0, {})
