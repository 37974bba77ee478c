"""replay says what it does with the plant FMU: every trial runs on the FMU's own robot with the
FMU's side parameter set to the trial's side, and trial files that carry their own robot
parameters (which verify uses) are named in a warning, since replay does not use them."""

from __future__ import annotations

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.data import csvfile
from armrobot.fmu.builder import build_fmu
from armrobot.verification.synthetic import bundled_dir

TRIAL = bundled_dir() / "cond1_target1_out_rep1.c3d"  # carries its own 4-link parameters


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    return build_fmu("kinarm-exo-4link", tmp_path_factory.mktemp("replay-plant") / "plant.fmu")


def test_replay_says_it_sets_the_side_and_does_not_use_a_files_own_robot(plant, tmp_path, capsys):
    assert main(["replay", str(TRIAL), "--plant", str(plant), "--controller", "pd", "--out", str(tmp_path / "a")]) == 0
    captured = capsys.readouterr()
    assert (f"replay: plant {plant}: kinarm-exo-4link (its own robot), built for the right side; each trial runs "
            "with the FMU's side parameter set to the trial's side") in captured.out
    warned = [x for x in captured.err.splitlines() if x.startswith("armrobot: warning: ")]
    assert len(warned) == 1 and "1 of 1 trial file(s) (e.g. cond1_target1_out_rep1.c3d) carry their own robot " \
        "parameters, which replay does not use" in warned[0], warned


def test_a_trial_without_robot_parameters_gives_no_such_warning(plant, tmp_path, capsys):
    t = np.arange(0.0, 0.5, 1e-3)
    trial = tmp_path / "plain.csv"
    csvfile.write(trial, {"time": t, "Right_L1Ang": 0.1 + 0.1 * t, "Right_L2Ang": 1.6 + 0.2 * t})
    assert main(["replay", str(trial), "--plant", str(plant), "--controller", "pd", "--out", str(tmp_path / "b")]) == 0
    assert "carry their own robot parameters" not in capsys.readouterr().err
