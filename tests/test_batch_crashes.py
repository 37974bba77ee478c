"""A batch survives a job whose process dies: a trial whose c3d makes the reader segfault, a
worker killed as the out-of-memory killer would. The dead job is reported by its file's name,
the other jobs are evaluated and written, on --jobs 1, --jobs N and --dask local; nothing hangs.

The batches run in a subprocess (a segfault in process would end pytest) or a thread, each with a
generous guard that turns a hang into a failure (never a timing assertion)."""

from __future__ import annotations

import csv
import os
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from armrobot.verification import batch
from armrobot.verification.synthetic import bundled_dir

HANG_GUARD = 900  # s: far beyond a normal run of these few trials; past it the batch is taken to hang
GOOD = [f"cond1_target{t}_out_rep1.c3d" for t in (1, 2, 3)]
CRASHING_BYTE = (525, 0xFF)  # a parameter-section byte of a bundled c3d whose change makes ezc3d segfault


def _crashing_c3d(path: Path) -> Path:
    raw = bytearray((bundled_dir() / "cond1_target4_out_rep1.c3d").read_bytes())
    offset, value = CRASHING_BYTE
    raw[offset] = value
    path.write_bytes(bytes(raw))
    return path


def _reader_dies(path: Path) -> int:
    """The signal that ends a fresh process reading `path` with ezc3d (0: it did not die)."""
    done = subprocess.run([sys.executable, "-c", f"import ezc3d; ezc3d.c3d({str(path)!r})"], capture_output=True,
                          timeout=HANG_GUARD)
    return -done.returncode if done.returncode < 0 else 0


@pytest.fixture
def session(tmp_path) -> tuple[Path, Path]:
    """A folder of three good condition-1 trials and one whose reader segfaults; the bad file."""
    folder = tmp_path / "session"
    folder.mkdir()
    for name in GOOD:
        shutil.copy(bundled_dir() / name, folder / name)
    bad = _crashing_c3d(folder / "damaged.c3d")
    assert _reader_dies(bad) == signal.SIGSEGV  # the premise: reading it crashes a process
    return folder, bad


@pytest.mark.parametrize("engine", [["--jobs", "1"], ["--jobs", "2"], ["--dask", "local"]],
                         ids=["jobs1", "jobs2", "dask"])
def test_a_trial_whose_reader_segfaults_is_reported_and_the_others_are_written(session, tmp_path, engine):
    folder, bad = session
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "armrobot.cli", "verify", str(folder), *engine, "--out", str(out)],
                          capture_output=True, text=True, timeout=HANG_GUARD, cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("armrobot: error: ")]
    assert len(errors) == 1 and errors[0].startswith(f"armrobot: error: {bad}: ") and "died" in errors[0], errors
    with (out / "trials.csv").open() as f:
        files = {row["file"] for row in csv.DictReader(f)}
    assert files == {str(folder / name) for name in GOOD}
    assert "3 trial(s) evaluated" in done.stdout


# -- batch.run itself, with jobs that kill their own process ------------------------------------------

def square_or_die(job: tuple) -> int:
    """A job of these tests: `value` squared, unless `die` names a signal to end its own process with
    first (every time, or with a `marker` file only the first time: the marker is made before dying)."""
    value, die, marker = job
    if die and (marker is None or not Path(marker).exists()):
        if marker is not None:
            Path(marker).touch()
        os.kill(os.getpid(), die)
    return value * value


def _crashed(job: tuple, why: str) -> str:
    return f"job {job[0]}: {why}"


def _run_guarded(jobs: list, processes: int) -> list:
    """batch.run of `jobs` in a thread, failing the test if it has not returned within the guard."""
    box: list = []
    worker = threading.Thread(target=lambda: box.append(batch.run(square_or_die, jobs, processes, crashed=_crashed)),
                              daemon=True)
    worker.start()
    worker.join(HANG_GUARD)
    assert box, f"batch.run of {len(jobs)} jobs on {processes} process(es) did not return: it hangs"
    return box[0]


@pytest.mark.parametrize("processes", [1, 2])
def test_a_job_killed_every_time_is_reported_by_crashed_and_the_others_are_finished(processes):
    jobs = [(k, signal.SIGKILL if k == 3 else 0, None) for k in range(6)]
    results = _run_guarded(jobs, processes)
    assert results[:3] == [0, 1, 4] and results[4:] == [16, 25]
    assert results[3].startswith("job 3: ") and "SIGKILL" in results[3]


@pytest.mark.parametrize("processes", [1, 2])
def test_a_job_killed_once_runs_again_and_every_job_gives_its_result(processes, tmp_path):
    jobs = [(k, signal.SIGKILL if k == 2 else 0, str(tmp_path / "killed-once") if k == 2 else None) for k in range(5)]
    assert _run_guarded(jobs, processes) == [0, 1, 4, 9, 16]
    assert (tmp_path / "killed-once").exists()  # the job's first process was killed indeed


def test_kept_workers_survive_a_killed_job_and_serve_the_next_batch():
    """batch.workers: the pool a crash broke is replaced; every batch on it gives its results,
    the killed job reported by crashed, and the later batch runs on (new) live workers."""
    box: list = []

    def batches():
        with batch.workers(2) as pool:
            first = pool.run(square_or_die, [(k, 0, None) for k in range(4)], crashed=_crashed)
            broken = pool.run(square_or_die, [(k, signal.SIGKILL if k == 1 else 0, None) for k in range(4)],
                              crashed=_crashed)
            after = pool.run(square_or_die, [(k, 0, None) for k in range(5)], crashed=_crashed)
            box.append((first, broken, after))

    worker = threading.Thread(target=batches, daemon=True)
    worker.start()
    worker.join(HANG_GUARD)
    assert box, "batches on kept workers did not return: they hang"
    first, broken, after = box[0]
    assert first == [0, 1, 4, 9] and after == [0, 1, 4, 9, 16]
    assert broken[0] == 0 and broken[2:] == [4, 9] and broken[1].startswith("job 1: ") and "SIGKILL" in broken[1]


def test_kept_workers_are_kept_between_batches():
    with batch.workers(2) as pool:
        first = set(pool.run(os_pid_job, [0, 1, 2, 3]))
        second = set(pool.run(os_pid_job, [0, 1, 2, 3]))
    assert first & second and len(first | second) <= 2  # processes of the first batch serve the second (a new pool: none)


def os_pid_job(_) -> int:
    """A job of these tests: the id of the process that runs it."""
    return os.getpid()
