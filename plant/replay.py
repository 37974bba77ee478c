"""Replay recorded channels through the plant: angles -> motor torques, torques -> angles.

Channels are keyed by output names of the description (e.g. ``L1Ang``); motor
torques by actuator name, in the recorded (channel) convention.
"""

from __future__ import annotations

import numpy as np

from armrobot.errors import ArmrobotError

from . import channels
from .assembly import Assembler
from .dynamics import MixedResult, Motion, forward_dynamics, joint_loads, mixed_dynamics, weld_reaction
from .motion import DEFAULT_CUTOFF_HZ, differentiate
from .system import Plant

ANGLE_OUTPUTS = ("L1Ang", "L2Ang")


def _prescribed_actuators(plant: Plant, coordinates: list[str]) -> list[str]:
    by_coordinate = {a.coordinate: a.name for a in plant.description.actuators}
    missing = [c for c in coordinates if c not in by_coordinate]
    if missing:
        raise ArmrobotError(f"{plant.description.label}: no actuator on prescribed coordinate(s) {missing}")
    return [by_coordinate[c] for c in coordinates]


def _prefixed(desc, values: dict | None) -> dict | None:
    pre = channels.robot_prefix(desc)
    return None if values is None else {pre + k: v for k, v in values.items()}


def _unprefixed(desc, values: dict) -> dict:
    pre = channels.robot_prefix(desc)
    return {k[len(pre):] if k.startswith(pre) else k: v for k, v in values.items()}


def motor_torques(plant: Plant, time: np.ndarray, angles: dict[str, np.ndarray],
                  rates: dict[str, np.ndarray] | None = None, accelerations: dict[str, np.ndarray] | None = None,
                  cutoff_hz: float = DEFAULT_CUTOFF_HZ, progress=None) -> tuple[MixedResult, dict[str, np.ndarray]]:
    """Mixed dynamics of recorded robot angles (rad, keyed L1Ang / L2Ang): the result and the
    torques (N·m) by robot actuator (channel convention) plus every robot torque output (e.g.
    shoulder_torque). On a coupled model the names carry no ``robot.`` prefix here. `progress`:
    as :func:`~armrobot.plant.dynamics.mixed_dynamics` takes it."""
    desc = plant.description
    values = channels.coordinates_from_angles(desc, _prefixed(desc, angles))
    r = channels.coordinate_rates(desc, _prefixed(desc, rates)) if rates else None
    a = channels.coordinate_rates(desc, _prefixed(desc, accelerations)) if accelerations else None
    result = mixed_dynamics(plant, time, values, r, a, cutoff_hz=cutoff_hz, progress=progress)
    by_actuator = dict(zip(_prescribed_actuators(plant, list(values)), result.loads.T))
    out = channels.channel_torques(desc, by_actuator)
    out.update(channels.torque_outputs(desc, by_actuator))
    return result, _unprefixed(desc, out)


def initial_state(plant: Plant, angles: dict[str, float] | None = None,
                  rates: dict[str, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Assembled state from angle outputs (rad) and their rates (rad/s); None: the neutral pose at rest."""
    desc = plant.description
    if angles is None:
        names = list(desc.independent_coordinates)
        values = {n: plant.default_coordinates()[plant.index[n]] for n in names}
        rate_values = {n: 0.0 for n in names}
    else:
        values = channels.coordinates_from_angles(desc, _prefixed(desc, angles))
        rate_values = channels.coordinate_rates(desc, _prefixed(desc, rates or {k: 0.0 for k in angles}))
        names = list(values)
    assembler = Assembler(plant, names)
    q, _ = assembler.positions(np.array([values[n] for n in names]))
    v = assembler.velocities(q, np.array([rate_values[n] for n in names]))
    return q, v


def trial_start(time: np.ndarray, angles: dict[str, np.ndarray], rates: dict[str, np.ndarray] | None,
                cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> tuple[dict[str, float], dict[str, float]]:
    """Angles and rates at a trial's first sample; rates from the smoothing spline when not recorded."""
    start = {k: float(v[0]) for k, v in angles.items()}
    if rates:
        return start, {k: float(v[0]) for k, v in rates.items()}
    return start, {k: float(differentiate(time, v, cutoff_hz)[1][0]) for k, v in angles.items()}


def motion_from_torques(plant: Plant, time: np.ndarray, torques: dict[str, np.ndarray],
                        start: tuple[np.ndarray, np.ndarray], progress=None) -> tuple[Motion, dict[str, np.ndarray]]:
    """Forward dynamics under channel torques (N·m, by robot actuator, unprefixed) from state
    `start`; returns the motion and every angle output (rad) at the sample times. `progress`: as
    :func:`~armrobot.plant.dynamics.forward_dynamics` takes it."""
    desc = plant.description
    loads = channels.loads_from_channel_torques(desc, _prefixed(desc, torques))
    motion = forward_dynamics(plant, time, loads, *start, progress=progress)
    values = {n: motion.q[:, i] for i, n in enumerate(plant.names)}
    names = [o.name for o in desc.outputs if o.kind == "angle"]
    return motion, _unprefixed(desc, channels.angles(desc, values, names))


def coupled_outputs(plant: Plant, result: MixedResult, weld: str = "interaction") -> dict[str, np.ndarray]:
    """Outputs of a robot–arm model over a mixed-dynamics result, by name.

    ``arm.<coordinate>`` (rad), ``arm.<coordinate>.speed`` (rad/s), ``arm.<coordinate>.torque``
    (N·m: actuators, passive moments, and for the locked shoulder_elv its lock's reaction);
    the weld's force and moment on the hand about the grip (N, N·m) in ground,
    ``interaction.force.x|y|z`` and ``interaction.torque.x|y|z``, and in the hand's grip
    frame, ``interaction.hand.force.x|y|z`` and ``interaction.hand.torque.x|y|z``.
    """
    motion = result.motion
    arm = [n for n in plant.described_names if n.startswith("arm.")]
    out: dict[str, np.ndarray] = {}
    for n in arm:
        out[n] = motion.q[:, plant.index[n]]
        out[f"{n}.speed"] = motion.v[:, plant.index[n]]
    out.update({f"{n}.torque": v for n, v in joint_loads(plant, result, arm).items()})
    force, torque, frame = result.wrench(plant, weld)
    hand_force = np.einsum("nji,nj->ni", frame, force)  # Rᵀ F at each sample
    hand_torque = np.einsum("nji,nj->ni", frame, torque)
    for k, axis in enumerate("xyz"):
        out[f"{weld}.force.{axis}"] = force[:, k]
        out[f"{weld}.torque.{axis}"] = torque[:, k]
        out[f"{weld}.hand.force.{axis}"] = hand_force[:, k]
        out[f"{weld}.hand.torque.{axis}"] = hand_torque[:, k]
    return out


def interaction_force(plant: Plant, result: MixedResult, weld: str = "interaction") -> dict[str, np.ndarray]:
    """The force (N, ground axes) weld `weld` exerts on the hand at each sample of a mixed-dynamics
    result, ``{"x", "y", "z"}``: the reduced plant's (its arm's inverse dynamics) or read from the
    full plant's multipliers (:func:`~armrobot.plant.dynamics.weld_reaction`); {} for a model
    without that weld."""
    if not any(c.name == weld for c in plant.description.constraints):
        return {}
    if result.welds is not None:
        force = result.welds[weld][0]
    else:
        force = np.array([weld_reaction(plant, q, mu, weld)[0] for q, mu in zip(result.motion.q, result.multipliers)])
    return dict(zip("xyz", force.T))
