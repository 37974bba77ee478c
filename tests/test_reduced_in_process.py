"""The exact reduced plant in process, in C (plant/native/reduced.c through plant/c_plant.py):
forward runs bit for bit as the Python RK4 (the reference), inverse and mixed dynamics in
closed form against the full closed-chain plant (Exudyn, sample by sample) on every bundled
model, with and without the arm, and a run that leaves a coordinate's range stopped at the
step where it does, as the full plant stops."""

from __future__ import annotations

import numpy as np
import pytest

import armrobot
from armrobot.errors import ArmrobotError
from armrobot.models import library
from armrobot.plant.c_plant import library as c_library
from armrobot.plant.dynamics import mixed_dynamics
from armrobot.plant.reduced_plant import reduced_forward, use
from armrobot.plant.replay import initial_state
from armrobot.plant.system import Plant

MODELS = ("kinarm-exo", "kinarm-exo-4link", "kinarm-exo+arm", "kinarm-exo-4link+arm")
T = np.linspace(0.0, 0.6, 601)
ANGLES = {"L1Ang": 0.2 + 0.3 * np.sin(2.0 * T), "L2Ang": 1.6 + 0.35 * np.sin(1.4 * T + 0.3)}
START = ({"L1Ang": 0.2, "L2Ang": 1.6}, {"L1Ang": 0.6, "L2Ang": 0.45})


def _plants(name: str) -> tuple[Plant, Plant]:
    reduced, full = Plant(library.model(name)), Plant(library.model(name))
    assert "plant: reduced" in use(reduced) and "plant: full" in use(full, "full")
    return reduced, full


def test_the_c_plant_is_built_with_armrobot():
    assert c_library() is not None  # pip install builds it: the in-process route never falls back to Python


@pytest.mark.parametrize("name", MODELS)
def test_a_forward_run_in_c_is_the_python_rk4_bit_for_bit(name):
    plant = _plants(name)[0]
    torques = armrobot.inverse(plant, T, ANGLES)
    loads = {a: torques[f"{m}_torque"] * 1.0 for a, m in zip(("motor1", "motor2"), ("motor1", "motor2"))}
    from armrobot.plant import channels

    desc = plant.description
    pre = channels.robot_prefix(desc)
    loads = channels.loads_from_channel_torques(desc, {pre + m: torques[f"{m}_torque"] for m in ("motor1", "motor2")})
    q0, v0 = initial_state(plant, *START)
    native = reduced_forward(plant.reduced, T, loads, q0, v0, 1e-3)
    python = reduced_forward(plant.reduced, T, loads, q0, v0, 1e-3, native=False)
    assert np.array_equal(native.q, python.q) and np.array_equal(native.v, python.v)
    assert np.ptp(native.q[:, plant.index[desc.independent_coordinates[0]]]) > 0.1  # it moved


def test_coulomb_friction_in_c_brakes_as_the_same_torque_taken_off_the_motor():
    """Friction against a perturbation of known sign and size: once the shoulder turns well above the
    smoothing rate (0.6 rad/s and faster, tanh(12) = 1 - 8e-11), Coulomb friction c on it is the motor
    torque less c; viscous friction besides, C is the Python law (models/forces.py) bit for bit."""
    from dataclasses import replace

    from armrobot.models.forces import JointFriction

    base = library.model("kinarm-exo-4link")
    t = np.linspace(0.0, 0.2, 201)

    def run(desc, torque: float, native: bool = True):
        plant = Plant(desc)
        use(plant)
        q0, v0 = initial_state(plant, *START)
        loads = {"motor1": np.full(t.size, torque), "motor2": np.zeros(t.size)}
        return plant, reduced_forward(plant.reduced, t, loads, q0, v0, 1e-3, native=native)

    plant, rubbing = run(replace(base, frictions=(JointFriction("f1", "shoulder", 0.0, 0.03),)), 0.4)
    _, lighter = run(base, 0.4 - 0.03)
    _, free = run(base, 0.4)
    shoulder = plant.index["shoulder"]
    assert rubbing.v[:, shoulder].min() >= 0.6
    # measured 2.7e-14 rad apart, where the friction moves the shoulder 3.1e-3 rad
    assert np.abs(rubbing.q[:, shoulder] - lighter.q[:, shoulder]).max() <= 1e-12
    assert np.abs(free.q[:, shoulder] - lighter.q[:, shoulder]).max() > 3e-3
    both = replace(base, frictions=(JointFriction("f1", "shoulder", 0.05, 0.03), JointFriction("f2", "crank", 0.08, 0.02)))
    _, native = run(both, 0.4)
    _, python = run(both, 0.4, native=False)
    assert np.array_equal(native.q, python.q) and np.array_equal(native.v, python.v)


@pytest.mark.parametrize("name", MODELS)
def test_inverse_dynamics_in_closed_form_equals_the_full_closed_chain(name):
    """Motor and joint torques within 1e-8 relative; with the arm its coordinates, their rates, its
    joint torques and the hand's force and moment, against the full plant's (the weld's wrench read from
    the DAE's multipliers)."""
    reduced, full = _plants(name)
    ours, theirs = armrobot.inverse(reduced, T, ANGLES), armrobot.inverse(full, T, ANGLES)
    assert set(ours) == set(theirs)
    for key in ours:
        scale = max(1.0, float(np.abs(theirs[key]).max()))
        tolerance = 1e-8 if key.endswith("_torque") else 1e-6 if key.startswith("interaction.") else 1e-8
        assert np.abs(ours[key] - theirs[key]).max() <= tolerance * scale, key
    if name.endswith("+arm"):
        from armrobot.plant.replay import interaction_force

        desc = reduced.description
        values = {c: np.asarray(v) for c, v in zip(desc.independent_coordinates, _coordinates(reduced))}
        exact = interaction_force(full, mixed_dynamics(full, T, values))  # the full plant's multipliers, no differences
        mine = interaction_force(reduced, mixed_dynamics(reduced, T, values))
        for axis in "xyz":
            assert np.abs(mine[axis] - exact[axis]).max() <= 1e-9 * max(1.0, np.abs(exact[axis]).max()), axis


def _coordinates(plant: Plant):
    from armrobot.plant import channels

    desc = plant.description
    pre = channels.robot_prefix(desc)
    values = channels.coordinates_from_angles(desc, {pre + k: v for k, v in ANGLES.items()})
    return [values[c] for c in desc.independent_coordinates]


@pytest.mark.parametrize("name", ["kinarm-exo", "kinarm-exo-4link+arm"])
def test_a_forward_run_in_c_equals_the_full_closed_chain(name):
    reduced, full = _plants(name)
    torques = armrobot.inverse(reduced, T, ANGLES)
    tq = {m: torques[f"{m}_torque"] for m in ("motor1", "motor2")}
    ours = armrobot.forward(reduced, T, tq, START, max_step=1e-3)
    theirs = armrobot.forward(full, T, tq, START, max_step=1e-4, plant="full")
    for key in ("L1Ang", "L2Ang"):
        assert np.abs(ours[key] - theirs[key]).max() <= 1e-7, key


def test_a_run_out_of_range_stops_at_the_step_that_leaves_it_naming_the_coordinate_as_the_full_plant():
    """A 1 s run whose elbow leaves its range at 0.206 s was reported as `motor1 = 100.5 deg at t = 0.462 s`:
    the first sample out of range of the whole run, after the motion had gone on past the linkage's lock.
    In C, in Python and on the full plant: the same words, the same coordinate, the same step."""
    reduced, full = _plants("kinarm-exo")
    t = np.linspace(0.0, 1.0, 1001)
    tq = {"motor1": np.zeros_like(t), "motor2": np.full_like(t, 0.8)}
    messages = []
    for plant, choice in ((reduced, None), (full, "full")):
        with pytest.raises(ArmrobotError) as refused:
            armrobot.forward(plant, t, tq, plant=choice)
        messages.append(str(refused.value))
    from armrobot.plant import channels

    loads = channels.loads_from_channel_torques(reduced.description, tq)
    q0, v0 = initial_state(reduced)
    with pytest.raises(ArmrobotError) as python:
        reduced_forward(reduced.reduced, t, loads, q0, v0, native=False)
    assert str(python.value) == messages[0]  # C and the Python reference
    where = [m.split("forward dynamics: ")[1].split(" =")[0] for m in messages]
    assert where[0] == where[1] == "coordinate 'elbow'", messages
    samples = [int(m.split(" at sample ")[1].split()[0]) for m in messages]
    assert abs(samples[0] - samples[1]) <= 1 and samples[0] < 900, messages  # stopped there, not at the end
    assert "is outside its range" in messages[0]
