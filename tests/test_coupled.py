"""The robot coupled to the arm: DOF, robust assembly, a planar closed form, energy,
the weld's wrench against static equilibrium, and the study's condition chains."""

from __future__ import annotations

import numpy as np
import pytest

from armrobot.data.reach import kinarm_reach
from armrobot.models import model
from armrobot.models.joints import ROTATION
from armrobot.verification import conditions
from armrobot.plant.assembly import Assembler
from armrobot.plant.audit import audit
from armrobot.plant.dynamics import mixed_dynamics
from armrobot.plant.replay import coupled_outputs, initial_state, motor_torques
from armrobot.plant.system import Plant

from .conftest import plant
from .oracles import weld_wrench as oracle

COUPLED = ("kinarm-exo+arm", "kinarm-exo-4link+arm")


@pytest.mark.parametrize("name", COUPLED)
@pytest.mark.parametrize("side", ["right", "left"])
def test_dof_of_coupled_models(name, side):
    result = audit(model(name, side))
    assert (result.grubler.dof, result.numerical_dof, result.redundant, result.violations) == (2, 2, 0, [])
    assert result.description.metadata["coupling"]["elbow_offset_m"] < 1e-12


@pytest.mark.parametrize("name", COUPLED)
def test_assembly_from_100_random_guesses(name):
    p = plant(name)
    a = Assembler(p, p.description.independent_coordinates)
    rng = np.random.default_rng(42)
    target = p.default_coordinates()[a.prescribed] + np.radians([15.0, 25.0])  # shoulder 15°, elbow 100°
    worst = [0.0, 0.0]
    retried = 0
    for _ in range(100):
        guess = p.default_coordinates().copy()
        for i, c in enumerate(p.coordinates):
            if c.locked:
                continue
            if c.name.startswith("arm.") and c.range is not None:
                guess[i] = rng.uniform(*c.range)
            elif c.name.startswith("robot.") and c.kind == ROTATION:
                guess[i] += rng.uniform(-np.pi / 6, np.pi / 6)
        q, report = a.positions(target, guess)
        position, orientation = p.constraint_errors(q, "interaction")
        worst = [max(worst[0], position), max(worst[1], orientation)]
        retried += len(report.attempts) > 1
    assert worst[0] <= 1e-9 and worst[1] <= 1e-8
    assert retried > 0  # the wrong-orientation minimum is met and recovered from


@pytest.mark.parametrize("name", ["kinarm-exo", "kinarm-exo-4link"])
def test_robot_assembly_from_random_guesses_keeps_the_parallelogram_branch(name):
    p = plant(name)
    a = Assembler(p, p.description.independent_coordinates)
    rng = np.random.default_rng(3)
    target = p.default_coordinates()[a.prescribed] + np.radians([15.0, 10.0])
    free = ~np.isin(np.arange(p.n), p.locked)
    for _ in range(100):
        q, _ = a.positions(target, p.default_coordinates() + rng.uniform(-np.pi / 6, np.pi / 6, p.n) * free)
        assert np.degrees(q[p.index["elbow"]]) == pytest.approx(85.0, abs=1e-6)  # elbow = L2Ang - L1Ang


def test_a_robot_that_does_not_fit_the_subject_reports_the_misalignment():
    from armrobot.models.robots.params import bundled

    params = {k: v for k, v in bundled("kinarm_exo_4link_params.json").items() if not k.startswith("_")}
    params["L1"] = 0.35  # the subject's upper arm is 0.2945 m
    coupling = model("kinarm-exo-4link+arm", parameters=params).metadata["coupling"]
    assert coupling["elbow_offset_m"] == pytest.approx(0.35 - 0.2945, abs=5e-4)


def _subject_lengths(name: str) -> tuple[float, float]:
    """The default subject's shoulder-elbow and elbow-grip lengths (m), as the arm's builder scales them."""
    lengths = model(name).metadata["arm"]["subject"]["lengths"]
    return lengths["upper_arm"], lengths["forearm"] + lengths["hand"]


@pytest.mark.parametrize("name, upper, rest", [("kinarm-exo-4link+arm", "L1", "L2"),
                                               ("kinarm-exo+arm", "upper_arm_length", "forearm_length")])
@pytest.mark.parametrize("side", ["right", "left"])
def test_a_robot_set_up_for_another_arm_audits_consistent_but_says_how_far_off(name, upper, rest, side):
    u, r = _subject_lengths(name)
    given = {upper: u + 0.0155, rest: r - 0.03}
    result = audit(model(name, side, parameters=given))
    # neutral pose: upper arms in line, elbows at 90 deg, so the hand rest misses the grip by the hypotenuse
    assert result.consistent
    assert result.verdict() == (f"audit: consistent, but elbow axes 15.5 mm apart, hand rest "
                                f"{np.hypot(15.5, 30.0):.1f} mm from the hand's grip: the weld strains the arm")
    assert result.lines()[-1] == result.verdict()
    unfitted = result.description.metadata["coupling"]["unfitted"]
    assert unfitted == {upper: {"given": u + 0.0155, "subject": pytest.approx(u)},
                        rest: {"given": r - 0.03, "subject": pytest.approx(r)}}


@pytest.mark.parametrize("offset, verdict", [(0.0009, "audit: consistent"),
                                             (0.0011, "audit: consistent, but elbow axes 1.1 mm apart, hand rest "
                                                      "1.1 mm from the hand's grip: the weld strains the arm")])
def test_the_misfit_tolerance_is_a_millimetre(offset, verdict):
    u, r = _subject_lengths("kinarm-exo-4link+arm")
    assert audit(model("kinarm-exo-4link+arm", parameters={"L1": u + offset, "L2": r})).verdict() == verdict


def test_a_hand_rest_off_the_grip_alone_does_not_strain_the_arm():
    u, r = _subject_lengths("kinarm-exo-4link+arm")
    assert audit(model("kinarm-exo-4link+arm", parameters={"L1": u, "L2": r + 0.02})).verdict() == (
        "audit: consistent, but hand rest 20.0 mm from the hand's grip: the weld holds the hand off the hand rest")


def test_a_fitted_robot_has_a_plain_verdict():
    result = audit(model("kinarm-exo-4link+arm", parameters={"MOTOR1_I": 0.002}))  # no fitted length changed
    assert result.verdict() == "audit: consistent" and "unfitted" not in result.description.metadata["coupling"]


def test_dof_names_the_length_a_partial_params_file_left_unfitted(tmp_path, capsys):
    from armrobot.cli import main

    u, r = _subject_lengths("kinarm-exo-4link+arm")
    path = tmp_path / "mine.json"
    path.write_text('{"L2": 0.30}')  # L2 only: L1 keeps its bundled 0.29 m instead of the subject's
    assert main(["dof", "kinarm-exo-4link+arm", "--params", str(path)]) == 0  # the DOF are right
    out = capsys.readouterr().out
    assert f"L1 = 0.29 m (the subject's {u:.4g} m), L2 = 0.3 m (the subject's {r:.4g} m)" in out
    assert f"audit: consistent, but elbow axes {(u - 0.29) * 1e3:.1f} mm apart, hand rest " in out


def test_assembly_that_cannot_succeed_says_why():
    from armrobot.errors import AssemblyError

    p = plant("kinarm-exo-4link+arm")
    a = Assembler(p, p.description.independent_coordinates)
    with pytest.raises(AssemblyError, match=r"arm\.elbow_flexion.*outside its range"):
        a.positions(p.default_coordinates()[a.prescribed] + np.radians([-20.0, 45.0]))  # elbow 155° > 130°


def _planar_arm_torques(arm_desc, s, e, sd, ed, sdd, edd):
    """Independent closed form: the arm in the horizontal plane as a 2-link (upper arm; forearm+hand)."""
    hum, rad, hand = (arm_desc.body(n) for n in ("humerus", "radius", "hand"))
    L1 = -hum.frames["elbow"].position[1]
    Lf = -rad.frames["wrist"].position[1]
    m1, c1, I1 = hum.mass, -hum.com[1], hum.I[0, 0]  # the vertical axis is the body X axis in this pose
    mr, cr, Ir = rad.mass, -rad.com[1], rad.I[0, 0]
    mh, ch, Ih = hand.mass, Lf - hand.com[1], hand.I[0, 0]
    m2 = mr + mh
    c2 = (mr * cr + mh * ch) / m2
    I2 = Ir + mr * (cr - c2) ** 2 + Ih + mh * (ch - c2) ** 2
    cos, sin = np.cos(e), np.sin(e)
    M11 = I1 + m1 * c1**2 + I2 + m2 * (L1**2 + c2**2 + 2 * L1 * c2 * cos)
    M12 = I2 + m2 * (c2**2 + L1 * c2 * cos)
    M22 = I2 + m2 * c2**2
    Qs = M11 * sdd + M12 * edd - m2 * L1 * c2 * sin * (2 * sd * ed + ed**2)
    Qe = M12 * sdd + M22 * edd + m2 * L1 * c2 * sin * sd**2
    return Qs - Qe, Qe  # conjugate to the global angles L1Ang, L2Ang


@pytest.mark.parametrize("robot", ["kinarm-exo-4link", "kinarm-exo"])
def test_passive_arm_adds_the_planar_two_link_closed_form(robot):
    reach = kinarm_reach(shoulder_deg=(0.0, 25.0), elbow_deg=(90.0, 60.0))
    t = reach["time"][::10]
    pick = lambda k: {a: reach[f"Right_{a}{k}"][::10] for a in ("L1", "L2")}
    rename = lambda d: {f"{k}Ang": v for k, v in d.items()}
    angles, rates, acc = rename(pick("Ang")), rename(pick("Vel")), rename(pick("Acc"))
    coupled_plant = plant(robot + "+arm")
    fitted = coupled_plant.description.metadata["robot"]["parameters"]  # the robot fitted to the subject
    _, alone = motor_torques(Plant(model(robot, parameters=fitted)), t, angles, rates, acc)
    _, coupled = motor_torques(coupled_plant, t, angles, rates, acc)
    s, e = angles["L1Ang"], angles["L2Ang"] - angles["L1Ang"]
    sd, ed = rates["L1Ang"], rates["L2Ang"] - rates["L1Ang"]
    sdd, edd = acc["L1Ang"], acc["L2Ang"] - acc["L1Ang"]
    arm = model(robot + "+arm")
    from armrobot.models.arms.mobl_arms import build

    T1, T2 = _planar_arm_torques(build(), s, e, sd, ed, sdd, edd)
    assert arm.metadata["arm"]["subject"]["height"] == 1.82
    assert np.abs(coupled["motor1"] - alone["motor1"] - T1).max() <= 1e-6
    assert np.abs(coupled["motor2"] - alone["motor2"] - T2).max() <= 1e-6


def test_weld_wrench_balances_gravity_on_every_free_arm_joint():
    p = plant("kinarm-exo-4link+arm")
    desc = p.description
    t = np.linspace(0.0, 0.02, 3)
    start = initial_state(p, {"L1Ang": 0.3, "L2Ang": 1.5})
    values = {n: np.full(t.size, start[0][p.index[n]]) for n in desc.independent_coordinates}
    result = mixed_dynamics(p, t, values, {n: np.zeros(t.size) for n in values}, {n: np.zeros(t.size) for n in values})
    out = coupled_outputs(p, result)
    F = np.array([out[f"interaction.force.{a}"][0] for a in "xyz"])
    M = np.array([out[f"interaction.torque.{a}"][0] for a in "xyz"])
    q = dict(zip(p.names, result.motion.q[0]))
    axes, poses = oracle.arm_axes(desc, q)
    r_grip = oracle.grip_point(desc, poses)
    held = oracle.held_moments(desc, lambda t: q, 0.0)
    for name, (point, axis) in axes.items():
        hand = np.cross(r_grip - point, F) + M
        assert hand @ axis + held[name] == pytest.approx(0.0, abs=1e-8), name
    # the six balances fix the wrench: the virtual-work solve gives it (10.87 N up)
    expected_force, expected_torque = oracle.static_weld_wrench(desc, q)
    np.testing.assert_allclose(F, expected_force, atol=1e-8)  # measured 1.8e-9 N (the plant's solve)
    np.testing.assert_allclose(M, expected_torque, atol=1e-8)
    assert F[1] > 0  # the hand rest holds the hand up
    assert out["arm.shoulder_elv.torque"][0] != 0.0 and out["arm.elv_angle.torque"][0] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name, side", [("kinarm-exo-4link+arm", "right"), ("kinarm-exo+arm", "left")])
def test_weld_wrench_while_moving_is_the_dalembert_balance_of_the_arm(name, side):
    """The weld's force and moment along a fast motion (mixed dynamics with the exact rates) against
    d'Alembert's balance of the arm's six free coordinates, the bodies' accelerations and angular
    momentum rates by differences of the numpy kinematics (tests/oracles/weld_wrench.py)."""
    from armrobot.plant import channels

    p = plant(name, side)
    desc = p.description
    pre = channels.robot_prefix(desc)

    def robot(t):  # L1Ang, L2Ang (rad) and their first two derivatives
        t = np.asarray(t, dtype=float)
        return ({"L1Ang": 0.9 + 0.3 * np.sin(2.0 * t), "L2Ang": 1.6 + 0.35 * np.sin(1.4 * t + 0.3)},
                {"L1Ang": 0.6 * np.cos(2.0 * t), "L2Ang": 0.49 * np.cos(1.4 * t + 0.3)},
                {"L1Ang": -1.2 * np.sin(2.0 * t), "L2Ang": -0.686 * np.sin(1.4 * t + 0.3)})

    if side == "left":  # the left side's L1Ang is mirrored: pi - the right's
        base = robot
        robot = lambda t: tuple({k: np.pi - v if i == 0 else -v for k, v in d.items()} for i, d in enumerate(base(t)))
    t = np.linspace(0.0, 0.6, 61)
    result, _ = motor_torques(p, t, *robot(t))
    out = coupled_outputs(p, result)
    independent = list(desc.independent_coordinates)
    assembler = Assembler(p, independent)

    def positions_at(time):
        angles = robot(time)[0]
        values = channels.coordinates_from_angles(desc, {pre + k: float(v) for k, v in angles.items()})
        q, _ = assembler.positions(np.array([values[n] for n in independent]))
        return dict(zip(p.names, q))

    moved = []
    for k in (10, 30, 55):
        force, torque = oracle.weld_wrench(desc, positions_at, float(t[k]))
        at_rest, _ = oracle.static_weld_wrench(desc, positions_at(float(t[k])))
        F = np.array([out[f"interaction.force.{a}"][k] for a in "xyz"])
        M = np.array([out[f"interaction.torque.{a}"][k] for a in "xyz"])
        # measured 5.6e-9 to 1.7e-8 N and 3.8e-10 to 1.7e-9 N·m: the differences' rounding (δ = 0.5 ms)
        np.testing.assert_allclose(F, force, rtol=0, atol=2e-7)
        np.testing.assert_allclose(M, torque, rtol=0, atol=2e-8)
        moved.append(np.abs(force - at_rest).max())
    # the motion's own share, what a static balance misses: 0.37, 0.67 and 0.88 N (the vertical 10.87 N stays)
    assert min(moved) > 0.3


@pytest.mark.parametrize("robot, side", [("kinarm-exo-4link", "right"), ("kinarm-exo", "right"),
                                         ("kinarm-exo-4link", "left")])
def test_condition_chains_reproduce_the_reach(robot, side):
    reach = kinarm_reach(side=side)
    t = reach["time"]
    pre = "Right" if side == "right" else "Left"
    angles = {k: reach[f"{pre}_{k}"] for k in ("L1Ang", "L2Ang")}
    for k, chain in conditions.CONDITIONS.items():
        result = chain(plant(robot, side) if k == 1 else plant(robot + "+arm", side), t, angles)
        for j in angles:
            rmse = np.degrees(np.sqrt(np.mean((result.simulated[j] - angles[j]) ** 2)))
            # measured 3.34e-5 to 3.35e-5 deg (L1Ang), 7.9e-6 to 8.5e-6 deg (L2Ang) in every chain, model
            # and side: the spline's derivatives and the torques' linear interpolation between samples
            assert rmse <= 3e-4, (k, j, rmse)
        if k >= 3:
            assert set(result.arm_torques) == {"arm.elv_angle", "arm.elbow_flexion"}
            assert len(result.arm_angles) == 7
