"""Two instances of the standalone FMU stepping at once in two threads give, bit for bit, what
each gives alone (and fmpy gives), with no data race ThreadSanitizer sees; 2000 instantiate /
initialise / free cycles keep the resident memory flat and leak nothing LeakSanitizer sees.
The C driver is tests/native/fmu_threads.c: on the FMU's shipped binary (dlopen), and on its
own sources/ built with a sanitizer."""

from __future__ import annotations

import functools
import tempfile
from pathlib import Path

import pytest

from . import standalone_fmus as S

CASES = [(m, fmi) for m in ("kinarm-exo-4link", "kinarm-exo-4link+arm") for fmi in (2, 3)]
ids = [f"{m}-fmi{fmi}" for m, fmi in CASES]
CYCLES = 2000
FLAT_KIB = 256  # a leak of 150 bytes a cycle would show; an instance holds tens of kilobytes


@functools.lru_cache(maxsize=None)
def driver(fmi: int, sanitizer: str | None = None, model: str = "kinarm-exo-4link+arm") -> Path:
    """fmu_threads for FMI `fmi`: for a shipped binary (no sanitizer), or linked with the FMU's own
    sources/ under `sanitizer` (thread, address)."""
    folder = Path(tempfile.mkdtemp(prefix="threads-", dir=S.standalone(model, fmi).folder))
    if sanitizer is None:
        return S.compile_c([S.NATIVE / "fmu_threads.c"], folder / "fmu_threads", f"-DFMI={fmi}")
    built = S.standalone(model, fmi)
    flags = {"thread": ("-fsanitize=thread",),
             "address": ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")}
    return S.compile_c([S.NATIVE / "fmu_threads.c", *sorted((built.folder / "sources").glob("*.c"))],
                       folder / f"fmu_threads_{sanitizer}", f"-DFMI={fmi}", f"-I{built.folder / 'sources'}",
                       "-rdynamic", *flags[sanitizer])


def threads_run(exe: Path, built: S.Built, binary, tmp_path: Path, *extra, env=None):
    exp = S.write_experiment(built, S.experiment(built), tmp_path / "experiment.txt")
    return S.run([exe, extra[0] if extra else "threads", binary, built.resources, built.token, exp, *extra[1:]],
                 env=env)


@pytest.mark.parametrize("model,fmi", CASES, ids=ids)
def test_two_instances_stepping_at_once_in_two_threads_give_their_results_alone_bit_for_bit(model, fmi, tmp_path):
    built = S.standalone(model, fmi)
    done = threads_run(driver(fmi), built, built.binary, tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.splitlines()
    assert "same 1" in lines and "differ 1" in lines  # equal to the runs alone; the two runs differ
    assert S.largest_difference(S.rows_of(done.stdout), S.reference(model, fmi)) == 0.0


@pytest.mark.parametrize("fmi", (2, 3))
def test_two_instances_in_two_threads_have_no_data_race_threadsanitizer_sees(fmi, tmp_path):
    built = S.standalone("kinarm-exo-4link+arm", fmi)
    done = threads_run(driver(fmi, "thread"), built, "-", tmp_path, env={"TSAN_OPTIONS": "halt_on_error=1"})
    assert done.returncode == 0 and "ThreadSanitizer" not in done.stderr, done.stderr[-3000:]
    assert "same 1" in done.stdout.splitlines()


def test_threadsanitizer_of_this_build_reports_a_race():
    """Negative control for the test above."""
    done = S.run([driver(3, "thread"), "race"])
    assert "WARNING: ThreadSanitizer: data race" in done.stderr, done.stderr[-2000:]


@pytest.mark.parametrize("model,fmi", CASES, ids=ids)
def test_2000_instantiate_initialise_free_cycles_keep_the_resident_memory_flat(model, fmi, tmp_path):
    built = S.standalone(model, fmi)
    done = threads_run(driver(fmi), built, built.binary, tmp_path, "cycles", CYCLES)
    assert done.returncode == 0, done.stderr[-2000:]
    rss = {int(c): int(k) for _, c, k in (line.split() for line in done.stdout.splitlines() if line.startswith("rss"))}
    assert set(rss) == {CYCLES // 10, CYCLES}
    assert rss[CYCLES] - rss[CYCLES // 10] < FLAT_KIB, rss


@pytest.mark.parametrize("fmi", (2, 3))
def test_2000_cycles_leak_nothing_leaksanitizer_sees(fmi, tmp_path):
    built = S.standalone("kinarm-exo-4link+arm", fmi)
    done = threads_run(driver(fmi, "address"), built, "-", tmp_path, "cycles", CYCLES,
                       env={"ASAN_OPTIONS": "detect_leaks=1"})
    assert done.returncode == 0 and "Sanitizer" not in done.stderr and "runtime error" not in done.stderr, \
        done.stderr[-3000:]
