"""Forces: coordinate actuators (motors) acting on tree-joint coordinates."""

from __future__ import annotations

import math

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


@dataclass(frozen=True)
class PassiveMoment:
    """A passive joint moment (N·m) on one rotational coordinate: exponential stiffness
    near the range ends plus linear damping, the double-exponential form used for
    passive joint moments (e.g. Riener & Edrich 1999, J Biomech 32:539):

        M(q, q') = k_low·exp(-rate·(q - q_low)) - k_high·exp(-rate·(q_high - q)) - damping·q'

    k_low, k_high in N·m, rate in 1/rad, q_low, q_high in rad, damping in N·m·s/rad.
    """

    name: str
    coordinate: str
    q_low: float
    q_high: float
    k_low: float = 1.0
    k_high: float = 1.0
    rate: float = 10.0
    damping: float = 0.0

    def moment(self, q: float, qd: float, exp=math.exp) -> float:
        """The moment (N·m) at angle `q` (rad) and rate `qd` (rad/s); `exp` may be numpy's, which
        overflows to inf where math's raises."""
        return (self.k_low * exp(-self.rate * (q - self.q_low))
                - self.k_high * exp(-self.rate * (self.q_high - q)) - self.damping * qd)

    def to_dict(self) -> dict:
        """JSON form of the passive moment."""
        return {"name": self.name, "coordinate": self.coordinate, "q_low": self.q_low, "q_high": self.q_high,
                "k_low": self.k_low, "k_high": self.k_high, "rate": self.rate, "damping": self.damping}

    @staticmethod
    def from_dict(d: dict) -> "PassiveMoment":
        """Build a passive moment from its (schema-validated) JSON form."""
        return PassiveMoment(d["name"], d["coordinate"], float(d["q_low"]), float(d["q_high"]),
                             float(d.get("k_low", 1.0)), float(d.get("k_high", 1.0)), float(d.get("rate", 10.0)),
                             float(d.get("damping", 0.0)))


@dataclass(frozen=True)
class JointFriction:
    """Joint friction (N·m) on one coordinate: viscous plus Coulomb smoothed by tanh,

        M(q') = -viscous·q' - coulomb·tanh(q' / smoothing)

    viscous in N·m·s/rad, coulomb in N·m, smoothing in rad/s.
    """

    name: str
    coordinate: str
    viscous: float = 0.0
    coulomb: float = 0.0
    smoothing: float = 0.05

    def moment(self, q: float, qd: float, tanh=math.tanh) -> float:
        """The friction moment (N·m) at rate `qd` (rad/s); `q` is unused; `tanh` may be numpy's."""
        return -self.viscous * qd - self.coulomb * tanh(qd / self.smoothing)

    def to_dict(self) -> dict:
        """JSON form of the friction element."""
        return {"name": self.name, "coordinate": self.coordinate, "viscous": self.viscous,
                "coulomb": self.coulomb, "smoothing": self.smoothing}

    @staticmethod
    def from_dict(d: dict) -> "JointFriction":
        """Build a friction element from its (schema-validated) JSON form."""
        return JointFriction(d["name"], d["coordinate"], float(d.get("viscous", 0.0)), float(d.get("coulomb", 0.0)),
                             float(d.get("smoothing", 0.05)))
