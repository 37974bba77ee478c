"""An empty list of trial paths (a glob that matched nothing) is refused; the bundled synthetic set
runs only when no paths are given at all, and the run says so (API, command line, sweep files)."""

from __future__ import annotations

import json
import shutil

import pytest

import armrobot
from armrobot.cli import main
from armrobot.errors import ArmrobotError, TrialError
from armrobot.verification import synthetic

TWO = ("cond1_target1_out_rep1.c3d", "cond1_target2_out_rep1.c3d")


@pytest.mark.parametrize("empty", [[], (), iter([])], ids=["list", "tuple", "iterator"])
def test_verify_refuses_an_empty_list_of_paths(empty):
    with pytest.raises(TrialError, match="verify: no trial paths given, only an empty list"):
        armrobot.verify(empty)


@pytest.fixture
def small_bundled(tmp_path, monkeypatch):
    """The bundled set's folder, here two of its trials (the choice of the set is what is tested)."""
    folder = tmp_path / "bundled"
    folder.mkdir()
    for name in TWO:
        shutil.copy(synthetic.bundled_dir() / name, folder / name)
    monkeypatch.setattr(synthetic, "bundled_dir", lambda: folder)
    return folder


def test_verify_without_paths_runs_the_bundled_set_and_says_so(small_bundled):
    result = armrobot.verify()
    assert sorted(r.file for r in result.trials) == [str(small_bundled / n) for n in TWO]
    assert "no trial paths given" in result.note and "bundled SYNTHETIC" in result.note
    assert armrobot.verify(list(armrobot.bundled_trials(condition=1))[:1]).note == ""


def test_the_verify_command_without_paths_says_it_runs_the_bundled_set(small_bundled, tmp_path, capsys):
    assert main(["verify", "--out", str(tmp_path / "out")]) == 0
    assert "no trial paths given: the 2 bundled SYNTHETIC trial file(s)" in capsys.readouterr().out


def test_a_sweep_file_with_an_empty_trial_list_is_refused(tmp_path):
    spec = tmp_path / "sweep.json"
    spec.write_text(json.dumps({"trials": [], "grid": {}}))
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    spec.write_text(json.dumps({"trials": [], "grid": {}}))
    from armrobot.verification.sweep import read_spec

    with pytest.raises(ArmrobotError, match="trials: an empty list"):
        read_spec(spec)
