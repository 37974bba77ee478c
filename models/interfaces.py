"""Contracts shared by the parts of a model description: frames and rotations.

A frame is a position (m) and a rotation matrix whose columns are the frame's
axes expressed in the owning body's coordinates. Ground frame: Y up, gravity
-Y; the planar robots move in the horizontal X-Z plane.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Vector3 = tuple[float, float, float]
Matrix3 = tuple[Vector3, Vector3, Vector3]

IDENTITY: Matrix3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
GROUND = "ground"


def as_vector3(values) -> Vector3:
    """Return `values` as a tuple of three floats."""
    x, y, z = (float(v) for v in values)
    return (x, y, z)


def as_matrix3(rows) -> Matrix3:
    """Return a 3x3 nested sequence as a tuple of row tuples."""
    a, b, c = (as_vector3(r) for r in rows)
    return (a, b, c)


def rotation_about(axis, angle) -> np.ndarray:
    """Rotation matrix for `angle` (rad) about the unit vector `axis` (Rodrigues); for an array
    of angles, one matrix per angle (shape (..., 3, 3))."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    s, c = np.sin(angle), np.cos(angle)
    if np.ndim(angle):
        s, c = s[..., None, None], c[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def z_to(axis) -> np.ndarray:
    """A rotation whose third column is the unit vector `axis` (maps local z onto it)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, a))
    if c > 1.0 - 1e-15:
        return np.eye(3)
    if c < -1.0 + 1e-15:
        return rotation_about([1.0, 0.0, 0.0], np.pi)
    return rotation_about(np.cross(z, a), np.arccos(np.clip(c, -1.0, 1.0)))


@dataclass(frozen=True)
class Frame:
    """A frame fixed on a body: origin `position` (m) and axes `rotation` (columns)."""

    position: Vector3 = (0.0, 0.0, 0.0)
    rotation: Matrix3 = field(default=IDENTITY)

    @property
    def R(self) -> np.ndarray:
        """Rotation matrix as a numpy array."""
        return np.array(self.rotation, dtype=float)

    @property
    def p(self) -> np.ndarray:
        """Origin as a numpy array (m)."""
        return np.array(self.position, dtype=float)

    @staticmethod
    def make(position=(0.0, 0.0, 0.0), rotation=None) -> "Frame":
        """Build a frame from array-likes; `rotation` defaults to the identity."""
        rot = IDENTITY if rotation is None else as_matrix3(np.asarray(rotation, dtype=float).tolist())
        return Frame(as_vector3(position), rot)

    def to_dict(self) -> dict:
        """JSON form: the rotation is omitted when it is the identity."""
        out: dict = {"position": list(self.position)}
        if tuple(map(tuple, self.rotation)) != IDENTITY:  # exactly the identity (as tuples: no numpy per frame)
            out["rotation"] = [list(r) for r in self.rotation]
        return out

    @staticmethod
    def from_dict(d: dict | None) -> "Frame":
        """Inverse of :meth:`to_dict`; a missing frame is the body's own frame."""
        if d is None:
            return Frame()
        return Frame.make(d.get("position", (0.0, 0.0, 0.0)), d.get("rotation"))
