"""Combining a robot and an arm into one description, coupled by a weld.

:func:`prefixed` renames every item of a description (``robot.`` / ``arm.``);
:func:`couple` places the robot so that its shoulder and elbow axes line up
with the arm's in the neutral pose, welds the arm's hand (its ``grip`` frame)
to the robot's hand rest, locks the arm's shoulder elevation, and reports the
remaining misalignment. A misalignment beyond :data:`OFFSET_TOLERANCE` or
:data:`ANGLE_TOLERANCE` (:meth:`CouplingReport.misfit`) is reported, not refused:
the model stays sound (the weld closes the loop and the DOF audit holds), but the robot
does not fit the arm, and the weld moves the arm's joints against the robot's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from armrobot.errors import DescriptionError

from .constraints import LoopConstraint
from .description import ModelDescription, check_references
from .interfaces import GROUND, Frame, as_matrix3, as_vector3
from .joints import TRANSLATION, Joint
from .kinematics import Pose, body_poses

ROBOT, ARM = "robot", "arm"
# Beyond these the robot does not fit the arm. A robot fitted to its subject couples to
# within 1e-12 m; setting a Kinarm up on a person aligns its joints with theirs to a few
# millimetres, so 1 mm and 1 degree flag a robot set up for someone else, not rounding.
OFFSET_TOLERANCE = 1e-3               # m: axes apart, hand rest to the hand's grip
ANGLE_TOLERANCE = math.radians(1.0)   # rad: between axes


def prefixed(desc: ModelDescription, prefix: str) -> ModelDescription:
    """A copy of `desc` with every name (bodies, joints, coordinates, constraints,
    actuators, outputs) prefixed by ``prefix.``; ``ground`` stays ground."""
    def n(name: str | None) -> str | None:
        return name if name in (None, GROUND) else f"{prefix}.{name}"

    joints = tuple(replace(j, name=n(j.name), parent=n(j.parent), child=n(j.child),
                           coordinates=tuple(replace(c, name=n(c.name)) for c in j.coordinates)) for j in desc.joints)
    def rename(outputs):
        return tuple(replace(o, name=n(o.name), body=n(o.body), relative_to=n(o.relative_to),
                             terms={n(k): v for k, v in o.terms.items()}) for o in outputs)

    outputs = rename(desc.outputs)
    return replace(
        desc, name=f"{prefix}:{desc.name}", bodies=tuple(replace(b, name=n(b.name)) for b in desc.bodies),
        joints=joints,
        constraints=tuple(replace(c, name=n(c.name), body_a=n(c.body_a), body_b=n(c.body_b)) for c in desc.constraints),
        couplers=tuple(replace(k, name=n(k.name), dependent=n(k.dependent), independent=n(k.independent))
                       for k in desc.couplers),
        actuators=tuple(replace(a, name=n(a.name), coordinate=n(a.coordinate), conjugate_output=n(a.conjugate_output))
                        for a in desc.actuators),
        passive_moments=tuple(replace(m, name=n(m.name), coordinate=n(m.coordinate)) for m in desc.passive_moments),
        frictions=tuple(replace(f, name=n(f.name), coordinate=n(f.coordinate)) for f in desc.frictions),
        outputs=outputs, branch_checks=rename(desc.branch_checks),
        independent_coordinates=tuple(n(c) for c in desc.independent_coordinates))


@dataclass(frozen=True)
class CouplingReport:
    """Misalignment of the coupled model in its neutral pose (m, rad) and the robot's placement."""

    shoulder_offset: float
    shoulder_angle: float
    elbow_offset: float
    elbow_angle: float
    hand_rest_offset: float
    placement: tuple[float, float, float, float]  # base x, y, z (m), yaw about +Y (rad)

    def lines(self) -> list[str]:
        """Human-readable summary."""
        x, y, z, yaw = self.placement
        return [f"robot placed at ({x:.4f}, {y:.4f}, {z:.4f}) m, yaw {math.degrees(yaw):.3f} deg",
                f"shoulder axes: {self.shoulder_offset * 1e3:.3f} mm apart, {math.degrees(self.shoulder_angle):.3f} deg",
                f"elbow axes: {self.elbow_offset * 1e3:.3f} mm apart, {math.degrees(self.elbow_angle):.3f} deg",
                f"hand rest to hand grip: {self.hand_rest_offset * 1e3:.3f} mm"]

    def misfit(self) -> str:
        """What lies beyond the tolerances (:data:`OFFSET_TOLERANCE`, :data:`ANGLE_TOLERANCE`) and
        what it does, e.g. ``elbow axes 15.5 mm apart: the weld strains the arm``; "" when the
        robot fits the arm."""
        axes = []
        for joint, offset, angle in (("shoulder", self.shoulder_offset, self.shoulder_angle),
                                     ("elbow", self.elbow_offset, self.elbow_angle)):
            if offset > OFFSET_TOLERANCE:
                axes.append(f"{joint} axes {offset * 1e3:.1f} mm apart")
            if angle > ANGLE_TOLERANCE:
                axes.append(f"{joint} axes {math.degrees(angle):.1f} deg apart")
        rest = [f"hand rest {self.hand_rest_offset * 1e3:.1f} mm from the hand's grip"
                ] if self.hand_rest_offset > OFFSET_TOLERANCE else []
        if not axes and not rest:
            return ""
        # joints apart turn about different axes, so the weld bends the arm's joints against the
        # robot's; a hand rest off the grip alone is a rigid offset that the weld carries
        effect = "the weld strains the arm" if axes else "the weld holds the hand off the hand rest"
        return f"{', '.join(axes + rest)}: {effect}"

    def to_dict(self) -> dict:
        """JSON form (for a description's metadata)."""
        return {"shoulder_offset_m": self.shoulder_offset, "shoulder_angle_rad": self.shoulder_angle,
                "elbow_offset_m": self.elbow_offset, "elbow_angle_rad": self.elbow_angle,
                "hand_rest_offset_m": self.hand_rest_offset, "placement": list(self.placement)}

    @classmethod
    def from_dict(cls, d: dict) -> CouplingReport:
        """The report of :meth:`to_dict`'s form (other keys of a description's coupling metadata ignored)."""
        return cls(d["shoulder_offset_m"], d["shoulder_angle_rad"], d["elbow_offset_m"], d["elbow_angle_rad"],
                   d["hand_rest_offset_m"], tuple(d["placement"]))


def _axis(desc: ModelDescription, poses: dict[str, Pose], joint: str) -> tuple[np.ndarray, np.ndarray]:
    """Point and unit direction (ground) of the first motion axis of a joint in the given poses."""
    try:
        j = next(j for j in desc.joints if j.name == joint)
    except StopIteration:
        raise DescriptionError(f"{desc.name}: coupling needs a joint named {joint!r}") from None
    R, p = poses[j.parent]
    axis = R @ j.parent_frame.R @ np.asarray(j.coordinates[0].axis)
    return p + R @ j.parent_frame.p, axis / np.linalg.norm(axis)


def _line_distance(p1, d1, p2, d2) -> float:
    n = np.cross(d1, d2)
    if np.linalg.norm(n) < 1e-12:
        return float(np.linalg.norm(np.cross(p2 - p1, d1)))
    return float(abs((p2 - p1) @ n) / np.linalg.norm(n))


def _angle(d1, d2) -> float:
    return float(math.acos(min(1.0, abs(float(d1 @ d2)))))


def _heading(v: np.ndarray) -> float:
    """Counter-clockwise angle (seen from above) of a vector's horizontal part."""
    return math.atan2(-v[2], v[0])


def _placement(base: Joint, position: np.ndarray, yaw: float) -> dict[str, float]:
    """Coordinates of a free base joint that put its child at `position` (m), turned by `yaw` about +Y."""
    if base.type != "free":
        raise DescriptionError(f"coupling needs the robot's base on a free joint, {base.name!r} is {base.type}")
    R_pf = base.parent_frame.R
    moves = [(c, R_pf @ np.asarray(c.axis)) for c in base.coordinates]
    translations = [(c, a) for c, a in moves if c.kind == TRANSLATION]
    values = dict(zip([c.name for c, _ in translations],
                      np.linalg.solve(np.column_stack([a for _, a in translations]), position - base.parent_frame.p)))
    for c, a in moves:
        if c.kind != TRANSLATION:
            values[c.name] = float(np.sign(a @ [0.0, 1.0, 0.0]) * yaw) if abs(a @ [0.0, 1.0, 0.0]) > 0.5 else 0.0
    return {k: float(v) for k, v in values.items()}


def _frame_named(desc: ModelDescription, frame: str) -> str:
    owners = [b.name for b in desc.bodies if frame in b.frames]
    if len(owners) != 1:
        raise DescriptionError(f"{desc.name}: coupling needs exactly one body with a frame {frame!r}, found {owners}")
    return owners[0]


def couple(robot: ModelDescription, arm: ModelDescription, locks: dict[str, float] | None = None,
           shoulder_joint: str = "shoulder", elbow_joint: str = "elbow") -> tuple[ModelDescription, CouplingReport]:
    """Combine `robot` and `arm` (same side) into one description and report the misalignment."""
    if robot.side != arm.side:
        raise DescriptionError(f"coupling a {robot.side} robot with a {arm.side} arm")
    locks = {"shoulder_elv": math.pi / 2} if locks is None else locks
    arm = arm.with_defaults(locks)
    arm_poses = body_poses(arm)
    robot_base = next(j for j in robot.joints if j.parent == GROUND)
    robot0 = robot.with_defaults({c.name: 0.0 for c in robot_base.coordinates})
    robot_poses = body_poses(robot0)
    # place: the robot's shoulder axis through the arm's, its upper arm along the arm's
    s_arm, a_arm = _axis(arm, arm_poses, shoulder_joint)
    e_arm, b_arm = _axis(arm, arm_poses, elbow_joint)
    s_rob, _ = _axis(robot0, robot_poses, shoulder_joint)
    e_rob, _ = _axis(robot0, robot_poses, elbow_joint)
    yaw = _heading(e_arm - s_arm) - _heading(e_rob - s_rob)
    c, s = math.cos(yaw), math.sin(yaw)
    Ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    offset = s_arm - Ry @ s_rob
    placement = _placement(robot_base, offset, yaw)
    placed = robot.with_defaults(placement)
    placed_poses = body_poses(placed)
    s_rob, a_rob = _axis(placed, placed_poses, shoulder_joint)
    e_rob, b_rob = _axis(placed, placed_poses, elbow_joint)
    # weld: the hand's grip frame, expressed on the robot's hand-rest body as it is in the neutral pose
    hand = _frame_named(arm, "grip")
    rest = _frame_named(robot, "hand_rest")
    R_h, p_h = arm_poses[hand]
    grip = arm.body(hand).frames["grip"]
    R_g, p_g = R_h @ grip.R, p_h + R_h @ grip.p
    R_r, p_r = placed_poses[rest]
    rest_point = p_r + R_r @ robot.body(rest).frames["hand_rest"].p
    frame_b = Frame.make(R_r.T @ (p_g - p_r), R_r.T @ R_g)
    report = CouplingReport(_line_distance(s_rob, a_rob, s_arm, a_arm), _angle(a_rob, a_arm),
                            _line_distance(e_rob, b_rob, e_arm, b_arm), _angle(b_rob, b_arm),
                            float(np.linalg.norm(rest_point - p_g)), (*map(float, offset), float(yaw)))
    # lock the arm's coordinates
    arm_locked = replace(arm, joints=tuple(replace(j, coordinates=tuple(
        replace(c_, locked=True) if c_.name in locks else c_ for c_ in j.coordinates)) for j in arm.joints),
        independent_coordinates=tuple(n for n in arm.independent_coordinates if n not in locks))
    r, a = prefixed(placed, ROBOT), prefixed(arm_locked, ARM)
    weld = LoopConstraint("interaction", "weld", f"{ARM}.{hand}", f"{ROBOT}.{rest}", Frame(grip.position, grip.rotation),
                          Frame(as_vector3(frame_b.position), as_matrix3(frame_b.rotation)))
    desc = ModelDescription(
        name=f"{robot.name}+arm", side=robot.side, intended_dof=robot.intended_dof + arm.intended_dof - 6 - len(locks),
        bodies=r.bodies + a.bodies, joints=r.joints + a.joints, constraints=r.constraints + a.constraints + (weld,),
        couplers=r.couplers + a.couplers,
        actuators=r.actuators + a.actuators, passive_moments=r.passive_moments + a.passive_moments,
        frictions=r.frictions + a.frictions,
        outputs=r.outputs + a.outputs, branch_checks=r.branch_checks + a.branch_checks,
        independent_coordinates=r.independent_coordinates,
        gravity=robot.gravity, assembly_tolerance=robot.assembly_tolerance,
        metadata={"robot": robot.metadata, "arm": arm.metadata, "coupling": report.to_dict()})
    check_references(desc, desc.name)
    return desc, report
