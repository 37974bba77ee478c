"""`kinarm-exo`: the study's detailed topology of the Kinarm exoskeleton (its §3.2, Fig. 3).

12 moving links on a base plate: U1–U5 carry motor 1 to the upper arm, F1–F7
carry motor 2 to the forearm. 12 tree joints (7 revolute, 5 cylindrical) and 5
point constraints, one per loop, at most one per body, none on the motor joints
base–U5 and base–F7. Every loop is a parallelogram, so each motor turns exactly
with its segment (motor 1 = upper-arm angle = Kinarm L1Ang, motor 2 = forearm
angle = L2Ang), the same convention as the 4-link model:

* loop A  base–U5–U4–U3: motor-1 crank U5 at M1, idler U3 at P, coupler U4;
* loop B  base–U3–U2–U1: idler U3, coupler U2, upper arm U1 at the shoulder S;
* loop C  base–F7–F5–F6: motor-2 crank F7 at M2, idler F6 at Q, coupler F5;
* loop D  base–F6–F4–F3: idler F6, coupler F4, elbow crank F3 at S;
* loop E  S–F3–F2–F1–U1: crank F3, coupler F2 (parallel to the upper arm), the
  forearm's rear extension; F1 is pinned to U1 at the elbow and carries the
  hand rest at `forearm_length`.

On the forearm side the couplers hang from the distal member of each loop
(F2 from F1, F4 from F3, F5 from F6) and close on the proximal one, so the
forearm F1, which carries the hand rest and will take the weld to a subject's
hand, carries no loop constraint of its own.
Each coupler sits on a cylindrical joint (its pin lets it slide along the
vertical axis): the loop's point constraint then fixes that slide, which removes
the out-of-plane redundancy of a 3-D parallelogram. The crank angles place
the parallelograms' dead centres outside the coordinate ranges. Masses and
inertias are representative, NOT manufacturer data; each link's centre of mass
is at the middle of its main segment.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..constraints import LoopConstraint
from ..description import ModelDescription, check_references
from ..forces import Actuator
from ..parts import Body
from ..sensors import Output
from . import params as P
from .kinarm_exo_4link import kinarm_outputs
from .planar import base_joint, link, pin, pivot, polar

NAME = "kinarm-exo"
LINKS = ("U1", "U2", "U3", "U4", "U5", "F1", "F2", "F3", "F4", "F5", "F6", "F7")
LINK_ROLES = {"U1": "the upper arm", "U2": "loop B's coupler", "U3": "the upper-arm idler", "U4": "loop A's coupler",
              "U5": "motor 1's crank", "F1": "the forearm", "F2": "loop E's coupler", "F3": "the elbow crank",
              "F4": "loop D's coupler", "F5": "loop C's coupler", "F6": "the forearm idler", "F7": "motor 2's crank"}
_POINTS = {"motor1": "motor 1 axis", "idler_u": "upper-arm idler axis", "motor2": "motor 2 axis",
           "idler_f": "forearm idler axis"}
SPECS: dict[str, P.Spec] = {
    "upper_arm_length": P.Spec("m", *P.SEGMENT, "shoulder to elbow axis (U1)"),
    "forearm_length": P.Spec("m", *P.SEGMENT, "elbow axis to hand rest (F1)"),
    "elbow_crank_length": P.Spec("m", *P.CRANK, "elbow crank F3 and the forearm's rear extension"),
    "elbow_crank_angle": P.Spec("rad", *P.ANGLE, "rear extension's angle from the forearm axis"),
    **{f"{k}_{a}": P.Spec("m", *P.PLANE, f"{text}, {a} on the base plate (x right, y forward of the shoulder)")
       for k, text in _POINTS.items() for a in "xy"},
    "crank_a_length": P.Spec("m", *P.CRANK, "motor 1's crank U5 (loop A)"),
    "crank_a_angle": P.Spec("rad", *P.ANGLE, "crank U5's angle at the neutral pose"),
    "crank_b_length": P.Spec("m", *P.CRANK, "the upper-arm idler's crank (loop B)"),
    "crank_c_length": P.Spec("m", *P.CRANK, "motor 2's crank F7 (loop C)"),
    "crank_c_angle": P.Spec("rad", *P.ANGLE, "crank F7's angle at the neutral pose"),
    "crank_d_length": P.Spec("m", *P.CRANK, "the forearm idler's crank (loop D)"),
    **P.rotor_specs(),
    **{k: s for n in LINKS for k, s in P.mass_specs(n, f"{n} ({LINK_ROLES[n]})").items()},
}
PARAMETERS = tuple(SPECS)
DEFAULT_PARAMETERS = "kinarm_exo_params.json"
MOTOR1_RANGE_DEG, MOTOR2_RANGE_DEG, ELBOW_RANGE_DEG = (-40, 100), (10, 170), (0, 155)
DEAD_CENTRE_MARGIN_DEG = 1.0  # a parallelogram closer than this to a dead centre within its motor's range is refused


FITTED = ("upper_arm_length", "forearm_length")  # the lengths fit() sets: shoulder–elbow, elbow–hand rest


def fit(parameters: dict, upper_arm: float, hand_rest: float) -> dict:
    """The parameter set with its lengths set to a subject's: shoulder–elbow and elbow–hand-rest (m)."""
    return {**parameters, **dict(zip(FITTED, (upper_arm, hand_rest)))}


def _dead_centre(crank_deg: float, ground_deg: float, motor_range: tuple[float, float]) -> float | None:
    """The motor angle (deg) within `motor_range` (plus the margin) at which a crank at
    `crank_deg` + motor angle lines up with its loop's ground link at `ground_deg`, if any."""
    low, high = motor_range[0] - DEAD_CENTRE_MARGIN_DEG, motor_range[1] + DEAD_CENTRE_MARGIN_DEG
    first = ground_deg - crank_deg + 180.0 * math.ceil((low - ground_deg + crank_deg) / 180.0)
    return first if first <= high else None


def _check_geometry(p: dict, where: str, ground: dict[str, tuple[float, float]]) -> None:
    """Construction checks a parameter set can break, told as what is wrong and what to change.

    `ground` maps each of loops A-D to its ground link's (length m, direction rad). A
    parallelogram is a linkage only if its ground link has a length, and it must not pass
    a dead centre (crank in line with the ground link, where it may lock or fold over)
    inside its motor's range.
    """
    ends = {"a": ("motor1", "idler_u"), "b": ("idler_u", "shoulder"), "c": ("motor2", "idler_f"),
            "d": ("idler_f", "shoulder")}
    cranks = {"a": (p["crank_a_angle"], MOTOR1_RANGE_DEG, "crank_a_angle", "motor 1"),
              "b": (p["crank_a_angle"] + math.pi, MOTOR1_RANGE_DEG, "crank_a_angle", "motor 1"),
              "c": (p["crank_c_angle"], MOTOR2_RANGE_DEG, "crank_c_angle", "motor 2"),
              "d": (p["crank_c_angle"] - math.pi, MOTOR2_RANGE_DEG, "crank_c_angle", "motor 2")}
    for loop, (length, direction) in ground.items():
        a, b = ends[loop]
        if length < P.CRANK[0]:
            moved = " or ".join(f"{n}_x/{n}_y" for n in (a, b) if n != "shoulder")
            raise P.DescriptionError(f"{where}: loop {loop.upper()}: the {a} and {b} axes are {1000 * length:.1f} mm "
                                     f"apart, so the parallelogram between them has no ground link; move {moved} "
                                     f"(at least {1000 * P.CRANK[0]:g} mm apart)")
        angle, motor_range, name, motor = cranks[loop]
        dead = _dead_centre(math.degrees(angle), math.degrees(direction), motor_range)
        if dead is not None:
            raise P.DescriptionError(
                f"{where}: loop {loop.upper()}: its crank lines up with the {a}-{b} line at {motor} = {dead:.1f} deg, "
                f"inside {motor}'s range [{motor_range[0]}, {motor_range[1]}] deg (a dead centre, where the "
                f"parallelogram can lock or fold over); change {name} or move the {a}/{b} axes")
    elbow_dead = _dead_centre(-math.degrees(p["elbow_crank_angle"]), 0.0, ELBOW_RANGE_DEG)
    if elbow_dead is not None:
        raise P.DescriptionError(f"{where}: loop E: the forearm's rear extension lines up with the upper arm at "
                                 f"elbow = {elbow_dead:.1f} deg, inside the elbow's range [{ELBOW_RANGE_DEG[0]}, "
                                 f"{ELBOW_RANGE_DEG[1]}] deg (a dead centre); change elbow_crank_angle")


def build(parameters: str | Path | dict | None = None) -> ModelDescription:
    """The right-side detailed description from a parameter set (file or dict; None: bundled)."""
    p, where = P.read_for_builder(parameters, DEFAULT_PARAMETERS, SPECS, NAME)
    l1, A_e = p["upper_arm_length"], p["elbow_crank_angle"]
    S = (0.0, 0.0)
    M1, PU = (p["motor1_x"], p["motor1_y"]), (p["idler_u_x"], p["idler_u_y"])
    M2, QF = (p["motor2_x"], p["motor2_y"]), (p["idler_f_x"], p["idler_f_y"])

    def seg(a, b) -> tuple[float, float]:
        """Length (m) and direction (rad) from plane point a to b."""
        return math.hypot(b[0] - a[0], b[1] - a[1]), math.atan2(b[1] - a[1], b[0] - a[0])

    (g_a, beta_a), (g_b, beta_b) = seg(M1, PU), seg(PU, S)
    (g_c, beta_c), (g_d, beta_d) = seg(M2, QF), seg(QF, S)
    _check_geometry(p, where, {"a": (g_a, beta_a), "b": (g_b, beta_b), "c": (g_c, beta_c), "d": (g_d, beta_d)})
    crank_a = polar(p["crank_a_length"], p["crank_a_angle"])
    crank_b = polar(p["crank_b_length"], p["crank_a_angle"] + math.pi)
    crank_c = polar(p["crank_c_length"], p["crank_c_angle"])
    crank_d = polar(p["crank_d_length"], p["crank_c_angle"] - math.pi)
    elbow_crank = polar(p["elbow_crank_length"], -A_e)

    def mid(*pts) -> tuple[float, float]:
        far = max(pts, key=lambda q: math.hypot(*q))
        return (far[0] / 2, far[1] / 2)

    def body(n: str, points: dict) -> Body:
        return link(n, p[f"{n}_M"], p[f"{n}_I"], mid(*points.values()), points)

    base = Body("base", 25.0, (0.0, 0.0, 0.0), ((0.8, 0, 0), (0, 1.5, 0), (0, 0, 0.8)),
                {"shoulder": pivot(*S), "motor1": pivot(*M1), "idler_u": pivot(*PU),
                 "motor2": pivot(*M2), "idler_f": pivot(*QF)})
    U5 = body("U5", {"crank_a": crank_a})
    U3 = body("U3", {"crank_a": crank_a, "crank_b": crank_b})
    U4 = body("U4", {"tip": (g_a, 0.0)})
    U2 = body("U2", {"tip": (g_b, 0.0)})
    U1 = body("U1", {"crank_b": crank_b, "elbow": (l1, 0.0)})
    F7 = body("F7", {"crank_c": crank_c})
    F6 = body("F6", {"crank_c": crank_c, "crank_d": crank_d})
    F5 = body("F5", {"tip": (g_c, 0.0)})   # from F6's crank back to F7's
    F4 = body("F4", {"tip": (g_d, 0.0)})   # from F3's crank back to F6's
    F3 = body("F3", {"crank_d": crank_d, "elbow_crank": elbow_crank})
    F2 = body("F2", {"tip": (l1, 0.0)})
    F1 = body("F1", {"rear": elbow_crank, "hand_rest": (p["forearm_length"], 0.0)})

    th_u, th_f = 0.0, math.pi / 2  # neutral pose: shoulder 0°, elbow 90°
    joints = (
        base_joint(base),
        pin("motor1", base, "motor1", U5, None, "motor1", th_u, MOTOR1_RANGE_DEG),
        pin("idler_u", base, "idler_u", U3, None, "idler_u", th_u),
        pin("shoulder", base, "shoulder", U1, None, "shoulder", th_u, (-40, 100)),
        pin("coupler_a", U5, "crank_a", U4, None, "coupler_a", beta_a - th_u, slide="coupler_a_slide"),
        pin("coupler_b", U3, "crank_b", U2, None, "coupler_b", beta_b - th_u, slide="coupler_b_slide"),
        pin("motor2", base, "motor2", F7, None, "motor2", th_f, MOTOR2_RANGE_DEG),
        pin("idler_f", base, "idler_f", F6, None, "idler_f", th_f),
        pin("elbow_crank", base, "shoulder", F3, None, "elbow_crank", th_f),
        pin("coupler_c", F6, "crank_c", F5, None, "coupler_c", beta_c + math.pi - th_f, slide="coupler_c_slide"),
        pin("coupler_d", F3, "crank_d", F4, None, "coupler_d", beta_d + math.pi - th_f, slide="coupler_d_slide"),
        pin("coupler_e", F1, "rear", F2, None, "coupler_e", th_u + math.pi - th_f, slide="coupler_e_slide"),
        pin("elbow", U1, "elbow", F1, None, "elbow", th_f - th_u, ELBOW_RANGE_DEG),
    )
    # every loop moves in the base plate's plane (all axes vertical): a fast plant keeps the in-plane rows
    constraints = (
        LoopConstraint("loop_a", "point", "U4", "U3", U4.frames["tip"], U3.frames["crank_a"], planar=True),
        LoopConstraint("loop_b", "point", "U2", "U1", U2.frames["tip"], U1.frames["crank_b"], planar=True),
        LoopConstraint("loop_c", "point", "F5", "F7", F5.frames["tip"], F7.frames["crank_c"], planar=True),
        LoopConstraint("loop_d", "point", "F4", "F6", F4.frames["tip"], F6.frames["crank_d"], planar=True),
        LoopConstraint("loop_e", "point", "F2", "F3", F2.frames["tip"], F3.frames["elbow_crank"], planar=True),
    )
    desc = ModelDescription(
        name=NAME, side="right", intended_dof=2,
        bodies=(base, U1, U2, U3, U4, U5, F1, F2, F3, F4, F5, F6, F7), joints=joints, constraints=constraints,
        actuators=(Actuator("motor1", "motor1", p["MOTOR1_I"], "M1Tor", "L1Ang"),
                   Actuator("motor2", "motor2", p["MOTOR2_I"], "M2Tor", "L2Ang")),
        outputs=kinarm_outputs("motor1", "motor2", 0.0, "elbow", "F1", F1.frames["hand_rest"].position),
        independent_coordinates=("motor1", "motor2"),
        # each parallelogram copies its motor's angle; the folded (anti-parallelogram) branch does not
        branch_checks=tuple(Output(f"{a}_follows_{b}", "angle", {a: 1.0, b: -1.0}) for a, b in (
            ("shoulder", "motor1"), ("idler_u", "motor1"), ("idler_f", "motor2"), ("elbow_crank", "motor2"))) + (
            Output("forearm_follows_motor2", "angle", {"shoulder": 1.0, "elbow": 1.0, "motor2": -1.0}),),
        metadata={"parameters": p, "source": "armrobot's detailed exoskeleton linkage (representative, not manufacturer data)"},
    )
    check_references(desc, NAME)
    return desc
