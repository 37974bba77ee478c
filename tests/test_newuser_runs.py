"""verify and replay runs as a new user meets them: a run in which no trial succeeds (or none
matches --conditions) writes nothing and keeps an earlier run's results; a run refused before
it starts creates no --out folder; a controller FMU tracking its own built-in reference, not
the trial's, is warned about."""

from __future__ import annotations

import pytest

from armrobot.cli import main
from armrobot.verification.synthetic import bundled_dir

TRIAL = bundled_dir() / "cond1_target1_out_rep1.c3d"  # condition 1, target 1
EARLIER = {"trials.csv": "file,condition\nmine.c3d,1\n", "summary.json": '{"verification": {"1": "mine"}}\n'}


def _last_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert err and all(line.startswith("armrobot: error: ") for line in err)
    return err[-1]


def _earlier_results(out):
    out.mkdir()
    for name, text in EARLIER.items():
        (out / name).write_text(text)


def _unchanged(out) -> bool:
    return {p.name: p.read_text() for p in out.iterdir()} == EARLIER


def test_verify_with_no_trial_of_the_conditions_writes_nothing(tmp_path, capsys):
    out = tmp_path / "v"
    assert main(["verify", str(TRIAL), "--conditions", "2", "--out", str(out)]) == 2
    assert "no trial evaluated: none of the 1 trial file(s) is of condition(s) 2" in _last_error(capsys)
    assert not out.exists()


def test_a_wholly_failed_verify_keeps_the_earlier_results_even_with_force(tmp_path, capsys):
    bad = tmp_path / "short.csv"  # too short to differentiate: the trial fails
    bad.write_text("time,Right_L1Ang,Right_L2Ang\n0,0,1.57\n0.001,0,1.57\n")
    out = tmp_path / "v"
    _earlier_results(out)
    assert main(["verify", str(bad), "--as-condition", "1", "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert "short.csv" in err and "no trial evaluated: all 1 trial(s)" in err and f"nothing written to {out}" in err
    assert _unchanged(out)


@pytest.mark.parametrize("refused", [["--jobs", "0"], ["--dask", "tcp://127.0.0.1:9"], ["--dask", "nonsense"]])
def test_a_verify_refused_before_it_starts_creates_no_folder(tmp_path, capsys, refused):
    out = tmp_path / "v"
    assert main(["verify", str(TRIAL), "--out", str(out), *refused]) == 2
    assert ("--jobs" if "--jobs" in refused else "--dask") in _last_error(capsys)
    assert not out.exists()


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    from armrobot.fmu.builder import build_fmu

    return build_fmu("kinarm-exo-4link", tmp_path_factory.mktemp("runs") / "plant.fmu")


def Boom(trial):  # noqa: N802 (used as module:Class): a controller that cannot be built for any trial
    raise ValueError(f"no controller for {trial}")


def test_a_replay_in_which_every_trial_fails_writes_nothing(plant, tmp_path, capsys):
    out = tmp_path / "r"
    _earlier_results(out)
    assert main(["replay", str(TRIAL), "--plant", str(plant), "--controller", "tests.test_newuser_runs:Boom",
                 "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err
    assert "no controller for" in err and f"no trial replayed: all 1 failed; nothing written to {out}" in err
    assert _unchanged(out)
    fresh = tmp_path / "fresh"
    assert main(["replay", str(TRIAL), "--plant", str(plant), "--controller", "tests.test_newuser_runs:Boom",
                 "--out", str(fresh)]) == 2
    assert not fresh.exists()


def test_a_replay_refused_before_it_starts_creates_no_folder(plant, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["replay", str(TRIAL), "--plant", str(plant), "--controller", "pd", "--jobs", "0",
                 "--out", str(out)]) == 2
    assert "--jobs" in _last_error(capsys) and not out.exists()


def test_a_controller_fmu_with_another_targets_reference_is_warned_about(plant, tmp_path, capsys):
    from armrobot.fmu.controllers import built_in_reference as fmu_reference

    other, own = tmp_path / "pd3.fmu", tmp_path / "pd_trial.fmu"
    assert main(["build-controller-fmu", "pd", "--target", "3", "--out", str(other)]) == 0
    assert main(["build-controller-fmu", "pd", "--trial", str(TRIAL), "--out", str(own)]) == 0
    reference = fmu_reference(other)  # the minimum-jerk reach out to target 3 and back, 2 s
    assert set(reference) == {"robot.motor1", "robot.motor2"} and reference["robot.motor1"][0][-1] == pytest.approx(2.0)
    capsys.readouterr()
    assert main(["replay", str(TRIAL), "--plant", str(plant), "--controller", str(other),
                 "--out", str(tmp_path / "a")]) == 0
    warning = [line for line in capsys.readouterr().err.splitlines() if "reference built into it" in line]
    assert len(warning) == 1 and "1 of 1 trial(s)" in warning[0] and TRIAL.name in warning[0]
    assert main(["replay", str(TRIAL), "--plant", str(plant), "--controller", str(own),
                 "--out", str(tmp_path / "b")]) == 0
    assert "reference built into it" not in capsys.readouterr().err
    passive = tmp_path / "passive.fmu"  # no reference: nothing to compare
    assert main(["build-controller-fmu", "passive", "--out", str(passive)]) == 0
    assert fmu_reference(passive) is None
