"""Parts: rigid bodies with mass properties and named frames."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .interfaces import Frame, Matrix3, Vector3, as_matrix3, as_vector3


@dataclass(frozen=True)
class Body:
    """A rigid body.

    mass in kg; `com` (m) in body coordinates; `inertia` (kg·m²) about the
    centre of mass in body axes; `frames` name points of interest; `visual` is
    an optional list of polylines (body coordinates, m) used only for drawings.
    """

    name: str
    mass: float
    com: Vector3 = (0.0, 0.0, 0.0)
    inertia: Matrix3 = field(default=((0.0, 0.0, 0.0),) * 3)
    frames: dict[str, Frame] = field(default_factory=dict)
    visual: tuple[tuple[Vector3, ...], ...] = ()

    @property
    def I(self) -> np.ndarray:
        """Inertia tensor about the centre of mass (kg·m²)."""
        return np.array(self.inertia, dtype=float)

    def to_dict(self) -> dict:
        """JSON form of the body."""
        out: dict = {"name": self.name, "mass": self.mass, "com": list(self.com),
                     "inertia": [list(r) for r in self.inertia]}
        if self.frames:
            out["frames"] = {k: f.to_dict() for k, f in self.frames.items()}
        if self.visual:
            out["visual"] = [[list(p) for p in line] for line in self.visual]
        return out

    @staticmethod
    def from_dict(d: dict) -> "Body":
        """Build a body from its (schema-validated) JSON form."""
        return Body(
            name=d["name"],
            mass=float(d["mass"]),
            com=as_vector3(d.get("com", (0.0, 0.0, 0.0))),
            inertia=as_matrix3(d.get("inertia", ((0, 0, 0),) * 3)),
            frames={k: Frame.from_dict(v) for k, v in d.get("frames", {}).items()},
            visual=tuple(tuple(as_vector3(p) for p in line) for line in d.get("visual", [])),
        )
