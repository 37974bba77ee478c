"""Forces: coordinate actuators (motors) acting on tree-joint coordinates."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Actuator:
    """A torque (N·m) or force (N) source on one coordinate, reacting on the joint's parent.

    `rotor_inertia` (kg·m², after the gear) turns with the coordinate.
    `channel` names the recorded torque channel (e.g. ``M1Tor``) and
    `conjugate_output` the angle output whose rate that channel's torque is
    conjugate to (its sign follows that output's coefficient).
    """

    name: str
    coordinate: str
    rotor_inertia: float = 0.0
    channel: str | None = None
    conjugate_output: str | None = None

    def to_dict(self) -> dict:
        """JSON form of the actuator."""
        out: dict = {"name": self.name, "coordinate": self.coordinate, "rotor_inertia": self.rotor_inertia}
        if self.channel:
            out["channel"] = self.channel
        if self.conjugate_output:
            out["conjugate_output"] = self.conjugate_output
        return out

    @staticmethod
    def from_dict(d: dict) -> "Actuator":
        """Build an actuator from its (schema-validated) JSON form."""
        return Actuator(d["name"], d["coordinate"], float(d.get("rotor_inertia", 0.0)),
                        d.get("channel"), d.get("conjugate_output"))
