"""`kinarm-exo`: the study's detailed topology of the Kinarm exoskeleton (SPEC §1.3).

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
GEOMETRY = ("upper_arm_length", "forearm_length", "elbow_crank_length", "elbow_crank_angle",
            "motor1_x", "motor1_y", "idler_u_x", "idler_u_y", "motor2_x", "motor2_y", "idler_f_x", "idler_f_y",
            "crank_a_length", "crank_a_angle", "crank_b_length", "crank_c_length", "crank_c_angle",
            "crank_d_length", "MOTOR1_I", "MOTOR2_I")
PARAMETERS = GEOMETRY + tuple(f"{n}_{k}" for n in LINKS for k in ("M", "I"))
DEFAULT_PARAMETERS = "kinarm_exo_params.json"


def fit(parameters: dict, upper_arm: float, hand_rest: float) -> dict:
    """The parameter set with its lengths set to a subject's: shoulder–elbow and elbow–hand-rest (m)."""
    return {**parameters, "upper_arm_length": upper_arm, "forearm_length": hand_rest}


def build(parameters: str | Path | dict | None = None) -> ModelDescription:
    """The right-side detailed description from a parameter set (file or dict; None: bundled)."""
    p = P.read(P.bundled(DEFAULT_PARAMETERS) if parameters is None else parameters, PARAMETERS)
    l1, A_e = p["upper_arm_length"], p["elbow_crank_angle"]
    S = (0.0, 0.0)
    M1, PU = (p["motor1_x"], p["motor1_y"]), (p["idler_u_x"], p["idler_u_y"])
    M2, QF = (p["motor2_x"], p["motor2_y"]), (p["idler_f_x"], p["idler_f_y"])

    def seg(a, b) -> tuple[float, float]:
        """Length (m) and direction (rad) from plane point a to b."""
        return math.hypot(b[0] - a[0], b[1] - a[1]), math.atan2(b[1] - a[1], b[0] - a[0])

    (g_a, beta_a), (g_b, beta_b) = seg(M1, PU), seg(PU, S)
    (g_c, beta_c), (g_d, beta_d) = seg(M2, QF), seg(QF, S)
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
        pin("motor1", base, "motor1", U5, None, "motor1", th_u, (-40, 100)),
        pin("idler_u", base, "idler_u", U3, None, "idler_u", th_u),
        pin("shoulder", base, "shoulder", U1, None, "shoulder", th_u, (-40, 100)),
        pin("coupler_a", U5, "crank_a", U4, None, "coupler_a", beta_a - th_u, slide="coupler_a_slide"),
        pin("coupler_b", U3, "crank_b", U2, None, "coupler_b", beta_b - th_u, slide="coupler_b_slide"),
        pin("motor2", base, "motor2", F7, None, "motor2", th_f, (10, 170)),
        pin("idler_f", base, "idler_f", F6, None, "idler_f", th_f),
        pin("elbow_crank", base, "shoulder", F3, None, "elbow_crank", th_f),
        pin("coupler_c", F6, "crank_c", F5, None, "coupler_c", beta_c + math.pi - th_f, slide="coupler_c_slide"),
        pin("coupler_d", F3, "crank_d", F4, None, "coupler_d", beta_d + math.pi - th_f, slide="coupler_d_slide"),
        pin("coupler_e", F1, "rear", F2, None, "coupler_e", th_u + math.pi - th_f, slide="coupler_e_slide"),
        pin("elbow", U1, "elbow", F1, None, "elbow", th_f - th_u, (0, 155)),
    )
    constraints = (
        LoopConstraint("loop_a", "point", "U4", "U3", U4.frames["tip"], U3.frames["crank_a"]),
        LoopConstraint("loop_b", "point", "U2", "U1", U2.frames["tip"], U1.frames["crank_b"]),
        LoopConstraint("loop_c", "point", "F5", "F7", F5.frames["tip"], F7.frames["crank_c"]),
        LoopConstraint("loop_d", "point", "F4", "F6", F4.frames["tip"], F6.frames["crank_d"]),
        LoopConstraint("loop_e", "point", "F2", "F3", F2.frames["tip"], F3.frames["elbow_crank"]),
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
