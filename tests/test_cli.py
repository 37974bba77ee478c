"""The command line: reports, files, and one-line errors with exit status 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.data import csvfile
from armrobot.data.reach import kinarm_reach
from armrobot.models import model


def _reach_csv(path, side="right", drop=(), nan_at=None):
    reach = kinarm_reach(side=side)
    cols = {k: v for k, v in reach.items() if not any(k.endswith(d) for d in drop)}
    if nan_at is not None:
        cols[f"{'Right' if side == 'right' else 'Left'}_L2Ang"] = cols[f"{'Right' if side == 'right' else 'Left'}_L2Ang"].copy()
        cols[f"{'Right' if side == 'right' else 'Left'}_L2Ang"][nan_at] = np.nan
    csvfile.write(path, cols)
    return reach


def _one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("armrobot: error: ") and "\n" not in err
    return err


def test_dof_report(capsys):
    assert main(["dof", "kinarm-exo"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "Grübler DOF: 2" in out and "numerical DOF: 2" in out and "redundant constraints: 0" in out
    assert "rule violations: 0" in out and "joints: 13 (cylindrical 5, free 1, revolute 7)" in out


def test_dof_exit_status_when_counts_disagree(tmp_path, capsys):
    d = model("kinarm-exo-4link").to_dict()
    d["intended_dof"] = 3
    path = tmp_path / "wrong.json"
    path.write_text(json.dumps(d))
    assert main(["dof", str(path)]) == 1
    assert "audit: INCONSISTENT" in capsys.readouterr().out


@pytest.mark.parametrize("side", ["right", "left"])
def test_inverse_then_forward_through_files(tmp_path, capsys, side):
    trial = tmp_path / "reach.csv"
    reach = _reach_csv(trial, side, drop=("Vel", "Acc"))
    torques, angles = tmp_path / "torques.csv", tmp_path / "angles.csv"
    assert main(["inverse", "--model", "kinarm-exo-4link", "--side", side, "--trial", str(trial),
                 "--out", str(torques)]) == 0
    t = csvfile.read(torques)
    assert list(t.channels) == ["motor1_torque", "motor2_torque", "shoulder_torque", "elbow_torque"]
    np.testing.assert_allclose(t.get("shoulder_torque"), t.get("motor1_torque") - t.get("motor2_torque")
                               if side == "right" else -(t.get("motor1_torque") - t.get("motor2_torque")), atol=1e-12)
    assert main(["forward", "--model", "kinarm-exo-4link", "--side", side, "--torques", str(torques),
                 "--trial", str(trial), "--out", str(angles)]) == 0
    a = csvfile.read(angles)
    pre = "Right" if side == "right" else "Left"
    assert list(a.channels) == [f"{pre}_L1Ang", f"{pre}_L2Ang", "shoulder_angle", "elbow_angle"]
    for k in ("L1Ang", "L2Ang"):
        err = np.degrees(np.sqrt(np.mean((a.get(f"{pre}_{k}") - reach[f"{pre}_{k}"]) ** 2)))
        assert err <= 2.5e-4  # measured 2.4e-5 deg (L1Ang), 6.3e-6 deg (L2Ang), both sides: the spline


def test_roundtrip_all_covers_every_robot_model_within_its_tolerance(capsys):
    """`armrobot roundtrip --all` (a `make run` step): one line per bundled model with a robot, each
    RMSE near what is measured, the 4-link's peak torque that of the sympy closed form at the exact
    motion, and the exit status 1 once an RMSE is above --tolerance."""
    import re

    from armrobot.models import library

    from .oracles import kinarm4link_sympy as oracle

    assert main(["roundtrip", "--all"]) == 0
    lines = capsys.readouterr().out.splitlines()
    robots = [n for n in library.names() if n != "arm"]
    assert [line.split(" (")[0] for line in lines] == robots and len(robots) == 4
    for line in lines:
        rmse = [float(x) for x in re.findall(r"L[12]Ang ([0-9.e+-]+) deg", line)]
        # measured 2.3e-5 to 2.4e-5 deg (L1Ang), 6.3e-6 to 7.1e-6 deg (L2Ang): the spline's smoothing
        assert len(rmse) == 2 and max(rmse) <= 2.5e-4 and min(rmse) > 0.0, line
        assert "right, reduced plant" in line
    reach = kinarm_reach()
    motion = [reach[f"Right_L{k}{x}"] for x in ("Ang", "Vel", "Acc") for k in (1, 2)]
    t1, t2 = oracle.motor_torques(model("kinarm-exo-4link").metadata["parameters"], *motion)
    peaks = re.search(r"peak \|T1\| ([0-9.]+) N·m, \|T2\| ([0-9.]+) N·m", lines[robots.index("kinarm-exo-4link")])
    # printed 0.605 and 0.081 N·m against 0.6054 and 0.0814: 3 decimals (the spline costs < 0.5 %)
    assert float(peaks[1]) == pytest.approx(np.abs(t1).max(), rel=1e-2)
    assert float(peaks[2]) == pytest.approx(np.abs(t2).max(), rel=1e-2)
    assert main(["roundtrip", "--model", "kinarm-exo-4link", "--tolerance", "1e-6"]) == 1


def test_forward_from_the_neutral_pose_at_rest(tmp_path):
    torques = tmp_path / "zero.csv"
    csvfile.write(torques, {"time": np.linspace(0, 0.2, 21), "motor1_torque": np.zeros(21),
                            "motor2_torque": np.zeros(21)})
    out = tmp_path / "a.csv"
    assert main(["forward", "--model", "kinarm-exo", "--torques", str(torques), "--out", str(out)]) == 0
    a = csvfile.read(out)
    np.testing.assert_allclose(a.get("elbow_angle"), np.pi / 2, atol=1e-9)  # no torque, no friction, at rest: stays
    # a positive motor-1 torque turns the upper arm counter-clockwise (L1Ang up), motor 2 stays nearly still
    push = tmp_path / "push.csv"
    csvfile.write(push, {"time": np.linspace(0, 0.2, 21), "motor1_torque": np.full(21, 0.5),
                         "motor2_torque": np.zeros(21)})
    out2 = tmp_path / "b.csv"
    assert main(["forward", "--model", "kinarm-exo-4link", "--torques", str(push), "--out", str(out2)]) == 0
    b = csvfile.read(out2)
    assert b.get("Right_L1Ang")[-1] > 0.05 and b.get("shoulder_angle")[-1] == b.get("Right_L1Ang")[-1]


def test_existing_output_is_not_overwritten(tmp_path, capsys):
    trial = tmp_path / "reach.csv"
    _reach_csv(trial)
    out = tmp_path / "out.csv"
    out.write_text("precious\n")
    err = _one_line_error(capsys, ["inverse", "--model", "kinarm-exo-4link", "--trial", str(trial), "--out", str(out)])
    assert "exists; use --force" in err and out.read_text() == "precious\n"


def test_missing_channel(tmp_path, capsys):
    trial = tmp_path / "no_l2.csv"
    _reach_csv(trial, drop=("L2Ang",))
    err = _one_line_error(capsys, ["inverse", "--model", "kinarm-exo", "--trial", str(trial), "--out", str(tmp_path / "o.csv")])
    assert str(trial) in err and "missing channel 'Right_L2Ang'" in err


def test_nan_sample(tmp_path, capsys):
    trial = tmp_path / "nan.csv"
    _reach_csv(trial, nan_at=417)
    err = _one_line_error(capsys, ["inverse", "--model", "kinarm-exo", "--trial", str(trial), "--out", str(tmp_path / "o.csv")])
    assert str(trial) in err and "'Right_L2Ang' sample 417" in err


def test_malformed_description_file(tmp_path, capsys):
    d = model("kinarm-exo").to_dict()
    d["joints"][3]["type"] = "hinge"
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    err = _one_line_error(capsys, ["dof", str(path)])
    assert f"{path}: field joints[3].type" in err


def test_non_assembling_geometry(tmp_path, capsys):
    d = model("kinarm-exo-4link").to_dict()
    d["constraints"][0]["frame_a"]["position"][0] += 0.2
    path = tmp_path / "long_coupler.json"
    path.write_text(json.dumps(d))
    err = _one_line_error(capsys, ["dof", str(path)])
    assert str(path) in err and "constraint parallelogram." in err
    trial = tmp_path / "reach.csv"
    _reach_csv(trial)
    err = _one_line_error(capsys, ["inverse", "--model", str(path), "--trial", str(trial), "--out", str(tmp_path / "o.csv")])
    assert "cannot assemble: constraint parallelogram." in err


def test_unknown_model_and_parameter(tmp_path, capsys):
    assert "unknown model 'kinarm-x'" in _one_line_error(capsys, ["dof", "kinarm-x"])
    params = tmp_path / "p.json"
    params.write_text(json.dumps({"L1_M": 1.0, "WRIST_I": 2.0}))
    assert "unknown parameter(s) ['WRIST_I']" in _one_line_error(capsys, ["dof", "kinarm-exo-4link", "--params", str(params)])


def test_out_of_range_sample_is_named(tmp_path, capsys):
    reach = kinarm_reach(shoulder_deg=(0.0, 170.0), elbow_deg=(90.0, 90.0))  # range: -60° to 150°
    trial = tmp_path / "far.csv"
    csvfile.write(trial, {k: reach[k] for k in ("time", "Right_L1Ang", "Right_L2Ang")})
    err = _one_line_error(capsys, ["inverse", "--model", "kinarm-exo-4link", "--trial", str(trial),
                                   "--out", str(tmp_path / "o.csv")])
    assert "coordinate 'shoulder'" in err and "sample" in err and "outside its range" in err


def test_bad_arguments_give_one_line_errors(tmp_path, capsys):
    trial = tmp_path / "reach.csv"
    _reach_csv(trial)
    for extra in (["--cutoff", "0"], ["--cutoff", "nan"], ["--cutoff", "-5"]):
        err = _one_line_error(capsys, ["inverse", "--model", "kinarm-exo-4link", "--trial", str(trial),
                                       "--out", str(tmp_path / "o.csv"), *extra])
        assert "cut-off" in err
    assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(trial),  # a missing folder is created
                 "--out", str(tmp_path / "new" / "o.csv")]) == 0 and (tmp_path / "new" / "o.csv").is_file()
    capsys.readouterr()
    assert "cannot write: " + str(trial) + " is a file" in _one_line_error(
        capsys, ["inverse", "--model", "kinarm-exo-4link", "--trial", str(trial), "--out", str(trial / "o.csv")])
    assert "is a folder" in _one_line_error(capsys, ["inverse", "--model", "kinarm-exo-4link", "--trial", str(trial),
                                                     "--out", str(tmp_path), "--force"])
    assert "the arm alone" in _one_line_error(capsys, ["roundtrip", "--model", "arm"])


def test_non_monotonic_time(tmp_path, capsys):
    trial = tmp_path / "t.csv"
    trial.write_text("time,Right_L1Ang,Right_L2Ang\n0,0,1.57\n0.002,0,1.57\n0.001,0,1.57\n")
    err = _one_line_error(capsys, ["inverse", "--model", "kinarm-exo", "--trial", str(trial), "--out", str(tmp_path / "o.csv")])
    assert "not strictly increasing at sample 2" in err


def test_study_convention_round_trip(tmp_path):
    from armrobot.data.conventions import kinarm_to_study_angles, kinarm_to_study_torques

    reach = kinarm_reach()
    m1, m2 = kinarm_to_study_angles(reach["Right_L1Ang"], reach["Right_L2Ang"])
    study, kinarm = tmp_path / "study.csv", tmp_path / "kinarm.csv"
    csvfile.write(study, {"time": reach["time"], "Right_L1Ang": m1, "Right_L2Ang": m2})
    csvfile.write(kinarm, {k: reach[k] for k in ("time", "Right_L1Ang", "Right_L2Ang")})
    outs = {}
    for name, path, conv in (("study", study, "study"), ("kinarm", kinarm, "kinarm")):
        outs[name] = tmp_path / f"{name}_tau.csv"
        assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(path), "--out", str(outs[name]),
                     "--convention", conv]) == 0
    s, k = csvfile.read(outs["study"]), csvfile.read(outs["kinarm"])
    tau1, tau2 = kinarm_to_study_torques(k.get("motor1_torque"), k.get("motor2_torque"))
    np.testing.assert_allclose(s.get("motor1_torque"), tau1, atol=1e-9)
    np.testing.assert_allclose(s.get("shoulder_torque"), k.get("shoulder_torque"), atol=1e-9)
    out = tmp_path / "angles.csv"
    assert main(["forward", "--model", "kinarm-exo-4link", "--torques", str(outs["study"]), "--trial", str(study),
                 "--convention", "study", "--out", str(out)]) == 0
    back = csvfile.read(out)
    # measured 7.5e-5 deg (L1Ang) and 3.3e-5 deg (L2Ang) at worst over the reach
    assert np.degrees(np.abs(back.get("Right_L1Ang") - m1).max()) < 7.5e-4
    assert np.degrees(np.abs(back.get("Right_L2Ang") - m2).max()) < 3.5e-4


def test_coupled_model_dof_and_arm_outputs(tmp_path, capsys):
    assert main(["dof", "kinarm-exo+arm", "--side", "left", "--height", "1.70", "--mass", "65"]) == 0
    out = capsys.readouterr().out
    assert "Grübler DOF: 2" in out and "numerical DOF: 2" in out and "redundant constraints: 0" in out
    trial = tmp_path / "reach.csv"
    reach = kinarm_reach()
    csvfile.write(trial, {k: reach[k][::20] for k in ("time", "Right_L1Ang", "Right_L2Ang")})
    o = tmp_path / "o.csv"
    assert main(["inverse", "--model", "kinarm-exo-4link+arm", "--trial", str(trial), "--out", str(o)]) == 0
    columns = csvfile.read(o).channels
    for name in ("motor1_torque", "arm.elbow_flexion", "arm.shoulder_elv.torque", "interaction.force.y",
                 "interaction.hand.torque.z"):
        assert name in columns
    np.testing.assert_allclose(columns["arm.shoulder_elv"], np.pi / 2)
    # the values: the arm's elbow turns with the robot's (on its axis: elbow = L2Ang - L1Ang) and its
    # elevation plane with the upper link (L1Ang), to the spline's smoothing of the 50 Hz samples
    # (measured 4.9e-6 and 1.2e-5 rad); the passive arm joints carry no torque, the locked elevation its
    # lock's reaction; the hand rest carries the arm's weight, the virtual-work balance's 10.87 N
    l1, l2 = reach["Right_L1Ang"][::20], reach["Right_L2Ang"][::20]
    assert np.abs(columns["arm.elbow_flexion"] - (l2 - l1)).max() < 5e-5
    assert np.abs(columns["arm.elv_angle"] - l1).max() < 1e-4
    for joint in ("elv_angle", "shoulder_rot", "elbow_flexion", "pro_sup", "deviation", "flexion"):
        assert np.abs(columns[f"arm.{joint}.torque"]).max() < 1e-9, joint
    assert np.abs(columns["arm.shoulder_elv.torque"]).min() > 0.1
    from armrobot.plant import channels
    from armrobot.plant.assembly import Assembler
    from armrobot.plant.system import Plant

    from .oracles import weld_wrench

    desc = model("kinarm-exo-4link+arm")
    p = Plant(desc)
    values = channels.coordinates_from_angles(desc, {"robot.L1Ang": l1[0], "robot.L2Ang": l2[0]})
    q, _ = Assembler(p, list(values)).positions(np.array(list(values.values())))
    force, _ = weld_wrench.static_weld_wrench(desc, dict(zip(p.names, q)))
    assert columns["interaction.force.y"] == pytest.approx(np.full(l1.size, force[1]), abs=1e-6)  # the motion is horizontal
