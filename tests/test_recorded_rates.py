"""A Kinarm-style recording's rates (L1Vel, L2Vel, rad/s) and accelerations (L1Acc, L2Acc, rad/s²)
are checked as rates and accelerations, not as angles: a fast reach with rates up to 10 rad/s and
accelerations up to 100 rad/s² (beyond a turn, 6.28, in number) is read as it is, through the CLI
and the API, from CSV and c3d. Oracle: the torques with the recorded (closed-form) derivatives agree
with those whose derivatives the smoothing spline takes from the angles alone (2% of the peak)."""

from __future__ import annotations

import numpy as np
import pytest

import armrobot
from armrobot.cli import main
from armrobot.data import c3dfile, csvfile
from armrobot.data.trial import Trial

DURATION, AMPLITUDE = 0.34, 1.55  # s, rad: the elbow's reach: peak rate 9.97 rad/s, acceleration 101 rad/s²


def _fast_reach() -> dict[str, np.ndarray]:
    """A right-side recording at 1 kHz: 0.2 s still, the reach (a 7th-order polynomial: rate, acceleration
    and jerk start and end at zero), 0.2 s still; closed-form rates and accelerations."""
    t = np.arange(0.0, DURATION + 0.4 + 5e-4, 1e-3)
    s = np.clip((t - 0.2) / DURATION, 0.0, 1.0)
    shape = 35 * s**4 - 84 * s**5 + 70 * s**6 - 20 * s**7
    rate = (140 * s**3 - 420 * s**4 + 420 * s**5 - 140 * s**6) / DURATION
    acceleration = (420 * s**2 - 1680 * s**3 + 2100 * s**4 - 840 * s**5) / DURATION**2
    l1 = 0.1 + 0.2 * shape
    l2 = 0.6 + AMPLITUDE * shape  # L2Ang = L1Ang + elbow: the elbow goes from 29 to 107 deg
    return {"time": t, "Right_L1Ang": l1, "Right_L2Ang": l2,
            "Right_L1Vel": 0.2 * rate, "Right_L2Vel": AMPLITUDE * rate,
            "Right_L1Acc": 0.2 * acceleration, "Right_L2Acc": AMPLITUDE * acceleration}


def _series(reach: dict, kind: str) -> dict[str, np.ndarray]:
    return {"L1Ang": reach[f"Right_L1{kind}"], "L2Ang": reach[f"Right_L2{kind}"]}


@pytest.fixture(scope="module")
def reach():
    r = _fast_reach()
    assert 9.9 < np.abs(r["Right_L2Vel"]).max() <= 10.0 and 100.0 < np.abs(r["Right_L2Acc"]).max() < 102.0
    return r


@pytest.fixture(scope="module")
def from_angles(reach):
    """The torques with derivatives from the smoothing spline of the angles (the oracle; these noise-free
    1 kHz samples take a cut-off of 60 Hz, which passes the reach's fast acceleration)."""
    return armrobot.inverse(armrobot.model("kinarm-exo-4link"), reach["time"], _series(reach, "Ang"), cutoff_hz=60.0)


def _close_to_oracle(torques: dict, oracle: dict) -> None:
    for k in ("motor1_torque", "motor2_torque"):
        peak = np.abs(oracle[k]).max()
        assert peak > 0.5  # N·m: a fast reach needs torque
        assert np.abs(torques[k] - oracle[k]).max() < 0.02 * peak, k


def test_the_api_reads_recorded_rates_and_accelerations_as_they_are(reach, from_angles):
    desc = armrobot.model("kinarm-exo-4link")
    torques = armrobot.inverse(desc, reach["time"], _series(reach, "Ang"), _series(reach, "Vel"),
                               _series(reach, "Acc"))
    _close_to_oracle(torques, from_angles)
    doubled = armrobot.inverse(desc, reach["time"], _series(reach, "Ang"), _series(reach, "Vel"),
                               {k: 2 * v for k, v in _series(reach, "Acc").items()})
    assert np.abs(doubled["motor2_torque"] - torques["motor2_torque"]).max() > 0.2  # the recorded values are used


@pytest.mark.parametrize("suffix", [".csv", ".c3d"])
def test_inverse_reads_a_files_recorded_rates_and_accelerations_as_they_are(reach, from_angles, tmp_path, suffix):
    path = tmp_path / f"fast{suffix}"
    if suffix == ".csv":
        csvfile.write(path, reach)
    else:
        c3dfile.write(path, Trial(reach["time"], {k: v for k, v in reach.items() if k != "time"}))
    out = tmp_path / "torques.csv"
    assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(path), "--out", str(out)]) == 0
    table = csvfile.read(out)
    _close_to_oracle({k: table.get(k) for k in ("motor1_torque", "motor2_torque")}, from_angles)


def test_an_angle_in_degrees_is_still_refused_beside_rates(reach):
    degrees = {k: np.degrees(v) for k, v in _series(reach, "Ang").items()}
    with pytest.raises(armrobot.errors.TrialError, match="inverse: angles: channel 'L1Ang'.*looks like degrees"):
        armrobot.inverse(armrobot.model("kinarm-exo-4link"), reach["time"], degrees, _series(reach, "Vel"),
                         _series(reach, "Acc"))
