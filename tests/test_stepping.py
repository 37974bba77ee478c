"""The stepping plant (plant/stepping.py): the same equations as the reference system, built
for speed; the oracles are the reference Plant's evaluators and an independent scipy
integration of the reference DAE, not the stepping code."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from armrobot.models import model
from armrobot.plant.dynamics import state_multipliers, weld_reaction, weld_wrench
from armrobot.plant.replay import initial_state
from armrobot.plant.stepping import SteppingPlant
from armrobot.plant.system import Plant


@pytest.fixture(scope="module")
def four_link():
    plant = Plant(model("kinarm-exo-4link"))
    return plant, initial_state(plant, {"L1Ang": 0.1, "L2Ang": math.pi / 2})


def test_locked_coordinates_are_folded_and_branches_are_trees():
    plant = Plant(model("kinarm-exo+arm"))
    fast = SteppingPlant(plant)
    locked = {plant.names[i] for i in plant.locked}
    assert "arm.shoulder_elv" in locked and not locked & {plant.names[i] for i in fast.free}
    assert len(fast.trees) >= 3
    # the robot's five planar loops fold their couplers' slides; closed in 3-D they stay coordinates
    slides = {plant.names[i] for i in fast.folded}
    assert slides == {f"robot.coupler_{k}_slide" for k in "abcde"} and fast.n == plant.n - len(plant.locked) - 5
    assert SteppingPlant(plant, planar=False).n == plant.n - len(plant.locked)


def test_mass_matrix_and_forces_equal_the_reference_system(four_link):
    plant, (q, v) = four_link
    fast = SteppingPlant(plant)
    v = v.copy()
    v[fast.free] += 0.3  # a moving state (not consistent, which these evaluators do not need); locks stay
    fast.set_state(q, v)
    solver = fast._solver
    solver.ComputeMassMatrix(fast.mbs)
    solver.ComputeODE2RHS(fast.mbs)
    free = np.ix_(fast.free, fast.free)
    np.testing.assert_allclose(np.array(solver.GetSystemMassMatrix()), plant.mass_matrix(q)[free], atol=1e-12)
    np.testing.assert_allclose(np.array(solver.GetSystemResidual())[: fast.n],
                               plant.generalized_forces(q, v)[fast.free], atol=1e-10)


def _reference_ode(plant: Plant, loads: dict[str, float]):
    """q'' of the reference DAE by the reference evaluators: [M Cᵀ; C 0][q''; λ] = [f; γ]
    with Baumgarte terms that keep the loops closed over the integration."""
    from armrobot.plant.assembly import Assembler

    rows = np.array([k for k, r in enumerate(plant.rows) if not r.name.endswith(".locked")])
    assembler = Assembler(plant, [])

    def rhs(t, x):
        q, v = x[: plant.n], x[plant.n:]
        plant.set_loads(loads)
        M, f = plant.mass_matrix(q), plant.generalized_forces(q, v)
        C = plant.constraint_jacobian(q)
        gamma = np.zeros(len(plant.rows))
        c, cd = plant.constraint_residual(q)[rows], (C @ v)[rows]
        gamma[rows] = -assembler.convective_term(q, v) - 2 * 50.0 * cd - 50.0 ** 2 * c
        m = len(plant.rows)
        a = np.linalg.lstsq(np.block([[M, C.T], [C, np.zeros((m, m))]]), np.concatenate([f, gamma]), rcond=None)[0]
        return np.concatenate([v, a[: plant.n]])

    return rhs


@pytest.mark.parametrize("planar", [True, False])  # the loop closed in its plane, or in 3-D as the reference
def test_stepping_follows_an_independent_integration_of_the_reference_dae(four_link, planar):
    plant, (q0, v0) = four_link
    loads = {"motor1": 0.4, "motor2": -0.2}
    span = 0.2
    truth = solve_ivp(_reference_ode(plant, loads), (0.0, span), np.concatenate([q0, v0]), method="DOP853",
                      rtol=1e-11, atol=1e-12).y[: plant.n, -1]
    plant.set_loads({})
    errors = []
    for step in (1e-4, 2e-4):
        fast = SteppingPlant(plant, max_step=step, planar=planar)
        fast.set_loads(loads)
        fast.set_state(q0, v0)
        fast.advance(span)
        q, _ = fast.state()
        errors.append(np.abs(q - truth)[[plant.index["shoulder"], plant.index["crank"]]].max())
    # the trapezoidal rule's own error: 7.36e-10 rad at 0.1 ms steps, 2.95e-9 at 0.2 ms (the motors move
    # 0.045 and 0.082 rad); second order, the error ratio 4.01 per halving
    assert errors[0] <= 5e-9
    assert 3.5 < errors[1] / errors[0] < 4.5


def test_restart_gives_consistent_accelerations_and_a_saved_state_resumes_exactly(four_link):
    plant, (q0, v0) = four_link
    loads = {"motor1": 0.4, "motor2": -0.2}
    fast = SteppingPlant(plant)
    fast.set_loads(loads)
    fast.set_state(q0, v0)
    fast.advance(0.05)
    q, v, a = fast.state(accelerations=True)
    fast.advance(0.05)
    ahead = fast.state()
    fast.set_state(q, v, 0.05, a)  # a rollback: exact
    fast.advance(0.05)
    np.testing.assert_array_equal(fast.state()[0], ahead[0])
    fast.set_loads({"motor1": -1.0})
    fast.restart()  # consistent with the new loads: M q'' + Cᵀλ = f and C q'' = γ at the state
    q, v, a = fast.state(accelerations=True)
    plant.set_loads({"motor1": -1.0})
    mu = state_multipliers(plant, q, v)
    residual = plant.mass_matrix(q) @ a + plant.constraint_jacobian(q).T @ mu - plant.generalized_forces(q, v)
    plant.set_loads({})
    assert np.abs(residual[fast.free]).max() <= 1e-9


def _rhs_matches(fast: SteppingPlant, reference: Plant, q: np.ndarray, v: np.ndarray) -> None:
    """The fast system's f(q, q') equals the reference system's on the free coordinates."""
    fast.set_state(q, v)
    fast._solver.ComputeODE2RHS(fast.mbs)
    np.testing.assert_allclose(np.array(fast._solver.GetSystemResidual())[: fast.n],
                               reference.generalized_forces(q, v)[fast.free], atol=1e-10)


def test_a_load_jump_moves_the_accelerations_to_the_consistent_ones(four_link):
    plant, (q0, v0) = four_link
    old, new = {"motor1": 0.4, "motor2": -0.2}, {"motor1": -0.6, "motor2": 0.3}
    fast, consistent = SteppingPlant(plant), SteppingPlant(plant)
    fast.set_loads(old)
    fast.set_state(q0, v0)
    fast.set_loads(new)
    fast.restart(before=old)  # carried + G·Δu
    consistent.set_loads(new)
    consistent.set_state(q0, v0)  # recomputed by the solver
    np.testing.assert_allclose(fast.state(accelerations=True)[2], consistent.state(accelerations=True)[2], atol=1e-9)
    fast.advance(0.01)
    consistent.advance(0.01)
    np.testing.assert_allclose(fast.state()[0], consistent.state()[0], atol=1e-12)


def test_friction_is_retuned_in_place(four_link):
    from dataclasses import replace

    from armrobot.models.forces import JointFriction

    plant0, (q, v) = four_link
    friction = lambda viscous, coulomb: replace(plant0.description, frictions=(  # noqa: E731
        JointFriction("motor1_friction", "shoulder", viscous, coulomb),))
    fast = SteppingPlant(Plant(friction(0.03, 0.06)))
    moving = v.copy()
    moving[fast.free] += 0.02  # the locked coordinates stay at rest
    _rhs_matches(fast, Plant(friction(0.03, 0.06)), q, moving)
    fast.set_friction("motor1_friction", 2.0, 0.5)
    _rhs_matches(fast, Plant(friction(2.0, 0.5)), q, moving)


def test_passive_moments_equal_the_description_law():
    from armrobot.models import library

    plant = Plant(library.coupled("kinarm-exo-4link", passive_moments=True))
    fast = SteppingPlant(plant)
    q, v = plant.default_coordinates(), np.zeros(plant.n)
    for m in plant.description.passive_moments:
        i = plant.index[m.coordinate]
        q[i], v[i] = m.q_low + 0.05, 0.3  # near the range end, where the stiffness acts
    _rhs_matches(fast, plant, q, v)


@pytest.mark.parametrize("robot", ["kinarm-exo-4link", "kinarm-exo"])
def test_weld_wrench_read_from_multipliers_equals_the_finite_difference_route(robot):
    plant = Plant(model(robot + "+arm"))
    q, v = initial_state(plant, {"L1Ang": 0.2, "L2Ang": 1.8})
    loads = {"robot.motor1": 0.5, "robot.motor2": -0.3}
    fast = SteppingPlant(plant)
    fast.set_loads(loads)
    fast.set_state(q, v)
    for _ in range(3):  # moving states, the hand turning
        fast.advance(0.02)
        q, v = fast.state()
        plant.set_loads(loads)
        mu = state_multipliers(plant, q, v)
        plant.set_loads({})
        force, torque, _ = weld_wrench(plant, q, mu, "interaction")
        direct_force, direct_torque, _ = weld_reaction(plant, q, mu, "interaction")
        np.testing.assert_allclose(direct_force, force, atol=1e-6)
        np.testing.assert_allclose(direct_torque, torque, atol=1e-6)
        fast_force, fast_torque = fast.weld_wrench("interaction")  # multipliers of the fast system
        np.testing.assert_allclose(fast_force, force, atol=1e-6)
        np.testing.assert_allclose(fast_torque, torque, atol=1e-6)
    assert np.abs(torque).max() > 1e-2 and np.abs(force).max() > 1e-1
    untouched = SteppingPlant(plant)  # reading the wrench leaves the stepping untouched
    untouched.set_loads(loads)
    untouched.set_state(*initial_state(plant, {"L1Ang": 0.2, "L2Ang": 1.8}))
    untouched.advance(0.06)
    np.testing.assert_array_equal(untouched.state()[0], fast.state()[0])


def test_locked_elevation_reaction_is_the_load_an_unlocked_elevation_needs():
    """The lock's reaction (its multiplier, armrobot.plant.dynamics.joint_loads) equals the load that
    inverse dynamics finds at shoulder_elv on the same model with the elevation free and
    prescribed at its locked value: another system, another solve."""
    from dataclasses import replace

    from armrobot.plant.dynamics import MixedResult, Motion, inverse_dynamics_with_multipliers, joint_loads

    plant = Plant(model("kinarm-exo-4link+arm"))
    q, v = initial_state(plant, {"L1Ang": 0.3, "L2Ang": 1.9}, {"L1Ang": 0.4, "L2Ang": -0.6})
    fast = SteppingPlant(plant)
    fast.set_state(q, v)
    a = fast.state(accelerations=True)[2]  # a consistent motion (q, q', q'') at rest loads
    motors = [plant.description.actuator(m).coordinate for m in ("robot.motor1", "robot.motor2")]
    loads, mu = inverse_dynamics_with_multipliers(plant, q, v, a, motors)
    result = MixedResult(Motion(np.zeros(1), q[None], v[None], a[None]), motors, loads[None], {}, mu[None])
    lock = joint_loads(plant, result, ["arm.shoulder_elv"])["arm.shoulder_elv"][0]

    desc = plant.description
    joints = tuple(replace(j, coordinates=tuple(replace(c, locked=False) if c.name == "arm.shoulder_elv" else c
                                                for c in j.coordinates)) for j in desc.joints)
    free = Plant(replace(desc, joints=joints, intended_dof=desc.intended_dof + 1))
    assert "arm.shoulder_elv" not in [free.names[i] for i in free.locked]
    needed = inverse_dynamics_with_multipliers(free, *(_reorder(x, plant, free) for x in (q, v, a)),
                                               motors + ["arm.shoulder_elv"])[0]
    assert abs(lock) > 1e-2
    assert needed[2] == pytest.approx(lock, abs=1e-6)
    np.testing.assert_allclose(needed[:2], loads, atol=1e-6)


def _reorder(x: np.ndarray, source: Plant, target: Plant) -> np.ndarray:
    """A coordinate vector of `source` in `target`'s coordinate order (by name)."""
    out = np.zeros(target.n)
    for i, name in enumerate(source.names):
        out[target.index[name]] = x[i]
    return out


def test_verify_robot_choice_picks_the_files_own_robot_or_the_named_one():
    from armrobot.data.files import read_trial
    from armrobot.verification.synthetic import bundled_dir
    from armrobot.verification.verification import plants_for

    trial = read_trial(bundled_dir() / "cond2_target1_out_rep1.c3d")
    assert trial.metadata.get("robot_parameters")  # the bundled files carry their robot's parameters
    own = plants_for(trial, 2, "kinarm-exo", robot="own")
    study = plants_for(trial, 2, "kinarm-exo", robot="kinarm-exo")
    assert "4link" in own.description.name and "4link" not in study.description.name
    assert len(study.description.constraints) == len(own.description.constraints) + 4  # five loops and the weld


def test_verify_refuses_an_unknown_robot_in_one_line(tmp_path, capsys):
    from armrobot.cli import main

    assert main(["verify", "--robot", "kinarm-x", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["armrobot: error: --robot 'kinarm-x': expected own or a bundled robot (kinarm-exo, kinarm-exo-4link)"]
