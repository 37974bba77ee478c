"""Tables of one trial print its value alone: a single trial has no spread, so no "± 0.0000"
(verify's Tables 4 and 5 and replay's table); with two trials the SD is printed."""

from __future__ import annotations

from armrobot.cli import main
from armrobot.verification.replay import table as replay_table
from armrobot.verification.synthetic import bundled_dir

TRIALS = [str(bundled_dir() / f"cond1_target{t}_out_rep1.c3d") for t in (1, 2)]


def _rows(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("   1 ")]


def test_verify_tables_of_one_trial_print_no_spread_and_of_two_print_it(tmp_path, capsys):
    assert main(["verify", TRIALS[0], "--out", str(tmp_path / "one")]) == 0
    one = _rows(capsys.readouterr().out)
    assert len(one) == 4 and all(" 1 " in r and "±" not in r for r in one), one
    assert main(["verify", *TRIALS, "--out", str(tmp_path / "two")]) == 0
    two = _rows(capsys.readouterr().out)
    assert len(two) == 4 and all(r.count("±") == 3 for r in two), two


def test_the_replay_table_of_one_trial_prints_no_spread():
    stats = {"mean": 0.25, "sd": 0.0, "n": 1}
    summary = {"tracking": {"1": {"shoulder": {"rmse": stats, "r": {**stats, "mean": 0.99}}}}}
    row = replay_table(summary)[1]
    assert "0.2500" in row and "0.9900" in row and "±" not in row
    summary["tracking"]["1"]["shoulder"] = {m: {"mean": 0.25, "sd": 0.01, "n": 2} for m in ("rmse", "r")}
    assert replay_table(summary)[1].count("± 0.0100") == 2
