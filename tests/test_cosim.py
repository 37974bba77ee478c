"""The co-simulation master: FMU and Python controllers give the same trajectory, Jacobi
equals libcosim, SSP systems run in three masters and round-trip, a foreign FMU runs,
every bad system is refused before the first step, NaN and refused steps stop the run."""

from __future__ import annotations

import math
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.controllers.pd import PD
from armrobot.controllers.table import minimum_jerk_reference
from armrobot.cosim.master import simulate
from armrobot.cosim.ssp import open_ssp, write_ssp
from armrobot.cosim.system import FMU, PYTHON, ComponentSpec, Connection, CosimError, System
from armrobot.cosim.wiring import system_of
from armrobot.fmu.builder import build_fmu
from armrobot.fmu.archive import fmi_headers
from armrobot.fmu.controllers import build_controller_fmu

MOTORS = ("motor1", "motor2")
REFERENCE = minimum_jerk_reference((0.0, math.pi / 2), (0.3, 1.2), duration=0.3)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cosim")
    out = {}
    for fmi in (2, 3):
        out["plant", fmi] = build_fmu("kinarm-exo-4link", folder / f"plant{fmi}" / "plant.fmu", fmi=fmi)
        out["pd", fmi] = build_controller_fmu(PD(REFERENCE, kp=40.0, kd=1.5), folder / f"plant{fmi}" / "pd.fmu",
                                              fmi)
    return out


def wired(controller: str, plant="plant") -> list[Connection]:
    out = []
    for m in MOTORS:
        out += [Connection((plant, f"robot.{m}.{s}"), (controller, f"robot.{m}.{s}")) for s in ("phi", "w")]
        out.append(Connection((controller, f"robot.{m}.tau"), (plant, f"robot.{m}.tau")))
    return out


def pd_system(plant: Path, controller, kind=FMU, parameters=None) -> System:
    return System("reach", [ComponentSpec("plant", str(plant), FMU, parameters or {}),
                            ComponentSpec("pd", controller, kind)], wired("pd"))


@pytest.mark.parametrize("fmi", (2, 3))
def test_pd_fmu_and_python_pd_give_the_same_trajectory(fmus, fmi):
    a = simulate(pd_system(fmus["plant", fmi], str(fmus["pd", fmi])), 0.3, 0.001)
    b = simulate(pd_system(fmus["plant", fmi], PD(REFERENCE, kp=40.0, kd=1.5), PYTHON), 0.3, 0.001)
    for m in MOTORS:
        phi = a.column(f"plant.robot.{m}.phi")
        assert np.max(np.abs(phi - b.column(f"plant.robot.{m}.phi"))) < 1e-9
        assert np.ptp(phi) > 0.05  # it moved
    assert a.times[0] == 0.0 and a.times[-1] == 0.3 and a.times.size == 301


def test_the_controller_starts_from_the_plants_initial_angles(fmus):
    start = {"robot.shoulder.phi_start": 0.2}
    result = simulate(pd_system(fmus["plant", 2], PD(REFERENCE, kp=40.0, kd=1.5), PYTHON, start), 0.01, 0.001)
    assert result.column("plant.robot.motor1.phi")[0] == pytest.approx(0.2)
    # tau1(0) = kp (ref(0) - 0.2) + kd (0 - 0): the plant's angle, not the start value 0 of the input
    assert result.column("pd.robot.motor1.tau")[0] == pytest.approx(40.0 * (0.0 - 0.2), abs=1e-12)


def test_jacobi_equals_libcosim_and_fmpy_runs_the_system_as_a_jacobi_loop_from_zero(fmus, tmp_path):
    from fmpy.ssp.simulation import simulate_ssp
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    ssp = write_ssp(system_of([fmus["plant", 2], fmus["pd", 2]], name="reach"), tmp_path / "reach.ssp")
    with open_ssp(ssp) as system:
        ours = simulate(system, 1.0, 0.001, ordering="jacobi")
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=1_000_000)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(slave_index=index["plant"])}
    execution.simulate_until(target_time=1_000_000_000)
    theirs = observer.last_real_values(slave_index=index["plant"],
                                       variable_references=[refs[f"robot.{m}.phi"] for m in MOTORS])
    for m, value in zip(MOTORS, theirs):
        assert abs(ours.column(f"plant.robot.{m}.phi")[-1] - value) < 1e-9
    fmpy_run = simulate_ssp(str(ssp), stop_time=0.3, step_size=0.001)
    # fmpy starts every connection at zero: its first torque is the PD law on zero angles at t = h,
    # kp L2(h) + kd L2'(h) with L2 the minimum-jerk motor 2 reference from π/2 to 1.5 rad over 0.3 s
    x = 0.001 / 0.3
    shape, rate = x**3 * (10 - 15 * x + 6 * x**2), (30 * x**2 - 60 * x**3 + 30 * x**4) / 0.3
    first = 40.0 * (math.pi / 2 + (1.5 - math.pi / 2) * shape) + 1.5 * (1.5 - math.pi / 2) * rate
    assert fmpy_run["pd.robot.motor2.tau"][0] == pytest.approx(first, rel=1e-12)
    assert abs(ours.column("pd.robot.motor2.tau")[0]) < 1e-12  # ours starts from the plant's outputs
    # the whole trajectory: what a hand-written Jacobi loop of the two FMUs in fmpy gives, every
    # connection starting at zero, the time summed step by step as fmpy sums it
    loop = _jacobi_from_zero(fmus["plant", 2], fmus["pd", 2], 0.3, 0.001)
    for name, column in loop.items():
        assert len(column) == len(fmpy_run) == 300
        assert np.array_equal(fmpy_run[name], column), name
    assert np.ptp(fmpy_run["plant.robot.motor1.phi"]) > 0.1  # it moved


def _jacobi_from_zero(plant: Path, controller: Path, stop: float, h: float) -> dict[str, np.ndarray]:
    """The plant and the PD FMU stepped in fmpy by hand: each step sets every input from the
    outputs of the step before (zero before the first), steps both, reads the outputs."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    slaves, refs = {}, {}
    for name, path in (("plant", plant), ("pd", controller)):
        md = read_model_description(str(path))
        refs[name] = {v.name: v.valueReference for v in md.modelVariables}
        slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName=name)
        slave.instantiate()
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        slaves[name] = slave
    wires = [(("plant", f"robot.{m}.{x}"), ("pd", f"robot.{m}.{x}")) for m in MOTORS for x in ("phi", "w")]
    wires += [(("pd", f"robot.{m}.tau"), ("plant", f"robot.{m}.tau")) for m in MOTORS]
    value = {end: 0.0 for _, end in wires}
    rows, t = {f"{c}.{n}": [] for (c, n), _ in wires}, 0.0
    while t < stop:
        for (c, n), v in value.items():
            slaves[c].setReal([refs[c][n]], [v])
        for slave in slaves.values():
            slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        for (c, n), end in wires:
            value[end] = slaves[c].getReal([refs[c][n]])[0]
            rows[f"{c}.{n}"].append(value[end])
        t += h
    for slave in slaves.values():
        slave.terminate()
        slave.freeInstance()
    return {k: np.array(v) for k, v in rows.items()}


def test_write_read_write_is_identical(fmus, tmp_path):
    system = system_of([fmus["plant", 3], fmus["pd", 3]], name="s", stop_time=0.5, step_size=0.001)
    system.components.append(ComponentSpec("passive", "armrobot.controllers.torques:Passive", PYTHON,
                                           {"outputs": "robot.motor1.tau"}, step_size=0.004))
    system.components[0].parameters = {"robot.shoulder.phi_start": 0.1, "robot.friction.enabled": True}
    first = write_ssp(system, tmp_path / "a.ssp")
    with open_ssp(first, allow_python=["armrobot.controllers.torques"]) as again:
        assert again.components[-1].step_size == 0.004 and again.step_size == 0.001 and again.stop_time == 0.5
        assert again.components[-1].parameters == {"outputs": "robot.motor1.tau"}
        assert again.components[0].parameters == {"robot.shoulder.phi_start": 0.1, "robot.friction.enabled": True}
        second = write_ssp(again, tmp_path / "b.ssp")  # the FMUs now come from the extracted copies
    assert first.read_bytes() == second.read_bytes()
    with zipfile.ZipFile(first) as z:  # units as the FMUs define them
        assert '<ssc:Unit name="N.m">\n      <ssc:BaseUnit kg="1" m="2" s="-2" />' in z.read("SystemStructure.ssd").decode()


def test_a_python_controller_at_a_quarter_of_the_plants_rate(fmus):
    system = pd_system(fmus["plant", 2], PD(REFERENCE, kp=40.0, kd=1.5), PYTHON)
    system.components[1].step_size = 0.004
    tau = simulate(system, 0.2, 0.001).column("pd.robot.motor1.tau")
    changes = np.flatnonzero(np.diff(tau) != 0) + 1
    assert changes.size > 10 and np.all(changes % 4 == 0)  # a new sample every 4 master steps


class Unit:
    """A configurable Python component for the bad-system cases."""

    def __init__(self, inputs=(), outputs=(), units=None, feedthrough=True, nan_after=None):
        self.inputs, self.outputs, self.units, self.feedthrough = tuple(inputs), tuple(outputs), units or {}, feedthrough
        self.nan_after = nan_after

    def step(self, t, values):
        bad = self.nan_after is not None and t >= self.nan_after
        return {o: float("nan") if bad else 0.0 for o in self.outputs}


def two(a: Unit, b: Unit, connections) -> System:
    return System("s", [ComponentSpec("a", a, PYTHON), ComponentSpec("b", b, PYTHON)],
                  [Connection(*c) for c in connections])


@pytest.mark.parametrize("case, message", [
    ("no variable", "component b has no variable 'y.other'"),
    ("causality", "a.x.in is input, not output"),
    ("units", "units differ, 'rad' output to 'deg' input"),
    ("loop", "algebraic loop between direct-feedthrough outputs"),
    ("twice", "is connected twice"),
    ("no component", "no component 'c'"),
])
def test_every_bad_system_is_refused_before_the_first_step(case, message):
    a, b = Unit(["x.in"], ["x.out"]), Unit(["y.in"], ["y.out"])
    connections = [(("b", "y.out"), ("a", "x.in")), (("a", "x.out"), ("b", "y.in"))]
    if case == "no variable":
        connections[1] = (("a", "x.out"), ("b", "y.other"))
    elif case == "causality":
        connections[1] = (("a", "x.in"), ("b", "y.in"))
    elif case == "units":
        b = Unit(["y.in"], ["y.out"], units={"y.in": "deg"})
        a.units = {"x.out": "rad"}
    elif case == "twice":
        connections.append((("a", "x.out"), ("b", "y.in")))
    elif case == "no component":
        connections.append((("c", "z.out"), ("b", "y.in")))
    calls = []
    a.step = lambda t, v: calls.append(t) or {"x.out": 0.0}
    with pytest.raises(CosimError, match=message.replace("(", r"\(").replace(")", r"\)")):
        simulate(two(a, b, connections), 0.01, 0.001)
    assert calls == []  # nothing ran


def test_a_nan_from_a_controller_stops_the_run_naming_it_and_the_time():
    a = Unit(["x.in"], ["x.out"], feedthrough=False, nan_after=0.0045)
    b = Unit(["y.in"], ["y.out"])
    with pytest.raises(CosimError, match=r"component a: output x.out = nan at t = 0.005 s"):
        simulate(two(a, b, [(("b", "y.out"), ("a", "x.in")), (("a", "x.out"), ("b", "y.in"))]), 0.01, 0.001)


def foreign_fmu(folder: Path) -> Path:
    """A damper FMU compiled here from the test's own C source (tests/native/damper_fmu.c)."""
    source = Path(__file__).parent / "native" / "damper_fmu.c"
    build = folder / "damper"
    (build / "binaries" / "linux64").mkdir(parents=True)
    subprocess.run(["cc", "-shared", "-fPIC", f"-I{fmi_headers()}", str(source), "-o",
                    str(build / "binaries" / "linux64" / "damper.so")], check=True)
    variables = [("robot.motor1.w", "input", "Real", 'start="0.0" unit="rad/s"'),
                 ("robot.motor2.w", "input", "Real", 'start="0.0" unit="rad/s"'),
                 ("robot.motor1.tau", "output", "Real", 'unit="N.m"'), ("robot.motor2.tau", "output", "Real", 'unit="N.m"'),
                 ("b", "parameter", "Real", 'start="0.05"'), ("max_step", "parameter", "Real", 'start="0.0006"'),
                 ("steps", "output", "Integer", "")]
    lines = []
    for k, (name, causality, kind, extra) in enumerate(variables):
        fixed = ' variability="fixed"' if causality == "parameter" else ' variability="discrete"' if kind == "Integer" else ""
        lines.append(f'<ScalarVariable name="{name}" valueReference="{k + 1}" causality="{causality}"{fixed}>'
                     f"<{kind} {extra}/></ScalarVariable>")
    (build / "modelDescription.xml").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<fmiModelDescription fmiVersion="2.0" modelName="damper" '
        'guid="{damper-test}" numberOfEventIndicators="0"><CoSimulation modelIdentifier="damper" '
        'canGetAndSetFMUstate="true"/><UnitDefinitions><Unit name="rad/s"><BaseUnit rad="1" s="-1"/></Unit>'
        '<Unit name="N.m"><BaseUnit kg="1" m="2" s="-2"/></Unit></UnitDefinitions><ModelVariables>'
        + "".join(lines) + '</ModelVariables><ModelStructure><Outputs><Unknown index="3" dependencies="1"/>'
        '<Unknown index="4" dependencies="2"/><Unknown index="7" dependencies=""/></Outputs></ModelStructure>'
        "</fmiModelDescription>\n")
    fmu = folder / "damper.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        for f in build.rglob("*"):
            if f.is_file():
                z.write(f, f.relative_to(build).as_posix())
    return fmu


def test_a_foreign_controller_fmu_runs_with_the_plant_through_the_cli(fmus, tmp_path, capsys):
    """Its steps longer than 0.6 ms are refused: the run stops naming it, or retries in halves."""
    damper = foreign_fmu(tmp_path)
    ssp, out = tmp_path / "damped.ssp", tmp_path / "run.csv"
    assert main(["system", "--fmu", str(fmus["plant", 2]), "--fmu", str(damper), "--out", str(ssp)]) == 0
    assert main(["cosim", str(ssp), "--stop-time", "0.05", "--step", "0.001", "--out", str(out)]) == 2
    assert "component damper refused doStep at t = 0 s (step 0.001 s): step of 0.001 s is longer than max_step" \
        in capsys.readouterr().err
    assert not out.exists()
    assert main(["cosim", str(ssp), "--stop-time", "0.05", "--step", "0.001", "--retry-smaller",
                 "--record", "damper.steps", "plant.robot.motor2.phi", "--out", str(out)]) == 0
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert table["dampersteps"][-1] == 100  # 50 master steps, each retried as two half steps
    assert main(["cosim", str(ssp), "--stop-time", "0.05", "--step", "0.001", "--out", str(out)]) == 2
    assert "exists; use --force" in capsys.readouterr().err


def test_a_hand_written_ssp_with_a_bad_connection_is_refused_and_writes_nothing(fmus, tmp_path, capsys):
    good = write_ssp(system_of([fmus["plant", 2], fmus["pd", 2]], name="reach"), tmp_path / "good.ssp")
    with zipfile.ZipFile(good) as z:
        text = z.read("SystemStructure.ssd").decode()
        members = {n: z.read(n) for n in z.namelist()}
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(broken, "w") as z:  # as a person would edit it: one connector name mistyped
        for name, data in members.items():
            if name == "SystemStructure.ssd":
                data = text.replace('endConnector="robot.motor2.w"', 'endConnector="robot.motor2.omega"').encode()
            z.writestr(name, data)
    out = tmp_path / "run.csv"
    assert main(["cosim", str(broken), "--stop-time", "0.1", "--step", "0.001", "--out", str(out)]) == 2
    assert "connection plant.robot.motor2.w -> pd.robot.motor2.omega: component pd has no variable " \
           "'robot.motor2.omega'" in capsys.readouterr().err
    assert not out.exists()


def test_system_writes_parameter_values_that_the_run_uses(fmus, tmp_path, capsys):
    ssp = tmp_path / "set.ssp"
    assert main(["system", "--fmu", str(fmus["plant", 2]), "--fmu", str(fmus["pd", 2]), "--set",
                 "plant.robot.shoulder.phi_start=0.25", "--stop-time", "0.01", "--step", "0.001",
                 "--out", str(ssp)]) == 0
    with open_ssp(ssp) as system:
        assert system.component("plant").parameters == {"robot.shoulder.phi_start": 0.25}
        assert simulate(system).column("plant.robot.motor1.phi")[0] == pytest.approx(0.25)
    assert main(["system", "--fmu", str(fmus["plant", 2]), "--fmu", str(fmus["pd", 2]), "--set", "plant.nothing",
                 "--out", str(ssp), "--force"]) == 2
    assert "--set 'plant.nothing': expected COMPONENT.VARIABLE=VALUE" in capsys.readouterr().err
    assert main(["system", "--fmu", str(fmus["plant", 2]), "--fmu", str(fmus["pd", 2]), "--set", "plant.kp=3",
                 "--out", str(ssp), "--force"]) == 2
    assert "component plant: no variable 'kp' to set" in capsys.readouterr().err


def test_an_fmu_that_will_not_instantiate_stops_the_run_with_its_message(fmus, tmp_path):
    source = fmus["pd", 2]
    wrong = tmp_path / "pd.fmu"
    with zipfile.ZipFile(source) as z, zipfile.ZipFile(wrong, "w") as out:
        for name in z.namelist():
            data = z.read(name)
            if name == "modelDescription.xml":  # a GUID the binary does not know
                text = data.decode()
                start = text.index('guid="') + len('guid="')
                data = (text[:start] + "{00000000-0000-0000-0000-000000000000}" + text[text.index('"', start):]).encode()
            out.writestr(name, data)
    with pytest.raises(CosimError, match=r"component pd: instantiate refused: wrong GUID \{0000"):
        simulate(pd_system(fmus["plant", 2], str(wrong)), 0.01, 0.001)


def test_the_three_masters_example_runs(fmus, capsys):
    import importlib.util

    path = Path(__file__).parents[1] / "examples" / "ssp_three_masters.py"
    spec = importlib.util.spec_from_file_location("ssp_three_masters", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    runs = example.main(str(fmus["plant", 2]), str(fmus["pd", 2]))
    assert runs["libcosim"][2:] == pytest.approx(runs["armrobot jacobi"][2:], abs=1e-12)
    assert runs["fmpy simulate_ssp"][1][0] == pytest.approx(40.0 * math.pi / 2, rel=1e-3)
    assert "libcosim" in capsys.readouterr().out


def test_inverse_torques_replayed_through_fmus_drive_the_coupled_plant_along_the_reach(tmp_path):
    """armrobot inverse (coupled model) -> torque-replay FMU of the motor torques (half a step
    late: each step's mean), a passive FMU holding the arm's inputs at zero, the plant FMU
    with the arm: the reach comes back."""
    from armrobot.data import csvfile
    from armrobot.data.reach import kinarm_reach

    reach = kinarm_reach(duration=1.0)
    csvfile.write(tmp_path / "reach.csv", reach)
    inverse = tmp_path / "inverse.csv"
    assert main(["inverse", "--model", "kinarm-exo-4link+arm", "--trial", str(tmp_path / "reach.csv"),
                 "--out", str(inverse)]) == 0
    plant = build_fmu("kinarm-exo-4link", tmp_path / "plant.fmu", arm="active")
    motors, zero = tmp_path / "motors.fmu", tmp_path / "zero.fmu"
    assert main(["build-controller-fmu", "torque-replay", "--torques", str(inverse), "--outputs",
                 "robot.motor1.tau,robot.motor2.tau", "--delay", "0.0005", "--out", str(motors)]) == 0
    assert main(["build-controller-fmu", "passive", "--outputs", "arm.elv_angle.tau,arm.elbow_flexion.tau",
                 "--out", str(zero)]) == 0
    system = system_of([motors, zero, plant], name="replayed")  # torques first: the plant holds τ(t_k+1)
    result = simulate(system, 1.0, 0.001)
    for m, angle in (("motor1", "Right_L1Ang"), ("motor2", "Right_L2Ang")):
        error = np.interp(reach["time"], result.times, result.column(f"plant.robot.{m}.phi")) - reach[angle]
        assert np.degrees(np.max(np.abs(error))) < 0.01
    assert np.ptp(result.column("plant.robot.motor1.phi")) > 0.1


def test_steps_that_do_not_fit_are_refused_before_the_first_step():
    a, b = Unit(["x.in"], ["x.out"], feedthrough=False), Unit(["y.in"], ["y.out"])
    system = two(a, b, [(("b", "y.out"), ("a", "x.in")), (("a", "x.out"), ("b", "y.in"))])
    with pytest.raises(CosimError, match="not a whole number of 0.001 s steps"):
        simulate(system, 0.0105, 0.001)
    system.components[0].step_size = 0.0025
    with pytest.raises(CosimError, match="component a: its step size 0.0025 s is not a whole multiple"):
        simulate(system, 0.01, 0.001)


AFTER_A_COSIMULATION = """
import gc, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from tests.test_cosim import PD, PYTHON, REFERENCE, pd_system, simulate

plant = sys.argv[1]
simulate(pd_system(plant, PD(REFERENCE, kp=40.0, kd=1.5), PYTHON), 0.01, 0.001)
gc.collect()  # the co-simulation's components and their callbacks are gone
md = read_model_description(plant)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(plant), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="after")
fmu.instantiate(loggingOn=True)  # fmpy's default callbacks
try:
    fmu.setReal([4294967295], [0.0])  # no such variable: the FMU logs an error through the default logger
except Exception:
    pass
fmu.freeInstance()
print("survived")
"""


def test_an_fmu_on_fmpys_default_logger_after_a_closed_cosimulation_logs_and_does_not_crash(fmus):
    """fmpy's logger proxy has one global logger: a co-simulation must not leave a freed one there
    (run in a fresh interpreter, so a regression fails this test instead of killing pytest)."""
    import sys

    run = subprocess.run([sys.executable, "-c", AFTER_A_COSIMULATION, str(fmus["plant", 2])],
                         cwd=Path(__file__).parents[1], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    assert "survived" in run.stdout
    assert "[ERROR]" in run.stdout and "4294967295" in run.stdout  # fmpy's printer got the FMU's message
