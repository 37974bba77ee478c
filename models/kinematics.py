"""Tree kinematics of a description in plain numpy.

Used for drawings, mirroring checks and as an independent cross-check of the
Exudyn plant's kinematics; it ignores loop constraints (the caller passes an
assembled set of coordinates).
"""

from __future__ import annotations

import numpy as np

from .description import ModelDescription
from .interfaces import GROUND, rotation_about
from .joints import ROTATION, Joint

Pose = tuple[np.ndarray, np.ndarray]  # (rotation 3x3, position m) of a body frame in ground


def turned(R: np.ndarray, v) -> np.ndarray:
    """R v for a rotation (3, 3) or a stack of them (..., 3, 3) and a vector (3,) or a stack (..., 3)."""
    return (R @ np.asarray(v, dtype=float)[..., None])[..., 0]


def joint_motion(joint: Joint, values: list) -> Pose:
    """Pose of the joint's moving frame relative to its frame on the parent (rad, m); values may
    be arrays (one pose per sample: rotations (..., 3, 3), positions (..., 3))."""
    R = np.eye(3)
    p = np.zeros(3)
    for coord, q in zip(joint.coordinates, values):
        if coord.kind == ROTATION:
            R = R @ rotation_about(coord.axis, q)
        else:
            p = p + turned(R, coord.axis) * np.asarray(q, dtype=float)[..., None]
    return R, p


def body_poses(desc: ModelDescription, values: dict | None = None) -> dict[str, Pose]:
    """Pose of every body frame in ground for coordinate `values` (defaults where missing).
    Values may be arrays of samples (all of one shape): each pose is then a stack, one per
    sample (a body that no given coordinate moves keeps a single pose)."""
    values = values or {}
    poses: dict[str, Pose] = {GROUND: (np.eye(3), np.zeros(3))}
    pending = list(desc.joints)
    while pending:
        progressed = False
        for j in list(pending):
            if j.parent not in poses:
                continue
            Rp, pp = poses[j.parent]
            Rm, pm = joint_motion(j, [values.get(c.name, c.default) for c in j.coordinates])
            RJ = Rp @ j.parent_frame.R @ Rm
            pJ = pp + turned(Rp, j.parent_frame.p + turned(j.parent_frame.R, pm))
            RB = RJ @ j.child_frame.R.T
            poses[j.child] = (RB, pJ - turned(RB, j.child_frame.p))
            pending.remove(j)
            progressed = True
        if not progressed:
            break
    return poses


def point_in_ground(poses: dict[str, Pose], body: str, point) -> np.ndarray:
    """Ground position (m) of `point` given in `body` coordinates."""
    R, p = poses[body]
    return p + turned(R, point)
