"""Progress of long runs: a bar on a terminal, one line per stage otherwise; the full plant's
loops report every sample or step, the reduced plant's closed form none."""

from __future__ import annotations

import re

import numpy as np
import pytest

from armrobot import api, cli, progress
from armrobot.data import csvfile
from armrobot.data.reach import kinarm_reach
from armrobot.models import library
from armrobot.verification.synthetic import bundled_dir

LINE = re.compile(r"^(\w[\w -]*): (\d+) (\w+) in (\d+\.\d) s$")


def _reach(seconds: float = 0.1):
    reach = kinarm_reach(side="right")
    keep = reach["time"] <= seconds + 1e-12
    return reach["time"][keep], {k: reach[f"Right_{k}"][keep] for k in ("L1Ang", "L2Ang")}


def _calls(plant: str, run) -> list[tuple[int, int]]:
    seen: list[tuple[int, int]] = []
    run(lambda done, total: seen.append((done, total)), plant)
    return seen


@pytest.mark.parametrize("plant", ["full", "reduced"])
def test_inverse_reports_each_of_the_full_plants_samples_and_none_of_the_closed_form(plant):
    t, angles = _reach()
    seen = _calls(plant, lambda p, choice: api.inverse(library.model("kinarm-exo-4link"), t, angles, plant=choice,
                                                        progress=p))
    if plant == "reduced":
        assert seen == []
        return
    n = t.size
    assert seen == [(k, 2 * n) for k in range(1, 2 * n + 1)]  # assembled, then solved


@pytest.mark.parametrize("plant", ["full", "reduced"])
def test_forward_reports_the_steps_taken_one_by_one(plant):
    t = np.linspace(0.0, 0.05, 6)
    torques = {"motor1": 0.1 * np.ones_like(t), "motor2": np.zeros_like(t)}
    seen = _calls(plant, lambda p, choice: api.forward(library.model("kinarm-exo-4link"), t, torques, plant=choice,
                                                        progress=p))
    assert seen == ([] if plant == "reduced" else [(k, 50) for k in range(1, 51)])  # 1 ms steps; reduced: in C


def test_a_log_gets_one_line_per_stage_and_no_bar(tmp_path, capsys):
    trial = bundled_dir() / "cond1_target2_out_rep2.c3d"
    out = tmp_path / "inverse.csv"
    assert cli.main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(trial), "--plant", "full",
                     "--out", str(out)]) == 0
    out_, err = capsys.readouterr()
    assert err == "" and "\r" not in out_ and "%|" not in out_  # no bar redraws in a log; stderr only for errors
    match = next(filter(None, map(LINE.match, out_.splitlines())), None)
    assert match and match.group(1) == "inverse" and match.group(3) == "samples", out_
    assert int(match.group(2)) == csvfile.read(out, "right").time.size


def test_a_verify_run_says_its_stages(tmp_path, capsys):
    trials = tmp_path / "trials"
    trials.mkdir()
    for name in ("cond1_target2_out_rep2.c3d", "cond2_target5_in_rep1.c3d"):
        (trials / name).write_bytes((bundled_dir() / name).read_bytes())
    assert cli.main(["verify", str(trials), "--out", str(tmp_path / "out"), "--no-report"]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("verify")]
    assert LINE.match(lines[0]).group(1, 2, 3) == ("verify", "2", "trials"), lines
    assert re.fullmatch(r"verify: tables and figures in \d+\.\d s", lines[1]), lines
    assert not any("replay report" in line for line in lines)  # --no-report: no such stage


def test_a_terminal_gets_a_bar_then_the_line(monkeypatch, capsys):
    monkeypatch.setattr(progress, "on_terminal", lambda: True)
    with progress.meter("inverse: 40 samples", "sample") as report:
        for k in range(1, 41):
            report(k, 40)
    out, err = capsys.readouterr()
    assert "%|" in err and "/40 [" in err  # tqdm's bar of the 40 (redrawn at most every 0.1 s), cleared at the end
    assert out.startswith("inverse: 40 samples in ")  # then the stage's line
    assert list(progress.bar(iter(range(3)), 3, "sweep", "run")) == [0, 1, 2]
    assert capsys.readouterr().out.startswith("sweep: 3 runs in ")
