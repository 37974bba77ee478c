"""MuJoCo's MJCF of an armrobot description: an export beside Modelica and OpenSim, which the
side-by-side benchmark (benchmarks/mujoco_4link.py) and the MuJoCo oracle in the tests use.

Every number comes from the description (:mod:`armrobot.models`):

* bodies: ``<body>`` nested as the tree joints nest them, at their pose with every coordinate
  zero (MuJoCo's reference configuration, ``ref`` 0, so that ``qpos`` is the description's
  coordinate value); ``<inertial>`` with the body's mass, centre of mass and full inertia tensor
  about it. A body whose joint's coordinates are all locked (the base plate) is fixed at the
  locked values (no joint: MuJoCo welds it to its parent);
* tree joints: one MuJoCo ``hinge`` / ``slide`` per coordinate (rotation / translation), at the
  joint's frame on the child with the coordinate's axis in it; MuJoCo composes a body's joints in
  order about the moving body's axes, as the description's motions compose (:mod:`armrobot.models.joints`);
  no range limits (the description's ranges are documented working ranges that armrobot checks,
  not stops);
* a motor's rotor inertia (after the gear), which the plant turns with its coordinate: its joint's
  ``armature`` where nothing before it turns (a parent fixed to ground, no rotation before it in
  the joint), the rotor's kinetic energy ½ I q'² being then exactly the armature's; on a joint's
  last rotation under a turning parent, on the child body about the joint axis, as the Exudyn plant
  does (with a thin disc's inertia across the axis, which MuJoCo's triangle inequality needs and
  no rotation about parallel axes sees); elsewhere refused;
* loop constraints: ``point`` as an equality ``connect``, ``weld`` as an equality ``weld``, both in
  the site form (the sites need not coincide in the reference configuration; the run starts from
  an assembled state); coordinate couplers as an equality ``joint`` (``polycoef`` c0, c1);
* actuators: torque motors on their coordinate (``gear`` 1: ``ctrl`` is the generalised load,
  N·m or N, as :meth:`armrobot.plant.system.Plant.set_loads` takes it), or with `ramp` actuators
  whose force is their activation, integrated from ``ctrl`` (``dyntype="integrator"``): ``ctrl``
  is then the load's rate, so that a load linear over a step is applied exactly (MuJoCo holds
  ``ctrl`` over a step, also inside its RK4 stages, but integrates the activation with them);
* gravity as the description has it (Y up); no geoms and contacts off: nothing collides.

Refused (:class:`~armrobot.export.naming.ExportError`, one line): partly locked joints, a
``point_on_line`` constraint, passive moments and joint friction (not needed for the robots
benchmarked; MuJoCo has no exponential passive moment).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from armrobot.export.naming import ExportError
from armrobot.models.description import ModelDescription
from armrobot.models.interfaces import GROUND, Frame
from armrobot.models.joints import ROTATION, Joint
from armrobot.models.kinematics import joint_motion


@dataclass(frozen=True)
class Solver:
    """MuJoCo's integrator, constraint solver and equality-constraint softness (``<option>`` and the
    equality's ``solref`` / ``solimp``; MuJoCo's XML reference, ``option`` and "Solver parameters")."""

    timestep: float = 1e-3
    integrator: str = "RK4"
    solver: str = "Newton"
    iterations: int = 100
    tolerance: float = 1e-10
    jacobian: str = "dense"
    cone: str = "pyramidal"
    noslip_iterations: int = 0
    solref: tuple[float, float] = (0.02, 1.0)  # (timeconst, dampratio), or (-stiffness, -damping)
    solimp: tuple[float, ...] = (0.9, 0.95, 0.001, 0.5, 2.0)
    refsafe: bool = True  # MuJoCo's clamp timeconst >= 2 timestep (positive solref only)

    def describe(self) -> str:
        """The settings in one line."""
        imp = " ".join(f"{v:g}" for v in self.solimp)
        return (f"{self.integrator} {self.timestep * 1e3:g} ms, {self.solver} tol {self.tolerance:g}, jacobian "
                f"{self.jacobian}, solref {self.solref[0]:g} {self.solref[1]:g}, solimp {imp}"
                + ("" if self.refsafe else ", refsafe off") + (f", cone {self.cone}" if self.cone != "pyramidal" else "")
                + (f", noslip {self.noslip_iterations}" if self.noslip_iterations else ""))


def _number(value: float) -> str:
    return repr(float(value))  # shortest text that reads back to the same double


def _numbers(values) -> str:
    return " ".join(_number(v) for v in np.ravel(values))


def _placed(element: ET.Element, R: np.ndarray, p: np.ndarray) -> None:
    """Set a body's or site's pose: position and the rotation's first two columns (``xyaxes``)."""
    element.set("pos", _numbers(p))
    if not np.allclose(R, np.eye(3), rtol=0.0, atol=0.0):
        element.set("xyaxes", _numbers(np.concatenate([R[:, 0], R[:, 1]])))


def _static(desc: ModelDescription) -> set[str]:
    """Bodies that cannot move: ground and the children of joints whose coordinates are all locked, recursively."""
    fixed = {GROUND}
    for _ in desc.joints:
        fixed |= {j.child for j in desc.joints if j.parent in fixed and all(c.locked for c in j.coordinates)}
    return fixed


def _rotors(desc: ModelDescription, joint: Joint, static: set[str]) -> tuple[dict[str, float], dict[str, float]]:
    """The rotor inertias (kg·m²) of the joint's coordinates: those that are armatures, those that go on the child.

    The plant turns a rotor with its coordinate's link (:class:`armrobot.plant.system.Plant`: rotations only):
    with a parent that cannot turn and no rotation before it in the joint, that is ½ I q'² (an armature);
    as the joint's last motion, the child body's rotation."""
    rotors = {a.coordinate: a.rotor_inertia for a in desc.actuators if a.rotor_inertia}
    armature, on_body = {}, {}
    turned = joint.parent not in static
    for k, c in enumerate(joint.coordinates):
        if c.kind != ROTATION:
            continue
        if c.name in rotors:
            if not turned:
                armature[c.name] = rotors[c.name]
            elif k == len(joint.coordinates) - 1:
                on_body[c.name] = rotors[c.name]
            else:
                raise ExportError(f"{desc.label}: coordinate {c.name!r}: MJCF export takes a rotor on a turning "
                                  "parent only on its joint's last motion")
        turned = True
    return armature, on_body


def _body(desc: ModelDescription, joint: Joint, parent: ET.Element, static: set[str]) -> ET.Element:
    """The child body of `joint` under `parent`, with its inertial and its joints."""
    locked = [c.locked for c in joint.coordinates]
    if any(locked) and not all(locked):
        raise ExportError(f"{desc.label}: joint {joint.name!r}: MJCF export takes a joint with all or none of its "
                          "coordinates locked")
    values = [c.default if c.locked else 0.0 for c in joint.coordinates]
    Rm, pm = joint_motion(joint, values)  # locked joints at their values, the others at MuJoCo's reference, 0
    Rc, pc = joint.child_frame.R, joint.child_frame.p
    R = joint.parent_frame.R @ Rm @ Rc.T
    p = joint.parent_frame.p + joint.parent_frame.R @ pm - R @ pc
    element = ET.SubElement(parent, "body", name=joint.child)
    _placed(element, R, p)
    body = desc.body(joint.child)
    inertia = body.I.copy()
    armature, on_body = _rotors(desc, joint, static)
    for name, rotor in on_body.items():
        axis = Rc @ np.asarray(desc.coordinate(name).axis, dtype=float)
        # a thin disc's: I about its axis, I/2 across it (MuJoCo refuses an inertia without the triangle
        # inequality); the plant adds the axial part alone, the same for motions about parallel axes
        inertia += rotor * (np.outer(axis, axis) + 0.5 * (np.eye(3) - np.outer(axis, axis)))
    ET.SubElement(element, "inertial", pos=_numbers(body.com), mass=_number(body.mass),
                  fullinertia=_numbers(inertia[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]))
    if all(locked):
        return element
    # each axis is in the joint frame as moved by the preceding motions, MuJoCo's in the body frame as moved by
    # the preceding joints: the same frame turned by the joint frame's rotation on the child
    for c in joint.coordinates:
        axis = Rc @ np.asarray(c.axis, dtype=float)
        attributes = {"name": c.name, "type": "hinge" if c.kind == ROTATION else "slide", "pos": _numbers(pc),
                      "axis": _numbers(axis), "limited": "false"}
        if c.name in armature:
            attributes["armature"] = _number(armature[c.name])
        ET.SubElement(element, "joint", **attributes)
    return element


def _site(desc: ModelDescription, bodies: dict[str, ET.Element], body: str, frame: Frame, name: str) -> str:
    element = ET.SubElement(bodies[body], "site", name=name)
    _placed(element, frame.R, frame.p)
    return name


def mjcf(desc: ModelDescription, solver: Solver = Solver(), ramp: bool = False) -> str:
    """The MJCF text of `desc` (see the module's docstring) with `solver`'s settings; `ramp`: actuators
    whose ``ctrl`` is the load's rate (see above) instead of the load."""
    if desc.passive_moments or desc.frictions:
        raise ExportError(f"{desc.label}: MJCF export takes no passive moments or joint friction")
    root = ET.Element("mujoco", model=desc.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="false")
    option = ET.SubElement(root, "option", timestep=_number(solver.timestep), integrator=solver.integrator,
                           gravity=_numbers(desc.gravity), solver=solver.solver, iterations=str(solver.iterations),
                           tolerance=_number(solver.tolerance), jacobian=solver.jacobian, cone=solver.cone,
                           noslip_iterations=str(solver.noslip_iterations))
    ET.SubElement(option, "flag", contact="disable", refsafe="enable" if solver.refsafe else "disable")
    world = ET.SubElement(root, "worldbody")
    bodies = {GROUND: world}
    static = _static(desc)
    pending = list(desc.joints)
    while pending:
        ready = [j for j in pending if j.parent in bodies]
        if not ready:
            raise ExportError(f"{desc.label}: joints {[j.name for j in pending]} do not hang from ground")
        for j in ready:
            bodies[j.child] = _body(desc, j, bodies[j.parent], static)
            pending.remove(j)
    softness = {"solref": _numbers(solver.solref), "solimp": _numbers(solver.solimp)}
    equality = ET.SubElement(root, "equality")
    for c in desc.constraints:
        if c.type not in ("point", "weld"):
            raise ExportError(f"{desc.label}: constraint {c.name!r}: MJCF export takes point and weld loops, "
                              f"not {c.type!r}")
        site1 = _site(desc, bodies, c.body_a, c.frame_a, f"{c.name}.a")
        site2 = _site(desc, bodies, c.body_b, c.frame_b, f"{c.name}.b")
        ET.SubElement(equality, "connect" if c.type == "point" else "weld", name=c.name, site1=site1, site2=site2,
                      **softness)
    for k in desc.couplers:
        ET.SubElement(equality, "joint", name=k.name, joint1=k.dependent, joint2=k.independent,
                      polycoef=_numbers([k.c0, k.c1, 0.0, 0.0, 0.0]), **softness)
    actuators = ET.SubElement(root, "actuator")
    for a in desc.actuators:
        if ramp:
            ET.SubElement(actuators, "general", name=a.name, joint=a.coordinate, dyntype="integrator",
                          gainprm="1", biastype="none", ctrllimited="false", actlimited="false")
        else:
            ET.SubElement(actuators, "motor", name=a.name, joint=a.coordinate, gear="1", ctrllimited="false")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")
