"""The new user's messages (item 6 of their report): each is one line, exits 2 and names what it is about."""

from __future__ import annotations

import json

import pytest

from armrobot.cli import main


def _one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("armrobot: error: ") and "\n" not in err
    return err


@pytest.fixture
def torques(tmp_path):
    """A torque CSV as `armrobot inverse` writes it (N·m), 1 kHz."""
    path = tmp_path / "torques.csv"
    path.write_text("time,motor1_torque,motor2_torque\n0.0,0.1,0.2\n0.001,0.1,0.2\n0.002,0.1,0.2\n")
    return path


def _params(tmp_path, values: dict):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(values))
    return str(path)


def test_controller_table_nan_names_file_column_sample_and_time(capsys, tmp_path, torques):
    torques.write_text(torques.read_text().replace("0.001,0.1,", "0.001,nan,"))
    err = _one_line_error(capsys, ["build-controller-fmu", "torque-replay", "--torques", str(torques),
                                   "--fmi", "2", "--out", str(tmp_path / "c.fmu")])
    assert f"{torques}: channel 'motor1_torque' sample 1 (t = 0.001 s) is not a finite number" in err
    assert not (tmp_path / "c.fmu").exists()


def test_outputs_not_in_the_torque_table_names_the_file(capsys, tmp_path, torques):
    err = _one_line_error(capsys, ["build-controller-fmu", "torque-replay", "--torques", str(torques),
                                   "--outputs", "robot.motor3.tau", "--fmi", "2", "--out", str(tmp_path / "c.fmu")])
    assert f"{torques}: no torque column 'robot.motor3.tau'" in err and "robot.motor1.tau, robot.motor2.tau" in err


def test_height_out_of_range_gives_the_range_and_unit(capsys):
    err = _one_line_error(capsys, ["dof", "kinarm-exo+arm", "--height", "3"])
    assert "subject: height 3.0 m is outside its range 0 < height < 3 m (--height)" in err


def test_too_short_an_arm_blames_the_subject_height(capsys):
    err = _one_line_error(capsys, ["dof", "kinarm-exo+arm", "--height", "0.5"])
    assert err.startswith("armrobot: error: subject: its upper arm, 0.0809 m (from --height 0.5 m), is too short")
    assert "upper_arm_length is fitted to it (allowed [0.12, 0.8] m); change --height" in err


def test_misspelt_params_name_suggests_the_closest(capsys, tmp_path):
    path = _params(tmp_path, {"upper_arm_lenght": 0.3})
    err = _one_line_error(capsys, ["dof", "kinarm-exo", "--params", path])
    assert f"{path}: unknown parameter(s) ['upper_arm_lenght'] of kinarm-exo; did you mean upper_arm_length" in err


def test_sweep_spelling_in_params_points_to_the_robot_names(capsys, tmp_path):
    path = _params(tmp_path, {"robot.L1": 0.3})
    err = _one_line_error(capsys, ["dof", "kinarm-exo-4link", "--params", path])
    assert "unknown parameter 'robot.L1' of kinarm-exo-4link: --params takes the robot's own names ('L1'); " \
           "the 'robot.<name>' spelling is for sweep grids" in err
    # a sweep spelling of a name the robot lacks, coupled to the arm: named before the fit renames the set
    err = _one_line_error(capsys, ["dof", "kinarm-exo+arm", "--params", path])
    assert err.startswith(f"armrobot: error: {path}: unknown parameter 'robot.L1' of kinarm-exo: --params takes the "
                          "robot's own names (it has no 'L1'") and "armrobot params kinarm-exo" in err


def test_dof_all_names_the_model_that_refused_the_params(capsys, tmp_path):
    path = _params(tmp_path, {"L1": 0.3})  # a 4-link name: the 12-link, audited first, refuses it
    err = _one_line_error(capsys, ["dof", "--all", "--params", path])
    assert f"{path}: unknown parameter(s) ['L1'] of kinarm-exo " in err and "`armrobot params kinarm-exo`" in err
