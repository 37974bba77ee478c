"""Dynamics against independent oracles: the sympy closed form, energy balance, round trips."""

from __future__ import annotations

import numpy as np
import pytest

from armrobot.data.reach import kinarm_reach
from armrobot.data.trial import channel
from armrobot.models import model
from armrobot.models.robots import kinarm_exo_4link
from armrobot.models.robots.params import bundled
from armrobot.plant import channels
from armrobot.plant.assembly import Assembler
from armrobot.plant.dynamics import forward_dynamics, inverse_dynamics, kinetic_energy
from armrobot.plant.replay import initial_state, motion_from_torques, motor_torques, trial_start
from armrobot.plant.system import Plant

from .conftest import MODELS, plant
from .oracles import kinarm4link_sympy as oracle


def _random_parameters(rng) -> dict:
    p = {k: v for k, v in bundled(kinarm_exo_4link.DEFAULT_PARAMETERS).items() if not k.startswith("_")}
    for k in p:
        p[k] *= rng.uniform(0.7, 1.3)
    # the crank's dead centres (L2_L5_ANGLE and 180 deg less) outside the elbow's range [-5, 165] deg + 1 deg margins
    p["L2_L5_ANGLE"] = rng.uniform(2.91, 3.02)
    return p


def _torques_at(plant_, angles, rates, accelerations):
    desc = plant_.description
    values = channels.coordinates_from_angles(desc, angles)
    names = list(values)
    a = Assembler(plant_, names)
    q, _ = a.positions(np.array([values[n] for n in names]))
    r = channels.coordinate_rates(desc, rates)
    acc = channels.coordinate_rates(desc, accelerations)
    v = a.velocities(q, np.array([r[n] for n in names]))
    qdd = a.accelerations(q, v, np.array([acc[n] for n in names]))
    tau = dict(zip(["motor1", "motor2"], inverse_dynamics(plant_, q, v, qdd, names)))
    return channels.channel_torques(desc, tau)


@pytest.mark.parametrize("side", ["right", "left"])
def test_four_link_inverse_dynamics_matches_sympy_closed_form(side):
    rng = np.random.default_rng(2026 if side == "right" else 2027)
    worst = 0.0
    for _ in range(4):
        params = _random_parameters(rng)
        p = Plant(model("kinarm-exo-4link", side, params))
        for _ in range(5):
            shoulder, elbow = rng.uniform(-0.3, 1.3), rng.uniform(0.4, 2.4)
            sign, off = (1.0, 0.0) if side == "right" else (-1.0, np.pi)
            ang = {"L1Ang": off + sign * shoulder, "L2Ang": off + sign * (shoulder + elbow)}
            vel = {"L1Ang": rng.uniform(-3, 3), "L2Ang": rng.uniform(-3, 3)}
            acc = {"L1Ang": rng.uniform(-20, 20), "L2Ang": rng.uniform(-20, 20)}
            ours = _torques_at(p, ang, vel, acc)
            t1, t2 = oracle.motor_torques(params, ang["L1Ang"], ang["L2Ang"], vel["L1Ang"], vel["L2Ang"],
                                          acc["L1Ang"], acc["L2Ang"], side=side)
            ref = np.array([float(t1), float(t2)])
            err = np.abs(np.array([ours["motor1"], ours["motor2"]]) - ref).max() / np.abs(ref).max()
            worst = max(worst, err)
    assert worst <= 1e-8


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize("side", ["right", "left"])
def test_inverse_then_forward_reproduces_a_minimum_jerk_reach(name, side):
    p = plant(name, side)
    reach = kinarm_reach(side=side)
    t = reach["time"]
    angles = {k: reach[channel(side, k)] for k in ("L1Ang", "L2Ang")}
    _, torques = motor_torques(p, t, angles)
    start = initial_state(p, *trial_start(t, angles, None))
    _, out = motion_from_torques(p, t, {a: torques[a] for a in ("motor1", "motor2")}, start)
    for k in angles:
        rmse = np.degrees(np.sqrt(np.mean((out[k] - angles[k]) ** 2)))
        # measured 3.3e-5 deg (L1Ang), 7.7e-6 deg (L2Ang): the smoothing spline's derivatives and
        # the torques' linear interpolation between the 1 kHz samples, every model and side alike
        assert rmse <= 3e-4, (k, rmse)
    # the spline's smoothing costs 0.43-0.48 % of the peak torque against the exact rates
    rates = {k: reach[channel(side, k.replace("Ang", "Vel"))] for k in angles}
    accelerations = {k: reach[channel(side, k.replace("Ang", "Acc"))] for k in angles}
    _, exact = motor_torques(p, t, angles, rates, accelerations)
    for m in ("motor1", "motor2"):
        assert np.abs(exact[m] - torques[m]).max() < 0.01 * np.abs(exact[m]).max()


@pytest.mark.parametrize("side", ["right", "left"])
def test_with_the_exact_rates_given_the_spline_is_not_used(side):
    """Given rates and accelerations, the torques do not depend on the spline's cut-off (a 5 Hz
    spline would change them by percents) and equal the sympy closed form at the exact motion."""
    p = plant("kinarm-exo-4link", side)
    reach = kinarm_reach(side=side)
    t = reach["time"]
    angles = {k: reach[channel(side, k)] for k in ("L1Ang", "L2Ang")}
    rates = {k: reach[channel(side, k.replace("Ang", "Vel"))] for k in angles}
    accelerations = {k: reach[channel(side, k.replace("Ang", "Acc"))] for k in angles}
    _, sharp = motor_torques(p, t, angles, rates, accelerations, cutoff_hz=40.0)
    _, blunt = motor_torques(p, t, angles, rates, accelerations, cutoff_hz=5.0)
    for m in ("motor1", "motor2"):
        np.testing.assert_array_equal(sharp[m], blunt[m])
    params = p.description.metadata["parameters"]
    t1, t2 = oracle.motor_torques(params, *(d[k] for d in (angles, rates, accelerations) for k in ("L1Ang", "L2Ang")),
                                  side=side)
    scale = max(np.abs(t1).max(), np.abs(t2).max())
    # measured up to 2.1e-12 of the peak torque: rounding (the smoothing spline is 4.3e-3 off)
    assert np.abs(sharp["motor1"] - t1).max() <= 2e-11 * scale
    assert np.abs(sharp["motor2"] - t2).max() <= 2e-11 * scale


@pytest.mark.parametrize("name", MODELS + ("kinarm-exo+arm", "kinarm-exo-4link+arm"))
def test_kinetic_energy_is_conserved_without_torque(name):
    p = plant(name)
    # 0.3 and 0.2 rad/s keep the linkage inside its coordinate ranges for 2 s
    q0, v0 = initial_state(p, {"L1Ang": 0.1, "L2Ang": 1.6}, {"L1Ang": 0.3, "L2Ang": 0.2})
    forward_dynamics(p, np.linspace(0.0, 2.0, 201), {}, q0, v0, max_step=5e-4)
    Q, V = p.recorded_motion()
    energy = np.array([kinetic_energy(p, q, v) for q, v in zip(Q[:, 1:], V[:, 1:])])
    assert Q[-1, 0] == pytest.approx(2.0)
    assert np.abs(energy / energy[0] - 1.0).max() <= 1e-6
    assert np.abs(p.constraint_residual(Q[-1, 1:])).max() < 1e-10


def test_forward_reports_leaving_the_range_before_a_dead_centre():
    from armrobot.errors import ArmrobotError

    p = plant("kinarm-exo")  # motor 2's parallelograms have dead centres at 0° and 180°; its range is [10°, 170°]
    q0, v0 = initial_state(p, {"L1Ang": 0.1, "L2Ang": 0.4}, {"L1Ang": 0.0, "L2Ang": -2.0})
    with pytest.raises(ArmrobotError, match=r"forward dynamics: coordinate 'motor2' = 9\.\d+ deg at sample \d+ .* outside"):
        forward_dynamics(p, np.linspace(0.0, 0.5, 51), {}, q0, v0)


def test_forward_rejects_non_finite_torques():
    from armrobot.errors import ArmrobotError

    p = plant("kinarm-exo-4link")
    t = np.linspace(0, 0.1, 11)
    u = np.zeros_like(t)
    u[4] = np.nan
    with pytest.raises(ArmrobotError, match="sample 4"):
        forward_dynamics(p, t, {"motor1": u}, *initial_state(p))
