"""Between named outputs (e.g. Kinarm's L1Ang, L2Ang, M1Tor) and plant coordinates / loads.

Angles enter through the description's single-coordinate ``angle`` outputs;
an actuator's recorded torque is conjugate to its `conjugate_output`, so the
generalised load is the channel torque times that output's coefficient.
"""

from __future__ import annotations

import numpy as np

from armrobot.errors import DescriptionError
from armrobot.models.description import ModelDescription
from armrobot.models.sensors import angle_value, coordinate_from_angle, torque_value


def robot_prefix(desc: ModelDescription) -> str:
    """'robot.' for a robot coupled to an arm, '' for a robot alone."""
    return "robot." if any(o.name == "robot.L1Ang" for o in desc.outputs) else ""


def _coefficient(desc: ModelDescription, output: str) -> tuple[str, float]:
    o = desc.output(output)
    if o.kind != "angle" or len(o.terms) != 1:
        raise DescriptionError(f"model {desc.name!r}: output {output!r} is not a single-coordinate angle")
    (name, w), = o.terms.items()
    return name, w


def coordinates_from_angles(desc: ModelDescription, angles: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Coordinate values (rad) from angle outputs by name (rad)."""
    return dict(coordinate_from_angle(desc.output(k), v) for k, v in angles.items())


def coordinate_rates(desc: ModelDescription, rates: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Coordinate rates (or accelerations) from those of angle outputs by name."""
    out = {}
    for k, v in rates.items():
        name, w = _coefficient(desc, k)
        out[name] = np.asarray(v) / w
    return out


def angles(desc: ModelDescription, values: dict[str, np.ndarray], names: list[str]) -> dict[str, np.ndarray]:
    """Angle outputs `names` (rad) from coordinate values by name."""
    return {n: angle_value(desc.output(n), values) for n in names}


def loads_from_channel_torques(desc: ModelDescription, torques: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Generalised actuator loads (N·m) by actuator name from channel torques by actuator name."""
    out = {}
    for name, T in torques.items():
        a = desc.actuator(name)
        w = _coefficient(desc, a.conjugate_output)[1] if a.conjugate_output else 1.0
        out[name] = np.asarray(T) * w
    return out


def channel_torques(desc: ModelDescription, loads: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Inverse of :func:`loads_from_channel_torques`."""
    out = {}
    for name, tau in loads.items():
        a = desc.actuator(name)
        w = _coefficient(desc, a.conjugate_output)[1] if a.conjugate_output else 1.0
        out[name] = np.asarray(tau) / w
    return out


def torque_outputs(desc: ModelDescription, loads: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every ``torque`` output (N·m) from generalised actuator loads by actuator name."""
    return {o.name: torque_value(o, loads) for o in desc.outputs if o.kind == "torque"}
