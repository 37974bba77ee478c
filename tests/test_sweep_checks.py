"""armrobot sweep: every grid value is checked before the first run (a robot parameter outside its
range, e.g. robot.L1 in mm, a value that breaks the robot's construction, a subject out of range,
negative friction: one line naming the variable and the value), and the summary is per condition
(conditions 1 and 2 are not pooled). Oracle for the summary: the means of sweep.csv's own rows."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.verification.synthetic import bundled_dir

TRIALS = [str(bundled_dir() / f"cond{c}_target1_out_rep1.c3d") for c in (1, 2)]


def _spec(tmp_path, grid: dict, **extra) -> str:
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps({"trials": TRIALS, "grid": grid, **extra}))
    return str(path)


@pytest.mark.parametrize("grid, words", [
    ({"robot.L1": [28, 30]}, "grid 'robot.L1': value 28 m is outside the allowed range [0.12, 0.8] m"),
    ({"robot.elbow_crank_angle": [2.96, 2.0]}, "grid point (robot.elbow_crank_angle=2.0): kinarm-exo: loop E"),
    ({"subject.height": [1.7, 25.0]}, "grid 'subject.height': value 25"),
    ({"friction.motor1.viscous": [0.0, -0.1]}, "grid 'friction.motor1.viscous': value -0.1 is negative"),
    ({"friction.motor2.coulomb": [-0.05]}, "grid 'friction.motor2.coulomb': value -0.05 is negative"),
], ids=["mm", "dead-centre", "subject", "viscous", "coulomb"])
def test_a_bad_grid_value_is_refused_before_the_first_run(tmp_path, capsys, grid, words):
    out = tmp_path / "out"
    assert main(["sweep", _spec(tmp_path, grid), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    errors = captured.err.strip().splitlines()
    assert len(errors) == 1 and words in errors[0], errors
    assert not out.exists() and "run(s)" not in captured.out  # nothing ran, nothing written


def test_the_summary_is_per_condition_and_matches_the_table(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", _spec(tmp_path, {"robot.MOTOR1_I": [0.0072, 0.01]}), "--out", str(out)]) == 0
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith("point ")]
    with open(out / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(lines) == 2 * 2  # two points × conditions 1 and 2
    for line in lines:
        point, condition = re.match(r"point (\d) \(.*\), condition (\d):", line).groups()
        for kind, section in (("angle", "verification"), ("torque", "validation")):
            means = [np.mean([float(r["rmse"]) for r in rows if (r["point"], r["condition"], r["kind"], r["joint"])
                              == (point, condition, kind, joint)]) for joint in ("shoulder", "elbow")]
            assert f"{section} RMSE {means[0]:.4f} / {means[1]:.4f}" in line, line
