"""Grübler–Kutzbach count and the construction rules for closed chains.

Everything here reads the description only; the numerical DOF and the count of
redundant constraints come from the assembled plant (:mod:`armrobot.plant.audit`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constraints import LoopConstraint
from .description import ModelDescription
from .interfaces import GROUND, rotation_about
from .joints import ROTATION, Coordinate
from .kinematics import Pose, body_poses


@dataclass(frozen=True)
class GrublerCount:
    """n = 6·bodies − constraints (3-D); locked coordinates count as constraints."""

    bodies: int
    joint_constraints: int
    loop_constraints: int
    locked_coordinates: int

    @property
    def dof(self) -> int:
        """Grübler–Kutzbach mobility."""
        return 6 * self.bodies - self.joint_constraints - self.loop_constraints - self.locked_coordinates


def grubler(desc: ModelDescription) -> GrublerCount:
    """Grübler–Kutzbach count of `desc` per Table 1 of the study."""
    return GrublerCount(
        bodies=len(desc.bodies),
        joint_constraints=sum(j.constraint_count for j in desc.joints),
        loop_constraints=sum(c.constraint_count for c in desc.constraints + desc.couplers),  # a coupler: 1
        locked_coordinates=sum(c.locked for c in desc.coordinates),
    )


def tree_path(desc: ModelDescription, body: str) -> list[str]:
    """Names of the tree joints from ground to `body` (outermost last)."""
    parent_joint = {j.child: j for j in desc.joints}
    path: list[str] = []
    seen = set()
    while body != GROUND and body in parent_joint and body not in seen:
        seen.add(body)
        j = parent_joint[body]
        path.append(j.name)
        body = j.parent
    return path[::-1]


def loop_joints(desc: ModelDescription, body_a: str, body_b: str) -> frozenset[str]:
    """The tree joints on the loop that a constraint between the two bodies closes."""
    return frozenset(set(tree_path(desc, body_a)) ^ set(tree_path(desc, body_b)))


def rule_violations(desc: ModelDescription) -> list[str]:
    """Every violation of the construction rules 1–5, each naming what is at fault."""
    out: list[str] = []
    # Rule 1: joints build a tree rooted at ground.
    parents: dict[str, list[str]] = {b.name: [] for b in desc.bodies}
    for j in desc.joints:
        parents.setdefault(j.child, []).append(j.name)
    for body, js in parents.items():
        if len(js) == 0:
            out.append(f"rule 1 (tree): body {body!r} has no parent joint")
        elif len(js) > 1:
            out.append(f"rule 1 (tree): body {body!r} has {len(js)} parent joints {js}; close loops with constraints")
    parent_of = {j.child: j.parent for j in desc.joints}
    for b in desc.bodies:
        seen, cur = set(), b.name
        while cur != GROUND and cur in parent_of:
            if cur in seen:
                out.append(f"rule 1 (tree): body {b.name!r} is on a cycle of tree joints, not connected to ground")
                break
            seen.add(cur)
            cur = parent_of[cur]
    # Rule 2: one loop-closing constraint per loop.
    loops: dict[frozenset[str], str] = {}
    for c in desc.constraints:
        key = loop_joints(desc, c.body_a, c.body_b)
        if key in loops:
            out.append(f"rule 2 (one closure per loop): constraints {loops[key]!r} and {c.name!r} close the same loop")
        else:
            loops[key] = c.name
    # Rule 3: at most one loop-closing constraint per body.
    carried: dict[str, list[str]] = {}
    for c in desc.constraints:
        for b in (c.body_a, c.body_b):
            if b != GROUND:
                carried.setdefault(b, []).append(c.name)
    for b, cs in carried.items():
        if len(cs) > 1:
            out.append(f"rule 3 (one closure per body): body {b!r} carries {len(cs)} loop constraints {cs}")
    # Rule 4: actuated, prescribed and measured coordinates sit on tree joints, never replaced by a constraint.
    used: dict[str, str] = {}
    for a in desc.actuators:
        used.setdefault(a.coordinate, f"actuated by {a.name!r}")
    for n in desc.independent_coordinates:
        used.setdefault(n, "prescribed")
    for o in desc.outputs:
        if o.kind == "angle":
            for n in o.terms:
                used.setdefault(n, f"measured by output {o.name!r}")
    for j in desc.joints:
        for coord in j.coordinates:
            if coord.locked and coord.name in desc.independent_coordinates:
                out.append(f"rule 5 (prescribe DOF coordinates): coordinate {coord.name!r} is prescribed but locked")
        special = [c.name for c in j.coordinates if c.name in used]
        if not special:
            continue
        for c in desc.constraints:
            if {c.body_a, c.body_b} == {j.parent, j.child}:
                out.append(f"rule 4 (no constraint where actuated / prescribed / measured): constraint {c.name!r} "
                           f"acts across joint {j.name!r}, whose coordinate {special[0]!r} is {used[special[0]]}")
    # Rule 5: prescribe exactly as many coordinates as the model has DOF.
    if len(desc.independent_coordinates) != desc.intended_dof:
        out.append(f"rule 5 (prescribe DOF coordinates): {len(desc.independent_coordinates)} independent "
                   f"coordinate(s) for an intended DOF of {desc.intended_dof}")
    return out


PARALLEL = 1e-9  # |sin| of the angle between two axes taken as parallel
OUT_OF_PLANE = 1e-9  # m: frames this far apart along a planar loop's normal are in one plane


def _loop_axes(desc: ModelDescription, c: LoopConstraint, poses: dict[str, Pose]) -> list[tuple[Coordinate, np.ndarray]]:
    """Each unlocked coordinate on the loop that `c` closes and its unit axis in ground at the default pose."""
    on_loop = loop_joints(desc, c.body_a, c.body_b)
    out = []
    for j in desc.joints:
        if j.name not in on_loop:
            continue
        R = poses[j.parent][0] @ j.parent_frame.R  # the joint frame, moved by the joint's preceding motions
        for coord in j.coordinates:
            if not coord.locked:
                out.append((coord, R @ (np.asarray(coord.axis, dtype=float) / np.linalg.norm(coord.axis))))
            if coord.kind == ROTATION:
                R = R @ rotation_about(coord.axis, coord.default)
    return out


def plane_normal(desc: ModelDescription, c: LoopConstraint, poses: dict[str, Pose] | None = None) -> np.ndarray:
    """The normal of a planar loop's plane in ground at the default pose: frame_a's z-axis."""
    poses = poses or body_poses(desc)
    return poses[c.body_a][0] @ c.frame_a.R[:, 2]


def planar_slides(desc: ModelDescription, c: LoopConstraint) -> tuple[str, ...]:
    """The coordinates of a planar loop that slide along its normal: a 3-D closure needs them
    (cylindrical joints' slides), in planar motion they keep their value. Read from the joints
    alone: unlike :func:`_loop_axes`, no poses (every stepping plant asks, for each planar loop)."""
    on_loop = loop_joints(desc, c.body_a, c.body_b)
    return tuple(coord.name for j in desc.joints if j.name in on_loop for coord in j.coordinates
                 if not coord.locked and coord.kind != ROTATION)


def check_planar_loops(desc: ModelDescription, fail) -> None:
    """A loop constraint flagged `planar` must close a loop that moves in the plane normal to
    frame_a's z-axis: every unlocked coordinate around the loop turns about or slides along
    that normal, both frames lie in one plane at the default pose (a weld's frames also share
    the normal), and the slides, which a planar plant keeps at their value, are neither driven,
    prescribed, coupled nor loaded. `fail(field, message)` raises."""
    poses = None
    used = ({a.coordinate for a in desc.actuators} | set(desc.independent_coordinates)
            | {m.coordinate for m in desc.passive_moments + desc.frictions}
            | {e for k in desc.couplers for e in (k.dependent, k.independent)})  # the same for every loop
    for i, c in enumerate(desc.constraints):
        if not c.planar:
            continue
        poses = poses or body_poses(desc)
        where = f"constraints[{i}].planar"
        n = plane_normal(desc, c, poses)
        axes = _loop_axes(desc, c, poses)
        if not axes:
            fail(where, f"constraint {c.name!r} closes no loop of moving joints, so it is not a planar loop")
        for coord, axis in axes:
            if np.linalg.norm(np.cross(axis, n)) > PARALLEL:
                fail(where, f"constraint {c.name!r} is not a planar loop: coordinate {coord.name!r} "
                     f"{'turns about' if coord.kind == ROTATION else 'slides along'} {np.round(axis, 6).tolist()}, "
                     f"not the plane normal {np.round(n, 6).tolist()} (frame_a's z-axis)")
        Rb, pb = poses[c.body_b]
        if c.type == "weld" and np.linalg.norm(np.cross(Rb @ c.frame_b.R[:, 2], n)) > PARALLEL:
            fail(where, f"constraint {c.name!r} is not a planar loop: frame_b's z-axis is not frame_a's")
        Ra, pa = poses[c.body_a]
        apart = float(n @ ((pb + Rb @ c.frame_b.p) - (pa + Ra @ c.frame_a.p)))
        if abs(apart) > OUT_OF_PLANE:
            fail(where, f"constraint {c.name!r} is not a planar loop: its frames are {apart:.3g} m apart along "
                 "the plane normal at the default pose")
        for coord, _ in axes:
            if coord.kind != ROTATION and coord.name in used:
                fail(where, f"constraint {c.name!r}: its slide {coord.name!r} along the plane normal is driven, "
                     "prescribed, coupled or loaded, so a planar plant cannot keep it at its value")
