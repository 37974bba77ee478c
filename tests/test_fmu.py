"""The plant FMUs: validation by two checkers, two importers, FMI 2 vs 3, the in-process
plant, rollback, independence of instances, and the error statuses."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from armrobot.errors import ArmrobotError
from armrobot.fmu.builder import build_fmu
from armrobot.models import model
from armrobot.models.robots.params import bundled
from armrobot.plant.control import loads_from_outputs
from armrobot.plant.reduced_plant import ReducedPlant, ReducedStepper
from armrobot.plant.stepping import SteppingPlant
from armrobot.plant.replay import initial_state
from armrobot.plant.system import Plant

H, STEPS = 0.01, 200  # 2 s


def torque(t: float) -> tuple[float, float]:
    return 0.3 * math.sin(2 * math.pi * t), 0.1 * math.cos(2 * math.pi * t)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmus")
    out = {}
    for fmi in (2, 3):
        for arm in ("none", "passive", "active"):
            out[fmi, arm] = build_fmu("kinarm-exo-4link", folder / f"plant_fmi{fmi}_{arm}.fmu", arm=arm, fmi=fmi)
    return out


class Instance:
    """A co-simulation instance of either FMI version through fmpy, by variable name."""

    def __init__(self, path: Path, name: str = "plant", parameters: dict | None = None, initialize: bool = True):
        self.md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmi3 = self.md.fmiVersion.startswith("3")
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=extract(path), modelIdentifier=self.md.coSimulation.modelIdentifier,
                       instanceName=name)
        self.fmu.instantiate(loggingOn=True)
        try:
            if not self.fmi3:
                self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            for k, v in (parameters or {}).items():
                self.set(k, v)
            if initialize:
                self.fmu.exitInitializationMode()
        except FMICallException:
            self.fmu.freeInstance()
            raise

    def set(self, name, value):
        if isinstance(value, str):
            self.fmu.setString([self.vr[name]], [value])
        elif isinstance(value, bool):
            self.fmu.setBoolean([self.vr[name]], [value])
        else:
            (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)([self.vr[name]], [value])

    def get(self, *names):
        return (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)([self.vr[n] for n in names])

    def run(self, steps=STEPS, start=0):
        out = []
        for k in range(start, start + steps):
            t1, t2 = torque(k * H)
            self.set("robot.motor1.tau", t1)
            self.set("robot.motor2.tau", t2)
            self.fmu.doStep(k * H, H)
            out.append(self.get("robot.motor1.phi", "robot.motor2.phi", "robot.elbow.phi"))
        return np.array(out)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_every_variant_validates_with_fmpy_and_the_fmu_manipulation_toolbox(fmus):
    fmutool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    for key, path in fmus.items():
        assert validate_fmu(str(path)) == [], key
        report = subprocess.run([fmutool, "-input", str(path), "-check"], capture_output=True, text=True, timeout=120)
        text = report.stdout + report.stderr
        assert f"compliant with FMI-{key[0]}.0" in text and f"No semantic error against the FMI-{key[0]} standard" in text, text


def test_model_structure_and_units(fmus):
    md = read_model_description(fmus[2, "active"])
    names = {v.name for v in md.modelVariables}
    assert {"robot.motor1.tau", "arm.elv_angle.tau", "arm.elbow_flexion.tau", "robot.hand.x", "arm.pro_sup.phi",
            "arm.pro_sup.w", "interaction.force.z",
            "arm.subject.height", "side"} <= names
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert len(md.outputs) == len(outputs) and len(md.initialUnknowns) == len(outputs)
    assert all(u.dependencies == [] for u in md.outputs)
    assert all(len(u.dependencies) == sum(v.causality == "parameter" for v in md.modelVariables) for u in md.initialUnknowns)
    assert next(v for v in md.modelVariables if v.name == "robot.motor1.phi").unit == "rad"
    assert md.defaultExperiment.stepSize == "0.001" or float(md.defaultExperiment.stepSize) == 1e-3


def test_second_importer_libcosim_gives_fmpys_outputs(fmus):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    ex = CosimExecution.from_step_size(step_size=int(round(H * 1e9)))
    idx = ex.add_local_slave(local_slave=CosimLocalSlave(fmu_path=str(fmus[2, "none"]), instance_name="plant"))
    manipulator, observer = CosimManipulator.create_override(), CosimObserver.create_last_value()
    ex.add_manipulator(manipulator=manipulator)
    ex.add_observer(observer=observer)
    vr = {v.name.decode() if isinstance(v.name, bytes) else v.name: v.reference for v in ex.slave_variables(slave_index=idx)}
    cosim = []
    for k in range(STEPS):
        manipulator.slave_real_values(slave_index=idx, variable_references=[vr["robot.motor1.tau"], vr["robot.motor2.tau"]],
                                      values=list(torque(k * H)))
        ex.step()
        cosim.append(observer.last_real_values(slave_index=idx, variable_references=[
            vr["robot.motor1.phi"], vr["robot.motor2.phi"], vr["robot.elbow.phi"]]))
    fmpy = Instance(fmus[2, "none"])
    ours = fmpy.run()
    fmpy.close()
    assert np.abs(np.array(cosim) - ours).max() <= 1e-9
    assert np.abs(ours[:, 0]).max() > 0.1  # it moved


def test_fmi3_gives_the_fmi2_outputs(fmus):
    a, b = Instance(fmus[2, "none"]), Instance(fmus[3, "none"])
    np.testing.assert_allclose(b.run(), a.run(), rtol=0, atol=1e-12)
    assert b.fmu.getFloat64([0])[0] == pytest.approx(STEPS * H)  # FMI 3.0's time variable
    a.close(), b.close()


def test_outputs_are_valid_in_initialization_mode_and_after_terminate(fmus):
    md = read_model_description(fmus[2, "none"])
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmus[2, "none"]), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="init")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    assert fmu.getReal([vr["robot.motor2.phi"]])[0] == pytest.approx(math.pi / 2)
    fmu.setReal([vr["robot.elbow.phi_start"]], [1.2])  # a parameter set in Initialization Mode applies
    fmu.exitInitializationMode()
    assert fmu.getReal([vr["robot.elbow.phi"]])[0] == pytest.approx(1.2)
    fmu.setReal([vr["robot.motor1.tau"]], [0.4])
    fmu.doStep(0.0, 0.1)
    last = fmu.getReal([vr["robot.motor1.phi"]])[0]
    fmu.terminate()
    assert fmu.getReal([vr["robot.motor1.phi"]])[0] == last != 0.0
    fmu.freeInstance()


def test_parameters_that_rebuild_the_model_work_after_another_fmu_is_gone(fmus):
    """side and arm.subject.mass rebuild the plant: the FMU's motion under a motor torque is the
    in-process full (Exudyn) plant's of that side and subject, and differs from the built subject's."""
    from fmpy import simulate_fmu

    from armrobot.models import library
    from armrobot.models.arms.anthropometry import Subject
    from armrobot.api import forward

    simulate_fmu(str(fmus[2, "none"]), stop_time=0.01)  # unpacks, runs and deletes its folder
    push = np.array([(0.0, 0.5, 0.0), (1.0, 0.5, 0.0)],
                    dtype=[("time", float), ("robot.motor1.tau", float), ("robot.motor2.tau", float)])
    runs = {mass: simulate_fmu(str(fmus[2, "passive"]), stop_time=0.05, output_interval=1e-3, input=push,
                               start_values={"side": "left", "arm.subject.mass": mass}) for mass in (82.0, 90.0)}
    left = runs[90.0]
    assert left["time"][-1] == pytest.approx(0.05)
    assert left["robot.motor1.phi"][0] == pytest.approx(math.pi)  # left side: L1Ang = pi - shoulder
    t = left["time"]
    desc = library.model("kinarm-exo-4link+arm", "left", subject=Subject(mass=90.0), passive_moments=True)
    full = forward(desc, t, {"motor1": np.full(t.size, 0.5), "motor2": np.zeros(t.size)}, plant="full", max_step=1e-4)
    for m, angle in (("motor1", "L1Ang"), ("motor2", "L2Ang")):
        # measured 1.9e-9 and 3.6e-9 rad: the trapezoidal rule at 0.1 ms against RK4 at 1 ms
        assert np.abs(left[f"robot.{m}.phi"] - full[angle]).max() <= 2e-8, m
    # the heavier arm moves 5 % less in 50 ms (1.346e-3 against 1.416e-3 rad, 7.1e-5 apart)
    moved = {mass: r["robot.motor1.phi"][-1] - math.pi for mass, r in runs.items()}
    assert 0.0 < moved[90.0] < moved[82.0] - 5e-5


def _in_process(max_step: float, reduced: bool = False) -> np.ndarray:
    """Motor angles of the in-process stepping plant (or, with `reduced`, of the reduced plant,
    the FMUs' default) under the same held torques, one solver call per communication step."""
    plant = Plant(model("kinarm-exo-4link"))
    q, v = initial_state(plant, {"L1Ang": 0.0, "L2Ang": math.pi / 2})
    offset = plant.description.output("L2Ang").offset
    fast = ReducedStepper(ReducedPlant.of(plant), max_step) if reduced else SteppingPlant(plant, max_step)
    fast.set_state(q, v)
    motor, before = [], {}
    for k in range(STEPS):
        t1, t2 = torque(k * H)
        loads = loads_from_outputs(plant, {"robot.motor1.tau": t1, "robot.motor2.tau": t2})
        fast.set_loads(loads)
        fast.restart() if reduced else fast.restart(before)  # the inputs jump at every communication point
        before = loads
        fast.advance(H)
        q, _ = fast.state()
        motor.append([q[plant.index["shoulder"]], q[plant.index["crank"]] + offset])
    return np.array(motor)


def test_fmu_is_close_to_a_finer_in_process_integration(fmus):
    fmu = Instance(fmus[2, "none"])
    ours = fmu.run()
    fmu.close()
    # measured 4.3e-8 rad: the reference's own error (Exudyn's trapezoidal rule at 0.1 ms), where the
    # FMU's RK4 at 1 ms is 1.6e-14 from its own 0.1 ms run
    assert np.abs(_in_process(1e-4) - ours[:, :2]).max() <= 4e-7


@pytest.fixture(scope="module")
def full_plant_fmu(tmp_path_factory):
    """The robot-alone FMU holding the stepping plant (the default holds the reduced one)."""
    return build_fmu("kinarm-exo-4link", tmp_path_factory.mktemp("full") / "full.fmu", plant="full")


def test_the_stepping_plant_fmu_is_close_to_a_finer_integration_and_equals_it_stepped_alike(full_plant_fmu):
    fmu = Instance(full_plant_fmu)
    ours = fmu.run()
    fmu.close()
    # measured 8.8e-7 rad: the trapezoidal rule's error at 1 ms steps against its own at 0.1 ms
    assert np.abs(_in_process(1e-4) - ours[:, :2]).max() <= 5e-6
    np.testing.assert_array_equal(_in_process(1e-3), ours[:, :2])  # the same code, stepped alike: bit for bit


def test_fmu_equals_the_in_process_plant_stepped_alike(fmus):
    fmu = Instance(fmus[2, "none"])
    ours = fmu.run()
    fmu.close()
    assert np.abs(_in_process(1e-3, reduced=True) - ours[:, :2]).max() <= 1e-12


@pytest.mark.parametrize("fmi", [2, 3])
def test_rollback_and_serialised_state(fmus, fmi):
    f = Instance(fmus[fmi, "active"])
    f.run(steps=1)
    state = f.fmu.getFMUState() if f.fmi3 else f.fmu.getFMUstate()
    first = f.run(steps=2, start=1)
    (f.fmu.setFMUState if f.fmi3 else f.fmu.setFMUstate)(state)
    again = f.run(steps=2, start=1)
    np.testing.assert_array_equal(again, first)
    blob = (f.fmu.serializeFMUState if f.fmi3 else f.fmu.serializeFMUstate)(state)
    restored = (f.fmu.deserializeFMUState if f.fmi3 else f.fmu.deSerializeFMUstate)(blob)
    (f.fmu.setFMUState if f.fmi3 else f.fmu.setFMUstate)(restored)
    np.testing.assert_array_equal(f.run(steps=2, start=1), first)
    for s in (state, restored):
        (f.fmu.freeFMUState if f.fmi3 else f.fmu.freeFMUstate)(s)
    f.close()


def test_two_instances_are_independent_and_reset_works(fmus):
    a, b = Instance(fmus[2, "none"], "a"), Instance(fmus[2, "none"], "b")
    b.set("robot.motor1.tau", -0.5)
    b.fmu.doStep(0.0, 0.1)
    alone = Instance(fmus[2, "none"], "c")
    np.testing.assert_array_equal(a.run(steps=20), alone.run(steps=20))
    assert b.get("robot.motor1.phi")[0] < -1e-3
    a.fmu.reset()
    a.fmu.setupExperiment(startTime=0.0)
    a.fmu.enterInitializationMode()
    a.fmu.exitInitializationMode()
    assert abs(a.get("robot.motor1.phi")[0]) < 1e-12
    for x in (a, b, alone):
        x.close()


def _refused(call) -> int:
    with pytest.raises(FMICallException) as e:
        call()
    return e.value.status


def test_nan_input_gives_an_error_status_and_a_log_message(fmus, capfd):
    for fmi in (2, 3):
        f = Instance(fmus[fmi, "none"])
        assert _refused(lambda: f.set("robot.motor2.tau", float("inf"))) == 3  # fmi2Error / fmi3Error
        assert "robot.motor2.tau = inf is not a finite number" in capfd.readouterr().out
        assert _refused(lambda: f.set("robot.motor1.tau", float("nan"))) == 3
        assert "robot.motor1.tau = nan is not a finite number" in capfd.readouterr().out
        f.close()


def test_assembly_failure_gives_an_error_status_naming_the_coordinate(fmus, capfd):
    for fmi in (2, 3):
        # 143° at the elbow is beyond the arm's 130°: the coupled chain cannot assemble
        assert _refused(lambda: Instance(fmus[fmi, "active"], parameters={"robot.elbow.phi_start": 2.5})) == 3
        out = capfd.readouterr().out
        assert "the start angles put coordinate 'arm.elbow_flexion' at 143.2 deg, outside its range [0, 130]" in out


@pytest.mark.parametrize("fmi", [2, 3])
def test_unknown_and_out_of_range_parameters_give_error_statuses(fmus, capfd, fmi):
    for name, value, message in [("solver.step_size", 5.0, "solver.step_size = 5.0 is outside [1e-06, 0.1] s"),
                                 ("side", "middle", "side = 'middle': expected 'right' or 'left'"),
                                 ("robot.elbow.phi_start", -1.0, "robot.elbow.phi_start = -1.0 is outside")]:
        assert _refused(lambda: Instance(fmus[fmi, "none"], parameters={name: value})) == 3
        assert message in capfd.readouterr().out
    f = Instance(fmus[fmi, "none"])
    setter = f.fmu.setFloat64 if f.fmi3 else f.fmu.setReal
    assert _refused(lambda: setter([9999], [1.0])) == 3
    assert "no variable has value reference 9999" in capfd.readouterr().out
    assert _refused(lambda: setter([f.vr["robot.hand.x"]], [1.0])) == 3
    assert "'robot.hand.x' is not an input or parameter" in capfd.readouterr().out
    assert _refused(lambda: f.set("solver.step_size", 1e-3)) == 3  # parameters are fixed once initialised
    assert "fixed after initialisation" in capfd.readouterr().out
    f.close()
    # a refused parameter keeps the instance out of Step Mode, with the reason
    g = Instance(fmus[fmi, "none"], initialize=False)
    assert _refused(lambda: g.set("solver.step_size", 0.0)) == 3
    assert _refused(g.fmu.exitInitializationMode) == 3
    assert "parameter(s) solver.step_size refused" in capfd.readouterr().out
    g.fmu.freeInstance()


@pytest.fixture(scope="module")
def python_hosted(tmp_path_factory):
    """The same FMUs hosted by armrobot's Python (the reference of the standalone C ones)."""
    folder = tmp_path_factory.mktemp("hosted")
    return {(fmi, arm): build_fmu("kinarm-exo-4link", folder / f"hosted_fmi{fmi}_{arm}.fmu", arm=arm, fmi=fmi,
                                  platforms="host", runtime="python")
            for fmi in (2, 3) for arm in ("none", "active")}


def _instantiate_in_a_python(tmp_path, fmu: Path, case: str, guid: str) -> str:
    """What instantiating `fmu` in a fresh Python prints; case 'blocked' first makes exudyn and scipy
    unimportable (as if not installed; fmpy itself needs numpy)."""
    md = read_model_description(fmu)
    script = tmp_path / "run.py"
    script.write_text(f"""
import sys
if sys.argv[1] == "blocked":
    for name in ("exudyn", "scipy"):
        sys.modules[name] = None  # as if not installed
from fmpy.fmi2 import FMU2Slave
from fmpy import extract
fmu = FMU2Slave(guid=sys.argv[2], unzipDirectory=extract({str(fmu)!r}), modelIdentifier={md.coSimulation.modelIdentifier!r})
try:
    fmu.instantiate()
    print("instantiated")
except Exception as e:
    print("refused:", e)
""")
    run = subprocess.run([sys.executable, str(script), case, guid], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    return run.stdout


def test_the_standalone_fmu_needs_no_python_package_and_refuses_a_wrong_token(fmus, tmp_path):
    md = read_model_description(fmus[2, "none"])
    assert "instantiated" in _instantiate_in_a_python(tmp_path, fmus[2, "none"], "blocked", md.guid)
    out = _instantiate_in_a_python(tmp_path, fmus[2, "none"], "token", "{00000000-0000-0000-0000-000000000000}")
    assert "refused:" in out and "cannot instantiate: instantiation token" in out and "is not this FMU's" in out, out


def test_the_python_hosted_fmu_refuses_a_python_without_exudyn_and_a_wrong_token(python_hosted, tmp_path):
    fmu = python_hosted[2, "none"]
    md = read_model_description(fmu)
    for case, guid, message in [("blocked", md.guid, "lacks scipy, exudyn; install armrobot's runtime "
                                 "dependencies"), ("token", "{00000000-0000-0000-0000-000000000000}", "is not this FMU's")]:
        out = _instantiate_in_a_python(tmp_path, fmu, case, guid)
        assert "refused:" in out and "cannot instantiate" in out and message in out, out


def test_states_left_unfreed_do_not_harm_the_importer(fmus):
    for _ in range(3):
        f = Instance(fmus[2, "active"])
        f.run(steps=2)
        state = f.fmu.getFMUstate()
        f.fmu.deSerializeFMUstate(f.fmu.serializeFMUstate(state))
        assert _refused(lambda: f.set("robot.motor1.tau", float("nan"))) == 3
        f.close()  # states still held: they are plain memory of the binary's, freed or not
    assert np.isfinite(Instance(fmus[2, "none"]).run(steps=2)).all()


@pytest.fixture(scope="module")
def native_importer(tmp_path_factory) -> Path:
    """tests/native/fmi2_importer.c, compiled: an FMI 2.0 importer with no Python in its process."""
    exe = tmp_path_factory.mktemp("native") / "fmi2_importer"
    subprocess.run(["cc", "-std=c11", "-D_DEFAULT_SOURCE", "-O1", "-o", str(exe),
                    str(Path(__file__).parent / "native" / "fmi2_importer.c"), "-ldl", "-lm", "-lpthread"], check=True)
    return exe


def _unpacked(path: Path) -> tuple[Path, str, dict]:
    md = read_model_description(path)
    folder = Path(extract(path))
    return folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so", md.guid, {
        v.name: v.valueReference for v in md.modelVariables}


def test_an_importer_without_python_runs_the_fmu(fmus, native_importer):
    """The FMU binary starts the building Python's libpython and finds armrobot's
    dependencies in the recorded site-packages."""
    binary, guid, vr = _unpacked(fmus[2, "none"])
    refs = [str(vr[n]) for n in ("robot.motor1.tau", "robot.motor2.tau", "robot.motor1.phi", "robot.motor2.phi")]
    run = subprocess.run([str(native_importer), str(binary), (binary.parents[2] / "resources").as_uri(), guid, "50",
                          str(H), *refs], capture_output=True, text=True, timeout=300, env={"PATH": "/usr/bin:/bin"})
    assert run.returncode == 0, run.stderr
    native = np.loadtxt(run.stdout.splitlines())
    fmpy = Instance(fmus[2, "none"])
    np.testing.assert_allclose(native, fmpy.run(steps=50)[:, :2], rtol=0, atol=1e-12)
    fmpy.close()


def test_two_copies_starting_python_at_once_in_an_importer_without_python(fmus, native_importer):
    """Both copies of the binary would start an interpreter: one must wait for the other."""
    (a, guid, _), (b, _, _) = _unpacked(fmus[2, "none"]), _unpacked(fmus[2, "none"])
    for _ in range(3):
        run = subprocess.run([str(native_importer), "--parallel", str(a), (a.parents[2] / "resources").as_uri(), str(b),
                              (b.parents[2] / "resources").as_uri(), guid], capture_output=True, text=True,
                             timeout=300, env={"PATH": "/usr/bin:/bin"})
        assert run.returncode == 0, run.stderr


def test_a_name_that_is_not_utf8_and_the_last_successful_time_after_a_rollback(fmus):
    import ctypes

    binary, guid, vr = _unpacked(fmus[2, "none"])
    fmi = ctypes.CDLL(str(binary))
    fmi.fmi2Instantiate.restype = ctypes.c_void_p
    fmi.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_void_p,
                                    ctypes.c_int, ctypes.c_int]
    c = fmi.fmi2Instantiate(b"bad\xff\xfe", 1, guid.encode(), (binary.parents[2] / "resources").as_uri().encode(),
                            None, 0, 0)
    assert c  # the name is decoded with replacement characters, not a crash
    fmi.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    fmi.fmi2FreeInstance(c)
    f = Instance(fmus[2, "none"])
    f.run(steps=2)
    state = f.fmu.getFMUstate()
    f.run(steps=3, start=2)
    assert f.fmu.getRealStatus(2) == pytest.approx(5 * H)  # fmi2LastSuccessfulTime
    f.fmu.setFMUstate(state)
    assert f.fmu.getRealStatus(2) == pytest.approx(2 * H)
    f.fmu.freeFMUstate(state)
    f.close()


@pytest.mark.parametrize("example", ["fmu_with_fmpy.py", "fmu_with_libcosim.py"])
def test_the_readme_examples_run(fmus, example):
    script = Path(__file__).parents[1] / "examples" / example
    run = subprocess.run([sys.executable, str(script), str(fmus[2, "passive"])], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "t = 1.00" in run.stdout or "t = 1.000" in run.stdout, run.stdout


@pytest.mark.parametrize("fmi", [2, 3])
def test_friction_coefficients_are_tunable_between_steps(fmus, fmi):
    friction = {"robot.friction.enabled": True}
    same, tuned = (Instance(fmus[fmi, "none"], parameters=friction) for _ in range(2))
    before = same.run(steps=50), tuned.run(steps=50)
    np.testing.assert_array_equal(*before)
    state = tuned.fmu.getFMUState() if fmi == 3 else tuned.fmu.getFMUstate()
    tuned.set("robot.motor1.friction.viscous", 2.0)  # 70 times the default: motor 1 slows
    slowed, plain = tuned.run(steps=50, start=50), same.run(steps=50, start=50)
    assert np.abs(slowed[-1, 0] - slowed[0, 0]) < 0.5 * np.abs(plain[-1, 0] - plain[0, 0])
    (tuned.fmu.setFMUState if fmi == 3 else tuned.fmu.setFMUstate)(state)  # back to the old coefficient
    np.testing.assert_array_equal(tuned.run(steps=50, start=50), plain)
    (tuned.fmu.freeFMUState if fmi == 3 else tuned.fmu.freeFMUstate)(state)
    assert read_model_description(fmus[fmi, "none"]).modelVariables[
        tuned.vr["robot.motor1.friction.viscous"] - (0 if fmi == 3 else 1)].variability == "tunable"
    same.close(), tuned.close()


def test_every_output_equals_an_independent_evaluation_of_the_same_state(fmus):
    """The standalone FMU's outputs (the reduced plant's exact map in C) after three steps under
    motor and arm torques, each against what does not share the C code or its map: the motor angles
    and speeds define the state; the robot's joint angles by their definitions (shoulder = L1Ang,
    elbow = L2Ang - L1Ang); the hand rest by the planar closed form L1 (cos, sin) L1Ang + L2 (cos,
    sin) L2Ang; every arm coordinate and rate by the full plant's Newton assembly of its loops (and
    its velocity solve); the weld wrench by the full (Exudyn) DAE's multipliers under the same loads."""
    from armrobot.models import library
    from armrobot.plant import channels
    from armrobot.plant.assembly import Assembler
    from armrobot.plant.dynamics import state_multipliers, weld_wrench

    f = Instance(fmus[2, "active"])
    arm = {"arm.elv_angle": 0.4, "arm.elbow_flexion": -0.2}
    for name, value in arm.items():
        f.set(f"{name}.tau", value)
    f.run(steps=3)
    names = [v.name for v in f.md.modelVariables if v.causality == "output"]
    out = dict(zip(names, f.get(*names)))
    motors = dict(zip(("robot.motor1", "robot.motor2"), f.get("robot.motor1.tau", "robot.motor2.tau")))
    f.close()
    desc = library.model("kinarm-exo-4link+arm")  # the FMU's build: right side, the default subject
    plant = Plant(desc)
    a1, a2, w1, w2 = (out[f"robot.motor{k}.{x}"] for x in ("phi", "w") for k in (1, 2))
    assert abs(out["arm.elbow_flexion.w"]) > 1e-3 and abs(w1) > 1e-3  # it moves: no start values
    assert (out["robot.shoulder.phi"], out["robot.shoulder.w"]) == (a1, w1)
    assert out["robot.elbow.phi"] == pytest.approx(a2 - a1, abs=1e-15)  # measured 8.9e-16
    assert out["robot.elbow.w"] == pytest.approx(w2 - w1, abs=1e-15)
    lengths = desc.metadata["robot"]["parameters"]
    hand = (lengths["L1"] * math.cos(a1) + lengths["L2"] * math.cos(a2),
            lengths["L1"] * math.sin(a1) + lengths["L2"] * math.sin(a2))
    assert (out["robot.hand.x"], out["robot.hand.y"]) == pytest.approx(hand, abs=5e-15)  # measured 2.8e-16 m
    values = channels.coordinates_from_angles(desc, {"robot.L1Ang": a1, "robot.L2Ang": a2})
    assembler = Assembler(plant, list(values))
    q, _ = assembler.positions(np.array(list(values.values())))
    rates = channels.coordinate_rates(desc, {"robot.L1Ang": w1, "robot.L2Ang": w2})
    v = assembler.velocities(q, np.array([rates[n] for n in values]))
    arm_outputs = [n for n in names if n.startswith("arm.")]
    assert len(arm_outputs) == 14
    for name in arm_outputs:
        coordinate, quantity = name.rsplit(".", 1)
        x = (q if quantity == "phi" else v)[plant.index[coordinate]]
        # measured 1.6e-13 rad (Newton's last step), 2.9e-15 rad/s
        assert out[name] == pytest.approx(x, abs=2e-12 if quantity == "phi" else 5e-14), name
    plant.set_loads({**motors, **arm})  # right side: Kinarm's torques are the motors' own loads
    force, torque, _ = weld_wrench(plant, q, state_multipliers(plant, q, v), "interaction")
    plant.set_loads({})
    assert np.linalg.norm(force) > 10.0  # the hand rest carries the arm (10.9 N)
    for axis, (F, M) in zip("xyz", zip(force, torque)):
        # measured 2.8e-9 N and 1.1e-9 N·m: the assembled positions' 1.6e-13 rad through the multipliers
        assert out[f"interaction.force.{axis}"] == pytest.approx(F, abs=3e-8), axis
        assert out[f"interaction.torque.{axis}"] == pytest.approx(M, abs=1e-8), axis


@pytest.mark.parametrize("fmi", [2, 3])
def test_arm_torque_inputs_act_as_the_motor_torques_of_the_same_virtual_work(fmus, fmi):
    """The active FMU's arm torques against the robot's own inputs, not through loads_from_outputs: on
    the coupled 4-link the arm's elevation plane turns with the upper link (elv_angle = L1Ang + c) and
    its elbow with the robot's (elbow_flexion = L2Ang - L1Ang + c), so by virtual work torques (e, f)
    on them are the motor torques (e - f, f) (each conjugate to its Kinarm angle)."""
    runs = []
    for arm, motors in (((0.4, -0.25), (0.0, 0.0)), ((0.0, 0.0), (0.4 + 0.25, -0.25))):
        f = Instance(fmus[fmi, "active"])
        rows = []
        for k in range(40):
            t1, t2 = torque(k * H)
            f.set("arm.elv_angle.tau", arm[0])
            f.set("arm.elbow_flexion.tau", arm[1])
            f.set("robot.motor1.tau", t1 + motors[0])
            f.set("robot.motor2.tau", t2 + motors[1])
            f.fmu.doStep(k * H, H)
            rows.append(f.get("robot.motor1.phi", "robot.motor2.phi", "arm.elbow_flexion.phi", "arm.elv_angle.w"))
        f.close()
        runs.append(np.array(rows))
    alone = Instance(fmus[fmi, "active"])
    plain = alone.run(steps=40)
    alone.close()
    pushed, same = runs
    assert np.abs(pushed[:, :2] - plain[:, :2]).max() > 0.1  # rad: the arm's torques move the robot (0.15 rad)
    # measured 1.4e-17 apart (rad, rad/s): the same generalised loads, summed in another order
    assert np.abs(pushed - same).max() <= 1e-13


def test_solver_step_size_sets_the_error_with_rk4s_fourth_order(fmus):
    """solver.step_size splits a 20 ms communication step into internal RK4 steps: against a run at
    20 µs the error falls 16-fold per halving (measured 15.4 to 15.8, from 2.3e-8 rad at 20 ms)."""
    def run(step_size: float, h: float = 0.02) -> np.ndarray:
        f = Instance(fmus[2, "none"], parameters={"solver.step_size": step_size, "robot.shoulder.w_start": 2.0})
        rows = []
        for k in range(15):
            f.set("robot.motor1.tau", 0.5 * math.sin(6.0 * k * h))
            f.set("robot.motor2.tau", -0.3)
            f.fmu.doStep(k * h, h)
            rows.append(f.get("robot.motor1.phi", "robot.motor2.phi"))
        f.close()
        return np.array(rows)

    reference = run(2e-5)
    assert np.ptp(reference, axis=0).min() > 0.1  # rad: both motors move
    errors = [np.abs(run(s) - reference).max() for s in (0.02, 0.01, 0.005)]
    assert 1e-8 < errors[0] < 1e-7
    for coarse, fine in zip(errors, errors[1:]):
        assert 13.0 < coarse / fine < 18.0, errors


def test_solver_assembly_tolerance_bounds_the_start_where_the_full_plant_assembles(fmus, full_plant_fmu):
    """The stepping (full) plant assembles its parallelogram at the start to solver.assembly_tolerance
    (m): its elbow is off the exact elbow = L2Ang - L1Ang by at most 20 rad/m times it (measured 8.1e-4
    rad at 1e-3 m, 6.7e-6 at 1e-4 to 1e-6 m, 4.6e-12 at 1e-10, 8.9e-16 at 1e-14), and a loose tolerance
    no longer reads as a folded parallelogram (it did for every tolerance from 1e-6 m up). The
    reduced plant's exact map does not assemble: its start is the same at every tolerance."""
    start = {"robot.shoulder.phi_start": 0.3, "robot.elbow.phi_start": 1.2}
    names = ["robot.motor1.phi", "robot.motor2.phi", "robot.elbow.phi", "robot.hand.x", "robot.hand.y"]
    errors, reduced = {}, []
    for tolerance in (1e-3, 1e-4, 1e-6, 1e-10, 1e-14):
        f = Instance(full_plant_fmu, parameters={**start, "solver.assembly_tolerance": tolerance})
        a1, a2, elbow, *_ = f.get(*names)
        f.close()
        errors[tolerance] = abs(elbow - (a2 - a1))
        assert errors[tolerance] <= 20.0 * tolerance, (tolerance, errors[tolerance])
        g = Instance(fmus[2, "none"], parameters={**start, "solver.assembly_tolerance": tolerance})
        reduced.append(g.get(*names))
        g.close()
    assert errors[1e-3] > 1e-4 and errors[1e-14] < 1e-14  # the tolerance acts where it is loose
    assert all(r == reduced[0] for r in reduced) and reduced[0][2] == pytest.approx(1.2, abs=1e-15)
