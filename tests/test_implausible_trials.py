"""Trials and models that would give silent nonsense are refused or warned about, naming the file:
a sample rate too low for the smoothing cut-off (5 Hz gave -1.00 N·m where +0.58 is right), time
in ms (torques ~1e-8), lengths in mm (torques ~1e5 times too big). (A massless description's
all-NaN torques: tests/test_divergence_messages.py.)"""

from __future__ import annotations

import json
import shutil
import warnings

import numpy as np
import pytest

import armrobot
from armrobot.cli import main
from armrobot.data import csvfile
from armrobot.data.reach import kinarm_reach
from armrobot.errors import ArmrobotWarning, TrialError
from armrobot.verification.synthetic import bundled_dir


def _reach_at(tmp_path, rate_hz: float, time_scale: float = 1.0):
    """The 1 s minimum-jerk reach sampled at `rate_hz`, its time column multiplied by `time_scale`."""
    reach = kinarm_reach(side="right")
    step = int(round(1000 / rate_hz))
    columns = {"time": reach["time"][::step] * time_scale, "Right_L1Ang": reach["Right_L1Ang"][::step],
               "Right_L2Ang": reach["Right_L2Ang"][::step]}
    path = tmp_path / f"reach_{rate_hz:g}Hz.csv"
    csvfile.write(path, columns)
    return path, columns


def _lines(capsys, kind: str) -> list[str]:
    return [x for x in capsys.readouterr().err.splitlines() if x.startswith(f"armrobot: {kind}: ")]


@pytest.mark.parametrize("rate", [5, 20])
def test_a_trial_sampled_below_twice_the_cut_off_is_refused_naming_the_file(tmp_path, capsys, rate):
    path, columns = _reach_at(tmp_path, rate)
    out = tmp_path / "torques.csv"
    assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(path), "--out", str(out)]) == 2
    errors = _lines(capsys, "error")
    assert len(errors) == 1 and str(path) in errors[0] and f"sample rate {rate:g} Hz" in errors[0], errors
    assert "cut-off 20 Hz" in errors[0] and not out.exists()
    with pytest.raises(TrialError, match=f"sample rate {rate:g} Hz is below twice the smoothing cut-off 20 Hz"):
        armrobot.inverse(armrobot.model("kinarm-exo-4link"), columns["time"],
                         {"L1Ang": columns["Right_L1Ang"], "L2Ang": columns["Right_L2Ang"]})
    # the same samples at a cut-off they can hold are accepted
    assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(path), "--cutoff", str(rate / 5),
                 "--out", str(out)]) == 0


def test_a_trial_whose_time_is_in_ms_is_refused_saying_so(tmp_path, capsys):
    path, _ = _reach_at(tmp_path, 1000, time_scale=1000.0)
    assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(path), "--out", str(tmp_path / "t.csv")]) == 2
    errors = _lines(capsys, "error")
    assert len(errors) == 1 and str(path) in errors[0] and "is its time in ms?" in errors[0], errors


def test_a_trial_sampled_a_little_above_twice_the_cut_off_is_warned_about(tmp_path, capsys):
    path, columns = _reach_at(tmp_path, 50)
    assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(path), "--out", str(tmp_path / "t.csv")]) == 0
    warned = _lines(capsys, "warning")
    assert len(warned) == 1 and str(path) in warned[0] and "sample rate 50 Hz" in warned[0], warned
    with pytest.warns(ArmrobotWarning, match="sample rate 50 Hz is less than 5 times"):
        armrobot.inverse(armrobot.model("kinarm-exo-4link"), columns["time"],
                         {"L1Ang": columns["Right_L1Ang"], "L2Ang": columns["Right_L2Ang"]})
    path, _ = _reach_at(tmp_path, 200)  # the README's example reach: no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error", ArmrobotWarning)
        assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(path), "--out",
                     str(tmp_path / "t200.csv")]) == 0


def test_verify_refuses_an_undersampled_trial_by_name_and_evaluates_the_others(tmp_path, capsys):
    folder = tmp_path / "session"
    folder.mkdir()
    shutil.copy(bundled_dir() / "cond1_target1_out_rep1.c3d", folder)
    path, _ = _reach_at(folder, 5)
    assert main(["verify", str(folder), "--as-condition", "1", "--model", "kinarm-exo-4link",
                 "--out", str(tmp_path / "out")]) == 2
    errors = _lines(capsys, "error")
    assert len(errors) == 1 and errors[0].startswith(f"armrobot: error: {path}: sample rate 5 Hz"), errors
    assert "cond1_target1_out_rep1.c3d" in (tmp_path / "out" / "trials.csv").read_text()


def test_a_description_in_mm_is_warned_about_naming_the_file(tmp_path, capsys):
    path = tmp_path / "in_mm.json"
    assert main(["describe", "kinarm-exo-4link", "--out", str(path)]) == 0
    data = json.loads(path.read_text())
    for body in data["bodies"]:
        body["com"] = [1000 * x for x in body["com"]]
        for frame in body.get("frames", {}).values():
            frame["position"] = [1000 * x for x in frame["position"]]
    for joint in data["joints"]:
        for end in ("parent_frame", "child_frame"):
            joint[end]["position"] = [1000 * x for x in joint[end]["position"]]
    path.write_text(json.dumps(data))
    capsys.readouterr()
    main(["dof", str(path)])
    warned = _lines(capsys, "warning")
    assert len(warned) == 1 and str(path) in warned[0] and "in mm?" in warned[0], warned
    main(["dof", "kinarm-exo+arm"])
    assert _lines(capsys, "warning") == []
