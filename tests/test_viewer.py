"""The replay report without a browser: its geometry against Exudyn's, the loops closed, the
page's data decoding to the posed points, the plotted residuals, the file it writes and the
columns it reads (the browser tests are in test_viewer_browser.py)."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.data import csvfile
from armrobot.data.files import read_trial
from armrobot.models import model
from armrobot.models.drawing import _plane
from armrobot.plant.assembly import Assembler, loop_constraints
from armrobot.plant.dynamics import mixed_dynamics
from armrobot.plant.replay import coupled_outputs, interaction_force
from armrobot.plant import channels
from armrobot.plant.system import Plant
from armrobot.verification.synthetic import bundled_dir
from armrobot.viewer.page import comparison, page_data, Run
from armrobot.viewer.runs import _run_columns, in_display_axes
from armrobot.plant import reduced
from armrobot.plant.reduced import NotReducible
from armrobot.viewer.scene import TO_DISPLAY, Scene, full_coordinates

TRIAL = bundled_dir() / "cond2_target1_out_rep1.c3d"


@pytest.fixture(scope="module")
def coupled():
    return Plant(model("kinarm-exo+arm"))


def _trial_angles(stride: int = 100):
    trial = read_trial(TRIAL)
    return trial, trial.side_channel("L1Ang")[::stride], trial.side_channel("L2Ang")[::stride]


def test_the_display_axes_turn_ground_y_up_into_z_up_as_the_top_view_lies():
    assert np.linalg.det(TO_DISPLAY) == pytest.approx(1.0)  # a rotation: nothing mirrored
    p = np.array([0.3, 1.2, -0.4])  # ground: x right, y up, z backward
    shown = TO_DISPLAY @ p
    assert tuple(shown[:2]) == _plane(p)  # the top view's (x, forward)
    assert shown[2] == p[1]  # and up


def test_the_scene_puts_every_loop_point_where_exudyn_puts_it(coupled):
    """models.kinematics (the scene) against Exudyn's kinematic tree (the plant's markers)."""
    desc = coupled.description
    drawn = Scene.of(desc)
    _, l1, l2 = _trial_angles()
    coordinates = full_coordinates(coupled, l1, l2)
    start = sum(len(p.points) for p in drawn.polylines)
    loops = [(k, m) for k, m in enumerate(drawn.markers) if m.kind in ("loop", "weld")]
    assert len(loops) == len(desc.constraints) >= 6
    for q in coordinates:
        points = drawn.pose(desc, dict(zip(coupled.names, q)))
        coupled.set_state(q)
        for k, marker in loops:
            _, exudyn = coupled.frame_pose(coupled.constraint_markers[marker.name][0])
            assert points[start + k] == pytest.approx(TO_DISPLAY @ exudyn, abs=1e-9)


@pytest.mark.parametrize("name", ["kinarm-exo", "kinarm-exo+arm"])
@pytest.mark.parametrize("way", ["reduced map", "assembly"])
def test_full_coordinates_close_every_loop_and_equal_the_assembly(name, way, monkeypatch):
    plant = Plant(model(name))  # a new plant: nothing derived for it yet
    trial, l1, l2 = _trial_angles(stride=125)
    if way == "assembly":  # as for a description without an exact reduced plant
        def not_reducible(desc):
            raise NotReducible("test")

        monkeypatch.setattr(reduced, "derive", not_reducible)  # what the scene asks for its exact map
    q = full_coordinates(plant, l1, l2)
    loops = loop_constraints(plant)
    assert max(np.abs(loops.residual(row)).max() for row in q) < 1e-9
    desc = plant.description
    pre = channels.robot_prefix(desc)
    values = channels.coordinates_from_angles(desc, {pre + "L1Ang": l1, pre + "L2Ang": l2})
    assembler = Assembler(plant, list(values))
    for k, row in enumerate(q):
        assembled, _ = assembler.positions(np.array([values[n][k] for n in values]))
        assert row == pytest.approx(assembled, abs=1e-8)


def test_the_pages_points_decode_to_the_posed_points_within_their_quantisation(coupled):
    desc = coupled.description
    trial = read_trial(TRIAL)
    angles = (trial.side_channel("L1Ang"), trial.side_channel("L2Ang"))
    data = page_data([Run("t", desc, trial.time, angles)], "title")
    frames = data["runs"][0]["frames"]
    assert frames["count"] == 51 and frames["step"] == pytest.approx(0.02)  # 1 s at 50 frames per second
    decoded = np.frombuffer(base64.b64decode(frames["points"]), dtype="<i2").reshape(frames["count"], -1, 3)
    at = np.linspace(0.0, 1.0, 51)
    expected = Scene.of(desc).frames(coupled, full_coordinates(coupled, *(np.interp(at, trial.time, a) for a in angles)))
    assert np.abs(decoded * frames["scale"] - expected).max() <= frames["scale"] / 2 + 1e-12
    assert frames["scale"] < 1e-4  # m per unit: finer than 0.1 mm


def test_a_residual_is_simulated_minus_recorded_at_the_recorded_samples():
    t = np.array([0.0, 1.0, 2.0])
    values, residual = comparison("angles", "deg", t, {"elbow": np.array([1.0, 2.0, 4.0])},
                                  {"elbow": np.array([0.0, 10.0])}, simulated_time=np.array([0.0, 2.0]))
    assert [line.kind for line in values.lines] == ["recorded", "simulated"]
    assert residual.lines[0].values.tolist() == [-1.0, 3.0, 6.0]  # the simulation at 0, 5, 10 minus 1, 2, 4


def test_the_interaction_force_from_the_welds_multipliers_equals_the_virtual_work_wrench(coupled):
    """plant.replay.interaction_force (the multipliers read directly) against coupled_outputs
    (the weld's generalised force through the hand's velocity Jacobian, by finite differences)."""
    trial = read_trial(TRIAL)
    time, keep = trial.time[:60], slice(0, 60)
    desc = coupled.description
    values = channels.coordinates_from_angles(desc, {f"robot.{k}": trial.side_channel(k)[keep] for k in ("L1Ang", "L2Ang")})
    result = mixed_dynamics(coupled, time, values)
    direct = interaction_force(coupled, result)
    wrench = coupled_outputs(coupled, result)
    for axis in "xyz":
        assert direct[axis] == pytest.approx(wrench[f"interaction.force.{axis}"], abs=1e-5, rel=1e-6)
    assert np.abs(direct["y"]).mean() > 5.0  # the relaxed arm rests on the hand rest: ~ its weight, N
    assert interaction_force(Plant(model("kinarm-exo")), result) == {}


def test_the_force_is_shown_in_the_3d_views_axes():
    shown = in_display_axes({"x": np.array([1.0]), "y": np.array([2.0]), "z": np.array([3.0])})
    assert {k: float(v[0]) for k, v in shown.items()} == {"x right": 1.0, "y forward": -3.0, "z up": 2.0}


def test_view_writes_one_self_contained_html_file_and_keeps_an_existing_one(tmp_path, capsys):
    out = tmp_path / "v.html"
    assert main(["view", "kinarm-exo-4link", "--trial", str(bundled_dir() / "cond1_target3_in_rep1.c3d"),
                 "--out", str(out)]) == 0
    text = out.read_text()
    assert not re.search(r"<(script|link|img|iframe)[^>]+(src|href)=", text)  # everything inline
    assert "plotly.js v" in text[:100_000]  # the library, inlined from the plotly package
    data = json.loads(re.search(r'<script type="application/json" id="armrobot-data">(.*?)</script>', text,
                                re.S).group(1).replace("<\\/", "</"))
    (run,) = data["runs"]
    assert data["models"][run["model"]]["name"] == "kinarm-exo-4link"
    assert [p["title"] for p in run["panels"]] == [
        "robot joint angles", "robot joint angles: residual, simulated − recorded", "robot joint torques (TSHO, TELB)",
        "robot joint torques (TSHO, TELB): residual, simulated − recorded"]
    assert main(["view", "kinarm-exo-4link", "--out", str(out)]) == 2  # kept: no --force
    assert "exists" in capsys.readouterr().err
    assert main(["view", "kinarm-exo-4link", "--out", str(tmp_path / "v.png")]) == 2
    assert "HTML file" in capsys.readouterr().err
    assert main(["view", "kinarm-exo-4link", "--out", str(out), "--force"]) == 0  # the model alone
    assert not (tmp_path / "v.png").exists()


def test_a_left_trial_on_a_right_model_is_refused_by_name(tmp_path, capsys):
    left = tmp_path / "left.csv"
    trial = read_trial(TRIAL)
    csvfile.write(left, {"time": trial.time, "Left_L1Ang": np.pi - trial.side_channel("L1Ang"),
                         "Left_L2Ang": np.pi - trial.side_channel("L2Ang")})
    assert main(["view", "kinarm-exo", "--trial", str(left), "--out", str(tmp_path / "v.html")]) == 2
    assert "--side left" in capsys.readouterr().err
    assert main(["view", "kinarm-exo", "--side", "left", "--trial", str(left), "--out", str(tmp_path / "v.html")]) == 0


def test_a_forward_runs_csv_is_shown_beside_its_trial(tmp_path):
    torques, run = tmp_path / "tau.csv", tmp_path / "run.csv"
    trial = str(bundled_dir() / "cond1_target3_in_rep1.c3d")
    assert main(["inverse", "--model", "kinarm-exo", "--trial", trial, "--out", str(torques)]) == 0
    assert main(["forward", "--model", "kinarm-exo", "--torques", str(torques), "--trial", trial, "--out", str(run)]) == 0
    out = tmp_path / "v.html"
    assert main(["view", "kinarm-exo", "--run", str(run), "--trial", trial, "--out", str(out)]) == 0
    data = json.loads(re.search(r'id="armrobot-data">(.*?)</script>', out.read_text(), re.S).group(1))
    (shown,) = data["runs"]
    assert [p["name"] for p in shown["paths"]] == ["hand path, simulated", "hand path, recorded"]
    assert shown["panels"][1]["title"].startswith("robot joint angles: residual")


def test_the_columns_of_a_cosim_csv_are_found_by_armrobots_names(tmp_path):
    path = tmp_path / "run.csv"
    t = np.linspace(0.0, 1.0, 11)
    columns = {"time": t, "plant.robot.motor1.phi": t, "plant.robot.motor2.phi": 2 * t, "plant.robot.motor1.tau": 0 * t,
               "plant.robot.motor2.tau": 0 * t, "pd.robot.motor1.tau": 3 * t, "pd.robot.motor2.tau": 4 * t,
               "plant.interaction.force.x": t, "plant.interaction.force.y": t, "plant.interaction.force.z": t,
               "plant.arm.elv_angle.phi": t, "plant.arm.elv_angle.w": t}
    csvfile.write(path, columns)
    angles, torques, force, arm = _run_columns(csvfile.read(path), "right", plant="plant")
    assert angles["L2Ang"].tolist() == (2 * t).tolist()
    assert torques["motor1"].tolist() == (3 * t).tolist()  # the controller's outputs, not the plant's inputs
    assert set(force[1]) == {"x", "y", "z"} and set(arm[1]) == {"elv_angle"}


def test_no_report_skips_the_cosim_report(tmp_path):
    from armrobot.controllers.pd import PD
    from armrobot.controllers.table import minimum_jerk_reference
    from armrobot.cosim.ssp import write_ssp
    from armrobot.cosim.wiring import system_of
    from armrobot.fmu.builder import build_fmu
    from armrobot.fmu.controllers import build_controller_fmu

    reference = minimum_jerk_reference((0.0, np.pi / 2), (0.3, 1.2), duration=0.1)
    fmus = [build_fmu("kinarm-exo-4link", tmp_path / "plant.fmu"), build_controller_fmu(PD(reference), tmp_path / "pd.fmu")]
    ssp = write_ssp(system_of(fmus, name="reach"), tmp_path / "reach.ssp")
    assert main(["cosim", str(ssp), "--stop-time", "0.05", "--step", "0.001", "--out", str(tmp_path / "a.csv"),
                 "--no-report"]) == 0
    assert (tmp_path / "a.csv").is_file() and not (tmp_path / "a.html").exists()
    assert main(["cosim", str(ssp), "--stop-time", "0.05", "--step", "0.001", "--out", str(tmp_path / "b.csv")]) == 0
    assert (tmp_path / "b.html").stat().st_size > 4_000_000  # plotly.js inside


def test_no_report_skips_the_verify_and_replay_reports(tmp_path):
    from armrobot.fmu.builder import build_fmu

    trial = str(bundled_dir() / "cond1_target3_in_rep1.c3d")
    assert main(["verify", trial, "--out", str(tmp_path / "verify"), "--no-report"]) == 0
    assert (tmp_path / "verify" / "trials.csv").is_file() and not (tmp_path / "verify" / "report.html").exists()
    plant = build_fmu("kinarm-exo-4link", tmp_path / "plant.fmu")
    assert main(["replay", trial, "--plant", str(plant), "--controller", "pd", "--out", str(tmp_path / "replay"),
                 "--no-report"]) == 0
    assert (tmp_path / "replay" / "trials.csv").is_file() and not (tmp_path / "replay" / "report.html").exists()


def test_all_frames_at_once_equal_the_pose_of_each_frame(coupled):
    """Scene.frames (the tree kinematics on arrays of samples) against Scene.pose frame by frame."""
    desc = coupled.description
    _, l1, l2 = _trial_angles(stride=50)
    q = full_coordinates(coupled, l1, l2)
    drawn = Scene.of(desc)
    at_once = drawn.frames(coupled, q)
    one_by_one = np.array([drawn.pose(desc, dict(zip(coupled.names, row))) for row in q])
    assert at_once.shape == one_by_one.shape == (len(q), sum(drawn.sizes), 3)
    assert np.abs(at_once - one_by_one).max() < 1e-13


@pytest.mark.parametrize("robot", ["own", "kinarm-exo"])
def test_a_verify_trials_run_posed_where_it_ran_equals_the_run_posed_on_a_new_plant(robot):
    """TrialResult.view (posed in the trial's process, on the plant it was simulated on) is the
    page data the report would make on a new plant of the same description, every condition."""
    from armrobot.verification.verification import evaluate
    from armrobot.viewer.runs import verification_run

    for condition in (1, 2, 3, 4):
        result = evaluate(bundled_dir() / f"cond{condition}_target3_in_rep2.c3d", robot=robot, view=True)
        assert result.error is None and result.view is not None and result.view.model == result.series["model"]
        assert page_data([result.view], "t") == page_data([verification_run(result)], "t")
    assert evaluate(bundled_dir() / "cond1_target3_in_rep2.c3d", robot=robot).view is None  # asked for only
