"""The study's simulation chains (its Table 3), one function per condition.

Each chain starts from recorded robot angles (Kinarm L1Ang, L2Ang in rad) and
ends with the robot angles of a final forward simulation; every output feeds
the next step:

1. robot alone: robot angles →(mixed)→ robot torques →(forward)→ robot angles
2. robot + passive arm: the same on the coupled model
3. passive robot, active arm: robot angles →(mixed)→ arm angles →(mixed)→ arm
   torques (at elv_angle, elbow_flexion) →(forward, motors off)→ robot angles
4. active robot and arm: as 3 for the arm torques; robot angles + 50 % arm
   torques →(mixed)→ robot torques; robot torques + 50 % arm torques
   →(forward)→ robot angles

Arm angles computed in a step are passed on with their exact rates and
accelerations (from the loop kinematics), so only the recorded angles are
differentiated (by the smoothing spline).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armrobot.errors import ArmrobotError

from armrobot.plant import channels
from armrobot.plant.dynamics import Motion, forward_dynamics, mixed_dynamics
from armrobot.plant.motion import DEFAULT_CUTOFF_HZ
from armrobot.plant.replay import interaction_force
from armrobot.plant.system import Plant

ARM_ACTUATED = ("elv_angle", "elbow_flexion")
ARM_SHARE = 0.5  # condition 4: the arm's share of the arm torques


@dataclass
class ChainResult:
    """The outputs of one condition chain; angles in rad, torques in N·m."""

    condition: int
    time: np.ndarray
    recorded: dict[str, np.ndarray]
    simulated: dict[str, np.ndarray]
    robot_torques: dict[str, np.ndarray] = field(default_factory=dict)
    arm_angles: dict[str, np.ndarray] = field(default_factory=dict)
    arm_torques: dict[str, np.ndarray] = field(default_factory=dict)
    steps: list[str] = field(default_factory=list)
    interaction: dict[str, np.ndarray] = field(default_factory=dict)  # on the hand, N, ground: the mixed step's


def _robot_values(plant: Plant, angles: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    pre = channels.robot_prefix(plant.description)
    return channels.coordinates_from_angles(plant.description, {pre + k: v for k, v in angles.items()})


def _robot_angles(plant: Plant, motion: Motion) -> dict[str, np.ndarray]:
    pre = channels.robot_prefix(plant.description)
    values = {n: motion.q[:, i] for i, n in enumerate(plant.names)}
    out = channels.angles(plant.description, values, [pre + "L1Ang", pre + "L2Ang"])
    return {k[len(pre):]: v for k, v in out.items()}


def _unprefixed(plant: Plant, values: dict) -> dict:
    pre = channels.robot_prefix(plant.description)
    return {k[len(pre):] if pre and k.startswith(pre) else k: v for k, v in values.items()}


def _motor_actuators(plant: Plant, coordinates: list[str]) -> list[str]:
    by_coordinate = {a.coordinate: a.name for a in plant.description.actuators}
    return [by_coordinate[c] for c in coordinates]


def _start(motion: Motion) -> tuple[np.ndarray, np.ndarray]:
    return motion.q[0], motion.v[0]


def robot_chain(plant: Plant, time: np.ndarray, angles: dict[str, np.ndarray], condition: int,
                arm_loads: dict[str, np.ndarray] | None = None,
                cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> ChainResult:
    """Robot angles →(mixed)→ robot torques →(forward)→ robot angles, with optional arm loads."""
    values = _robot_values(plant, angles)
    mixed = mixed_dynamics(plant, time, values, loads=arm_loads, cutoff_hz=cutoff_hz)
    motors = _motor_actuators(plant, list(values))
    torques = dict(zip(motors, mixed.loads.T))
    motion = forward_dynamics(plant, time, {**torques, **(arm_loads or {})}, *_start(mixed.motion))
    return ChainResult(condition, time, angles, _robot_angles(plant, motion),
                       robot_torques=_unprefixed(plant, channels.channel_torques(plant.description, torques)),
                       interaction=interaction_force(plant, mixed),
                       steps=["robot angles -(mixed)-> robot torques", "robot torques -(forward)-> robot angles"])


def condition_1(robot: Plant, time, angles, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> ChainResult:
    """Active robot, no arm."""
    if channels.robot_prefix(robot.description):
        raise ArmrobotError("condition 1 is the robot alone; pass the robot's plant")
    return robot_chain(robot, time, angles, 1, cutoff_hz=cutoff_hz)


def condition_2(coupled: Plant, time, angles, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> ChainResult:
    """Active robot, passive arm (the coupled model)."""
    _require_arm(coupled, 2)
    return robot_chain(coupled, time, angles, 2, cutoff_hz=cutoff_hz)


def _require_arm(plant: Plant, condition: int) -> None:
    if not channels.robot_prefix(plant.description):
        raise ArmrobotError(f"condition {condition} needs a robot coupled to an arm (e.g. kinarm-exo+arm)")


def arm_chain(coupled: Plant, time, angles, cutoff_hz: float = DEFAULT_CUTOFF_HZ
              ) -> tuple[Motion, dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Robot angles →(mixed)→ arm angles →(mixed)→ arm torques: the robot motion, the arm's
    angles (all coordinates), its torques by arm actuator and the hand's interaction force of
    the second step (the arm driving the unpowered robot)."""
    kinematics = mixed_dynamics(coupled, time, _robot_values(coupled, angles), cutoff_hz=cutoff_hz).motion
    arm = [n for n in coupled.described_names if n.startswith("arm.")]
    arm_angles = {n: kinematics.q[:, coupled.index[n]] for n in arm}
    driven = [f"arm.{c}" for c in ARM_ACTUATED]
    idx = [coupled.index[n] for n in driven]
    mixed = mixed_dynamics(coupled, time, {n: kinematics.q[:, i] for n, i in zip(driven, idx)},
                           {n: kinematics.v[:, i] for n, i in zip(driven, idx)},
                           {n: kinematics.a[:, i] for n, i in zip(driven, idx)})
    arm_torques = dict(zip(_motor_actuators(coupled, driven), mixed.loads.T))
    return kinematics, arm_angles, arm_torques, interaction_force(coupled, mixed)


def condition_3(coupled: Plant, time, angles, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> ChainResult:
    """Passive robot, active arm."""
    _require_arm(coupled, 3)
    kinematics, arm_angles, arm_torques, interaction = arm_chain(coupled, time, angles, cutoff_hz)
    motion = forward_dynamics(coupled, time, arm_torques, *_start(kinematics))
    return ChainResult(3, time, angles, _robot_angles(coupled, motion), arm_angles=arm_angles,
                       arm_torques=arm_torques, interaction=interaction,
                       steps=["robot angles -(mixed)-> arm angles", "arm angles -(mixed)-> arm torques",
                              "arm torques -(forward)-> robot angles"])


def condition_4(coupled: Plant, time, angles, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> ChainResult:
    """Active robot and active arm (cooperative): the arm provides 50 % of its torques."""
    _require_arm(coupled, 4)
    _, arm_angles, arm_torques, _ = arm_chain(coupled, time, angles, cutoff_hz)
    share = {k: ARM_SHARE * v for k, v in arm_torques.items()}
    result = robot_chain(coupled, time, angles, 4, arm_loads=share, cutoff_hz=cutoff_hz)
    result.arm_angles, result.arm_torques = arm_angles, arm_torques
    result.steps = ["robot angles -(mixed)-> arm angles", "arm angles -(mixed)-> arm torques",
                    "robot angles + 50 % arm torques -(mixed)-> robot torques",
                    "robot torques + 50 % arm torques -(forward)-> robot angles"]
    return result


CONDITIONS = {1: condition_1, 2: condition_2, 3: condition_3, 4: condition_4}
