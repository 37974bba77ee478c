"""The bundled synthetic trials carry the effects verification/synthetic.py documents, read back
from the files alone: the 2^18-count encoder, the per-session calibration offsets within ±0.15°,
the recorded commands' gain (±3 %) and offset (±0.05 N·m) against the torques the motion needed
(inverse dynamics of the truth: the file's robot with the documented friction), and the friction
channels' estimate within ±15 % of the documented coefficients."""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
import pytest

import armrobot
from armrobot.data.files import read_trial
from armrobot.models.forces import JointFriction
from armrobot.models.robots import kinarm_exo_4link
from armrobot.plant.motion import differentiate
from armrobot.plant.system import Plant
from armrobot.verification import synthetic
from armrobot.verification.synthetic import bundled_dir

COUNT = 2 * math.pi / 2**18  # rad: one encoder count, 0.0014 deg
# the documented truth friction (viscous N·m·s/rad, Coulomb N·m, smoothing 0.05 rad/s)
FRICTION = {"motor1": (0.030, 0.060), "motor2": (0.020, 0.045)}


@functools.lru_cache(maxsize=None)
def _trials() -> dict:
    files = sorted(bundled_dir().glob("cond*.c3d"))
    assert len(files) == 96
    return {f.name: read_trial(f) for f in files}


def test_the_constants_are_the_documented_ones():
    assert synthetic.ENCODER_COUNTS == 2**18 and synthetic.CALIBRATION_OFFSET_DEG == 0.15
    assert (synthetic.CMD_GAIN_ERROR, synthetic.CMD_OFFSET_NM, synthetic.FRICTION_ESTIMATE_ERROR) == (0.03, 0.05, 0.15)
    assert synthetic.FRICTION == FRICTION and synthetic.FRICTION_SMOOTHING == 0.05


def test_every_recorded_angle_is_a_whole_number_of_encoder_counts():
    for name, trial in _trials().items():
        for k in ("L1Ang", "L2Ang"):
            counts = trial.side_channel(k) / COUNT
            # measured 2.5e-3 of a count at most: the c3d's float32 storage
            assert np.abs(counts - np.round(counts)).max() < 0.01, (name, k)
    steps = np.abs(np.diff(_trials()["cond1_target1_out_rep1.c3d"].side_channel("L1Ang")))
    assert steps[steps > 0].min() == pytest.approx(COUNT, rel=1e-3)  # the finest step the file holds: one count


def test_the_calibration_offset_is_constant_per_session_and_within_0_15_deg():
    """Every 'out' reach starts settled at the neutral pose (shoulder 0, L2Ang 90 deg). In condition 3 the
    robot has no controller: its start is the neutral pose plus the session's offset, the same in all 12
    files. Elsewhere the robot's PD (kp) holds the start against the trial's command offset, which moves
    it by up to 0.05 N·m / kp on top of the session's offset."""
    starts = {c: np.array([[t.side_channel("L1Ang")[0], t.side_channel("L2Ang")[0] - math.pi / 2]
                           for n, t in _trials().items() if n.startswith(f"cond{c}_") and "_out_" in n])
              for c in (1, 2, 3, 4)}
    session = starts[3]
    assert len(session) == 12 and np.ptp(session, axis=0).max() <= COUNT  # one offset for the session
    assert np.all(np.abs(session[0]) <= math.radians(0.15)) and np.all(np.abs(session[0]) > 10 * COUNT)  # 0.060, -0.087 deg
    held = synthetic.CMD_OFFSET_NM / synthetic.ROBOT_GAINS[0]
    for c in (1, 2, 4):  # measured spreads 0.086 to 0.088 deg against 2 x 0.048 deg
        assert np.ptp(starts[c], axis=0).max() <= 2 * held + 2 * COUNT, c
        assert np.abs(starts[c]).max() <= math.radians(0.15) + held + COUNT, c


def test_recorded_commands_are_the_applied_torques_through_a_gain_and_an_offset():
    """Condition 1 (the robot alone): the torques the recorded motion needed, by inverse dynamics of the
    file's robot with the documented friction, against the recorded commands: applied = g·cmd + o with
    the per-trial g within ±3 % and o within ±0.05 N·m (a least-squares fit; 0.5 % and 5 mN·m allowed
    for the fit's own error). Without the friction the fit leaves 3 times the residual: the truth has it."""
    gains, fits = [], {}
    for name in sorted(n for n in _trials() if n.startswith("cond1_"))[:6]:
        trial = _trials()[name]
        robot = kinarm_exo_4link.build(trial.metadata["robot_parameters"])
        truth = replace(robot, frictions=tuple(JointFriction(m, robot.actuator(m).coordinate, v, c, 0.05)
                                               for m, (v, c) in FRICTION.items()))
        angles = {k: trial.side_channel(k) for k in ("L1Ang", "L2Ang")}
        inside = slice(50, -50)  # the spline's ends aside
        for label, desc in (("truth", truth), ("no friction", robot)):
            needed = armrobot.inverse(Plant(desc), trial.time, angles)
            for k in (1, 2):
                command = trial.side_channel(f"M{k}TorCMD")[inside]
                A = np.vstack([command, np.ones(command.size)]).T
                (g, o), residual, *_ = np.linalg.lstsq(A, needed[f"motor{k}_torque"][inside], rcond=None)
                fits.setdefault(label, []).append(math.sqrt(residual[0] / command.size))
                if label == "truth":
                    # measured g 0.969 to 1.022, o -0.042 to 0.048 N·m
                    assert abs(g - 1.0) <= 0.035 and abs(o) <= 0.055, (name, k, g, o)
                    gains.append(g)
    assert max(abs(g - 1.0) for g in gains) > 0.01  # the gain error is there (up to 3.1 %)
    # measured residuals 0.6 to 2.9 mN·m with the friction, 8.4 to 12.8 without: 4.3 to 12 times, fit by fit
    assert max(fits["truth"]) < 5e-3
    assert all(without > 3 * with_ for with_, without in zip(fits["truth"], fits["no friction"]))


def test_the_friction_channels_hold_an_estimate_within_15_percent_fixed_per_session():
    """…TorFRC = -(viscous·w + coulomb·tanh(w / 0.05)) at the motor's speed w (here the recorded
    angle's spline rate, where |w| > 0.25 rad/s and tanh is 1 to 1e-4): the fitted coefficients are
    the same in every trial of a session (a condition) and within ±15 % of the documented ones."""
    errors = {}
    for name, trial in _trials().items():
        for k, angle in ((1, "L1Ang"), (2, "L2Ang")):
            w = differentiate(trial.time, trial.side_channel(angle))[1]
            fast = np.abs(w) > 0.25
            if fast.sum() < 100:
                continue
            A = np.vstack([-w, -np.tanh(w / 0.05)]).T[fast]
            (viscous, coulomb), residual, *_ = np.linalg.lstsq(A, trial.side_channel(f"M{k}TorFRC")[fast], rcond=None)
            nominal = FRICTION[f"motor{k}"]
            errors.setdefault((name[:5], k), []).append((viscous / nominal[0] - 1, coulomb / nominal[1] - 1))
            assert math.sqrt(residual[0] / fast.sum()) < 2e-5, (name, k)  # measured 4.2e-6 N·m at most
    assert len(errors) == 8
    for session, found in errors.items():
        found = np.array(found)
        assert np.ptp(found, axis=0).max() < 5e-3, session  # measured 7.6e-4: one estimate per session
        assert np.abs(found).max() <= 0.15 + 2e-3, session  # measured 0.146 at most
    assert max(np.abs(np.array(v)).max() for v in errors.values()) > 0.05  # the estimate is off: up to 14.6 %
