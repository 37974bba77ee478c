"""Joints: the tree joints of a description and the coordinates they carry.

Every joint moves its child frame relative to its parent frame by a sequence of
elementary motions about / along axes of the (moving) joint frame; each motion
is one generalised coordinate. Constraint counts follow Table 1 of the study
(3-D): weld 6, revolute 5, prismatic 5, universal 4, cylindrical 4, gimbal 3,
ball 3, planar 3, free 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .interfaces import Frame, Vector3, as_vector3

X: Vector3 = (1.0, 0.0, 0.0)
Y: Vector3 = (0.0, 1.0, 0.0)
Z: Vector3 = (0.0, 0.0, 1.0)
ROTATION = "rotation"
TRANSLATION = "translation"


@dataclass(frozen=True)
class JointType:
    """Number of constraints a joint type imposes and its default elementary motions."""

    constraints: int
    motions: tuple[tuple[str, Vector3], ...]


JOINT_TYPES: dict[str, JointType] = {
    "weld": JointType(6, ()),
    "revolute": JointType(5, ((ROTATION, Z),)),
    "prismatic": JointType(5, ((TRANSLATION, Z),)),
    "cylindrical": JointType(4, ((ROTATION, Z), (TRANSLATION, Z))),
    "universal": JointType(4, ((ROTATION, X), (ROTATION, Y))),
    "planar": JointType(3, ((TRANSLATION, X), (TRANSLATION, Y), (ROTATION, Z))),
    "gimbal": JointType(3, ((ROTATION, Z), (ROTATION, X), (ROTATION, Y))),
    "ball": JointType(3, ((ROTATION, Z), (ROTATION, X), (ROTATION, Y))),
    "free": JointType(0, ((TRANSLATION, X), (TRANSLATION, Y), (TRANSLATION, Z),
                          (ROTATION, Z), (ROTATION, X), (ROTATION, Y))),
}


@dataclass(frozen=True)
class Coordinate:
    """One generalised coordinate (rad or m) of a tree joint.

    `axis` is expressed in the joint frame as moved by the preceding motions of
    the same joint; `range` (lo, hi) is the documented working range; a locked
    coordinate stays at `default`.
    """

    name: str
    kind: str
    axis: Vector3
    range: tuple[float, float] | None = None
    default: float = 0.0
    locked: bool = False

    def to_dict(self) -> dict:
        """JSON form of the coordinate."""
        out: dict = {"name": self.name, "kind": self.kind, "axis": list(self.axis), "default": self.default}
        if self.range is not None:
            out["range"] = list(self.range)
        if self.locked:
            out["locked"] = True
        return out


@dataclass(frozen=True)
class Joint:
    """A tree joint from `parent` (a body name or ``ground``) to `child`.

    `parent_frame` and `child_frame` are the joint frame expressed in the parent
    and the child body; they coincide when all coordinates are zero.
    """

    name: str
    type: str
    parent: str
    child: str
    parent_frame: Frame = field(default_factory=Frame)
    child_frame: Frame = field(default_factory=Frame)
    coordinates: tuple[Coordinate, ...] = ()

    @property
    def constraint_count(self) -> int:
        """Constraints this joint imposes (Grübler, 3-D)."""
        return JOINT_TYPES[self.type].constraints

    def to_dict(self) -> dict:
        """JSON form of the joint."""
        return {"name": self.name, "type": self.type, "parent": self.parent, "child": self.child,
                "parent_frame": self.parent_frame.to_dict(), "child_frame": self.child_frame.to_dict(),
                "coordinates": [c.to_dict() for c in self.coordinates]}

    @staticmethod
    def from_dict(d: dict) -> "Joint":
        """Build a joint from its (schema-validated) JSON form; motions default by type."""
        motions = JOINT_TYPES[d["type"]].motions
        coords = []
        for (kind, axis), c in zip(motions, d.get("coordinates", [])):
            rng = c.get("range")
            coords.append(Coordinate(
                name=c["name"], kind=c.get("kind", kind), axis=as_vector3(c.get("axis", axis)),
                range=None if rng is None else (float(rng[0]), float(rng[1])),
                default=float(c.get("default", 0.0)), locked=bool(c.get("locked", False))))
        return Joint(d["name"], d["type"], d["parent"], d["child"], Frame.from_dict(d.get("parent_frame")),
                     Frame.from_dict(d.get("child_frame")), tuple(coords))
