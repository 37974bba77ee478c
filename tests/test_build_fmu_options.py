"""build-fmu neither changes the model nor ignores an option: --passive-moments never adds the
arm, subject options need an arm, the log says which arm the FMU holds and why, and a
description whose FMU could not initialise (an OpenSim import without --model) is refused
when the FMU is built."""

from __future__ import annotations

import json
import zipfile

import pytest

from armrobot.cli import main
from armrobot.errors import ArmrobotError
from armrobot.fmu.builder import build_fmu
from armrobot.models import library, save
from armrobot.models.arms.anthropometry import Subject


def _error(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


def test_passive_moments_do_not_add_the_arm(tmp_path, capsys):
    out = tmp_path / "x.fmu"
    err = _error(capsys, ["build-fmu", "--model", "kinarm-exo", "--passive-moments", "--out", str(out)])
    assert err.endswith("build-fmu: --passive-moments needs an arm: use --model kinarm-exo+arm or --arm passive")
    assert not out.exists()


@pytest.mark.parametrize("option, value", [("--sex", "female"), ("--height", "1.7"), ("--mass", "60"),
                                           ("--upper-arm", "0.3"), ("--forearm", "0.25"), ("--hand", "0.1")])
def test_subject_options_on_the_robot_alone_are_refused_naming_the_option(option, value, tmp_path, capsys):
    out = tmp_path / "x.fmu"
    for arm in ([], ["--arm", "none"]):
        err = _error(capsys, ["build-fmu", "--model", "kinarm-exo-4link", *arm, option, value, "--out", str(out)])
        assert f"build-fmu: {option} is a subject option, and kinarm-exo-4link is the robot alone" in err
        assert "--model kinarm-exo-4link+arm or --arm passive|active" in err
    assert not out.exists()


def test_a_description_file_takes_no_subject(tmp_path, capsys):
    path = tmp_path / "exo.json"
    save(library.model("kinarm-exo-4link"), path)
    err = _error(capsys, ["build-fmu", "--model", str(path), "--sex", "female", "--out", str(tmp_path / "x.fmu")])
    assert f"--sex: {path} is a description file" in err
    with pytest.raises(ArmrobotError, match="description file"):
        build_fmu(str(path), tmp_path / "y.fmu", subject=Subject("female"))


def test_the_api_refuses_a_subject_for_the_robot_alone(tmp_path):
    with pytest.raises(ArmrobotError, match="a subject is for the arm"):
        build_fmu("kinarm-exo-4link", tmp_path / "x.fmu", subject=Subject("female"))
    assert not (tmp_path / "x.fmu").exists()


def _arm_of(fmu) -> str:
    with zipfile.ZipFile(fmu) as z:
        return json.loads(z.read("resources/armrobot_build.json"))["arm"]


@pytest.mark.parametrize("argv, line", [
    (["--model", "kinarm-exo-4link+arm"], "arm: passive (passive joint moments), the model's default"),
    (["--model", "kinarm-exo-4link"], "arm: none (the robot alone), the model's default"),
    (["--model", "kinarm-exo-4link", "--arm", "active"], "arm: active (arm torque inputs), as given"),
    (["--model", "kinarm-exo-4link", "--arm", "passive", "--passive-moments"],
     "arm: passive (passive joint moments), as given")])
def test_the_build_log_says_which_arm_the_fmu_holds(argv, line, tmp_path, capsys):
    out = tmp_path / "x.fmu"
    assert main(["build-fmu", *argv, "--plant", "full", "--out", str(out)]) == 0
    log = capsys.readouterr().out
    assert f"right, {line})" in log
    assert _arm_of(out) == line.split()[1]  # what the FMU holds


def test_a_description_without_the_fmus_outputs_is_refused_at_build_time(tmp_path, capsys):
    """An OpenSim import without --model has no outputs (OpenSim holds none): its FMU used to
    build and then stop at fmi2ExitInitializationMode ('no output named L1Ang')."""
    data = library.model("kinarm-exo-4link+arm").to_dict()
    data.update(outputs=[], branch_checks=[], metadata={"imported_from": "OpenSim"})
    data["actuators"] = [{k: v for k, v in a.items() if k not in ("channel", "conjugate_output")}
                         for a in data["actuators"]]
    path = tmp_path / "imported.json"
    path.write_text(json.dumps(data))
    out = tmp_path / "imported.fmu"
    err = _error(capsys, ["build-fmu", "--model", str(path), "--out", str(out)])
    assert "FMU refused, it could not initialise" in err and "no output named 'L1Ang'" in err
    assert "import it with --model" in err
    assert not out.exists()
