"""Independent oracle: the weld wrench the hand rest of a coupled model exerts on the hand, at rest
and while moving, by d'Alembert's principle on the arm's free coordinates.

About every free arm coordinate j (axis a_j through p_j, ground) the weld's force F at the grip
point and moment M on the hand balance the weights, the inertial forces and the rates of angular
momentum of the bodies j carries, and j's passive moment and friction:

    a_j · [ (r_grip - p_j) × F + M + Σ_b ((r_b - p_j) × m_b (g - r̈_b) - Ḣ_b) ] + Q_j(q, q') = 0,

Ḣ_b the rate of body b's angular momentum about its centre of mass. The arm has six free
coordinates on its path to the hand (the seventh, shoulder elevation, is locked), so the six
equations fix F and M. Only the numpy kinematics of the description
(:func:`armrobot.models.kinematics.body_poses`: positions and axes) enter; the motion's rates,
body accelerations and angular momentum rates are 5-point central differences of those poses
along the motion (error ~δ⁴): no mass matrix, no multiplier, no inverse dynamics of armrobot's.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from armrobot.models.kinematics import body_poses, joint_motion

FIRST = np.array([1.0, -8.0, 0.0, 8.0, -1.0]) / 12.0      # f'(0) δ from f(-2δ), ..., f(2δ)
SECOND = np.array([-1.0, 16.0, -30.0, 16.0, -1.0]) / 12.0  # f''(0) δ²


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


def _com(body, pose) -> np.ndarray:
    R, p = pose
    return p + R @ np.asarray(body.com)


def held_moments(desc, positions_at: Callable[[float], dict], t: float, delta: float = 5e-4) -> dict[str, float]:
    """a_j · Σ_b ((r_b - p_j) × m_b (g - r̈_b) - Ḣ_b) + Q_j(q, q') (N·m) at time t (s) for every free
    arm coordinate j, b over the arm bodies j carries; `positions_at(t)`: every coordinate's value
    (by name) at time t. A constant `positions_at` gives the weights' moments and the passive
    moments at rest (every difference is zero)."""
    samples = [positions_at(t + i * delta) for i in range(-4, 5)]  # 9 times: rates of rates at the middle
    poses = [body_poses(desc, v) for v in samples]
    values = samples[4]
    axes, _ = arm_axes(desc, values)
    g = np.asarray(desc.gravity)
    inertial = {}  # body -> (centre of mass, m (g - r̈), Ḣ) at t
    for b in (b for b in desc.bodies if b.name.startswith("arm.")):
        centres = np.array([_com(b, pose[b.name]) for pose in poses[2:7]])
        acceleration = SECOND @ centres / delta**2
        momenta = []
        for i in range(2, 7):  # H = R I Rᵀ ω about the centre of mass, ω from Ṙ Rᵀ
            rotations = np.array([poses[i + k][b.name][0] for k in range(-2, 3)])
            R = poses[i][b.name][0]
            W = np.tensordot(FIRST, rotations, axes=1) / delta @ R.T
            omega = 0.5 * np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]])
            momenta.append(R @ b.I @ R.T @ omega)
        inertial[b.name] = (centres[2], b.mass * (g - acceleration), FIRST @ np.array(momenta) / delta)
    out = {}
    for name, (point, axis) in axes.items():
        total = sum(np.cross(r - point, weight) - spin for body, (r, weight, spin) in inertial.items()
                    if carried_by(desc, name, body))
        rate = float(FIRST @ [samples[4 + k][name] for k in range(-2, 3)]) / delta
        forces = [m for m in (*desc.passive_moments, *desc.frictions) if m.coordinate == name]
        out[name] = float(np.asarray(total) @ axis) + sum(m.moment(values[name], rate) for m in forces)
    return out


def weld_wrench(desc, positions_at: Callable[[float], dict], t: float, delta: float = 5e-4
                ) -> tuple[np.ndarray, np.ndarray]:
    """(F, M): the weld's force (N) at the grip point and moment (N·m) on the hand, ground axes, at
    time t of the motion `positions_at` (as :func:`held_moments` takes it)."""
    values = positions_at(t)
    axes, poses = arm_axes(desc, values)
    if len(axes) != 6:
        raise ValueError(f"the d'Alembert balance needs six free arm coordinates, the model has {len(axes)}")
    r = grip_point(desc, poses)
    held = held_moments(desc, positions_at, t, delta)
    rows, rhs = [], []
    for name, (point, axis) in axes.items():
        # a · ((r - p) × F + M) = (a × (r - p)) · F + a · M: a row acting on (F, M)
        rows.append(np.concatenate([np.cross(axis, r - point), axis]))
        rhs.append(-held[name])
    x = np.linalg.solve(np.array(rows), np.array(rhs))
    return x[:3], x[3:]


def static_weld_wrench(desc, values: dict) -> tuple[np.ndarray, np.ndarray]:
    """(F, M) holding the arm at rest at coordinate `values` (by name, every coordinate)."""
    return weld_wrench(desc, lambda t: values, 0.0)
