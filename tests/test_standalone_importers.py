"""The standalone plant FMU in importers nobody here wrote, none of which needs Python for it:
OMSimulator's command line and its C API (../shared/tools/omsimulator), libcosim (libcosimpy),
and fmpy in a fresh virtual environment that holds fmpy and nothing else.

Each importer's outputs are held to fmpy's run in the test venv (tests/fmpy_run.py): within
1e-12 at every step, and bit for bit where fmpy steps as the importer does. The importers do
not all step identically: OMSimulator's fixed-step master sums its time and steps over
(t + h) - t, libcosim over differences of integer nanoseconds, which differ from h = 1 ms in
the last bit; fmpy reproduces each clock (fmpy_run.CLOCKS), and then the bits must agree.
"""

from __future__ import annotations

import importlib.metadata
import json
import subprocess
import sys
from pathlib import Path

import pytest

from . import standalone_fmus as S
from .fmpy_run import communication_points

IMPORTER_CASES = [(m, fmi) for m in ("kinarm-exo-4link", "kinarm-exo-4link+arm") for fmi in (2, 3)]
ids = [f"{m}-fmi{fmi}" for m, fmi in IMPORTER_CASES]
needs_omsimulator = pytest.mark.skipif(not (S.OMSIMULATOR / "bin" / "OMSimulator").is_file(),
                                       reason="OMSimulator (../shared/tools/omsimulator) is absent")


def assert_same_motion(got, built: S.Built, exact_clock: str, driven: bool = True, steps: int = S.STEPS):
    """`got` (rows of every output) equals fmpy's run bit for bit when fmpy steps on the
    importer's clock, and fmpy's own run within 1e-12."""
    same_clock = S.reference(built.model, built.fmi, steps, exact_clock, driven)
    assert S.largest_difference(got, same_clock) == 0.0
    assert S.largest_difference(got, S.reference(built.model, built.fmi, steps, "multiples", driven)) <= 1e-12


def moved(rows, built: S.Built) -> float:
    k = built.names("output").index("robot.motor1.phi")
    return max(abs(r[k] - rows[0][k]) for r in rows)


def initialised_libraries(ld_debug: str) -> set[str]:
    """The shared libraries the dynamic loader initialised in a process run with LD_DEBUG=libs
    (those it was started with and those it dlopened, e.g. an FMU's binary and what it needs)."""
    return {line.split("calling init:")[1].strip() for line in ld_debug.splitlines() if "calling init:" in line}


def assert_loaded_without_python(ld_debug: str, built: S.Built) -> None:
    loaded = initialised_libraries(ld_debug)
    assert any(p.endswith(f"/{built.identifier}.so") for p in loaded), sorted(loaded)
    assert not [p for p in loaded if "python" in p or "exudyn" in p or "numpy" in p], sorted(loaded)


# -- OMSimulator's command line ---------------------------------------------------------------


def read_omsimulator_mat(path: Path) -> dict[str, list[float]]:
    """Time-varying signals of an OMSimulator result file (Dymola's MAT v4 layout, binTrans), in full precision;
    a time OMSimulator records twice (before and after an event iteration) keeps its last sample."""
    from scipy.io import loadmat

    m = loadmat(str(path), chars_as_strings=False)
    names = ["".join(m["name"][:, i]).rstrip() for i in range(m["name"].shape[1])]
    info = m["dataInfo"]
    signals = {}
    for i, name in enumerate(names):  # the time-varying ones (data_2; data_1 holds the parameters)
        matrix, column = int(info[0, i]) or 2, int(info[1, i])
        if matrix == 2:
            signals[name] = list(m["data_2"][abs(column) - 1] * (1 if column > 0 else -1))
    last = {t: k for k, t in enumerate(signals["time"])}
    return {n: [v[k] for k in sorted(last.values())] for n, v in signals.items()}


def omsimulator_alone(fmu: Path, fmi: int, cwd: Path, *options: str) -> subprocess.CompletedProcess:
    """OMSimulator's command line on one FMU, with an empty environment but LD_DEBUG=libs."""
    workaround = ["--algLoopSolver=fixedpoint"] if fmi == 3 else []  # OMSimulator's FMI 3 InitialUnknown bug
    done = S.run([S.OMSIMULATOR / "bin" / "OMSimulator", fmu, *options, *workaround], cwd=cwd,
                 env={"LD_DEBUG": "libs"})
    assert done.returncode == 0 and "error" not in done.stdout.lower(), done.stdout[-3000:]
    return done


@needs_omsimulator
def test_the_loaded_library_check_sees_the_python_hosted_fmu_load_libpython(tmp_path):
    """The check of the tests below is not vacuous: the Python-hosted FMU loads libpython, exudyn
    and numpy into OMSimulator."""
    from armrobot.fmu.builder import build_fmu

    fmu = build_fmu("kinarm-exo-4link", tmp_path / "hosted.fmu", fmi=2, platforms="host", runtime="python")
    loaded = initialised_libraries(omsimulator_alone(fmu, 2, tmp_path, "--stopTime=0.002", "--resultFile=r.mat").stderr)
    assert [p for p in loaded if "libpython" in p] and [p for p in loaded if "exudyn" in p], sorted(loaded)


@needs_omsimulator
@pytest.mark.parametrize("model", S.MODELS)
@pytest.mark.parametrize("fmi", (2, 3))
def test_omsimulator_command_line_runs_the_fmu_alone_as_fmpy_does(model, fmi, tmp_path):
    """`OMSimulator MODEL.fmu --stopTime=1 --resultFile=r.mat`: the FMU alone with its start values
    and no input (the passive arm falls under gravity; the robot alone stays at rest), recorded at
    every 1 ms step in full precision (.mat; the .csv keeps 12 digits)."""
    built = S.standalone(model, fmi)
    steps = 1000
    done = omsimulator_alone(built.path, fmi, tmp_path, "--stopTime=1", "--stepSize=0.001", "--resultFile=r.mat")
    assert_loaded_without_python(done.stderr, built)
    signals = read_omsimulator_mat(tmp_path / "r.mat")
    # its clock: the summed steps, each 1 ms, but the last, which ends at the stop time exactly
    times = [t for t, _ in communication_points(S.H, steps, "accumulated")] + [1.0]
    assert signals["time"] == times
    got = [[signals[n][k] for n in built.names("output")] for k in range(1, steps + 1)]
    assert_same_motion(got[:-1], built, "accumulated", driven=False, steps=steps - 1)
    assert S.largest_difference(got, S.reference(model, fmi, steps, "multiples", False)) <= 1e-12
    if model.endswith("+arm"):
        assert moved(got, built) > 1e-4


# -- OMSimulator's C API --------------------------------------------------------------------


@pytest.fixture(scope="module")
def oms_run(tmp_path_factory):
    if not (S.OMSIMULATOR / "lib" / "x86_64-linux-gnu" / "libOMSimulator.so").is_file():
        pytest.skip("OMSimulator (../shared/tools/omsimulator) is absent")
    lib = S.OMSIMULATOR / "lib" / "x86_64-linux-gnu"
    return S.compile_c([S.NATIVE / "oms_run.c"], tmp_path_factory.mktemp("oms") / "oms_run",
                       f"-I{S.OMSIMULATOR / 'include'}", libraries=(f"-L{lib}", "-lOMSimulator", f"-Wl,-rpath,{lib}"))


@pytest.mark.parametrize("model,fmi", IMPORTER_CASES, ids=ids)
def test_omsimulator_c_api_steps_the_fmu_as_fmpy_does_with_no_python_in_the_process(oms_run, model, fmi, tmp_path):
    """A C program over libOMSimulator, run with an empty environment (but LD_DEBUG): parameters
    set, inputs set before every oms_doStep, every output read after it."""
    built = S.standalone(model, fmi)
    exp = S.write_experiment(built, S.experiment(built), tmp_path / "experiment.txt")
    done = S.run([oms_run, built.path, exp, tmp_path, int(fmi == 3)], env={"LD_DEBUG": "libs"}, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "python-mapped 0" in done.stdout.splitlines()
    assert_loaded_without_python(done.stderr, built)
    got = S.rows_of(done.stdout)
    assert_same_motion(got, built, "accumulated")
    assert moved(got, built) > 1e-3


# -- libcosim ---------------------------------------------------------------------------------


@pytest.mark.parametrize("model", ("kinarm-exo-4link", "kinarm-exo-4link+arm"))
def test_libcosim_steps_the_fmi2_fmu_as_fmpy_does(model):
    """libcosim's fixed-step algorithm with one slave: parameters as initial values, inputs through
    an override manipulator before each step, outputs from a last-value observer. (libcosim has
    no FMI 3.0 yet: open-simulation-platform/libcosim#741; it crashes on loading any FMI 3 FMU,
    the Reference FMUs' too.)"""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    built = S.standalone(model, 2)
    exp = S.experiment(built)
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=round(S.H * 1e9))
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(built.path), instance_name="plant"))
    manipulator, observer = CosimManipulator.create_override(), CosimObserver.create_last_value()
    execution.add_manipulator(manipulator=manipulator)
    execution.add_observer(observer=observer)
    vr = {v.name.decode(): v.reference for v in execution.slave_variables(slave_index=index)}
    for name, value in exp["parameters"].items():
        initial = execution.boolean_initial_value if isinstance(value, bool) else execution.real_initial_value
        assert initial(slave_index=index, variable_reference=vr[name], value=value)
    got = []
    for row in exp["table"]:
        assert manipulator.slave_real_values(slave_index=index, variable_references=[vr[n] for n in exp["inputs"]],
                                             values=[float.fromhex(x) for x in row])
        assert execution.step()
        got.append(observer.last_real_values(slave_index=index, variable_references=[vr[n] for n in exp["outputs"]]))
    assert execution.status().current_time == round(S.STEPS * S.H * 1e9)
    assert_same_motion(got, built, "nanoseconds")


# -- fmpy in a fresh virtual environment ---------------------------------------------------------


@pytest.fixture(scope="module")
def fmpy_alone(tmp_path_factory):
    """A virtual environment with fmpy (this venv's version) and its own dependencies only."""
    folder = tmp_path_factory.mktemp("fmpy-alone")
    venv = folder / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, capture_output=True, timeout=300)
    python = venv / "bin" / "python"
    version = importlib.metadata.version("fmpy")
    install = S.run([python, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", f"fmpy=={version}"],
                    timeout=900)
    if install.returncode != 0:
        pytest.skip(f"fmpy {version} cannot be installed in a fresh venv here: {install.stderr.strip()[-300:]}")
    listed = S.run([python, "-m", "pip", "list", "--format=freeze", "--disable-pip-version-check"])
    installed = {line.split("==")[0].lower() for line in listed.stdout.split()}
    return python, installed, folder


@pytest.mark.parametrize("model,fmi", IMPORTER_CASES, ids=ids)
def test_fmpy_in_a_fresh_venv_with_fmpy_alone_runs_the_fmu_as_the_test_venv_does(fmpy_alone, model, fmi, tmp_path):
    """No armrobot, exudyn or scipy there, nor in the process; the FMU maps no libpython."""
    python, installed, folder = fmpy_alone
    assert "fmpy" in installed and not installed & {"armrobot", "exudyn", "scipy", "opensim"}, installed
    built = S.standalone(model, fmi)
    exp = tmp_path / "experiment.json"
    exp.write_text(json.dumps(S.experiment(built)))
    script = Path(S.__file__).with_name("fmpy_run.py")
    done = S.run([python, "-I", script, built.path, exp], cwd=folder,
                 env={"PATH": "/usr/bin:/bin", "HOME": str(folder)})
    assert done.returncode == 0, done.stderr[-3000:]
    out = S.json_rows(done.stdout)
    assert not {m.split(".")[0] for m in out["modules"]} & {"armrobot", "exudyn", "scipy"}
    loaded = out["mapped_while_running"]
    assert any(p.endswith(f"{built.identifier}.so") for p in loaded), loaded
    assert not [p for p in loaded if "libpython" in p or "exudyn" in p], loaded
    assert S.largest_difference(out["rows"], S.reference(model, fmi)) == 0.0


def test_the_fmu_binary_needs_only_the_c_library():
    """The ELF's own needs (readelf -d): libc, libm, libdl; no libpython, no path of the build machine."""
    for fmi in (2, 3):
        built = S.standalone("kinarm-exo-4link+arm", fmi)
        done = S.run(["readelf", "-d", built.binary])
        needed = {line.split("[")[1].rstrip("]") for line in done.stdout.splitlines() if "(NEEDED)" in line}
        assert needed <= {"libm.so.6", "libc.so.6", "libdl.so.2"}, needed
        assert needed and "RPATH" not in done.stdout and "RUNPATH" not in done.stdout
