"""Input handling found by a new-user review: each bad input is one clear line (ArmrobotError,
CLI exit 2) naming the file / field / variable, and nothing is written."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import armrobot
from armrobot.errors import ArmrobotError, TrialError
from armrobot.models import library

from .test_cli import _one_line_error as _error  # exit 2 and one line on stderr


@pytest.mark.parametrize("command", ["export-modelica", "export-osim", "draw", "describe"])
def test_a_missing_model_is_a_usage_error_listing_the_bundled_names(capsys, tmp_path, command):
    out = tmp_path / "x"
    err = _error(capsys, [command, "--out", str(out)])
    assert f"{command}: give a MODEL" in err and all(n in err for n in library.names())
    assert not out.exists()


def test_a_missing_model_in_the_api_is_a_description_error():
    with pytest.raises(ArmrobotError, match="no model given.*kinarm-exo"):
        armrobot.model(None)


T = np.linspace(0.0, 1.0, 101)
ANGLES = {"L1Ang": 0.2 * T, "L2Ang": 1.5 + 0.3 * T}


def _nan_at(series: dict, key: str, k: int) -> dict:
    bad = {n: np.array(v, float) for n, v in series.items()}
    bad[key][k] = np.nan
    return bad


@pytest.mark.parametrize("call, message", [
    (lambda d: armrobot.inverse(d, T, _nan_at(ANGLES, "L2Ang", 7)),
     r"inverse: angles: channel 'L2Ang' sample 7 \(t = 0.07 s\) is not a finite number"),
    (lambda d: armrobot.inverse(d, T[::-1], ANGLES), r"inverse: time: .*not strictly increasing at sample 1"),
    (lambda d: armrobot.inverse(d, T, {"L1Ang": ANGLES["L1Ang"]}), r"inverse: angles: missing key 'L2Ang'"),
    (lambda d: armrobot.inverse(d, T, ANGLES, rates={"L1Ang": T[:50], "L2Ang": T}),
     r"inverse: rates: channel 'L1Ang' has 50 samples, time has 101"),
    (lambda d: armrobot.forward(d, T, {"motor1": np.zeros(50), "motor2": np.zeros(101)}),
     r"forward: torques: channel 'motor1' has 50 samples, time has 101"),
    (lambda d: armrobot.forward(d, T, {"motor3": np.zeros(101)}), r"forward: torques: unknown key 'motor3'"),
    (lambda d: armrobot.forward(d, T, None, start=({"L1Ang": 0.0, "L2Ang": np.nan}, {"L1Ang": 0.0, "L2Ang": 0.0})),
     r"forward: start angles: channel 'L2Ang' sample 0 is not a finite number"),
    (lambda d: armrobot.forward(d, np.array([0.0, np.inf]), None), r"forward: time: channel 'time' sample 1"),
])
def test_api_inputs_are_checked_at_the_boundary(call, message):
    with pytest.raises(TrialError, match=message):
        call(armrobot.model("kinarm-exo"))


def test_api_verify_refuses_a_missing_file(tmp_path):
    with pytest.raises(TrialError, match="nope.c3d: no such file or folder"):
        armrobot.verify([tmp_path / "nope.c3d"])


def test_verify_refuses_a_missing_path_and_writes_nothing(capsys, tmp_path):
    out = tmp_path / "out"
    err = _error(capsys, ["verify", str(tmp_path / "nope"), "--out", str(out)])
    assert err.endswith("nope: no such file or folder") and not out.exists()


def test_sweep_refuses_a_missing_trials_path_naming_the_sweep_file(capsys, tmp_path):
    spec = tmp_path / "sw.json"
    spec.write_text(json.dumps({"trials": [str(tmp_path / "nope")]}))
    out = tmp_path / "out"
    err = _error(capsys, ["sweep", str(spec), "--out", str(out)])
    assert f"{spec}: trials: " in err and "nope: no such file or folder" in err and not out.exists()


@pytest.mark.parametrize("spec, message", [
    ({"grid": {"robot.L11": [0.3]}}, r"grid 'robot.L11': 'L11' is not a parameter of kinarm-exo-4link or kinarm-exo"
                                     r".*did you mean robot.L1\b"),
    ({"robot": "kinarm-exo", "grid": {"robot.L1": [0.3]}}, r"grid 'robot.L1': 'L1' is not a parameter of kinarm-exo "),
    ({"model": "kinarm-x", "grid": {}}, r"model 'kinarm-x': expected a bundled robot"),
])
def test_sweep_checks_robot_parameter_names_before_any_trial(capsys, tmp_path, spec, message):
    path = tmp_path / "sw.json"
    path.write_text(json.dumps(spec))
    out = tmp_path / "out"
    err = _error(capsys, ["sweep", str(path), "--out", str(out)])
    assert err.startswith(f"armrobot: error: {path}: ") and re.search(message, err), err
    assert not out.exists()


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """A robot-only plant FMU and a controller FMU (Passive: zero torques), ~1 s to build."""
    from armrobot.controllers.torques import Passive
    from armrobot.fmu.builder import build_fmu
    from armrobot.fmu.controllers import build_controller_fmu

    folder = tmp_path_factory.mktemp("review")
    return {"plant": build_fmu("kinarm-exo-4link", folder / "plant.fmu"),
            "controller": build_controller_fmu(Passive(("robot.motor1.tau", "robot.motor2.tau")),
                                               folder / "ctl.fmu", 2)}


def _trial(condition: int) -> str:
    from armrobot.verification.synthetic import bundled_dir

    return str(sorted(bundled_dir().glob(f"cond{condition}_*.c3d"))[0])


@pytest.mark.parametrize("plant, controller, message", [
    ("plant", "nomod:Stiff", r"--controller nomod:Stiff: cannot import nomod:Stiff: No module named 'nomod'"),
    ("plant", "tests.test_review_inputs:Nope", r"--controller tests.test_review_inputs:Nope: cannot import"),
    ("plant", "stiff", r"--controller 'stiff': expected pd or assist-as-needed"),
    ("controller", "pd", r"--plant .*ctl.fmu: not a plant FMU \(no variable robot.motor1.phi"),
    ("plant", "plant", r"--controller .*plant.fmu: none of its outputs \(robot.motor1.phi, .*in all\)\) is an input"),
])
def test_replay_checks_controller_and_plant_once_before_any_trial(capsys, tmp_path, fmus, plant, controller,
                                                                  message):
    out = tmp_path / "out"
    controller = str(fmus[controller]) if controller in fmus else controller
    err = _error(capsys, ["replay", _trial(1), _trial(2), "--plant", str(fmus[plant]), "--controller", controller,
                          "--out", str(out)])
    assert re.search(message, err), err
    assert not out.exists()


def test_replay_of_an_arm_coupled_trial_through_a_robot_only_plant_warns_once(capsys, tmp_path, fmus):
    from armrobot.cli import main

    assert main(["replay", _trial(2), _trial(3), "--plant", str(fmus["plant"]), "--controller",
                 str(fmus["controller"]), "--out", str(tmp_path / "out")]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if line.startswith("armrobot: warning: ")]
    arm = [line for line in warnings if "robot-only --plant" in line]  # the other: their own robot parameters
    assert len(arm) == 1 and "2 trial(s) of conditions 2-4" in arm[0]


@pytest.mark.parametrize("item, message", [
    ("plant.robot.elbow.phi_start=9", r"robot.elbow.phi_start: 9 is above its maximum 2.7"),
    ("plant.robot.elbow.phi_start=-1", r"robot.elbow.phi_start: -1 is below its minimum 0"),
    ("plant.robot.elbow.phi_start=abc", r"robot.elbow.phi_start: 'abc' is not a number"),
    ("plant.side=middle", r"side: 'middle' is not one of right, left"),
    ("plant.robot.elbo.phi_start=1", r"no variable 'robot.elbo.phi_start' to set in plant.fmu; did you mean robot.elbow"),
    ("plant.robot.friction.enabled=2", r"robot.friction.enabled: 2 is not a Boolean"),
    ("plant.robot.motor1.phi=1", r"robot.motor1.phi is not a parameter \(causality output"),
])
def test_system_set_values_are_checked_against_the_model_description(capsys, tmp_path, fmus, item, message):
    out = tmp_path / "s.ssp"
    err = _error(capsys, ["system", "--fmu", str(fmus["plant"]), "--fmu", str(fmus["controller"]), "--set", item,
                          "--out", str(out)])
    assert err.startswith(f"armrobot: error: --set {item}: component plant: ") and re.search(message, err), err
    assert not out.exists()


def test_write_ssp_checks_parameter_values_too(tmp_path, fmus):
    system = armrobot.system_of([fmus["plant"], fmus["controller"]])
    system.component("plant").parameters["robot.elbow.phi_start"] = 9.0
    with pytest.raises(ArmrobotError, match=r"component plant: robot.elbow.phi_start: 9.0 is above its maximum 2.7"):
        armrobot.write_ssp(system, tmp_path / "s.ssp")
    assert not (tmp_path / "s.ssp").exists()


def test_inverse_and_forward_read_a_mot_trial_as_verify_does(capsys, tmp_path):
    """The same reach as .csv and as .mot (degrees) gives the same torques; forward starts from it."""
    from armrobot.cli import main
    from armrobot.data import csvfile, motfile
    from armrobot.data.files import read_trial
    from armrobot.data.reach import kinarm_reach

    reach = kinarm_reach(side="right")
    columns = {k: reach[k] for k in ("time", "Right_L1Ang", "Right_L2Ang")}
    csvfile.write(tmp_path / "reach.csv", columns)
    motfile.write(tmp_path / "reach.mot", read_trial(tmp_path / "reach.csv", "right"))
    for name in ("reach.csv", "reach.mot"):
        assert main(["inverse", "--model", "kinarm-exo", "--trial", str(tmp_path / name),
                     "--out", str(tmp_path / f"{name}.torques.csv")]) == 0
    a, b = (csvfile.read(tmp_path / f"{n}.torques.csv", "right") for n in ("reach.csv", "reach.mot"))
    for k in ("motor1_torque", "motor2_torque"):
        assert np.allclose(a.get(k), b.get(k), rtol=1e-6, atol=1e-6)
    assert main(["forward", "--model", "kinarm-exo", "--torques", str(tmp_path / "reach.mot.torques.csv"),
                 "--trial", str(tmp_path / "reach.mot"), "--out", str(tmp_path / "motion.csv")]) == 0
    motion = csvfile.read(tmp_path / "motion.csv", "right")
    assert abs(motion.get("Right_L1Ang")[0] - columns["Right_L1Ang"][0]) < 1e-9


def _edited_ssp(source: Path, target: Path, old: str, new: str) -> Path:
    """A copy of SSP `source` with text `old` of its SystemStructure.ssd replaced by `new`."""
    import zipfile

    with zipfile.ZipFile(source) as z:
        text = z.read("SystemStructure.ssd").decode()
        assert old in text
        with zipfile.ZipFile(target, "w") as out:
            for name in z.namelist():
                out.writestr(name, text.replace(old, new, 1) if name == "SystemStructure.ssd" else z.read(name))
    return target


def test_a_broken_ssp_keeps_its_reason_and_connection_errors_name_the_file(capsys, tmp_path, fmus):
    ssp = armrobot.write_ssp(armrobot.system_of([fmus["plant"], fmus["controller"]]), tmp_path / "s.ssp")
    bad = _edited_ssp(ssp, tmp_path / "bad.ssp", "<ssd:Connections>", "<ssd:Connections><ssd:Bogus/>")
    err = _error(capsys, ["cosim", str(bad), "--out", str(tmp_path / "c.csv")])
    assert re.search(r"bad.ssp: not a readable SSP 1.0 file: Failed to validate SystemStructure.ssd: "
                     r"ERROR \(line \d+, column \d+\): Element 'Bogus': This element is not expected", err), err
    wrong = _edited_ssp(ssp, tmp_path / "wrong.ssp", 'startConnector="robot.motor1.tau"',
                        'startConnector="robot.motor9.tau"')
    err = _error(capsys, ["cosim", str(wrong), "--out", str(tmp_path / "c.csv"), "--stop-time", "0.01",
                          "--step", "0.001"])
    assert f"{wrong}: connection ctl.robot.motor9.tau -> plant.robot.motor1.tau: " in err, err
    assert not (tmp_path / "c.csv").exists()


@pytest.mark.parametrize("options, line", [
    ([], "robot: each file's own 4-link parameters, else kinarm-exo (--robot own); plant: reduced where exact, else full"),
    (["--robot", "kinarm-exo", "--plant", "full"],
     "robot: kinarm-exo for every file (--robot kinarm-exo); plant: full closed-chain Exudyn"),
])
def test_verify_says_which_robot_and_plant_it_uses_in_one_line(capsys, tmp_path, options, line):
    from armrobot.cli import main

    main(["verify", _trial(1), "--conditions", "1", "--out", str(tmp_path / "out"), *options])
    out = capsys.readouterr().out.splitlines()
    assert out[0] == line and sum(x.startswith("robot: ") for x in out) == 1


def test_verify_force_into_an_earlier_run_leaves_no_figure_of_it(capsys, tmp_path):
    """An earlier run's figures that this run does not write again are removed (by verify's own
    names only): every figure in the folder belongs to the tables beside it."""
    from armrobot.cli import main

    out = tmp_path / "out"
    out.mkdir()
    for name in ("condition4_torques.png", "condition3_angles.png", "condition_notes.txt", "mine.png"):
        (out / name).write_text("earlier")
    assert main(["verify", _trial(1), "--conditions", "1", "--out", str(out)]) == 2  # refused without --force
    assert main(["verify", _trial(1), "--conditions", "1", "--out", str(out), "--force"]) == 0
    assert "removed 2 figure(s) of the earlier run" in capsys.readouterr().out
    names = {p.name for p in out.iterdir()}
    assert {"condition1_angles.png", "condition_notes.txt", "mine.png", "trials.csv"} <= names
    assert not names & {"condition4_torques.png", "condition3_angles.png"}
