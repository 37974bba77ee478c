"""The Python API (`import armrobot`): its surface, and the commands as thin layers over it."""

from __future__ import annotations

import ast
import inspect
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import armrobot
from armrobot import api
from armrobot.cli import main
from armrobot.data import csvfile
from armrobot.errors import ArmrobotError, DescriptionError

ROOT = Path(__file__).resolve().parents[1]


def _reach(n: int = 301, duration: float = 0.3):
    t = np.linspace(0.0, duration, n)
    s = t / duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    rate = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    angles = {"L1Ang": 0.25 * shape, "L2Ang": np.pi / 2 + 0.35 * shape}
    rates = {"L1Ang": 0.25 * rate, "L2Ang": 0.35 * rate}
    return t, angles, rates


def test_the_namespace_is_the_documented_api():
    assert sorted(armrobot.__all__) == sorted(api.__all__)
    assert "kinarm-exo+arm" in armrobot.model_names()
    for name in armrobot.__all__:
        value = getattr(armrobot, name)
        assert value is getattr(api, name)
        assert inspect.getdoc(value), f"armrobot.{name} has no docstring"
    with pytest.raises(AttributeError):
        armrobot.no_such_thing  # noqa: B018


def test_import_armrobot_errors_loads_no_engine():
    code = "import sys, armrobot, armrobot.errors; print(any(m in sys.modules for m in ('exudyn', 'scipy', 'dask')))"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "False"


def test_inverse_then_forward_returns_the_reach():
    plant = armrobot.Plant(armrobot.model("kinarm-exo-4link"))
    t, angles, rates = _reach(1001, 1.0)
    torques = armrobot.inverse(plant, t, angles)
    assert {"motor1_torque", "motor2_torque", "shoulder_torque", "elbow_torque"} <= set(torques)
    np.testing.assert_allclose(torques["elbow_torque"], torques["motor2_torque"], atol=1e-12)  # TELB = T2
    start = ({k: v[0] for k, v in angles.items()}, {k: v[0] for k, v in rates.items()})
    motion = armrobot.forward(plant, t, {m: torques[f"{m}_torque"] for m in ("motor1", "motor2")}, start)
    for k in angles:
        assert np.degrees(np.abs(motion[k] - angles[k])).max() < 0.005


def test_forward_with_a_controller_follows_its_reference():
    plant = armrobot.Plant(armrobot.model("kinarm-exo-4link"))
    t, angles, rates = _reach(401, 0.4)
    refs = {f"robot.motor{k}": armrobot.Reference(t, angles[f"L{k}Ang"], rates[f"L{k}Ang"]) for k in (1, 2)}
    start = ({k: v[0] for k, v in angles.items()}, {k: 0.0 for k in angles})
    stiff = armrobot.forward(plant, t, start=start, controllers=[armrobot.PositionController(refs, 200.0, 5.0)])
    soft = armrobot.forward(plant, t, start=start, controllers=[armrobot.PositionController(refs, 20.0, 0.5)])
    lag = {name: max(np.abs(m[k] - angles[k]).max() for k in angles) for name, m in (("stiff", stiff), ("soft", soft))}
    assert lag["stiff"] < np.radians(1.0) and lag["stiff"] < lag["soft"] / 3  # stiffer gains, closer tracking
    rest = armrobot.forward(plant, t, start=start)  # no torques, no controller: the linkage stays put
    assert max(np.abs(rest[k] - angles[k][0]).max() for k in angles) < 1e-6


def test_subject_and_partial_parameters_reach_the_model():
    desc = armrobot.model("kinarm-exo+arm", subject=armrobot.Subject("female", 1.6, 55.0),
                          parameters={"U1_M": 2.0})
    assert desc.metadata["arm"]["subject"]["height"] == 1.6
    assert desc.metadata["robot"]["parameters"]["U1_M"] == 2.0
    with pytest.raises(DescriptionError, match="unknown model"):
        armrobot.model("kinarm-x")


def test_verify_returns_the_cli_summary_and_writes_like_it(tmp_path):
    files = armrobot.bundled_trials(condition=1)[:2]
    result = armrobot.verify(files)
    assert len(result.trials) == 2 and not result.failed
    assert main(["verify", *map(str, files), "--out", str(tmp_path / "cli")]) == 0
    written = result.write(tmp_path / "api")  # the tables and figures, as the command writes them
    assert sorted(p.name for p in written) == sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert [p.read_bytes() for p in written] == [(tmp_path / "cli" / p.name).read_bytes() for p in written]
    with pytest.raises(ArmrobotError, match="holds results of an earlier run .*; use --force"):
        result.write(tmp_path / "api")


def test_the_inverse_command_writes_what_the_function_returns(tmp_path):
    t, angles, _ = _reach()
    trial = tmp_path / "reach.csv"
    csvfile.write(trial, {"time": t, "Right_L1Ang": angles["L1Ang"], "Right_L2Ang": angles["L2Ang"]})
    assert main(["inverse", "--model", "kinarm-exo-4link", "--trial", str(trial), "--out", str(tmp_path / "o.csv")]) == 0
    table = csvfile.read(tmp_path / "o.csv")
    expected = armrobot.inverse(armrobot.model("kinarm-exo-4link"), t, angles)
    for k, v in expected.items():
        np.testing.assert_allclose(table.get(k), v, rtol=1e-9, atol=1e-12)


def test_the_example_uses_only_the_namespace_and_runs(tmp_path):
    path = ROOT / "examples" / "api_reach.py"
    tree = ast.parse(path.read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "armrobot" in imported and not any(m.startswith("armrobot.") for m in imported)
    used = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)
            and isinstance(n.value, ast.Name) and n.value.id == "armrobot"}
    assert used <= set(armrobot.__all__)
    run = subprocess.run([sys.executable, str(path), str(tmp_path)], capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert "audit: consistent" in run.stdout and (tmp_path / "KinarmArm.fmu").is_file()


def test_the_readme_example_runs(tmp_path):
    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Python API"):]
    code = section[section.index("```python\n") + len("```python\n"):section.index("```\n", section.index("```python"))]
    script = tmp_path / "example.py"  # saved as a script, as a user would (worker processes import it again)
    script.write_text(code)
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert float(run.stdout.strip().splitlines()[-1]) < 0.01 and (tmp_path / "Plant.fmu").is_file()


def test_a_co_simulation_through_the_namespace(tmp_path):
    plant = armrobot.build_fmu("kinarm-exo-4link", tmp_path / "plant.fmu")
    system = armrobot.system_of([plant], [("armrobot.controllers.torques:Passive", {})], name="relaxed",
                                stop_time=0.02, step_size=0.002)
    assert isinstance(system, armrobot.System) and [c.name for c in system.components] == ["plant", "passive"]
    result = armrobot.cosimulate(system)
    phi = result.column("plant.robot.motor1.phi")
    assert len(phi) == 11 and np.all(np.abs(phi - phi[0]) < 1e-12)  # no torque: the linkage stays put (0 moved)
    # a torque reaches the plant through the wiring: from rest, θ(t) = θ0 + ½ M⁻¹τ t² to within the
    # velocity-product terms (measured 1.5e-4 to 1.9e-4 of it over 20 ms), M the sympy oracle's mass matrix at the start
    torques = tmp_path / "push.csv"
    csvfile.write(torques, {"time": np.array([0.0, 1.0]), "motor1_torque": np.full(2, 0.4),
                            "motor2_torque": np.full(2, -0.2)})
    pushed = armrobot.cosimulate(armrobot.system_of(
        [plant], [("armrobot.controllers.torques:TorqueReplay", {"torques": str(torques)})], name="pushed",
        stop_time=0.02, step_size=0.002))
    from .oracles import kinarm4link_sympy as oracle

    params = armrobot.model("kinarm-exo-4link").metadata["parameters"]
    accelerations = np.linalg.solve(oracle.mass_matrix(params, 0.0, np.pi / 2), [0.4, -0.2])
    t = pushed.times
    for k, (m, start) in enumerate((("motor1", 0.0), ("motor2", np.pi / 2))):
        moved = pushed.column(f"plant.robot.{m}.phi") - start
        expected = 0.5 * accelerations[k] * t**2
        assert abs(expected[-1]) > 1e-4  # rad: 4.2e-4 and -7.7e-4, both motors move
        np.testing.assert_allclose(moved, expected, rtol=1e-3, atol=1e-12)
    ssp = armrobot.write_ssp(system, tmp_path / "relaxed.ssp")
    with armrobot.open_ssp(ssp, allow_python=["armrobot.controllers"]) as again:
        assert [c.name for c in again.components] == ["plant", "passive"]
