"""One SSP file, several masters nobody here wrote: `armrobot system` output runs unchanged in
libcosim (whose fixed-step algorithm is armrobot's jacobi ordering) and in OMSimulator's
Python API (whose fixed-step master, for a plant + controller with direct feedthrough, is
armrobot's gauss-seidel with the plant first), SSP 1.0 and 2.0; a parameter set with
``--set`` changes the physics the same way in each; an SSP 2.0 file written by OMSimulator's
own writer runs in `armrobot cosim`. OMSimulator runs in a child process (its library keeps
global state), from ../shared/tools/omsimulator."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from armrobot.cli import main
from armrobot.controllers.pd import PD
from armrobot.controllers.table import minimum_jerk_reference
from armrobot.fmu.builder import build_fmu
from armrobot.fmu.controllers import build_controller_fmu

from .test_interop_types import needs_reference_fmus, reference_fmu

OMSIMULATOR = Path(__file__).resolve().parents[1].parent.parent / "shared" / "tools" / "omsimulator"
if not OMSIMULATOR.is_dir():
    OMSIMULATOR = Path("/work/shared/tools/omsimulator")
OMS_PYTHON = OMSIMULATOR / "lib" / "x86_64-linux-gnu"
needs_omsimulator = pytest.mark.skipif(not (OMS_PYTHON / "OMSimulator").is_dir(),
                                       reason="OMSimulator (../shared/tools/omsimulator) is absent")
MOTORS = ("robot.motor1.phi", "robot.motor2.phi")
STOP, H = 0.3, 0.001

RUN_IN_OMSIMULATOR = """
import json, sys
from OMSimulator import SSP, CRef
path, step, stop, names = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4:]
model = SSP(path)
system = model.activeVariant.system.name
instance = model.instantiate()
instance.setResultFile("")
instance.setFixedStepSize(step)
instance.setStopTime(stop)
instance.initialize()
instance.simulate()
print(json.dumps({n: instance.getValue(CRef(system, *n.split(".", 1))) for n in names}))
instance.terminate()
instance.delete()
"""

WRITE_WITH_OMSIMULATOR = """
import sys
from OMSimulator import SSP, CRef
vdp, ft, out = sys.argv[1:4]
model = SSP()
model.addResource(vdp, new_name="resources/vdp.fmu")
model.addResource(ft, new_name="resources/ft.fmu")
model.addComponent(CRef("default", "vdp"), "resources/vdp.fmu")
model.addComponent(CRef("default", "ft"), "resources/ft.fmu")
model.addConnection(CRef("default", "vdp", "x0"), CRef("default", "ft", "Float64_continuous_input"))
model.setValue(CRef("default", "vdp", "mu"), 1.5)
model.export(out)
"""


def omsimulator(script: str, *args, cwd: Path) -> str:
    env = {**os.environ, "PYTHONPATH": str(OMS_PYTHON)}
    run = subprocess.run([sys.executable, "-c", script, *map(str, args)], capture_output=True, text=True, env=env,
                         cwd=cwd, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    lines = run.stdout.strip().splitlines()
    return lines[-1] if lines else ""


def in_omsimulator(ssp: Path, names: list[str], step: float = H, stop: float = STOP) -> dict[str, float]:
    return json.loads(omsimulator(RUN_IN_OMSIMULATOR, ssp, step, stop, *names, cwd=ssp.parent))


def in_libcosim(ssp: Path, component: str, names: list[str]) -> list[float]:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(ssp), step_size=int(round(H * 1e9)))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(slave_index=index[component])}
    execution.simulate_until(target_time=int(round(STOP * 1e9)))
    return observer.last_real_values(slave_index=index[component], variable_references=[refs[n] for n in names])


def in_armrobot(ssp: Path, ordering: str, out: Path) -> list[float]:
    assert main(["cosim", str(ssp), "--ordering", ordering, "--out", str(out), "--force"]) == 0
    with out.open(newline="") as f:
        last = list(csv.DictReader(f))[-1]
    assert float(last["time"]) == STOP
    return [float(last[f"plant.{n}"]) for n in MOTORS]


@pytest.fixture(scope="module")
def plant_and_pd(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tools")
    reference = minimum_jerk_reference((0.0, math.pi / 2), (0.3, 1.2), duration=0.3)
    return (build_fmu("kinarm-exo-4link", folder / "plant.fmu", fmi=2),
            build_controller_fmu(PD(reference, kp=40.0, kd=1.5), folder / "pd.fmu", 2))


def system_file(plant_and_pd, out: Path, *options: str) -> Path:
    plant, pd = plant_and_pd
    assert main(["system", "--fmu", str(plant), "--fmu", str(pd), "--stop-time", str(STOP), "--step", str(H),
                 *options, "--out", str(out)]) == 0
    return out


@needs_omsimulator
@pytest.mark.parametrize("version", ("1.0", "2.0"))
def test_system_set_kp_gives_the_same_motor_angles_in_armrobot_libcosim_and_omsimulator(plant_and_pd, tmp_path,
                                                                                        version, capsys):
    runs = {}
    for kp in (40, 60):
        options = ["--ssp-version", version] + (["--set", f"pd.kp={kp}"] if kp != 40 else [])
        ssp = system_file(plant_and_pd, tmp_path / f"kp{kp}.ssp", *options)
        with zipfile.ZipFile(ssp) as z:
            assert (f'<ssv:Real value="{kp}.0" />' in z.read("SystemStructure.ssd").decode()) == (kp != 40)
        runs[kp] = {"jacobi": in_armrobot(ssp, "jacobi", tmp_path / "j.csv"),
                    "gauss-seidel": in_armrobot(ssp, "gauss-seidel", tmp_path / "g.csv"),
                    "omsimulator": [v for v in in_omsimulator(ssp, [f"plant.{n}" for n in MOTORS]).values()]}
        if version == "1.0":  # libcosim reads SSP 1.0
            runs[kp]["libcosim"] = in_libcosim(ssp, "plant", list(MOTORS))
    capsys.readouterr()
    for kp, run in runs.items():
        if "libcosim" in run:
            assert run["jacobi"] == pytest.approx(run["libcosim"], abs=1e-12, rel=0), (kp, run)
        assert run["gauss-seidel"] == pytest.approx(run["omsimulator"], abs=1e-12, rel=0), (kp, run)
    for master in runs[40]:
        assert abs(runs[60][master][1] - runs[40][master][1]) > 1e-4, master  # kp = 60 tracks differently


@needs_omsimulator
def test_system_ssp_version_2_output_conforms_to_the_ssp_2_schema(plant_and_pd, tmp_path):
    """Against the SSP 2.0 schemas OMSimulator ships (the Modelica Association's)."""
    from lxml import etree

    ssp = system_file(plant_and_pd, tmp_path / "s.ssp", "--ssp-version", "2.0", "--set", "pd.kp=60")
    schema = etree.XMLSchema(file=str(OMS_PYTHON / "OMSimulator" / "schema" / "ssp" / "SystemStructureDescription.xsd"))
    with zipfile.ZipFile(ssp) as z:
        root = etree.fromstring(z.read("SystemStructure.ssd"))
    assert root.get("version") == "2.0"
    assert schema.validate(root), schema.error_log


@needs_omsimulator
@needs_reference_fmus
def test_an_ssp_2_file_written_by_omsimulators_writer_runs_in_armrobot_cosim(tmp_path, capsys):
    ssp = tmp_path / "oms.ssp"
    omsimulator(WRITE_WITH_OMSIMULATOR, reference_fmu(2, "VanDerPol"), reference_fmu(2, "Feedthrough"), ssp,
                cwd=tmp_path)
    with zipfile.ZipFile(ssp) as z:
        assert 'version="2.0"' in z.read("SystemStructure.ssd").decode()
    out = tmp_path / "run.csv"
    assert main(["cosim", str(ssp), "--step", "0.01", "--stop-time", "2", "--out", str(out)]) == 0
    capsys.readouterr()
    with out.open(newline="") as f:
        last = list(csv.DictReader(f))[-1]
    theirs = in_omsimulator(ssp, ["vdp.x0", "vdp.x1", "ft.Float64_continuous_output"], step=0.01, stop=2.0)
    assert float(last["vdp.x0"]) == pytest.approx(theirs["vdp.x0"], abs=1e-12, rel=0)
    assert float(last["vdp.x1"]) == pytest.approx(theirs["vdp.x1"], abs=1e-12, rel=0)
    assert float(last["ft.Float64_continuous_output"]) == float(last["vdp.x0"])  # passed through, Gauss-Seidel
    # mu = 1.5 from the file's binding, not the FMU's default 1: the reference result (mu = 1) differs
    import numpy as np

    reference = np.genfromtxt(reference_fmu(2, "VanDerPol").parents[1] / "results" / "VanDerPol" / "VanDerPol_out.csv",
                              delimiter=",", names=True)
    assert abs(float(last["vdp.x1"]) - reference["x1"][200]) > 1e-3
