"""Controller FMUs: every kind and FMI version validates (fmpy, FMU Manipulation Toolbox),
equals its Python twin in the master, rebuilds from its own sources, and refuses bad values."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from armrobot.controllers.assist import AssistAsNeeded
from armrobot.controllers.pd import PD
from armrobot.controllers.table import Table, minimum_jerk_reference
from armrobot.controllers.torques import Passive, Share, TorqueReplay
from armrobot.cosim.master import simulate
from armrobot.cosim.system import FMU, PYTHON, ComponentSpec, Connection, System
from armrobot.errors import ArmrobotError
from armrobot.fmu.archive import fmi_headers
from armrobot.fmu.controllers import build_controller_fmu

STOP, H = 0.4, 0.001


class Signals:
    """A test source: motor angles and rates that wander around a reach (no feedthrough)."""

    inputs: tuple[str, ...] = ()
    outputs = tuple(f"robot.motor{k}.{s}" for k in (1, 2) for s in ("phi", "w"))
    feedthrough = False

    def step(self, t, values):
        return {"robot.motor1.phi": 0.1 * math.sin(7 * t), "robot.motor1.w": 0.7 * math.cos(7 * t),
                "robot.motor2.phi": 1.5 + 0.2 * math.sin(5 * t + 1), "robot.motor2.w": math.cos(5 * t + 1)}


def twins() -> dict:
    ref = minimum_jerk_reference((0.0, math.pi / 2), (0.3, 1.2), duration=0.3)
    t = ref.times
    torques = Table(t, {"robot.motor1.tau": np.sin(9 * t), "robot.motor2.tau": np.cos(4 * t),
                        "arm.elv_angle.tau": 0.5 + t, "arm.elbow_flexion.tau": -t})
    ff = Table(t, {**ref.columns, "robot.motor1.tau": 0.2 * np.cos(3 * t), "robot.motor2.tau": 0.1 + 0 * t})
    return {"pd": PD(ff, kp=35.0, kd=1.2), "assist-as-needed": AssistAsNeeded(ref, kd=1.0, gain=30.0, forgetting=0.5),
            "passive": Passive(), "torque-replay": TorqueReplay(torques, delay=0.0005),
            "share": Share(torques, share=0.3, delay=0.0005)}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    folder = tmp_path_factory.mktemp("controllers")
    return {(kind, fmi): (c, build_controller_fmu(c, folder / f"{kind.replace('-', '_')}{fmi}.fmu", fmi))
            for kind, c in twins().items() for fmi in (2, 3)}


def run_beside_signals(controller_source, kind) -> dict:
    probe = controller_source if kind == PYTHON else None
    inputs = probe.inputs if probe is not None else read_inputs(controller_source)
    system = System("probe", [ComponentSpec("signals", Signals(), PYTHON), ComponentSpec("c", controller_source, kind)],
                    [Connection(("signals", n), ("c", n)) for n in inputs])
    result = simulate(system, STOP, H)
    return {n: result.column(n) for n in result.names if n.startswith("c.")}


def read_inputs(path) -> list[str]:
    return [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "input"]


def test_every_kind_validates_with_fmpy_and_the_fmu_manipulation_toolbox(built):
    fmutool = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    for key, (_, path) in built.items():
        assert validate_fmu(str(path)) == [], key
        report = subprocess.run([fmutool, "-input", str(path), "-check"], capture_output=True, text=True, timeout=120)
        text = report.stdout + report.stderr
        assert report.returncode == 0 and "No semantic error" in text and "ERROR" not in text, (key, text[-800:])


@pytest.mark.parametrize("kind", list(twins()))
def test_the_fmu_equals_its_python_twin(built, kind):
    for fmi in (2, 3):
        twin, path = built[kind, fmi]
        from_fmu, from_python = run_beside_signals(path, FMU), run_beside_signals(twin, PYTHON)
        assert set(from_fmu) == set(from_python) and from_fmu
        for name in from_fmu:
            assert np.max(np.abs(from_fmu[name] - from_python[name])) < 1e-12, (kind, fmi, name)
            if kind != "passive":
                assert np.ptp(from_fmu[name]) > 0.05, (kind, name)  # a law that does something


def test_share_scales_the_arm_torques_only(built):
    out = run_beside_signals(built["share", 2][1], FMU)
    replay = run_beside_signals(built["torque-replay", 2][1], FMU)
    np.testing.assert_allclose(out["c.arm.elv_angle.tau"], 0.3 * replay["c.arm.elv_angle.tau"], rtol=1e-14)
    np.testing.assert_array_equal(out["c.robot.motor1.tau"], replay["c.robot.motor1.tau"])


def test_the_sources_in_the_fmu_rebuild_it(built, tmp_path):
    """A tool rebuilds the binary from sources/ (SourceFiles / buildDescription.xml) and the FMI headers."""
    for fmi in (2, 3):
        twin, path = built["assist-as-needed", fmi]
        folder = Path(extract(str(path), str(tmp_path / f"x{fmi}")))
        md = read_model_description(str(folder))
        files = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
        binary = next((folder / "binaries").rglob("*.so"))
        binary.unlink()
        subprocess.run(["cc", "-shared", "-fPIC", "-std=c99", f"-I{fmi_headers()}", f"-I{folder / 'sources'}",
                        *[str(folder / "sources" / f) for f in files], "-lm", "-o", str(binary)], check=True)
        rebuilt = tmp_path / f"rebuilt{fmi}.fmu"
        with zipfile.ZipFile(rebuilt, "w") as z:
            for f in folder.rglob("*"):
                if f.is_file():
                    z.write(f, f.relative_to(folder).as_posix())
        a, b = run_beside_signals(rebuilt, FMU), run_beside_signals(twin, PYTHON)
        for name in a:
            assert np.max(np.abs(a[name] - b[name])) < 1e-12


def test_bad_values_are_refused_with_a_logged_reason(built):
    _, path = built["pd", 2]
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    messages = []
    from armrobot.cosim.components import fmi2_callbacks

    # not a logger of its own given to fmpy's proxy: the proxy would keep it, freed, after this test
    callbacks = fmi2_callbacks(messages)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="pd")
    fmu.instantiate(callbacks=callbacks)
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        with pytest.raises(FMICallException):
            fmu.setReal([vr["kp"]], [-1.0])
        assert "kp = -1 is outside" in messages[-1]
        fmu.exitInitializationMode()
        with pytest.raises(FMICallException):
            fmu.setReal([vr["robot.motor1.phi"]], [float("nan")])
        assert "robot.motor1.phi = nan is not a finite number" in messages[-1]
        with pytest.raises(FMICallException):
            fmu.setReal([vr["kd"]], [2.0])
        assert "fixed after initialisation" in messages[-1]
        with pytest.raises(FMICallException):
            fmu.doStep(currentCommunicationPoint=0.5, communicationStepSize=0.001)
        assert "last step ended at 0" in messages[-1]
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.001)  # the instance is still valid
    finally:
        fmu.terminate()
        fmu.freeInstance()


def test_a_parameter_outside_its_range_is_refused_at_build(tmp_path):
    ref = minimum_jerk_reference((0.0, math.pi / 2), (0.3, 1.2), duration=0.1)
    with pytest.raises(ArmrobotError, match="share = 2.0 is outside"):
        build_controller_fmu(Share(Table(ref.times, {"robot.motor1.tau": ref.times}), share=2.0), tmp_path / "s.fmu")
    assert not (tmp_path / "s.fmu").exists()


def test_the_command_line_builds_each_kind(tmp_path, capsys):
    from armrobot.cli import main

    torques = tmp_path / "torques.csv"
    torques.write_text("time,motor1_torque,motor2_torque,arm.elv_angle.torque\n0,0.1,0.2,1\n1,0.3,0.4,2\n")
    pd = tmp_path / "pd.fmu"
    assert main(["build-controller-fmu", "pd", "--kp", "40", "--kd", "1.5", "--fmi", "2", "--out", str(pd)]) == 0
    assert "outputs robot.motor1.tau, robot.motor2.tau" in capsys.readouterr().out
    md = read_model_description(str(pd))
    assert {v.name: v.start for v in md.modelVariables if v.causality == "parameter"} == {"kp": "40.0", "kd": "1.5"}
    assert main(["build-controller-fmu", "share", "--torques", str(torques), "--share", "0.25", "--fmi", "3",
                 "--out", str(tmp_path / "share.fmu")]) == 0
    outputs = [v.name for v in read_model_description(str(tmp_path / "share.fmu")).modelVariables
               if v.causality == "output"]
    assert outputs == ["robot.motor1.tau", "robot.motor2.tau", "arm.elv_angle.tau"]
    for kind in ("passive", "assist-as-needed"):
        assert main(["build-controller-fmu", kind, "--out", str(tmp_path / f"{kind}.fmu")]) == 0
    assert main(["build-controller-fmu", "torque-replay", "--out", str(tmp_path / "t.fmu")]) == 2
    assert "give --torques CSV" in capsys.readouterr().err
    assert main(["build-controller-fmu", "pd", "--out", str(pd)]) == 2
    assert "exists; use --force" in capsys.readouterr().err


@pytest.mark.parametrize("fmi", (2, 3))
def test_a_saved_and_serialised_state_brings_the_adaptive_weights_back(built, fmi):
    from armrobot.cosim.components import FMUComponent

    _, path = built["assist-as-needed", fmi]
    c = FMUComponent("aan", Path(path))
    c.start(0.0)
    try:
        signals, h = Signals(), 0.001

        def run(k0: int, n: int) -> list:
            out = []
            for k in range(k0, k0 + n):
                c.set(signals.step((k + 1) * h, {}))
                c.do_step(k * h, h)
                out.append(c.get(list(c.outputs())))
            return out

        run(0, 100)
        state = c.get_state()
        first = run(100, 50)
        c.set_state(state)
        assert run(100, 50) == first  # bit for bit: the weights came back with the time
        s = c.slave
        blob = s.serializeFMUState(state) if fmi == 3 else s.serializeFMUstate(state)
        again = s.deserializeFMUState(blob) if fmi == 3 else s.deSerializeFMUstate(blob)
        c.set_state(again)
        assert run(100, 50) == first
        c.free_state(state)
        c.free_state(again)
    finally:
        c.close()


def test_a_controller_fmu_runs_in_an_importer_without_python(built, tmp_path):
    """tests/native/fmu_importer.c (a C importer, no Python in its process, an empty
    environment) drives the pd FMU: it sets the motor angles and reads the torques."""
    from . import c_importer as C

    twin, path = built["pd", 2]
    fmu = C.Unpacked(path, tmp_path / "pd")
    # the angles and the rates driven (none left at zero, where an FMU ignoring them would still agree)
    waves = {"robot.motor1.phi": ("sin", 0.3, 1.0), "robot.motor2.phi": ("cos", 0.1, 1.0),
             "robot.motor1.w": ("cos", 0.8, 0.5), "robot.motor2.w": ("tri", 0.5, 0.2)}
    plan = C.Plan(inputs=waves, outputs=["robot.motor1.tau", "robot.motor2.tau"], steps=200, h=0.001)
    done = C.run(C.build_importer("x86_64-linux", tmp_path), "x86_64-linux", fmu, plan, env={})
    assert done.python_modules == []
    rates = []
    for k, (t, *values, tau1, tau2) in enumerate(done.rows[1:]):  # after step k: the law at t_k+1
        inputs = dict(zip(waves, values))
        assert t == (k + 1) * plan.h and inputs["robot.motor1.phi"] == 0.3 * math.sin(2 * math.pi * (k * plan.h))
        expected = twin.step(t, inputs)
        assert [tau1, tau2] == pytest.approx([expected["robot.motor1.tau"], expected["robot.motor2.tau"]], abs=1e-12)
        rates.append((inputs["robot.motor1.w"], inputs["robot.motor2.w"]))
    assert np.ptp(np.array(rates), axis=0).min() > 0.1  # the rates moved: the law's kd term was exercised
