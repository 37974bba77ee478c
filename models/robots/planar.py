"""Helpers for planar linkages moving in the horizontal plane.

Kinarm's plane coordinates (x: subject's right, y: forward) map to ground as
(x, 0, -y), so a counter-clockwise angle seen from above is a positive rotation
about +Y. A link's body frame has its origin at the proximal joint and its
x-axis along the link's reference direction; (u, v) are link coordinates along
that axis and along it turned +90°.
"""

from __future__ import annotations

import math

import numpy as np

from ..interfaces import Frame, rotation_about
from ..joints import Coordinate, Joint, JOINT_TYPES
from ..parts import Body

UP = (0.0, 1.0, 0.0)
# Joint frames turn about their z-axis; this one points z up.
Z_UP = rotation_about([1.0, 0.0, 0.0], -math.pi / 2)


def plane(u: float, v: float) -> tuple[float, float, float]:
    """Plane coordinates (m) to 3-D body / ground coordinates."""
    return (float(u), 0.0, float(-v))


def polar(r: float, angle: float) -> tuple[float, float]:
    """Plane point at distance `r` (m) and angle `angle` (rad, CCW)."""
    return (r * math.cos(angle), r * math.sin(angle))


def pivot(u: float, v: float) -> Frame:
    """A joint frame at plane point (u, v) whose z-axis points up."""
    return Frame.make(plane(u, v), Z_UP)


def link(name: str, mass: float, inertia: float, com: tuple[float, float],
         points: dict[str, tuple[float, float]]) -> Body:
    """A planar link: mass (kg), yaw inertia about its COM (kg·m²), COM and named points (u, v in m).

    The out-of-plane inertias are set as for a thin plate (Iyy = Ixx + Izz).
    """
    frames = {k: pivot(*p) for k, p in points.items()}
    outline = [plane(0.0, 0.0)] + [plane(*p) for p in points.values()]
    return Body(name, float(mass), plane(*com), tuple(map(tuple, np.diag([inertia / 2, inertia, inertia / 2]).tolist())),
                frames, (tuple(outline),))


def pin(name: str, parent: Body | None, at: str | tuple[float, float], child: Body, child_at: str | None,
        coordinate: str, default: float = 0.0, range_deg: tuple[float, float] | None = None,
        slide: str | None = None) -> Joint:
    """A revolute joint about the vertical axis (cylindrical with a `slide` coordinate).

    `at` is a frame name on `parent` or a plane point on ground (parent None);
    `child_at` a frame name on `child` (None: the child's origin).
    """
    parent_frame = parent.frames[at] if parent is not None else pivot(*at)
    child_frame = child.frames[child_at] if child_at else pivot(0.0, 0.0)
    rng = None if range_deg is None else (math.radians(range_deg[0]), math.radians(range_deg[1]))
    kind = "cylindrical" if slide else "revolute"
    (rk, ra), *rest = JOINT_TYPES[kind].motions
    coords = [Coordinate(coordinate, rk, ra, rng, float(default))]
    if slide:
        coords.append(Coordinate(slide, rest[0][0], rest[0][1], (-0.05, 0.05), 0.0))
    return Joint(name, kind, parent.name if parent is not None else "ground", child.name,
                 parent_frame, child_frame, tuple(coords))


def base_joint(base: Body, placement=(0.0, 0.0, 0.0)) -> Joint:
    """The base plate's 6-DOF joint to ground, locked at `placement` (m) so the robot can be moved."""
    names = ("base_x", "base_y", "base_z", "base_rz", "base_rx", "base_ry")
    values = list(placement) + [0.0, 0.0, 0.0]
    coords = tuple(Coordinate(n, k, a, None, float(v), locked=True)
                   for n, (k, a), v in zip(names, JOINT_TYPES["free"].motions, values))
    return Joint("base_placement", "free", "ground", base.name, Frame(), Frame(), coords)
