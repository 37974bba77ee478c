"""Fuzzing every FMI function of the standalone plant FMU under AddressSanitizer and
UndefinedBehaviorSanitizer: the FMU's own sources/ compiled into tests/native/fuzz_fmi.c (FMI 2
and FMI 3 builds), driven by seeded random call sequences, damaged FMU states and damaged model
files. Only error statuses and log messages may come back: no sanitizer report, crash, abort
or exit; every error says why through the logger; what the FMI state machine forbids is refused.

A bounded run goes into `make test` (about a minute on this machine); for a long one by hand:

    ARMROBOT_FUZZ_SCALE=50 ARMROBOT_FUZZ_SEED=7 .venv/bin/python -m pytest -q tests/test_standalone_fuzz.py

(iterations x SCALE; a failure names its mode, seed and iteration, which replays alone with
FUZZ_FIRST=iteration, 1 iteration and FUZZ_TRACE=1: see the driver's header.)

Every finding keeps its reproducer below as a regression test, with the file, line and cause
as found (FINDING_n); all six are fixed. A new one is marked xfail(strict=True) while open, so
that its fix turns it into a failure until the mark goes, and the fuzz runs step around it
(FUZZ_AVOID / FUZZ_PROTECT) so that they still look for others, and stop stepping around it as
soon as its reproducer passes.
"""

from __future__ import annotations

import functools
import os
import shutil
import struct
import tempfile
from pathlib import Path

import pytest

from . import standalone_fmus as S
from .fmpy_run import initialised
from .plant_model_file import CAUSALITY, ModelFile

SEED = int(os.environ.get("ARMROBOT_FUZZ_SEED", "20261221"))
SCALE = float(os.environ.get("ARMROBOT_FUZZ_SCALE", "1"))
# gcc's -fsanitize=undefined leaves out float-cast-overflow (a double too large for its integer
# type), which the model file's counts could cause: asked for explicitly
SANITIZERS = ("-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all",
              "-fno-omit-frame-pointer")
SANITIZER_ENVIRONMENT = {"ASAN_OPTIONS": "detect_leaks=1:quarantine_size_mb=32:allocator_may_return_null=1",
                         "UBSAN_OPTIONS": "print_stacktrace=1", "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
REPORTS = ("ERROR: AddressSanitizer", "ERROR: LeakSanitizer", "runtime error:", "FUZZ PROBLEM")
FUZZED = [("kinarm-exo-4link+arm", 2), ("kinarm-exo-4link+arm", 3), ("kinarm-exo-4link", 2), ("kinarm-exo-4link", 3)]
ids = [f"{m}-fmi{fmi}" for m, fmi in FUZZED]
CALLED = FUZZED + [(S.ACTIVE, 2), (S.ACTIVE, 3)]  # the arm's torque inputs too


def iterations(n: int) -> int:
    return max(1, round(n * SCALE))


@functools.lru_cache(maxsize=None)
def fuzzer(model: str, fmi: int) -> tuple[Path, S.Built, Path]:
    """(the sanitized fuzz driver linked with the FMU's own sources/, the FMU, its variables file)."""
    built = S.standalone(model, fmi)
    folder = Path(tempfile.mkdtemp(prefix="fuzz-", dir=built.folder))
    sources = sorted((built.folder / "sources").glob("*.c"))
    exe = S.compile_c([S.NATIVE / "fuzz_fmi.c", *sources], folder / "fuzz", f"-DFUZZ_FMI={fmi}",
                      f"-I{built.folder / 'sources'}", *SANITIZERS)
    lines = []
    for v in built.variables:
        start = repr(float(v.start or 0.0)) if v.kind == "r" else "1" if v.start == "true" else "0"
        number = (lambda x: "nan" if x is None else repr(x))
        lines.append(f"{v.vr} {v.kind} {v.causality[0] if v.causality != 'independent' else 'x'} {start} "
                     f"{number(v.low)} {number(v.high)}")
    variables = folder / "variables.txt"
    variables.write_text("\n".join(lines) + "\n")
    return exe, built, variables


def scratch_folder() -> Path:
    """A folder for the damaged model files: in memory where it can be (tens of thousands of writes)."""
    shm = Path("/dev/shm")
    return Path(tempfile.mkdtemp(prefix="armrobot-fuzz-", dir=shm if shm.is_dir() and os.access(shm, os.W_OK) else None))


def fuzz(model: str, fmi: int, mode: str, count: int, *extra, resources: Path | None = None, avoid=(), protect=(),
         seed: int = SEED, timeout: float = 900):
    exe, built, variables = fuzzer(model, fmi)
    env = dict(SANITIZER_ENVIRONMENT)
    if avoid:
        env["FUZZ_AVOID"] = ",".join(avoid)
    if protect:
        env["FUZZ_PROTECT"] = ",".join(f"{a}-{b}" for a, b in protect)
    return S.run([exe, mode, seed, count, resources or built.resources, built.token, variables, *extra],
                 env=env, timeout=timeout)


def assert_clean(done, mode: str) -> str:
    text = done.stdout + done.stderr
    reports = [line for line in text.splitlines() if any(r in line for r in REPORTS)]
    assert done.returncode == 0 and not reports, "\n".join(reports[:5]) + "\n" + text[-4000:]
    assert f"fuzz {mode}:" in done.stdout, text[-2000:]
    return text


# -- the findings still open, with their reproducers ---------------------------------------------


def model_file(model: str, fmi: int) -> ModelFile:
    return ModelFile((S.standalone(model, fmi).resources / "armrobot_plant.bin").read_bytes())


def run_damaged(model: str, fmi: int, damage) -> str:
    """The text of a sanitized run of 20 short lives of an instance of the model file `damage`
    makes (a function of a ModelFile), '' if clean."""
    data = model_file(model, fmi)
    damage(data)
    folder = scratch_folder()
    try:
        (folder / "armrobot_plant.bin").write_bytes(data.bytes())
        done = fuzz(model, fmi, "model-use", 20, folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    text = done.stdout + done.stderr
    return "" if done.returncode == 0 and not any(r in text for r in REPORTS) else text


def driver_report(fmi: int, mode: str) -> str:
    """The text of a sanitized run of one of the driver's reproducing modes, '' if clean."""
    done = fuzz("kinarm-exo-4link", fmi, mode, 1)
    text = done.stdout + done.stderr
    return "" if done.returncode == 0 and not any(r in text for r in REPORTS) else text


def forces_count_is_huge(m: ModelFile) -> None:
    for side in (0, 1):
        for i in m.forces_count(side):
            m.values[i] = 1e300


def an_output_is_an_input(m: ModelFile) -> None:
    k = next(k for k in range(m.n_variables) if m.values[m.variable_field(k, CAUSALITY)] == 1.0)
    m.values[m.variable_field(k, CAUSALITY)] = 0.0


def a_range_more_in_the_blob(side: int):
    def damage(m: ModelFile) -> None:  # a range no state satisfies: initialisation refuses, naming it
        m.add_range_record(side, (0.0, 0.0, 0.0, 1.0, -1.0))
    return damage


def refused_set_state_moves_time(fmi: int) -> bool:
    """A setFMUState refused because its plant cannot be rebuilt (a start angle out of range in a
    state altered to need a rebuild) leaves the FMU at another time: the next doStep from the
    FMU's time before the call is refused."""
    from fmpy.fmi1 import FMICallException as Refused

    built = S.standalone("kinarm-exo-4link+arm", fmi)
    slave, _, _ = initialised(str(built.path), "restore", folder=str(built.folder))
    get, set_, serialize, deserialize = ((slave.getFMUState, slave.setFMUState, slave.serializeFMUState,
                                          slave.deserializeFMUState) if fmi == 3 else
                                         (slave.getFMUstate, slave.setFMUstate, slave.serializeFMUstate,
                                          slave.deSerializeFMUstate))
    try:
        for k in range(5):
            slave.doStep(k * S.H, S.H)
        blob = bytearray(serialize(get()))
        for k in range(5, 10):
            slave.doStep(k * S.H, S.H)
        # the FMU state's header, the unit's head (fmu/native/plant/unit.c StateHead), then one float64
        # per variable in value-reference order, 1, 2, ...
        assert sorted(v.vr for v in built.variables if v.vr) == list(range(1, len(built.variables) + (fmi == 2)))
        values = 24 + 80
        struct.pack_into("<d", blob, values + 8 * (built.vr("solver.step_size") - 1), 0.002)  # a rebuild
        struct.pack_into("<d", blob, values + 8 * (built.vr("robot.elbow.phi_start") - 1), 2.7)  # out of range
        altered = deserialize(bytes(blob))
        with pytest.raises(Refused):
            set_(altered)
        try:
            slave.doStep(10 * S.H, S.H)
            return False
        except Refused:
            return True
    finally:
        slave.freeInstance()


@functools.lru_cache(maxsize=None)
def open_findings() -> frozenset[str]:
    """The findings below whose reproducer still fails."""
    found = set()
    if driver_report(2, "empty-arrays") or driver_report(3, "empty-arrays"):
        found.add("null-empty-strings")
    if driver_report(2, "many-strings") or driver_report(3, "many-strings"):
        found.add("many-strings")
    if refused_set_state_moves_time(2) or refused_set_state_moves_time(3):
        found.add("restore-time")
    if run_damaged("kinarm-exo-4link+arm", 3, forces_count_is_huge):
        found.add("forces-count")
    if run_damaged("kinarm-exo-4link+arm", 3, an_output_is_an_input):
        found.add("input-count")
    if run_damaged("kinarm-exo-4link", 3, a_range_more_in_the_blob(0)):
        found.add("range-count")
    return frozenset(found)


def avoided() -> tuple[str, ...]:
    return tuple(f for f in ("null-empty-strings", "many-strings", "restore-time") if f in open_findings())


def protected(model: str, fmi: int) -> list[tuple[int, int]]:
    """The model file's bytes the model modes leave alone while their findings are open."""
    m, found, indices = model_file(model, fmi), open_findings(), []
    if "forces-count" in found:
        indices += [i for side in (0, 1) if m.sides[side] for i in m.forces_count(side)]
    if "input-count" in found:
        indices += [m.variable_field(k, CAUSALITY) for k in range(m.n_variables)]
    if "range-count" in found:
        for s in m.sides:
            if s:
                rec = s.vector_at + s.forces_end
                indices += [s.n_ranges_at, rec + 1 + 7 * int(m.values[rec])]
    return [m.byte_range(i) for i in indices]


FINDING_1 = ("fmu/native/plant/unit.c:588 unit_get_strings: memcpy(values, u->strings, 0) with values == NULL "
             "(fmi2GetString / fmi3GetString of no values into a NULL array) is undefined behaviour (C11 7.24.1: "
             "memcpy's pointers must be valid even for size 0); UBSan: 'null pointer passed as argument 1'. "
             "Fix: `if (n) memcpy(...)`, or return before it when n == 0")
FINDING_6 = ("fmu/native/plant/unit.c:586 unit_get_strings writes u->strings[i] for every i < n, but u->strings "
             "holds n_variables pointers (unit.c:149): fmi2GetString / fmi3GetString of more value references "
             "than the model has variables (the side asked for 25 times of the robot alone's 24 variables; FMI "
             "allows repeated value references) writes past the block (ASan heap-buffer-overflow WRITE). Found "
             "by the long run (ARMROBOT_FUZZ_SCALE=15, seed 99). Fix: grow u->strings to n when a call asks for "
             "more (they need live only until the next call)")
FINDING_2 = ("fmu/native/plant/unit.c:708 unit_restore sets u->time = time before build_plant (line 712) can "
             "fail; the failure path (line 713) puts the values back but not the time: a refused setFMUState "
             "moves the FMU to the state's time, and the next doStep from its own time is refused. Fix: keep "
             "the old time and restore it with the values")
FINDING_3 = ("fmu/native/plant/unit.c:217 build_plant: size_t forces = (size_t)v[s->forces_at] casts a model "
             "file value to size_t before anything checks it is a count (1e300 or -1 is undefined behaviour; "
             "UBSan float-cast-overflow). Fix: refuse unless it is an integer in [0, (forces_end - forces_at - "
             "1) / 11] (model.c read_side), or take the count from the loaded plant (reduced_force_count)")
FINDING_4 = ("fmu/native/plant/unit.c:659 unit_save (and held_inputs, line 355) read reduced_input(u->plant, k) "
             "for k < u->n_inputs, the model file's input variables, but the blob's INPUTS may be fewer: a model "
             "file declaring an output as an input (one value, causality 1 -> 0) reads past Reduced.inputs "
             "(plant/native/reduced.c:588; ASan heap-buffer-overflow). Fix: in build_plant, refuse a plant whose "
             "reduced_input_count / reduced_input_id differ from the input variables")
FINDING_5 = ("fmu/native/plant/unit.c:254-256 build_plant (and refuse_step, line 370) index the side's range "
             "names and shown ranges (s->ranges[i], VECTOR_RANGE(s, i)) by the blob's RANGES index, but nothing "
             "checks the blob has exactly the side's n_ranges records: one record more reads past u->vector "
             "(ASan heap-buffer-overflow, right side) or a NULL name (text.c:81, UBSan nonnull; a SEGV without "
             "it, left side). Fix: in build_plant, refuse a plant whose reduced_range_count differs from "
             "s->n_ranges")


@pytest.mark.parametrize("fmi", (2, 3))
def test_every_getter_and_setter_takes_no_values_with_null_arrays(fmi):
    assert driver_report(fmi, "empty-arrays") == ""


@pytest.mark.parametrize("fmi", (2, 3))
def test_a_string_asked_for_more_often_than_the_model_has_variables_is_given_every_time(fmi):
    assert driver_report(fmi, "many-strings") == ""


@pytest.mark.parametrize("fmi", (2, 3))
def test_a_refused_set_fmu_state_leaves_the_fmu_at_its_time(fmi):
    assert not refused_set_state_moves_time(fmi)


def test_a_model_file_whose_forces_count_is_no_count_is_refused_without_undefined_behaviour():
    assert run_damaged("kinarm-exo-4link+arm", 3, forces_count_is_huge) == ""


@pytest.mark.parametrize("fmi", (2, 3))
def test_a_model_file_declaring_an_output_an_input_is_refused_without_reading_out_of_bounds(fmi):
    assert run_damaged("kinarm-exo-4link+arm", fmi, an_output_is_an_input) == ""


@pytest.mark.parametrize("side", (0, 1), ids=("right", "left"))
def test_a_model_file_whose_blob_has_a_range_more_than_its_side_is_refused_without_a_crash(side):
    assert run_damaged("kinarm-exo-4link", 3, a_range_more_in_the_blob(side)) == ""


# -- the sanitizers work, the damaged-file editor is exact -------------------------------------


@pytest.mark.parametrize("what,report", [("heap", "heap-buffer-overflow"), ("overflow", "signed integer overflow"),
                                         ("leak", "detected memory leaks")])
def test_the_sanitizers_of_the_fuzz_build_report_what_they_are_for(what, report):
    """Negative controls: a clean run below means something."""
    done = fuzz("kinarm-exo-4link", 3, f"self-test-{what}", 1)
    assert done.returncode != 0 and report in done.stderr, done.stderr[-2000:]


def test_the_model_file_editor_reads_and_writes_the_file_unchanged():
    for model, fmi in FUZZED:
        data = (S.standalone(model, fmi).resources / "armrobot_plant.bin").read_bytes()
        assert ModelFile(data).bytes() == data


def test_an_intact_model_file_runs_clean_in_the_model_mode():
    """The reproducers' harness itself: the FMU's own model file, copied, gives no report."""
    assert run_damaged("kinarm-exo-4link+arm", 3, lambda m: None) == ""


# -- the fuzz runs -----------------------------------------------------------------------------


@pytest.mark.parametrize("model,fmi", CALLED, ids=[f"{m}-fmi{fmi}" for m, fmi in CALLED])
def test_random_call_sequences_of_every_fmi_function_give_errors_never_a_crash(model, fmi):
    done = fuzz(model, fmi, "calls", iterations(400), avoid=avoided())
    text = assert_clean(done, "calls")
    calls = int(text.split(" calls,")[0].rsplit(" ", 1)[1])
    assert calls > iterations(400) * 50  # the sequences ran, not just the instantiations


@pytest.fixture(scope="module")
def foreign_states(tmp_path_factory):
    """Serialized states of other FMUs: the other FMI version's and another model's (this driver
    family), and a Reference FMU's (fmpy), plus random bytes."""
    folder = tmp_path_factory.mktemp("foreign")
    blobs = {}
    for model, fmi in (("kinarm-exo-4link+arm", 2), ("kinarm-exo-4link+arm", 3), ("kinarm-exo-4link", 2),
                       ("kinarm-exo-4link", 3)):
        out = folder / f"{model.replace('+', '_')}-{fmi}.state"
        assert_clean(fuzz(model, fmi, "dump-state", 1, out), "dump-state")
        blobs[model, fmi] = out
    for fmi in (2, 3):
        reference = S.SHARED_TOOLS / "reference-fmus" / f"fmi{fmi}" / "BouncingBall.fmu"
        if reference.is_file():
            blobs["BouncingBall", fmi] = reference_state(reference, fmi, folder / f"bouncing-{fmi}.state")
    random = folder / "random.state"
    random.write_bytes(bytes((1103515245 * k + 12345) >> 16 & 0xFF for k in range(300)))
    blobs["random"] = random
    return blobs


def reference_state(fmu: Path, fmi: int, out: Path) -> Path:
    """A Reference FMU's state after one step, serialized by it."""
    from fmpy import extract

    with tempfile.TemporaryDirectory() as folder:
        slave, _, _ = initialised(str(fmu), "ball", folder=extract(str(fmu), unzipdir=folder))
        slave.doStep(0.0, 0.01)
        out.write_bytes(bytes(slave.serializeFMUState(slave.getFMUState()) if fmi == 3 else
                              slave.serializeFMUstate(slave.getFMUstate())))
        slave.terminate()
        slave.freeInstance()
    return out


@pytest.mark.parametrize("model,fmi", FUZZED, ids=ids)
def test_cut_altered_random_and_foreign_fmu_states_give_errors_never_a_crash(model, fmi, foreign_states):
    """Real states of every mode cut at every length and extended (with their header's length made to
    agree too), altered, random; states of the other FMI version, another model and a Reference FMU."""
    others = [p for key, p in foreign_states.items() if key != (model, fmi)]
    assert_clean(fuzz(model, fmi, "states", iterations(1500), "-", *others, avoid=avoided()), "states")


@pytest.fixture
def scratch():
    folder = scratch_folder()
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


@pytest.mark.parametrize("model,fmi", [("kinarm-exo-4link+arm", 3), ("kinarm-exo-4link", 2)],
                         ids=("kinarm-exo-4link+arm-fmi3", "kinarm-exo-4link-fmi2"))
def test_a_model_file_cut_anywhere_is_refused_or_runs_without_a_crash(model, fmi, scratch):
    """Every length of resources/armrobot_plant.bin, and every value count and string length with
    its header made to agree."""
    text = assert_clean(fuzz(model, fmi, "model-truncate", 1, scratch), "model-truncate")
    assert "instantiated" in text


@pytest.mark.parametrize("mode", ("model-flip", "model-values"))
@pytest.mark.parametrize("model,fmi", [("kinarm-exo-4link+arm", 2), ("kinarm-exo-4link+arm", 3), ("kinarm-exo-4link", 3)],
                         ids=("kinarm-exo-4link+arm-fmi2", "kinarm-exo-4link+arm-fmi3", "kinarm-exo-4link-fmi3"))
def test_a_model_file_with_changed_bytes_or_values_is_refused_or_runs_without_a_crash(model, fmi, mode, scratch):
    done = fuzz(model, fmi, mode, iterations(600), scratch, avoid=avoided(), protect=protected(model, fmi))
    assert_clean(done, mode)
