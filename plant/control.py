"""Driving a plant with controllers that speak in variable names.

Variables follow ``<part>.<joint>.phi|w|tau``: ``robot.motorN.phi`` / ``.w`` are the
robot's Kinarm angle outputs (L1Ang for motor 1, L2Ang for motor 2; rad, rad/s),
``robot.shoulder.phi`` / ``robot.elbow.phi`` (and ``.w``) its joint angles,
``arm.<coordinate>.phi`` / ``.w`` the arm's coordinates; ``robot.motorN.tau`` is a motor
torque in Kinarm's channel convention and ``arm.<coordinate>.tau`` an arm torque (N·m) on
the coordinate its actuator drives. The plant FMU's outputs carry the same names.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from armrobot.errors import ArmrobotError

from . import channels
from .system import Plant

MOTOR_OUTPUTS = {"motor1": "L1Ang", "motor2": "L2Ang"}
ROBOT_JOINTS = ("shoulder", "elbow")  # the robot's joint angle outputs <joint>_angle


def variables(plant: Plant, q: np.ndarray, v: np.ndarray) -> dict[str, float]:
    """Every named variable a controller may read, at state (q, q')."""
    return _names(plant).variables(q, v)


def affine_variables(plant: Plant) -> list[tuple[str, str, float, list[tuple[int, float]]]]:
    """The variables of :func:`variables` as affine maps of the state: (name, 'phi' or 'w',
    offset, [(coordinate index, weight)]); a 'phi' variable is offset + Σ weight·q_i (rad), a
    'w' one Σ weight·q_i' (rad/s). What the FMU binary's native kernel evaluates."""
    names = _names(plant)
    out = []
    for phi, w_name, offset, terms in names.angles:
        out += [(phi, "phi", float(offset), list(terms)), (w_name, "w", 0.0, list(terms))]
    for phi, w_name, i in names.coordinates:
        out += [(phi, "phi", 0.0, [(i, 1.0)]), (w_name, "w", 0.0, [(i, 1.0)])]
    return out


def loads_from_outputs(plant: Plant, outputs: dict[str, float]) -> dict[str, float]:
    """Generalised actuator loads (by actuator name) from controller outputs by variable name."""
    return _names(plant).loads(outputs)


class _Names:
    """The variables of one plant as affine maps of its state, and the torque variables as
    actuator loads: worked out once per plant, since an FMU evaluates them at every step."""

    def __init__(self, plant: Plant):
        desc = plant.description
        pre = channels.robot_prefix(desc)
        self.angles: list[tuple[str, str, float, list[tuple[int, float]]]] = []  # phi name, w name, offset, terms
        for motor, output in MOTOR_OUTPUTS.items():
            o = desc.output(pre + output)
            self.angles.append((f"robot.{motor}.phi", f"robot.{motor}.w", o.offset,
                                [(plant.index[c], w) for c, w in o.terms.items()]))
        for joint in ROBOT_JOINTS:
            o = desc.output(f"{pre}{joint}_angle")
            (c, w), = o.terms.items()
            self.angles.append((f"robot.{joint}.phi", f"robot.{joint}.w", o.offset, [(plant.index[c], w)]))
        self.coordinates = [(f"{n}.phi", f"{n}.w", plant.index[n]) for n in plant.described_names if n.startswith("arm.")]
        self.description, self.prefix = desc, pre
        self.torques: dict[str, tuple[str, float]] = {}  # torque variable -> (actuator, load per N·m), as met

    def names(self) -> set[str]:
        """The names :meth:`variables` gives."""
        return {n for phi, w_name, *_ in (*self.angles, *self.coordinates) for n in (phi, w_name)}

    def variables(self, q: np.ndarray, v: np.ndarray) -> dict[str, float]:
        qs, vs = np.asarray(q, dtype=float).tolist(), np.asarray(v, dtype=float).tolist()
        out: dict[str, float] = {}
        for phi, w_name, offset, terms in self.angles:
            angle, rate = offset, 0.0  # summed in this order (the FMU binary's kernel sums alike)
            for i, w in terms:
                angle, rate = angle + w * qs[i], rate + w * vs[i]
            out[phi], out[w_name] = float(angle), float(rate)
        for phi, w_name, i in self.coordinates:
            out[phi], out[w_name] = float(qs[i]), float(vs[i])
        return out

    def loads(self, outputs: dict[str, float]) -> dict[str, float]:
        loads: dict[str, float] = {}
        for name, value in outputs.items():
            actuator, gain = self.torques.get(name) or self._torque(name)
            if not math.isfinite(value):
                raise ArmrobotError(f"controller output {name!r} is not finite")
            loads[actuator] = float(value * gain)
        return loads

    def _torque(self, name: str) -> tuple[str, float]:
        """The actuator a torque variable drives and its load per N·m of the channel torque."""
        if not name.endswith(".tau"):
            raise ArmrobotError(f"controller output {name!r} is not a torque (…tau)")
        target = name[: -len(".tau")]
        actuator = self.prefix + target[len("robot."):] if target.startswith("robot.") else target
        if actuator not in {a.name for a in self.description.actuators}:
            raise ArmrobotError(f"controller output {name!r}: the model has no actuator {actuator!r}")
        gain = float(channels.loads_from_channel_torques(self.description, {actuator: 1.0})[actuator])
        self.torques[name] = (actuator, gain)
        return actuator, gain


def _names(plant: Plant) -> _Names:
    names = getattr(plant, "_names", None)
    if names is None:
        names = plant._names = _Names(plant)
    return names


def closed_loop(plant: Plant, controllers: list, actuation: Callable[[dict[str, float]], dict[str, float]] | None = None
                ) -> Callable[[float, np.ndarray, np.ndarray], dict[str, float]]:
    """A (t, q, q') -> loads function for :func:`~armrobot.plant.dynamics.forward_dynamics`.

    `actuation` may alter the commanded outputs on their way to the plant (e.g. an
    actuator's gain error); the commands are kept in the returned function's `log`.
    """
    log: list[tuple[float, dict[str, float]]] = []
    from armrobot.names import did_you_mean

    known = _names(plant).names()
    for c in controllers:  # before the first step: a misspelt input is a one-line error, not a KeyError mid-run
        unknown = [n for n in getattr(c, "inputs", ()) if n not in known]
        if unknown:
            raise ArmrobotError(f"forward: controller {type(c).__name__}: input {unknown[0]!r} is not a variable of "
                                f"{plant.description.label}{did_you_mean(unknown[0], known)}")

    def step(t: float, q: np.ndarray, v: np.ndarray) -> dict[str, float]:
        values = variables(plant, q, v)
        commands: dict[str, float] = {}
        for c in controllers:
            commands.update(c.step(t, {k: values[k] for k in c.inputs}))
        log.append((t, dict(commands)))
        return loads_from_outputs(plant, actuation(commands) if actuation else commands)

    step.log = log  # type: ignore[attr-defined]
    return step
