"""--plant reduced|full on forward and verify: the same results (to the two integrators' difference
for the forward step, to rounding for mixed dynamics) and the same printed digits."""

from __future__ import annotations

import numpy as np
import pytest

from armrobot import cli
from armrobot.data import csvfile
from armrobot.verification.synthetic import bundled_dir
from armrobot.verification.verification import evaluate


def test_forward_with_either_plant(tmp_path, capsys):
    t = np.linspace(0.0, 0.5, 51)
    torques = tmp_path / "torques.csv"
    csvfile.write(torques, {"time": t, "motor1_torque": 0.3 * np.sin(2 * np.pi * t),
                            "motor2_torque": 0.1 * np.cos(2 * np.pi * t)}, False)
    out = {}
    for plant in ("reduced", "full"):
        path = tmp_path / f"{plant}.csv"
        assert cli.main(["forward", "--model", "kinarm-exo-4link", "--torques", str(torques), "--plant", plant,
                         "--out", str(path)]) == 0
        out[plant] = csvfile.read(path, "right")
    for k in ("Right_L1Ang", "Right_L2Ang", "elbow_angle"):
        difference = np.abs(out["reduced"].get(k) - out["full"].get(k)).max()
        assert 0.0 < difference <= 1e-6, k  # two integrators (RK4, trapezoidal at 1 ms), one motion
    with pytest.raises(SystemExit) as caught:  # argparse's own refusal
        cli.main(["forward", "--model", "kinarm-exo-4link", "--torques", str(torques), "--plant", "exact",
                  "--out", str(tmp_path / "x.csv")])
    assert caught.value.code == 2 and "invalid choice: 'exact'" in capsys.readouterr().err


@pytest.mark.parametrize("trial", ["cond1_target2_out_rep2.c3d", "cond2_target5_in_rep1.c3d"])
def test_verify_rows_are_unchanged_to_the_printed_digits(trial):
    rows = {}
    for plant in ("reduced", "full"):
        result = evaluate(bundled_dir() / trial, plant=plant)
        assert result.error is None
        rows[plant] = result.rows
    assert len(rows["reduced"]) == len(rows["full"]) == 4
    for ours, theirs in zip(rows["reduced"], rows["full"]):
        assert ours["kind"] == theirs["kind"] and ours["joint"] == theirs["joint"]
        if ours["kind"] == "angle":
            # the forward step: RK4 (reduced) and the trapezoidal rule (full) at 1 ms, RMSE ~4e-4 deg
            # apart by 4.5e-4 to 7.5e-4 of itself (3.8e-7 deg); R = 1 - 3e-9, apart by 1.3e-12
            assert ours["rmse"] == pytest.approx(theirs["rmse"], rel=5e-3, abs=0)
            assert ours["r"] == pytest.approx(theirs["r"], rel=0, abs=1e-11)
        else:
            # mixed dynamics: the same equations, another engine; apart by 5e-13 (RMSE) and 2e-13 (R)
            assert ours["rmse"] == pytest.approx(theirs["rmse"], rel=5e-12, abs=0)
            assert ours["r"] == pytest.approx(theirs["r"], rel=0, abs=2e-12)
    # what the table prints (4 decimals) is the same
    assert [f"{r['rmse']:.4f}" for r in rows["reduced"]] == [f"{r['rmse']:.4f}" for r in rows["full"]]
