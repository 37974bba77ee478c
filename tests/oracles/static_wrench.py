"""Independent oracle: the weld wrench that holds the arm of a coupled model at rest, by virtual work.

At rest the hand's weld wrench (force F at the grip point and moment M, on the hand, ground
axes) balances, about every free arm coordinate's axis, the moment of the weights of the bodies
it carries and the coordinate's passive moment:

    a_j · [ (r_grip - p_j) × F + M + Σ_distal (r_b - p_j) × m_b g ] + Q_passive,j(q) = 0.

The arm has six free coordinates on its path to the hand (the seventh, shoulder elevation, is
locked), so the six equations fix F and M. Only the numpy kinematics of the description
(:func:`armrobot.models.kinematics.body_poses`, positions and axes) enter: no mass matrix, no
multiplier, no inverse dynamics of armrobot's. In the horizontal plane the motion does not change
the vertical force (the inertial forces lie in the plane and have no moment about its axes), so
F_y of this oracle is the weld's vertical force while the robot moves too.
"""

from __future__ import annotations

import numpy as np

from armrobot.models.kinematics import body_poses, joint_motion


def arm_axes(desc, values: dict) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], dict]:
    """(point, unit axis) in ground of every unlocked arm coordinate, and every body's pose."""
    poses = body_poses(desc, values)
    out = {}
    for j in desc.joints:
        if not j.child.startswith("arm."):
            continue
        R, p = poses[j.parent]
        RJ, pJ = R @ j.parent_frame.R, p + R @ j.parent_frame.p
        for k, c in enumerate(j.coordinates):
            Rm, _ = joint_motion(j, [values[x.name] for x in j.coordinates[:k]] + [0.0] * (len(j.coordinates) - k))
            if not c.locked:
                out[c.name] = (pJ, RJ @ Rm @ np.asarray(c.axis))
    return out, poses


def carried_by(desc, coordinate: str, body: str) -> bool:
    """Whether `body` moves with `coordinate` (is in the subtree of its joint)."""
    joint = next(j for j in desc.joints if coordinate in [c.name for c in j.coordinates])
    parent = {j.child: j.parent for j in desc.joints}
    cur = body
    while cur in parent:
        if cur == joint.child:
            return True
        cur = parent[cur]
    return False


def grip_point(desc, poses) -> np.ndarray:
    """The weld's point on the hand (its frame_a origin on body_a), ground."""
    grip = next(c for c in desc.constraints if c.name == "interaction")
    Rh, ph = poses[grip.body_a]
    return ph + Rh @ np.asarray(grip.frame_a.position)


def gravity_moments(desc, values: dict) -> dict[str, float]:
    """a_j · Σ (r_b - p_j) × m_b g over the arm bodies coordinate j carries (N·m), and the
    coordinate's passive moment at rest added."""
    axes, poses = arm_axes(desc, values)
    g = np.asarray(desc.gravity)
    out = {}
    for name, (point, axis) in axes.items():
        moment = sum(np.cross(poses[b.name][1] + poses[b.name][0] @ np.asarray(b.com) - point, b.mass * g)
                     for b in desc.bodies if b.name.startswith("arm.") and carried_by(desc, name, b.name))
        out[name] = float(np.asarray(moment) @ axis) + sum(
            m.moment(values[name], 0.0) for m in desc.passive_moments if m.coordinate == name)
    return out


def static_weld_wrench(desc, values: dict) -> tuple[np.ndarray, np.ndarray]:
    """(F, M): the weld's force (N) at the grip point and moment (N·m) on the hand, ground axes, that
    hold the arm at rest at coordinate `values` (by name, every coordinate of the description)."""
    axes, poses = arm_axes(desc, values)
    if len(axes) != 6:
        raise ValueError(f"the virtual-work balance needs six free arm coordinates, the model has {len(axes)}")
    r = grip_point(desc, poses)
    held = gravity_moments(desc, values)
    rows, rhs = [], []
    for name, (point, axis) in axes.items():
        # a · ((r - p) × F + M) = (a × (r - p)) · F + a · M: a row acting on (F, M)
        rows.append(np.concatenate([np.cross(axis, r - point), axis]))
        rhs.append(-held[name])
    x = np.linalg.solve(np.array(rows), np.array(rhs))
    return x[:3], x[3:]
