"""armrobot sweep: a grid of model variants over trials, on the same engines as verify."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.errors import ArmrobotError
from armrobot.verification import sweep
from armrobot.verification.synthetic import bundled_dir
from armrobot.verification.verification import evaluate

TRIAL = str(bundled_dir() / "cond1_target3_out_rep1.c3d")


def _spec(tmp_path, grid: dict, **extra) -> str:
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps({"trials": [TRIAL], "conditions": [1], "grid": grid, **extra}))
    return str(path)


def _table(path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_friction_points_change_the_validation_not_the_verification(tmp_path, capsys):
    spec = _spec(tmp_path, {"friction.motor1.viscous": [0.0, 0.2], "subject.height": [1.7]})
    assert main(["sweep", spec, "--out", str(tmp_path / "out")]) == 0
    rows = _table(tmp_path / "out" / "sweep.csv")
    assert len(rows) == 2 * 4 and {r["friction.motor1.viscous"] for r in rows} == {"0.0", "0.2"}
    by = {(r["point"], r["kind"], r["joint"]): float(r["rmse"]) for r in rows}
    # the forward step (the reduced plant's RK4 by default) sees the friction between the samples
    # too, where the mixed-dynamics torques are interpolated: a few 1e-9 deg
    assert by["0", "angle", "shoulder"] == pytest.approx(by["1", "angle", "shoulder"], abs=1e-8)
    assert abs(by["0", "torque", "shoulder"] - by["1", "torque", "shoulder"]) > 1e-3
    # the nominal point is the plain verify run of the same trial
    plain = {(r["kind"], r["joint"]): r["rmse"] for r in evaluate(TRIAL, conditions=(1,)).rows}
    assert all(by["0", k, j] == pytest.approx(plain[k, j], rel=1e-6) for k, j in plain)
    assert "point 1 (friction.motor1.viscous=0.2, subject.height=1.7)" in capsys.readouterr().out


def _torque_change(name: str, value: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A condition-1 point against the nominal model on TRIAL: the changes of the shoulder and elbow
    torques, the time, and the recorded shoulder angle under a 25-sample moving average (rad), which
    takes out the encoder's steps."""
    nominal = evaluate(TRIAL, conditions=(1,))
    point = sweep.evaluate_point((TRIAL, "kinarm-exo", (1,), "own", ((name, value),)))
    d_shoulder, d_elbow = (point.series["torque"][j][1] - nominal.series["torque"][j][1] for j in ("shoulder", "elbow"))
    recorded = np.convolve(np.radians(nominal.series["angle"]["shoulder"][0]), np.ones(25) / 25, "same")
    return d_shoulder, d_elbow, nominal.series["time"], recorded


def _slope(change: np.ndarray, regressor: np.ndarray) -> float:
    """Least-squares slope of `change` on `regressor`, the 50 samples at each end left out."""
    change, regressor = change[50:-50], regressor[50:-50]
    return float(change @ regressor / (regressor @ regressor))


def test_a_friction_point_adds_its_torque_to_the_motor(tmp_path):
    # independent of the table: the mixed-dynamics motor 1 torque grows by viscous · L1 rate
    d_shoulder, d_elbow, t, recorded = _torque_change("friction.motor1.viscous", 0.2)
    rate = np.gradient(recorded, t)
    assert _slope(d_shoulder, rate) == pytest.approx(0.2, rel=0.02)  # TSHO = T1 - T2 grows by viscous · rate
    np.testing.assert_allclose(d_elbow, 0.0, atol=1e-9)


def test_a_rotor_inertia_point_adds_its_inertia_times_the_shoulder_acceleration(tmp_path):
    """robot.MOTOR1_I: the rotor turns with the shoulder, so the shoulder torque TSHO = T1 - T2 grows by
    ΔI · L1Ang'' (the acceleration here by differences of the smoothed recorded angle) and TELB not at all."""
    from armrobot.data.files import read_trial

    own = read_trial(TRIAL).metadata["robot_parameters"]["MOTOR1_I"]  # 0.0072 kg·m²
    d_shoulder, d_elbow, t, recorded = _torque_change("robot.MOTOR1_I", 0.01)
    acceleration = np.gradient(np.gradient(recorded, t), t)
    # measured 0.002716 against ΔI = 0.0028: the moving average flattens the acceleration's peaks by 3 %
    assert _slope(d_shoulder, acceleration) == pytest.approx(0.01 - own, rel=0.06)
    np.testing.assert_allclose(d_elbow, 0.0, atol=1e-12)


def test_subject_mass_points_scale_the_arms_share_of_the_torque(tmp_path):
    """subject.mass at a fixed height: every segment's mass and inertia scale with it (de Leva), so the
    motor torques of condition 2 are affine in the mass (the robot's share and the passive moments stay):
    60, 71 and 82 kg give equal steps, measured 4.4e-16 N·m apart, of 0.059 N·m (shoulder) per 22 kg."""
    trial = str(bundled_dir() / "cond2_target1_out_rep1.c3d")
    torques = {}
    for mass in (60.0, 71.0, 82.0):
        result = sweep.evaluate_point((trial, "kinarm-exo", (2,), "own", (("subject.mass", mass),)))
        torques[mass] = {j: result.series["torque"][j][1] for j in ("shoulder", "elbow")}
    for joint, moved in (("shoulder", 0.05), ("elbow", 0.03)):
        light, middle, heavy = (torques[m][joint] for m in (60.0, 71.0, 82.0))
        assert np.abs((middle - light) - (heavy - middle)).max() <= 1e-12, joint
        assert np.abs(heavy - light).max() > moved, joint  # measured 0.059 and 0.037 N·m
        assert np.sqrt(np.mean(heavy**2)) > np.sqrt(np.mean(light**2)), joint  # a heavier arm takes more torque


def test_the_sweep_on_dask_writes_the_serial_table(tmp_path):
    spec = _spec(tmp_path, {"subject.mass": [60.0, 82.0]}, conditions=[2],
                 trials=[str(bundled_dir() / "cond2_target1_out_rep1.c3d")])
    assert main(["sweep", spec, "--out", str(tmp_path / "serial")]) == 0
    assert main(["sweep", spec, "--dask", "local", "--out", str(tmp_path / "dask")]) == 0
    serial = (tmp_path / "serial" / "sweep.csv").read_text()
    assert (tmp_path / "dask" / "sweep.csv").read_text() == serial and serial.count("\n") == 1 + 2 * 4


def test_bad_sweep_files_and_points_are_named(tmp_path, capsys):
    with pytest.raises(ArmrobotError, match="grid 'robot': expected robot.<parameter>"):
        sweep.read_spec(_spec(tmp_path, {"robot": [1.0]}))
    with pytest.raises(ArmrobotError, match=r"unknown field\(s\) \['gird'\]"):
        sweep.read_spec(_spec(tmp_path, {}, gird={}))
    with pytest.raises(ArmrobotError, match="value 'tall' is not a finite number"):
        sweep.read_spec(_spec(tmp_path, {"subject.height": ["tall"]}))
    spec = _spec(tmp_path, {"robot.L1": [0.29, 5.0]})  # refused before the first run (test_sweep_checks.py)
    assert main(["sweep", spec, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"{spec}: grid 'robot.L1': value 5 m is outside the allowed range" in err
    assert not (tmp_path / "out").exists()


def test_a_sweep_whose_every_run_fails_writes_nothing_and_keeps_an_earlier_table(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,Right_L1Ang,Right_L2Ang\n0.0,nan,1.5\n0.001,0.0,1.5\n")
    spec = tmp_path / "sweep.json"
    spec.write_text(json.dumps({"trials": [str(bad)], "conditions": [1], "grid": {"subject.height": [1.7]}}))
    out = tmp_path / "out"
    out.mkdir()
    (out / "sweep.csv").write_text("an earlier sweep")
    assert main(["sweep", str(spec), "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "bad.csv" in err[0] and err[-1].startswith("armrobot: error: no run succeeded: all 1 run(s) failed")
    assert (out / "sweep.csv").read_text() == "an earlier sweep"
