"""Sensors: named outputs of a model.

* ``angle``: an affine map ``offset + sum(terms[c] * q_c)`` of coordinates (rad).
  With ``global_angle`` it is a segment angle in the ground plane, which
  mirroring maps to ``pi - angle``.
* ``position``: a point on a body, projected on a `direction` (m) of ground or, with
  `relative_to`, of that body's frame (e.g. Kinarm's hand position in the robot's frame).
* ``torque``: a linear map of actuator loads (N·m), e.g. Kinarm's joint torques.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .interfaces import Vector3, as_vector3


@dataclass(frozen=True)
class Output:
    """A named output; see the module docstring for the kinds."""

    name: str
    kind: str
    terms: dict[str, float] = field(default_factory=dict)
    offset: float = 0.0
    global_angle: bool = False
    body: str | None = None
    point: Vector3 = (0.0, 0.0, 0.0)
    direction: Vector3 = (1.0, 0.0, 0.0)
    relative_to: str | None = None

    def to_dict(self) -> dict:
        """JSON form of the output."""
        if self.kind == "position":
            out = {"name": self.name, "kind": self.kind, "body": self.body,
                   "point": list(self.point), "direction": list(self.direction)}
            if self.relative_to:
                out["relative_to"] = self.relative_to
            return out
        out: dict = {"name": self.name, "kind": self.kind, "terms": dict(self.terms)}
        if self.kind == "angle":
            out["offset"] = self.offset
            out["global_angle"] = self.global_angle
        return out

    @staticmethod
    def from_dict(d: dict) -> "Output":
        """Build an output from its (schema-validated) JSON form."""
        return Output(d["name"], d["kind"], {k: float(v) for k, v in d.get("terms", {}).items()},
                      float(d.get("offset", 0.0)), bool(d.get("global_angle", False)), d.get("body"),
                      as_vector3(d.get("point", (0.0, 0.0, 0.0))), as_vector3(d.get("direction", (1.0, 0.0, 0.0))),
                      d.get("relative_to"))


def angle_value(output: Output, coordinates: dict[str, "float"]):
    """Value (rad) of an ``angle`` output for coordinate values (arrays broadcast)."""
    return output.offset + sum(w * coordinates[c] for c, w in output.terms.items())


def coordinate_from_angle(output: Output, value):
    """Invert a single-coordinate ``angle`` output: (coordinate name, coordinate value in rad)."""
    if output.kind != "angle" or len(output.terms) != 1:
        raise ValueError(f"output {output.name!r} is not a single-coordinate angle")
    (name, w), = output.terms.items()
    return name, (value - output.offset) / w


def torque_value(output: Output, loads: dict[str, "float"]):
    """Value (N·m) of a ``torque`` output for actuator loads by actuator name."""
    return sum(w * loads[a] for a, w in output.terms.items())
