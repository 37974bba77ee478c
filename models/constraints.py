"""Joints.Constraints: loop-closing constraints between two bodies.

point: the origins of frame_a and frame_b coincide (3 constraints, like a ball);
point_on_line: the origin of frame_b stays on the z-axis of frame_a (2, like a
bearing); weld: the two frames coincide (6).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .interfaces import Frame

# Constrained axes of frame_a: three translations, then three rotations.
CONSTRAINT_AXES: dict[str, tuple[int, ...]] = {
    "point": (1, 1, 1, 0, 0, 0),
    "point_on_line": (1, 1, 0, 0, 0, 0),
    "weld": (1, 1, 1, 1, 1, 1),
}


@dataclass(frozen=True)
class LoopConstraint:
    """A loop-closing constraint between `body_a` and `body_b` (either may be ``ground``)."""

    name: str
    type: str
    body_a: str
    body_b: str
    frame_a: Frame = field(default_factory=Frame)
    frame_b: Frame = field(default_factory=Frame)

    @property
    def constraint_count(self) -> int:
        """Constraints this loop closure imposes (Grübler, 3-D)."""
        return sum(CONSTRAINT_AXES[self.type])

    def to_dict(self) -> dict:
        """JSON form of the constraint."""
        return {"name": self.name, "type": self.type, "body_a": self.body_a, "body_b": self.body_b,
                "frame_a": self.frame_a.to_dict(), "frame_b": self.frame_b.to_dict()}

    @staticmethod
    def from_dict(d: dict) -> "LoopConstraint":
        """Build a constraint from its (schema-validated) JSON form."""
        return LoopConstraint(d["name"], d["type"], d["body_a"], d["body_b"],
                              Frame.from_dict(d.get("frame_a")), Frame.from_dict(d.get("frame_b")))
