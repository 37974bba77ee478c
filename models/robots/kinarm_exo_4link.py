"""`kinarm-exo-4link`: Kinarm's own 4-link description of the exoskeleton.

L1 (upper arm) turns about the shoulder axis, driven by motor 1; L3 (crank,
length L3_L) turns about the same axis, driven by motor 2; L2 (forearm) is
pinned at the elbow at distance L1 along L1; L2's rear extension L5 (length
L3_L at -L2_L5_ANGLE from L2's axis) is joined to L3's tip by the coupler L4
(parallel to L1, length L1). C_AXIAL is measured from each link's proximal joint
along its axis, C_ANTERIOR along that axis turned +90°; I is about the centre
of mass; MOTORn_I is the rotor inertia after the gear.

Coordinates: `shoulder` (L1's global angle = Kinarm L1Ang), `crank` (L3's
global angle = L2Ang - L2_L5_ANGLE), `elbow` (L2 relative to L1), `coupler`
and `coupler_slide` (L4 on L5's tip: a cylindrical joint, so that the 3-D
loop has no redundant constraint). The loop closes with a point constraint
between L4's proximal end (Kinarm's L4 origin) and L3's tip; the forearm L2,
which carries the hand rest, carries no loop constraint.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import warnings
from collections.abc import Iterator
from pathlib import Path

from armrobot.errors import ArmrobotWarning

from ..description import ModelDescription, check_references
from ..forces import Actuator
from ..constraints import LoopConstraint
from ..parts import Body
from ..sensors import Output
from . import params as P
from .planar import base_joint, link, pin, polar, pivot

NAME = "kinarm-exo-4link"
LINK_ROLES = {1: "L1 (upper arm)", 2: "L2 (forearm)", 3: "L3 (crank)", 4: "L4 (coupler)"}
SPECS: dict[str, P.Spec] = {
    **{k: s for i, role in LINK_ROLES.items() for k, s in {
        **P.mass_specs(f"L{i}", role),
        f"L{i}_C_AXIAL": P.Spec("m", *P.PLANE, f"centre of mass of {role} along its axis from its proximal joint"),
        f"L{i}_C_ANTERIOR": P.Spec("m", *P.PLANE, f"centre of mass of {role} across its axis (+90 deg)"),
    }.items()},
    "L3_L": P.Spec("m", *P.CRANK, "crank L3's length (= the forearm's rear extension L5)"),
    "L2_L5_ANGLE": P.Spec("rad", *P.ANGLE, "angle of the rear extension L5 from the forearm's axis"),
    **P.rotor_specs(),
    "L1": P.Spec("m", *P.SEGMENT, "upper-arm length, shoulder to elbow axis"),
    "L2": P.Spec("m", *P.SEGMENT, "forearm length, elbow axis to hand rest"),
}
PARAMETERS = tuple(SPECS)
ELBOW_RANGE_DEG = (-5, 165)
DEAD_CENTRE_MARGIN_DEG = 1.0
DEFAULT_PARAMETERS = "kinarm_exo_4link_params.json"

# Kinarm's torque convention (KINARM analysis software): TSHO = T1 - T2, TELB = T2.
JOINT_TORQUES = (Output("shoulder_torque", "torque", {"motor1": 1.0, "motor2": -1.0}),
                 Output("elbow_torque", "torque", {"motor2": 1.0}))


def kinarm_outputs(shoulder: str, forearm: str, forearm_offset: float, elbow: str, hand_body: str,
                   hand_point) -> tuple[Output, ...]:
    """The Kinarm channels every exoskeleton model offers (angles in rad, hand in m)."""
    return (
        Output("L1Ang", "angle", {shoulder: 1.0}, 0.0, True),
        Output("L2Ang", "angle", {forearm: 1.0}, forearm_offset, True),
        Output("shoulder_angle", "angle", {shoulder: 1.0}),
        Output("elbow_angle", "angle", {elbow: 1.0}),
        Output("HandX", "position", body=hand_body, point=hand_point, direction=(1.0, 0.0, 0.0), relative_to="base"),
        Output("HandY", "position", body=hand_body, point=hand_point, direction=(0.0, 0.0, -1.0), relative_to="base"),
    ) + JOINT_TORQUES


FITTED = ("L1", "L2")  # the lengths fit() sets: shoulder–elbow, elbow–hand rest


def fit(parameters: dict, upper_arm: float, hand_rest: float) -> dict:
    """The parameter set with its lengths set to a subject's: shoulder–elbow and elbow–hand-rest (m)."""
    return {**parameters, **dict(zip(FITTED, (upper_arm, hand_rest)))}


# A recording's elbow motion (deg): its parameter set's dead centre is checked against it (recorded_elbow)
_RECORDED_ELBOW: contextvars.ContextVar[tuple[float, float] | None] = contextvars.ContextVar("recorded_elbow",
                                                                                             default=None)
DEAD_CENTRE_MOTION_MARGIN_DEG = 10.0  # a recording this close to a dead centre: refused (transmission degenerates)


@contextlib.contextmanager
def recorded_elbow(low_deg: float, high_deg: float) -> Iterator[None]:
    """Within the block, a parameter set is a recording's (its file's own): its dead centre is
    refused only within :data:`DEAD_CENTRE_MOTION_MARGIN_DEG` of the recorded elbow motion
    [`low_deg`, `high_deg`] and warned about (ArmrobotWarning) elsewhere in the elbow's range."""
    token = _RECORDED_ELBOW.set((float(low_deg), float(high_deg)))
    try:
        yield
    finally:
        _RECORDED_ELBOW.reset(token)


def _dead_centres_in_range(angle: float) -> list[float]:
    """The elbow angles (deg) of the dead centres of L2_L5_ANGLE `angle` (rad) inside the elbow's range
    (with its margin)."""
    a = math.degrees(angle) % 180.0
    low, high = ELBOW_RANGE_DEG[0] - DEAD_CENTRE_MARGIN_DEG, ELBOW_RANGE_DEG[1] + DEAD_CENTRE_MARGIN_DEG
    return [e for e in (a - 180.0, a, a + 180.0) if low <= e <= high]


def recording_matters(parameters: dict) -> bool:
    """Whether a description built from `parameters` (a recording's own) depends on the recorded elbow
    motion (:func:`recorded_elbow`): only a dead centre inside the elbow's range is checked against it."""
    angle = parameters.get("L2_L5_ANGLE")
    return not isinstance(angle, (int, float)) or bool(_dead_centres_in_range(float(angle)))


def _check_dead_centre(angle: float, where: str) -> None:
    """Refuse an L2_L5_ANGLE that puts the parallelogram's dead centre (the crank L3 in line
    with L1, at elbow = L2_L5_ANGLE mod 180 deg) inside the elbow's range, or, for a recording's
    parameters (:func:`recorded_elbow`), near its recorded motion (elsewhere in the range: a warning)."""
    inside = _dead_centres_in_range(angle)
    if not inside:
        return
    dead, assumed = inside[0], f"[{ELBOW_RANGE_DEG[0]}, {ELBOW_RANGE_DEG[1]}] deg"
    lines_up = f"{where}: the crank L3 lines up with the upper arm L1 at elbow = {dead:.1f} deg"
    recorded = _RECORDED_ELBOW.get()
    if recorded is None:
        raise P.DescriptionError(f"{lines_up}, inside the elbow's range {assumed} (a dead centre, where the "
                                 f"parallelogram can lock or fold over); change L2_L5_ANGLE")
    motion = f"the recorded elbow motion [{recorded[0]:.1f}, {recorded[1]:.1f}] deg"
    distance = max(recorded[0] - dead, dead - recorded[1], 0.0)
    if distance <= DEAD_CENTRE_MOTION_MARGIN_DEG:
        raise P.DescriptionError(f"{lines_up}, {distance:.1f} deg from {motion} (within "
                                 f"{DEAD_CENTRE_MOTION_MARGIN_DEG:g} deg: a dead centre, where the parallelogram can "
                                 "lock or fold over); check L2_L5_ANGLE")
    warnings.warn(f"{lines_up}, a dead centre inside the elbow's range {assumed}, {distance:.1f} deg from {motion}: "
                  "the trial is evaluated; a motion nearer it would lock or fold the parallelogram",
                  ArmrobotWarning, stacklevel=2)


def build(parameters: str | Path | dict | None = None) -> ModelDescription:
    """The right-side 4-link description from a Kinarm parameter set (file or dict; None: bundled)."""
    p, where = P.read_for_builder(parameters, DEFAULT_PARAMETERS, SPECS, NAME)
    A, r, l1 = p["L2_L5_ANGLE"], p["L3_L"], p["L1"]
    _check_dead_centre(A, where)

    def com(i: int, axis_angle: float = 0.0) -> tuple[float, float]:
        a, n = p[f"L{i}_C_AXIAL"], p[f"L{i}_C_ANTERIOR"]
        c, s = math.cos(axis_angle), math.sin(axis_angle)
        return (a * c - n * s, a * s + n * c)

    def mass(i: int) -> tuple[float, float]:
        return p[f"L{i}_M"], p[f"L{i}_I"]

    base = Body("base", 20.0, (0.0, 0.0, 0.0), ((0.5, 0, 0), (0, 1.0, 0), (0, 0, 0.5)), {"shoulder": pivot(0, 0)})
    L1 = link("L1", *mass(1), com(1), {"elbow": (l1, 0.0)})
    L3 = link("L3", *mass(3), com(3), {"tip": (r, 0.0)})
    L2 = link("L2", *mass(2), com(2), {"L5_tip": polar(r, -A), "hand_rest": (p["L2"], 0.0)})
    L4 = link("L4", *mass(4), com(4), {"tip": (l1, 0.0)})
    neutral_shoulder, neutral_elbow = 0.0, math.pi / 2
    crank0 = neutral_shoulder + neutral_elbow - A
    joints = (
        base_joint(base),
        pin("shoulder", base, "shoulder", L1, None, "shoulder", neutral_shoulder, (-60, 150)),
        pin("crank", base, "shoulder", L3, None, "crank", crank0),
        pin("elbow", L1, "elbow", L2, None, "elbow", neutral_elbow, ELBOW_RANGE_DEG),
        # L4 hangs from L5's tip and closes on L3's tip, so the forearm L2 (hand rest) carries no closure
        pin("coupler", L2, "L5_tip", L4, "tip", "coupler", neutral_shoulder - (neutral_shoulder + neutral_elbow),
            slide="coupler_slide"),
    )
    desc = ModelDescription(
        name=NAME, side="right", intended_dof=2, bodies=(base, L1, L3, L2, L4), joints=joints,
        constraints=(LoopConstraint("parallelogram", "point", "L4", "L3", pivot(0.0, 0.0), L3.frames["tip"],
                                    planar=True),),
        actuators=(Actuator("motor1", "shoulder", p["MOTOR1_I"], "M1Tor", "L1Ang"),
                   Actuator("motor2", "crank", p["MOTOR2_I"], "M2Tor", "L2Ang")),
        outputs=kinarm_outputs("shoulder", "crank", A, "elbow", "L2", L2.frames["hand_rest"].position),
        independent_coordinates=("shoulder", "crank"),
        # the parallelogram turns the forearm with the crank; its folded branch does not
        branch_checks=(Output("forearm_follows_crank", "angle", {"shoulder": 1.0, "elbow": 1.0, "crank": -1.0}, -A),),
        metadata={"parameters": p, "source": "Kinarm 4-link exoskeleton description",
                  "hand": "HandX/HandY: the hand rest, at L2 along L2 from the elbow (no pointer offset)"},
    )
    check_references(desc, NAME)
    return desc
