"""Both plants accept any finite start time, a negative one too (Exudyn refuses a negative start:
the full plant counts its own clock from the start). Oracle: the plants are time-invariant, so a
run over [-1, 0] s equals the same torque samples over [0, 1] s."""

from __future__ import annotations

import numpy as np
import pytest

import armrobot
from armrobot.cli import main
from armrobot.data import csvfile

T = np.linspace(0.0, 0.5, 501)
TORQUES = {"motor1": 0.3 * np.sin(2 * np.pi * T), "motor2": -0.2 * T}


@pytest.mark.parametrize("plant", ["reduced", "full"])
@pytest.mark.parametrize("start", [-1.0, -1e4, 2.5])
def test_a_run_starting_at_any_finite_time_equals_the_run_from_zero(plant, start):
    desc = armrobot.model("kinarm-exo-4link")
    from_zero = armrobot.forward(desc, T, TORQUES, plant=plant)
    shifted = armrobot.forward(desc, T + start, TORQUES, plant=plant)
    for k in ("L1Ang", "L2Ang"):
        assert np.abs(shifted[k] - from_zero[k]).max() < 1e-9, k
    assert np.ptp(from_zero["L1Ang"]) > 0.01  # it moved


def test_forward_on_the_full_plant_takes_a_torque_file_starting_before_zero(tmp_path, capsys):
    torques = tmp_path / "torques.csv"
    csvfile.write(torques, {"time": T - 1.0, "motor1_torque": TORQUES["motor1"], "motor2_torque": TORQUES["motor2"]})
    for plant in ("full", "reduced"):
        out = tmp_path / f"{plant}.csv"
        assert main(["forward", "--model", "kinarm-exo-4link", "--torques", str(torques), "--plant", plant,
                     "--out", str(out)]) == 0, capsys.readouterr().err
    full, reduced = csvfile.read(tmp_path / "full.csv"), csvfile.read(tmp_path / "reduced.csv")
    assert full.time[0] == -1.0
    assert np.abs(full.get("Right_L1Ang") - reduced.get("Right_L1Ang")).max() < 1e-6
