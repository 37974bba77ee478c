"""A trial file's own robot parameters are refused for a dead centre (the 4-link's crank L3 in line
with the upper arm L1) only when the recorded motion comes within a margin of it, naming both; a
dead centre inside the elbow's assumed range but away from the recording is warned about and the
trial evaluated. Without a recording (--params) the assumed range still decides."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.data import c3dfile
from armrobot.data.conventions import joint_angles
from armrobot.data.trial import channel
from armrobot.models.robots.kinarm_exo_4link import DEAD_CENTRE_MOTION_MARGIN_DEG
from armrobot.verification.synthetic import bundled_dir

BUNDLED = bundled_dir() / "cond1_target1_out_rep1.c3d"


def _recorded_elbow_deg() -> tuple[float, float]:
    trial = c3dfile.read(BUNDLED)
    _, elbow = joint_angles(trial.side_channel("L1Ang"), trial.side_channel("L2Ang"), trial.side)
    return float(np.degrees(elbow.min())), float(np.degrees(elbow.max()))


def _with_dead_centre_at(tmp_path, elbow_deg: float):
    """The bundled trial with its own L2_L5_ANGLE moved so that its dead centre is at elbow = `elbow_deg`."""
    trial = c3dfile.read(BUNDLED)
    trial.metadata["robot_parameters"]["L2_L5_ANGLE"] = math.radians(elbow_deg)
    path = tmp_path / f"dead_centre_{elbow_deg:g}.c3d"
    c3dfile.write(path, trial)
    return path


def _lines(capsys, kind: str) -> list[str]:
    return [x for x in capsys.readouterr().err.splitlines() if x.startswith(f"armrobot: {kind}: ")]


def test_a_dead_centre_far_from_the_recorded_motion_is_a_warning_and_the_trial_is_evaluated(tmp_path, capsys):
    low, high = _recorded_elbow_deg()
    dead = high + DEAD_CENTRE_MOTION_MARGIN_DEG + 30.0  # inside the elbow's assumed range [-5, 165] deg
    assert dead < 165
    path = _with_dead_centre_at(tmp_path, dead)
    out = tmp_path / "out"
    assert main(["verify", str(path), "--out", str(out)]) == 0
    warned = _lines(capsys, "warning")
    assert len(warned) == 1 and warned[0].startswith(f"armrobot: warning: {path}: ") and f"{dead:.1f} deg" in warned[0]
    assert f"[{low:.1f}, {high:.1f}] deg" in warned[0], warned
    summary = json.loads((out / "summary.json").read_text())
    assert summary["verification"]["1"]["elbow"]["rmse"]["mean"] < 0.01  # deg: the linkage works there


@pytest.mark.parametrize("where", ["inside", "within-margin"])
def test_a_dead_centre_at_the_recorded_motion_is_refused_naming_both(tmp_path, capsys, where):
    low, high = _recorded_elbow_deg()
    dead = (low + high) / 2 if where == "inside" else high + DEAD_CENTRE_MOTION_MARGIN_DEG / 2
    path = _with_dead_centre_at(tmp_path, dead)
    assert main(["verify", str(path), "--out", str(tmp_path / "out")]) == 2
    errors = _lines(capsys, "error")
    assert errors[0].startswith(f"armrobot: error: {path}: ") and f"elbow = {dead:.1f} deg" in errors[0], errors
    assert f"recorded elbow motion [{low:.1f}, {high:.1f}] deg" in errors[0]


def test_a_parameter_set_without_a_recording_is_still_checked_against_the_assumed_range(tmp_path, capsys):
    params = tmp_path / "params.json"
    params.write_text(json.dumps({"L2_L5_ANGLE": math.radians(140.0)}))
    assert main(["dof", "kinarm-exo-4link", "--params", str(params)]) == 2
    assert "inside the elbow's range [-5, 165] deg" in _lines(capsys, "error")[0]


def test_a_sweep_says_a_trials_warning_once_over_its_points(tmp_path, capsys):
    low, high = _recorded_elbow_deg()
    path = _with_dead_centre_at(tmp_path, high + DEAD_CENTRE_MOTION_MARGIN_DEG + 30.0)
    spec = tmp_path / "sweep.json"
    spec.write_text(json.dumps({"trials": [str(path)], "grid": {"robot.MOTOR1_I": [0.007, 0.008]}}))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 0
    warned = _lines(capsys, "warning")
    assert len(warned) == 1 and warned[0].startswith(f"armrobot: warning: {path}: ") and "the crank L3" in warned[0]


def test_each_recording_is_judged_by_its_own_motion_in_one_process(tmp_path):
    """verify builds a file's own robot once per process where the recording cannot matter; with a
    dead centre in the elbow's range it does: the same parameters are refused for a recording that
    reaches the dead centre and warned about for one that keeps away, one after the other in a process."""
    from armrobot.verification.verification import evaluate

    low, high = _recorded_elbow_deg()
    dead = high + DEAD_CENTRE_MOTION_MARGIN_DEG + 30.0
    far = _with_dead_centre_at(tmp_path, dead)
    near = tmp_path / "near.c3d"
    trial = c3dfile.read(far)
    name = channel(trial.side, "L2Ang")
    for sign in (1.0, -1.0):  # the same parameters; the elbow's motion moved onto the dead centre
        moved = trial.channels[name] + sign * np.radians(dead - high)
        _, elbow = joint_angles(trial.side_channel("L1Ang"), moved, trial.side)
        if np.degrees(elbow.max()) == pytest.approx(dead):
            break
    assert np.degrees(elbow.max()) == pytest.approx(dead)  # the premise: the moved recording reaches it
    trial.channels[name] = moved
    c3dfile.write(near, trial)
    for path, refused in ((far, False), (near, True), (far, False)):
        result = evaluate(path, robot="own")
        assert (result.error is not None and "dead centre" in result.error) == refused, result.error
        if not refused:
            assert len(result.warnings) == 1 and f"{dead:.1f} deg" in result.warnings[0], result.warnings
