"""Trial replay through plant and controller FMUs, and the chains' forward steps through FMUs."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.data.files import read_trial
from armrobot.fmu.builder import build_fmu
from armrobot.plant.control import loads_from_outputs
from armrobot.plant.dynamics import forward_dynamics
from armrobot.plant.motion import differentiate
from armrobot.plant.replay import initial_state
from armrobot.verification import via_fmu
from armrobot.verification.conditions import CONDITIONS
from armrobot.verification.replay import replay_trial
from armrobot.verification.synthetic import bundled_dir
from armrobot.verification.verification import plants_for

CONDITION_1 = sorted(bundled_dir().glob("cond1_*.c3d"))


@pytest.fixture(scope="module")
def plant(tmp_path_factory):
    return build_fmu("kinarm-exo-4link", tmp_path_factory.mktemp("replay") / "plant.fmu")


def test_pd_replay_of_the_condition_1_trials_tracks_within_a_tenth_of_a_degree(plant, tmp_path, capsys):
    assert len(CONDITION_1) == 24
    out = tmp_path / "replay"
    assert main(["replay", *map(str, CONDITION_1), "--plant", str(plant), "--controller", "pd", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "trials.csv").open()))
    tracking = [r for r in rows if r["kind"] == "tracking"]
    # measured RMSE 0.0047 to 0.063 deg, R 1 - 4.9e-5 at worst (the default PD gains on the bundled trials)
    assert len(tracking) == 48 and max(float(r["rmse"]) for r in tracking) < 0.1
    assert min(float(r["r"]) for r in tracking) > 1.0 - 5e-4
    torques = [r for r in rows if r["kind"] == "torque"]
    assert {r["joint"] for r in torques} == {"robot.motor1", "robot.motor2"}
    assert all(float(r["peak"]) >= float(r["rms"]) > 0 for r in torques) and all(r["rmse"] == "" for r in torques)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["tracking"]["1"]["elbow"]["rmse"]["n"] == 24
    assert (out / "condition1_replay.png").stat().st_size > 10_000
    assert main(["replay", str(CONDITION_1[0]), "--plant", str(plant), "--controller", "pd", "--out", str(out)]) == 2
    assert "earlier replay" in capsys.readouterr().err


def test_a_python_controller_replays_like_its_controller_fmu(plant):
    """module:Class is built with trial=<file>; the pd kind is its C twin."""
    a = replay_trial(CONDITION_1[3], plant, "pd", kp=200.0, kd=5.0)
    b = replay_trial(CONDITION_1[3], plant, "tests.test_replay:StiffPD")
    for x, y in zip(a.rows, b.rows):
        assert x["kind"] == y["kind"] and x["joint"] == y["joint"]
        for metric in ("rmse", "peak", "rms"):
            if metric in x:
                assert x[metric] == pytest.approx(y[metric], abs=1e-9)


def StiffPD(trial):  # noqa: N802 (used as module:Class)
    from armrobot.controllers.pd import PD

    return PD(trial=trial, kp=200.0, kd=5.0)


def test_replay_with_an_arm_reports_the_hand_interaction_force(tmp_path):
    coupled = build_fmu("kinarm-exo-4link", tmp_path / "coupled.fmu", arm="passive")
    trial = next(bundled_dir().glob("cond2_target1_out_rep1.c3d"))
    result = replay_trial(trial, coupled, "pd")
    forces = {r["joint"]: r for r in result.rows if r["kind"] == "force"}
    assert set(forces) == {"x", "y", "z", "magnitude"}
    assert forces["magnitude"]["peak"] >= max(forces[a]["peak"] for a in "xyz") > 0
    # the values: the plant FMU's force (forward dynamics in C) against the in-process inverse dynamics of
    # the motion it made, and its vertical part against the virtual-work balance of the arm at rest in
    # the same posture (a horizontal motion has no inertial moment about the horizontal axes)
    import armrobot
    from armrobot.models import library
    from armrobot.plant import channels
    from armrobot.plant.assembly import Assembler
    from armrobot.plant.system import Plant

    from .oracles import weld_wrench as oracle

    t = read_trial(trial).time
    times, parts = result.series["force"]
    fmu = {a: np.interp(t, times, parts[a]) for a in "xyz"}
    desc = library.model("kinarm-exo-4link+arm", "right", passive_moments=True)  # what arm="passive" builds
    p = Plant(desc)
    simulated = result.series["robot"]["simulated"]
    inverse = armrobot.inverse(p, t, simulated)
    assert np.abs(inverse["interaction.force.y"] - fmu["y"]).max() <= 1e-9  # measured 7.1e-14 N
    for a in "xz":  # measured 0.026 and 0.042 N (median 2.3e-3 N): the spline's accelerations of a PD motion
        assert np.abs(inverse[f"interaction.force.{a}"] - fmu[a]).max() <= 0.1, a
    assembler = Assembler(p, list(desc.independent_coordinates))
    for k in (100, t.size // 2, t.size - 100):
        values = channels.coordinates_from_angles(desc, {f"robot.{n}": float(v[k]) for n, v in simulated.items()})
        q, _ = assembler.positions(np.array([values[n] for n in desc.independent_coordinates]))
        force, _ = oracle.static_weld_wrench(desc, dict(zip(p.names, q)))
        # 11.44 N (10.87 N without passive moments), measured 1.6e-9 N apart
        assert fmu["y"][k] == pytest.approx(force[1], abs=2e-8)
    assert forces["y"]["peak"] == pytest.approx(11.443, abs=1e-3) and forces["magnitude"]["peak"] < 11.5


def _in_process_forward_step(trial, plant, chain) -> dict:
    """The chain's forward step in process, linear torques between samples, from the smoothed
    first angles and rates (where the chain and the plant FMU start)."""
    names = {f"robot.{m}.tau": np.asarray(v) for m, v in chain.robot_torques.items()}
    if chain.condition in (3, 4):
        share = 0.5 if chain.condition == 4 else 1.0
        names.update({f"{k}.tau": share * np.asarray(v) for k, v in chain.arm_torques.items()})
    series = [loads_from_outputs(plant, {n: float(v[k]) for n, v in names.items()}) for k in range(trial.time.size)]
    loads = {a: np.array([s[a] for s in series]) for a in series[0]}
    spline = {k: differentiate(trial.time, v) for k, v in chain.recorded.items()}
    q0, v0 = initial_state(plant, {k: s[0][0] for k, s in spline.items()}, {k: s[1][0] for k, s in spline.items()})
    motion = forward_dynamics(plant, trial.time, loads, q0, v0)
    values = {n: motion.q[:, i] for i, n in enumerate(plant.names)}
    from armrobot.plant import channels

    pre = channels.robot_prefix(plant.description)
    out = channels.angles(plant.description, values, [pre + "L1Ang", pre + "L2Ang"])
    return {k[len(pre):]: v for k, v in out.items()}


@pytest.mark.parametrize("name", ["cond1_target2_out_rep1.c3d", "cond2_target1_out_rep1.c3d", "cond3_target6_out_rep2.c3d",
                                  "cond4_target5_in_rep2.c3d"])
def test_the_forward_step_through_fmus_equals_the_in_process_plant(name):
    trial = read_trial(bundled_dir() / name)
    plant = plants_for(trial, trial.condition, "kinarm-exo")
    chain = CONDITIONS[trial.condition](plant, trial.time, {k: trial.side_channel(k) for k in ("L1Ang", "L2Ang")})
    through_fmus = via_fmu.forward(trial, plant, chain)
    oracle = _in_process_forward_step(trial, plant, chain)
    for k in ("L1Ang", "L2Ang"):
        assert np.degrees(np.max(np.abs(through_fmus[k] - oracle[k]))) < 1e-4
        assert np.ptp(through_fmus[k]) > 0.01  # the reach moved (0.02 rad and more in these trials)


def test_verify_via_fmu_gives_table_4_of_the_in_process_pipeline(tmp_path, capsys):
    files = [str(bundled_dir() / f) for f in ("cond1_target1_out_rep1.c3d", "cond3_target4_in_rep1.c3d")]
    assert main(["verify", *files, "--via-fmu", "--out", str(tmp_path / "v")]) == 0
    text = capsys.readouterr().out
    assert "the forward step in process and through FMUs" in text
    rows = list(csv.DictReader((tmp_path / "v" / "trials.csv").open()))
    assert {r["kind"] for r in rows} == {"angle", "torque"}
    for line in text.split("through FMUs (mean over trials)")[1].splitlines()[3:7]:
        assert abs(float(line.split()[-1])) < 1e-4, line


def test_the_readme_controller_example_replays_a_trial(plant, tmp_path, monkeypatch):
    """README "Testing your controller": examples/my_controller.py through `armrobot replay`."""
    from pathlib import Path

    monkeypatch.syspath_prepend(str(Path(__file__).parents[1] / "examples"))
    out = tmp_path / "replay"
    assert main(["replay", str(CONDITION_1[0]), "--plant", str(plant), "--controller", "my_controller:Stiff",
                 "--out", str(out)]) == 0
    tracking = [r for r in csv.DictReader((out / "trials.csv").open()) if r["kind"] == "tracking"]
    assert max(float(r["rmse"]) for r in tracking) < 0.1  # measured 0.0049 and 0.018 deg
    assert (out / "condition1_replay.png").exists()


def _tracking_rmse(plant, controller, trial) -> float:
    from armrobot.cosim.master import simulate
    from armrobot.cosim.system import FMU, PYTHON, ComponentSpec, System
    from armrobot.cosim.wiring import wire_by_name

    specs = [ComponentSpec("plant", str(plant), FMU, {"robot.shoulder.phi_start": 0.0}),
             ComponentSpec("c", controller, PYTHON)]
    result = simulate(System("aan", specs, wire_by_name(specs), float(trial.time[0])), float(trial.time[-1]), 0.001)
    errors = [np.interp(trial.time, result.times, result.column(f"plant.robot.{m}.phi")) - trial.side_channel(a)
              for m, a in (("motor1", "L1Ang"), ("motor2", "L2Ang"))]
    return float(np.degrees(np.sqrt(np.mean(np.square(errors)))))


def test_assist_as_needed_learns_the_missing_force_and_forgets_it(plant):
    """Adaptation (Wolbrecht et al. 2008) lowers the tracking error of the same compliant law;
    a short forgetting time constant takes the assistance away again."""
    from armrobot.controllers.assist import AssistAsNeeded
    from armrobot.controllers.table import reference_from_trial

    trial = read_trial(CONDITION_1[2])
    reference = reference_from_trial(CONDITION_1[2])
    soft = dict(kd=1.0, lam=10.0)
    fixed = _tracking_rmse(plant, AssistAsNeeded(reference, gain=0.0, **soft), trial)
    adaptive = _tracking_rmse(plant, AssistAsNeeded(reference, gain=60.0, forgetting=2.0, **soft), trial)
    forgetful = _tracking_rmse(plant, AssistAsNeeded(reference, gain=60.0, forgetting=0.005, **soft), trial)
    assert adaptive < 0.7 * fixed
    assert adaptive < forgetful


def test_replay_with_two_processes_writes_what_the_serial_replay_writes(plant, tmp_path):
    trials = [str(p) for p in CONDITION_1[:3]]
    for jobs in (1, 2):
        args = ["replay", *trials, "--plant", str(plant), "--controller", "pd", "--jobs", str(jobs)]
        assert main([*args, "--out", str(tmp_path / f"jobs{jobs}")]) == 0
    for name in ("trials.csv", "summary.json"):
        assert (tmp_path / "jobs2" / name).read_bytes() == (tmp_path / "jobs1" / name).read_bytes()
    rows = list(csv.DictReader((tmp_path / "jobs2" / "trials.csv").open()))
    assert [r["file"] for r in rows if r["kind"] == "tracking"] == [t for t in trials for _ in range(2)]
    assert main(["replay", trials[0], "--plant", str(plant), "--controller", "pd", "--jobs", "0",
                 "--out", str(tmp_path / "none")]) == 2 and not (tmp_path / "none").exists()
