"""MuJoCo as an independent oracle of the plant: the MJCF that armrobot.export.mujoco generates from a
description loads, has the description's bodies, joints, rotor inertias and loop, places every body where
armrobot's tree kinematics do with armrobot's mass matrix, keeps the 4-link's loop closed at rest, and
follows armrobot's reduced plant along a reach within the error `make bench` reports for it."""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np
import pytest

import armrobot
from armrobot.export.naming import ExportError
from armrobot.models.kinematics import body_poses
from armrobot.plant.replay import initial_state
from armrobot.plant.system import Plant

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))
from mujoco_4link import STIFF, Case, MujocoRun, armrobot_angles, max_error, reach_case  # noqa: E402
from armrobot.export.mujoco import Solver, mjcf

PARAMETERS = json.loads(resources.files("armrobot.models.robots").joinpath("kinarm_exo_4link_params.json").read_text())
# `make bench` reports MuJoCo (STIFF, loads applied exactly) within 2e-9 rad of the converged reference over its
# 3 s reach, armrobot's reduced plant at 1 ms within 1e-11: the two agree to 2e-9 over any part of it
AGREEMENT = 2e-9


@pytest.fixture(scope="module")
def case() -> Case:
    return reach_case(span=0.5)


def _model(desc, solver: Solver = STIFF) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(mjcf(desc, solver))


def test_the_mjcf_loads_with_the_descriptions_bodies_joints_rotors_loop_and_motors():
    desc = armrobot.model("kinarm-exo-4link")
    m = _model(desc)
    free = [c.name for c in desc.coordinates if not c.locked]
    assert sorted(m.joint(j).name for j in range(m.njnt)) == sorted(free)  # MuJoCo's order: depth first
    for i in range(1, 5):
        body = m.body(f"L{i}")
        assert body.mass[0] == PARAMETERS[f"L{i}_M"]
        assert body.inertia.max() == pytest.approx(PARAMETERS[f"L{i}_I"], rel=1e-12)  # yaw, the largest axis
    assert m.joint("shoulder").armature[0] == PARAMETERS["MOTOR1_I"]
    assert m.joint("crank").armature[0] == PARAMETERS["MOTOR2_I"]
    assert [m.joint(n).armature[0] for n in ("elbow", "coupler", "coupler_slide")] == [0.0, 0.0, 0.0]
    assert m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_CONNECT
    assert [m.actuator(k).name for k in range(m.nu)] == ["motor1", "motor2"]
    assert [m.joint(m.actuator(k).trnid[0]).name for k in range(m.nu)] == ["shoulder", "crank"]
    assert list(m.opt.gravity) == [0.0, -9.81, 0.0] and m.opt.timestep == 1e-3
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_what_mjcf_cannot_express_is_refused_naming_it():
    desc = armrobot.model("kinarm-exo-4link")
    with pytest.raises(ExportError, match="parallelogram.*point_on_line"):
        mjcf(replace(desc, constraints=(replace(desc.constraints[0], type="point_on_line"),)))


def _rotor_on_the_elbow():
    """The 4-link with motor 2 on the elbow, whose parent L1 turns: its rotor cannot be an armature."""
    desc = armrobot.model("kinarm-exo-4link")
    return replace(desc, actuators=(desc.actuators[0], replace(desc.actuators[1], coordinate="elbow")))


@pytest.mark.parametrize("desc", [armrobot.model("kinarm-exo-4link"), armrobot.model("kinarm-exo"), _rotor_on_the_elbow()],
                         ids=["kinarm-exo-4link", "kinarm-exo", "rotor on a moving joint"])
def test_mujoco_places_the_bodies_and_has_the_mass_matrix_of_armrobot_at_an_assembled_pose(desc):
    plant = Plant(desc)
    q, _ = initial_state(plant, {"L1Ang": 0.4, "L2Ang": 2.1})
    m = _model(desc)
    d = mujoco.MjData(m)
    joints = [m.joint(j).name for j in range(m.njnt)]
    d.qpos[[m.jnt_qposadr[j] for j in range(m.njnt)]] = [q[plant.index[n]] for n in joints]
    mujoco.mj_forward(m, d)
    poses = body_poses(desc, {n: q[i] for i, n in enumerate(plant.names)})  # armrobot's numpy tree kinematics
    for body in desc.bodies:
        R, p = poses[body.name]
        assert np.abs(d.body(body.name).xmat.reshape(3, 3) - R).max() < 1e-12, body.name
        assert np.abs(d.body(body.name).xpos - p).max() < 1e-12, body.name
    for e in range(m.neq):  # an assembled pose closes every loop: the sites coincide
        if m.eq_objtype[e] == mujoco.mjtObj.mjOBJ_SITE:
            assert np.linalg.norm(d.site_xpos[m.eq_obj1id[e]] - d.site_xpos[m.eq_obj2id[e]]) < desc.assembly_tolerance
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    rows = [plant.index[m.joint(m.dof_jntid[k]).name] for k in range(m.nv)]
    ours = plant.mass_matrix(q)[np.ix_(rows, rows)]  # Exudyn's, rotor inertias included
    assert np.abs(M - ours).max() < 1e-12 * np.abs(ours).max()


def test_at_rest_with_zero_torque_mujoco_keeps_the_loop_closed(case):
    times = np.linspace(0.0, 1.0, 1001)
    rest = Case(case.plant, times, {"motor1": np.zeros_like(times), "motor2": np.zeros_like(times)},
                ({"L1Ang": 0.0, "L2Ang": np.pi / 2}, {"L1Ang": 0.0, "L2Ang": 0.0}))
    run = MujocoRun(rest)
    angles = run.motion()
    # the stiff connect carries L4's weight (gravity is along the hinges) with a sag of about a nanometre
    assert run.max_gap < 1e-8
    assert np.abs(angles - angles[0]).max() < 1e-12
    soft = MujocoRun(rest, Solver(), ramp=False)  # MuJoCo's default softness sags by a quarter millimetre
    soft.run()
    assert 1e-4 < soft.max_gap < 1e-3


def test_mujoco_follows_armrobots_reduced_plant_along_a_reach(case):
    ours = armrobot_angles(case, 1e-3)
    theirs = MujocoRun(case).motion()
    assert max_error(theirs, ours) < AGREEMENT
    assert max_error(MujocoRun(case).rollout_angles(), ours) < AGREEMENT
    # a generator that lost the rotor inertias (or held the loads over a step) is caught
    desc = case.plant.description
    without_rotors = replace(desc, actuators=tuple(replace(a, rotor_inertia=0.0) for a in desc.actuators))
    assert max_error(MujocoRun(case, desc=without_rotors).motion(), ours) > 1e3 * AGREEMENT
    assert max_error(MujocoRun(case, ramp=False).motion(), ours) > 10 * AGREEMENT
