"""Every file armrobot writes goes to a temporary beside it and is renamed when complete, and a
run's files (tables and figures) replace an earlier run's together: a write that fails (here a
file-size limit, as a full disk or a quota would) leaves the earlier results whole, leaves no
temporary, and is one error line with exit status 2.

The failing runs are subprocesses under ``RLIMIT_FSIZE`` (Python ignores SIGXFSZ, so a write past
the limit is an OSError "File too large", as ENOSPC would be)."""

from __future__ import annotations

import json
import resource
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.data import csvfile
from armrobot.data.reach import kinarm_reach
from armrobot.verification.synthetic import bundled_dir

TRIALS = [str(bundled_dir() / f"cond1_target{t}_out_rep1.c3d") for t in (1, 2)]
OTHER_TRIALS = [str(bundled_dir() / f"cond1_target{t}_out_rep1.c3d") for t in (3, 4)]


def _limited(limit: int, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """`armrobot ARGS` in a subprocess that cannot write a file past `limit` bytes."""
    def limit_file_size():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "armrobot.cli", *args], capture_output=True, text=True,
                          preexec_fn=limit_file_size, cwd=cwd, timeout=900)


def _contents(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _one_write_error(done: subprocess.CompletedProcess, names: str) -> None:
    errors = [line for line in done.stderr.splitlines() if line.startswith("armrobot: error: ")]
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert len(errors) == 1 and "cannot write" in errors[0] and "File too large" in errors[0], done.stderr
    assert names in errors[0], errors


@pytest.mark.parametrize("limit", [200, 20_000], ids=["no-table-fits", "tables-fit-no-figure"])
def test_a_verify_that_cannot_write_keeps_the_earlier_runs_tables_and_figures_whole(tmp_path, limit):
    out = tmp_path / "out"
    assert main(["verify", *TRIALS, "--out", str(out)]) == 0
    earlier = _contents(out)
    assert {"trials.csv", "summary.json", "condition1_angles.png", "condition1_torques.png"} <= set(earlier)
    done = _limited(limit, ["verify", *OTHER_TRIALS, "--out", str(out), "--force"], tmp_path)
    _one_write_error(done, str(out))
    assert _contents(out) == earlier  # no new table beside the old figures, nothing truncated, no temporary
    json.loads((out / "summary.json").read_text())


def test_a_sweep_that_cannot_write_keeps_the_earlier_table(tmp_path):
    spec = tmp_path / "sweep.json"
    spec.write_text(json.dumps({"trials": TRIALS[:1], "conditions": [1], "grid": {"robot.L1": [0.29]}}))
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out)]) == 0
    earlier = _contents(out)
    spec.write_text(json.dumps({"trials": TRIALS[:1], "conditions": [1], "grid": {"robot.L1": [0.28, 0.3]}}))
    _one_write_error(_limited(300, ["sweep", str(spec), "--out", str(out), "--force"], tmp_path), "sweep.csv")
    assert _contents(out) == earlier


def _torques(tmp_path: Path) -> Path:
    reach = kinarm_reach(side="right")
    path = tmp_path / "torques.csv"
    t = reach["time"]
    csvfile.write(path, {"time": t, "motor1_torque": 0.1 * np.sin(t), "motor2_torque": 0.0 * t})
    return path


def _trial(tmp_path: Path) -> Path:
    path = tmp_path / "reach.csv"
    csvfile.write(path, kinarm_reach(side="right"))
    return path


# one command per kind of writer: (its arguments before --out, the output's name, the earlier run's arguments)
def _changed(*extra: str):
    return lambda args: [*args, *extra]


WRITERS = {
    "inverse": (lambda d: ["inverse", "--model", "kinarm-exo-4link", "--trial", str(_trial(d))], "out.csv",
                _changed("--cutoff", "10")),
    "forward": (lambda d: ["forward", "--model", "kinarm-exo-4link", "--torques", str(_torques(d))], "out.csv",
                _changed("--side", "left")),
    "describe": (lambda d: ["describe", "kinarm-exo-4link"], "out.json", _changed("--side", "left")),
    "params": (lambda d: ["params", "kinarm-exo"], "out.json", lambda args: ["params", "kinarm-exo-4link"]),
    "draw": (lambda d: ["draw", "kinarm-exo-4link"], "out.png", _changed("--side", "left")),
    "export-modelica": (lambda d: ["export-modelica", "kinarm-exo-4link"], "Pkg", _changed("--side", "left")),
    "export-modelica-flat": (lambda d: ["export-modelica", "kinarm-exo-4link", "--flat"], "Flat",
                             _changed("--side", "left")),
}


@pytest.mark.parametrize("command", list(WRITERS))
def test_a_writer_that_cannot_write_keeps_the_users_earlier_output(tmp_path, command):
    make, name, earlier_run = WRITERS[command]
    args = make(tmp_path)
    out = tmp_path / "results" / name
    assert main([*earlier_run(args), "--out", str(out)]) == 0
    earlier = _contents(out.parent)
    assert earlier
    _one_write_error(_limited(100, [*args, "--out", str(out), "--force"], tmp_path), str(out))
    assert _contents(out.parent) == earlier


def test_a_file_that_fails_inside_a_set_is_not_renamed_with_the_others(tmp_path):
    from armrobot.errors import atomic_write, written_together

    (tmp_path / "b.txt").write_text("earlier b")
    with written_together():
        with atomic_write(tmp_path / "a.txt") as a:
            a.write_text("new a")
        with pytest.raises(OSError):
            with atomic_write(tmp_path / "b.txt") as b:
                b.write_text("half of b")
                raise OSError("disk full")
        assert not (tmp_path / "a.txt").exists()  # renamed with the set, at its end
    assert (tmp_path / "a.txt").read_text() == "new a" and (tmp_path / "b.txt").read_text() == "earlier b"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt", "b.txt"]
