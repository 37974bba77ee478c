"""The exact reduced plant: its equivalence check, a refused linkage, and agreement with the full plant."""

from __future__ import annotations

import functools
import json
from dataclasses import replace

import numpy as np
import pytest

from armrobot.errors import ArmrobotError
from armrobot.models import library
from armrobot.models.description import from_dict
from armrobot.models.forces import JointFriction
from armrobot.models.robots import kinarm_exo_4link
from armrobot.models.robots.params import bundled
from armrobot.plant import channels
from armrobot.plant.dynamics import forward_dynamics, state_multipliers, weld_wrench
from armrobot.plant.reduced import TOLERANCE, NotReducible, ReducedEquations, derive
from armrobot.plant.reduced_plant import ReducedPlant, ReducedStepper, reduced_forward, select, use
from armrobot.plant.replay import initial_state
from armrobot.plant.system import Plant

from .oracles import kinarm4link_sympy as oracle

ROBOTS = tuple(library.names(robots_only=True))
REDUCIBLE = ROBOTS + tuple(r + library.COUPLED for r in ROBOTS)
TERMS = {"kinematic map (coordinates)", "kinematic map (rates)", "mass matrix", "velocity-product terms", "gravity"}


@functools.lru_cache(maxsize=None)
def _reduced(name: str, side: str = "right") -> ReducedPlant:
    plant = Plant(library.model(name, side))
    return ReducedPlant(derive(plant.description)[0], plant)


@pytest.mark.parametrize("side", library.SIDES)
@pytest.mark.parametrize("name", REDUCIBLE)
def test_every_bundled_2dof_model_is_exactly_reducible(name, side):
    equations, report = derive(library.model(name, side))
    assert report.passed and report.states >= 20
    assert {t.term for t in report.terms} == TERMS
    residual = {t.term: t.residual for t in report.terms}
    # the velocity-product terms measured 4.5e-11 (4-link) to 1.2e-10 (12-link + arm) against the full
    # model's convective term; every other term 4e-16 to 8.7e-15, rounding
    assert residual.pop("velocity-product terms") <= 1e-9
    assert max(residual.values()) <= 1e-13, residual
    assert equations.worst_residual == report.worst.residual and equations.worst_term == report.worst.term
    # the parallel-axis structure: M̄ depends on the difference of the two motor angles
    assert equations.sigma == (-1, 1)
    assert "exact" in report.summary() and report.worst.term in report.summary()


def test_friction_and_passive_moments_are_checked_through_the_kinematic_map():
    desc = library.model("kinarm-exo-4link+arm", passive_moments=True)
    desc = replace(desc, frictions=(JointFriction("f1", "robot.shoulder", 0.03, 0.06),
                                    JointFriction("f2", "robot.crank", 0.02, 0.045),
                                    JointFriction("f3", "arm.elbow_flexion", 0.01, 0.02)))
    assert desc.passive_moments
    _, report = derive(desc)
    forces = next(t for t in report.terms if t.term == "friction and passive moments")
    assert forces.residual <= 1e-13 and report.passed  # measured 4.2e-15: the map is exact, rounding only


def test_the_arm_alone_is_not_a_2dof_linkage():
    with pytest.raises(NotReducible, match="2-DOF"):
        derive(library.model("arm"))


def _five_bar():
    """The 4-link with a coupler 10 % longer than the upper arm: a five-bar linkage, no
    longer a parallelogram, whose reduced mass matrix depends on both motor angles."""
    d = library.model("kinarm-exo-4link").to_dict()
    coupler = next(j for j in d["joints"] if j["name"] == "coupler")
    coupler["child_frame"]["position"][0] *= 1.1
    d["branch_checks"] = []  # the parallelogram's identity no longer holds
    return from_dict(d, "five-bar.json")


def test_a_non_reducible_linkage_is_refused_with_its_residual_term_and_state():
    with pytest.raises(NotReducible) as caught:
        derive(_five_bar())
    report = caught.value.report
    assert not report.passed
    mass = next(t for t in report.terms if t.term == "mass matrix")
    assert mass.residual > 1e-3  # not a rounding effect
    assert report.worst.residual > TOLERANCE  # the refusal's own threshold (1e-9): what it refuses by
    message = str(caught.value)
    assert "refused" in message and f"{report.worst.residual:.2e}" in message and report.worst.term in message
    assert "shoulder = " in message and "crank' = " in message


def test_reduced_equations_round_trip_through_json():
    equations = _reduced("kinarm-exo-4link").equations
    again = ReducedEquations.from_dict(json.loads(equations.dumps()))
    assert again == equations
    assert again.terms(0.3, 1.2, -0.7, 2.0) == equations.terms(0.3, 1.2, -0.7, 2.0)


@pytest.mark.parametrize("side", library.SIDES)
def test_reduced_inverse_dynamics_matches_the_sympy_closed_form(side):
    """The 4-link's reduced equations against the independently derived Lagrange equations."""
    rng = np.random.default_rng(11 if side == "right" else 12)
    p = {k: v for k, v in bundled(kinarm_exo_4link.DEFAULT_PARAMETERS).items() if not k.startswith("_")}
    p = {k: v * (1.0 if k == "L2_L5_ANGLE" else rng.uniform(0.8, 1.2)) for k, v in p.items()}  # the bundled
    # L2_L5_ANGLE keeps the parallelogram's dead centre out of the elbow's range
    desc = library.model("kinarm-exo-4link", side, p)
    eq, _ = derive(desc)
    n = 5
    shoulder, elbow = rng.uniform(-0.3, 1.3, n), rng.uniform(0.4, 2.4, n)
    sign, off = (1.0, 0.0) if side == "right" else (-1.0, np.pi)
    ang = {"L1Ang": off + sign * shoulder, "L2Ang": off + sign * (shoulder + elbow)}
    vel, acc = ({k: rng.uniform(-x, x, n) for k in ang} for x in (3.0, 20.0))
    theta, w, a = (np.column_stack([f(desc, d)[c] for c in eq.coordinates]) for f, d in (
        (channels.coordinates_from_angles, ang), (channels.coordinate_rates, vel), (channels.coordinate_rates, acc)))
    m11, m12, m22, c1, c2, g1, g2 = np.array([eq.terms(*t, *x) for t, x in zip(theta, w)]).T
    ours = channels.channel_torques(desc, {"motor1": m11 * a[:, 0] + m12 * a[:, 1] + c1 - g1,
                                           "motor2": m12 * a[:, 0] + m22 * a[:, 1] + c2 - g2})
    ref = np.column_stack(oracle.motor_torques(p, ang["L1Ang"], ang["L2Ang"], vel["L1Ang"], vel["L2Ang"],
                                               acc["L1Ang"], acc["L2Ang"], side=side))
    assert np.abs(np.column_stack([ours["motor1"], ours["motor2"]]) - ref).max() <= 1e-9 * np.abs(ref).max()


def test_rk4_converges_with_order_four():
    reduced = _reduced("kinarm-exo-4link")
    x0 = reduced.reduced_state(*initial_state(reduced.plant))
    u = reduced.reduced_loads({"motor1": 0.4, "motor2": -0.25})
    ends = [np.array(reduced.advance(x0, 0.2, u, h)) for h in (4e-3, 2e-3, 1e-3)]
    ratio = np.abs(ends[0] - ends[1]).max() / np.abs(ends[1] - ends[2]).max()
    assert 12.0 < ratio < 20.0  # 2⁴ = 16


TORQUES = {"motor1": 0.4, "motor2": -0.25}  # N·m, Kinarm's convention; 0.5 s stays inside the ranges


@pytest.mark.parametrize("name", REDUCIBLE)
def test_reduced_plant_agrees_with_the_full_plant_at_a_converged_step(name):
    """0.5 s of constant torques: RK4 at 1 ms against Exudyn's trapezoidal rule at 50 µs."""
    reduced = _reduced(name)
    plant, desc = reduced.plant, reduced.plant.description
    pre = channels.robot_prefix(desc)
    loads = channels.loads_from_channel_torques(desc, {pre + k: v for k, v in TORQUES.items()})
    times = np.linspace(0.0, 0.5, 11)
    series = {k: np.full(times.size, float(u)) for k, u in loads.items()}
    q0, v0 = initial_state(plant)
    full = forward_dynamics(plant, times, series, q0, v0, max_step=50e-6)
    ours = reduced_forward(reduced, times, series, q0, v0, max_step=1e-3)
    motors = [plant.index[c] for c in reduced.equations.coordinates]
    assert np.abs(full.q[-1, motors] - q0[motors]).min() > 0.1  # it did move
    assert np.abs(ours.q[:, motors] - full.q[:, motors]).max() <= 1e-8
    assert np.abs(ours.v[:, motors] - full.v[:, motors]).max() <= 1e-7
    # outputs that need the full model, evaluated on the full plant from the reduced state
    hand_full, hand_ours = plant.output_positions(full.q[-1]), plant.output_positions(ours.q[-1])
    assert max(abs(hand_full[k] - hand_ours[k]) for k in hand_full) <= 1e-8


def test_stepper_rolls_back_exactly_and_its_outputs_come_from_the_full_model():
    reduced = _reduced("kinarm-exo-4link+arm")
    plant = reduced.plant
    stepper = ReducedStepper(reduced)
    q0, v0 = initial_state(plant)
    stepper.set_state(q0, v0)
    stepper.set_loads({"robot.motor1": 0.4, "robot.motor2": -0.25})
    stepper.advance(0.05)
    saved = stepper.state()
    stepper.advance(0.05)
    first = stepper.state()
    stepper.set_state(*saved, time=0.05)
    stepper.advance(0.05)
    assert all(np.array_equal(a, b) for a, b in zip(first, stepper.state()))
    q, v = first
    assert np.abs(plant.constraint_residual(q)).max() <= 1e-10  # the map closes every loop
    assert stepper.output_positions() == plant.output_positions(q)
    force, torque = stepper.weld_wrench("interaction")
    assert 1.0 < np.linalg.norm(force) < 100.0
    plant.set_loads({"robot.motor1": 0.4, "robot.motor2": -0.25})  # the full model's own route
    mu = state_multipliers(plant, q, v)
    plant.set_loads({})
    for ours, theirs in zip((force, torque), weld_wrench(plant, q, mu, "interaction")):
        assert np.abs(ours - theirs).max() <= 1e-6 * np.abs(theirs).max()


def test_retuned_friction_acts_as_a_description_with_those_values():
    base = library.model("kinarm-exo-4link")
    friction = lambda viscous: replace(base, frictions=(JointFriction("f1", "shoulder", viscous, 0.06),))
    tuned = ReducedStepper(ReducedPlant.of(Plant(friction(0.03))))
    reference = ReducedStepper(ReducedPlant.of(Plant(friction(0.5))))
    tuned.set_friction("f1", 0.5, 0.06)
    q0, v0 = initial_state(reference.plant)
    for s in (tuned, reference):
        s.set_state(q0, v0)
        s.set_loads({"motor1": 0.4})
        s.advance(0.1)
    assert np.array_equal(tuned.state()[0], reference.state()[0])


def test_stepper_refuses_a_step_out_of_the_ranges_and_keeps_its_state():
    reduced = _reduced("kinarm-exo-4link")
    stepper = ReducedStepper(reduced)
    stepper.set_state(*initial_state(reduced.plant))
    stepper.set_loads({"motor1": 0.0, "motor2": 3.0})  # drives the elbow to its range end
    steps, before = 0, None
    with pytest.raises(ArmrobotError, match="coordinate 'elbow' .* outside its range"):
        for steps in range(2000):
            before = stepper.state(accelerations=True)
            stepper.advance(1e-3)
    assert steps > 100  # it moved a long way first: the state kept is not the start
    after = stepper.state(accelerations=True)
    assert all(np.array_equal(x, y) for x, y in zip(after, before))  # the last good step's, bit for bit
    assert stepper.time == pytest.approx(steps * 1e-3, abs=1e-12)
    q, _, a = after
    lo, hi = reduced.plant.coordinates[reduced.plant.index["elbow"]].range
    assert lo - 1e-9 <= q[reduced.plant.index["elbow"]] <= hi + 1e-9
    assert np.abs(a[reduced.prescribed]).max() > 1.0
    with pytest.raises(ArmrobotError, match="outside its range"):  # refused again from the same state
        stepper.advance(1e-3)
    assert np.array_equal(stepper.state()[0], before[0])


def test_select_takes_the_reduced_plant_where_the_check_passes_and_the_full_plant_otherwise():
    plant = Plant(library.model("kinarm-exo-4link"))
    reduced, line = select(plant)
    assert isinstance(reduced, ReducedPlant) and "plant: reduced" in line and "residual" in line
    assert select(plant, "full") == (None, f"{plant.description.label}: plant: full (as requested)")
    five = Plant(_five_bar())
    none, line = select(five)
    assert none is None and "plant: full" in line and "refused" in line
    with pytest.raises(NotReducible):
        select(five, "reduced")
    with pytest.raises(ArmrobotError, match="plant must be one of"):
        select(plant, "fast")


def test_forward_dynamics_integrates_the_reduced_plant_once_it_is_chosen():
    plant = Plant(library.model("kinarm-exo-4link"))
    q0, v0 = initial_state(plant)
    times = np.linspace(0.0, 0.2, 21)
    loads = {"motor1": np.linspace(0.0, 0.4, 21), "motor2": np.full(21, -0.25)}
    full = forward_dynamics(plant, times, loads, q0, v0, max_step=1e-3)
    assert "plant: reduced" in use(plant)
    ours = forward_dynamics(plant, times, loads, q0, v0, max_step=1e-3)
    assert plant.recorded_motion()[0].shape == (201, plant.n + 1)
    assert np.array_equal(ours.q, reduced_forward(plant.reduced, times, loads, q0, v0).q)
    assert 1e-12 < np.abs(ours.q - full.q).max() <= 1e-6  # another integrator, the same motion
    assert use(plant, "full").endswith("plant: full (as requested)") and plant.reduced is None
