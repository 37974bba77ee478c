"""The plant as an OpenSim 4 model (.osim), built with OpenSim's own API.

Mapping (every item from the description):

* bodies: ``Body`` with mass, centre of mass and inertia about it; a motor's rotor inertia
  (which turns with its coordinate) is added to the inertia of the body its joint moves;
* tree joints: ``WeldJoint`` (weld), ``PinJoint`` (one rotation), otherwise a ``CustomJoint``
  whose ``SpatialTransform`` carries the rotations in order (body-fixed) and the
  translations (parent frame; refused where that differs from the description's order);
  a joint whose rotation axes are not independent (the arm's Y-Z-Y shoulder), which a
  CustomJoint cannot take, becomes a chain of joints (a CustomJoint and a PinJoint) through a massless body
  ``<joint>N_frame`` (as OpenSim's own MoBL-ARMS model splits its shoulder);
  joint frames as ``PhysicalOffsetFrame`` s (XYZ body-fixed angles, :mod:`.frames`);
* coordinates: default value = the assembled neutral pose, range (clamped) when the
  description has one, locked when locked; a robot motor's coordinate is named and
  zeroed like the FMU's ``robot.motorN.phi`` (:mod:`.naming`);
* loop constraints: ``PointConstraint`` (point), ``PointOnLineConstraint``
  (point_on_line), ``WeldConstraint`` (weld); coordinate couplers:
  ``CoordinateCouplerConstraint`` with a ``LinearFunction`` in the exported coordinates;
* actuators: ``CoordinateActuator`` s, optimal force 1 (control = torque, N·m, in the
  FMU's ``…tau`` convention), controls unbounded;
* passive moments and joint friction: ``ExpressionBasedCoordinateForce`` with the
  description's formula. Left out: drawings' polylines (no geometry is attached) and the
  description's named outputs (OpenSim has no such element).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from armrobot.errors import atomic_write, refuse_overwrite, writing
from armrobot.models.constraints import CoordinateCoupler
from armrobot.models.description import ModelDescription
from armrobot.models.forces import JointFriction, PassiveMoment
from armrobot.models.interfaces import GROUND, Frame, z_to
from armrobot.models.joints import ROTATION, TRANSLATION, Joint
from armrobot.plant.system import joint_order

from .opensim_package import opensim
from .frames import euler_xyz, rotation_z
from .naming import CoordinateMap, ExportError, actuator_name, coordinate_maps
from .neutral import assembled_defaults

osim = opensim()  # an optional dependency: a clear line when it is missing

osim.Logger.removeFileSink()  # OpenSim would otherwise write opensim.log into the user's folder
osim.Logger.setLevelString("warn")  # and print "Loaded model ..." lines between ours


def opensim_message(error: Exception) -> str:
    """An OpenSim / Simbody exception as one line: its 'Error detected ...' sentence when it has one."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    detail = next((line for line in lines if line.startswith("Error detected")), lines[0] if lines else "")
    return detail.split(": ", 1)[-1] if detail.startswith("Error detected") else detail


def _vec3(v) -> osim.Vec3:
    x, y, z = (float(a) for a in v)
    return osim.Vec3(x, y, z)


def model_name(name: str) -> str:
    """`name` without the characters OpenSim refuses in names (``\\*+/``, blanks): each becomes ``_``."""
    return "".join("_" if ch in "\\*+/" or ch.isspace() else ch for ch in name)


def _body(desc: ModelDescription, name: str) -> osim.Body:
    b = desc.body(name)
    inertia = b.I.copy()
    for j in desc.joints:  # rotors turn with their coordinate: about its axis, on the joint's child
        if j.child != name:
            continue
        for a in desc.actuators:
            c = next((c for c in j.coordinates if c.name == a.coordinate), None)
            if c is None or a.rotor_inertia == 0.0:
                continue
            if c is not j.coordinates[-1] or c.kind != ROTATION:
                raise ExportError(f"model {desc.name!r}: actuator {a.name!r}: a rotor inertia is exported only on "
                                  "a joint's last, rotational coordinate")
            axis = j.child_frame.R @ (np.asarray(c.axis) / np.linalg.norm(c.axis))
            inertia += a.rotor_inertia * np.outer(axis, axis)
    I = osim.Inertia(inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2])
    return osim.Body(name, b.mass, _vec3(b.com), I)


def _frame_args(frame: osim.PhysicalFrame, position, rotation) -> tuple:
    return frame, _vec3(position), _vec3(euler_xyz(rotation))


def _pin(j: Joint, parent, child, m: CoordinateMap) -> osim.Joint:
    """A PinJoint whose coordinate is m.value(q): rot(axis, q) = A·Rz(θ)·(A·Rz(offset))ᵀ, A = z_to(w·axis)."""
    c = j.coordinates[0]
    A = z_to(m.weight * np.asarray(c.axis, dtype=float))
    joint = osim.PinJoint(j.name, *_frame_args(parent, j.parent_frame.p, j.parent_frame.R @ A),
                          *_frame_args(child, j.child_frame.p, j.child_frame.R @ A @ rotation_z(m.offset)))
    joint.upd_coordinates(0).setName(m.name)
    return joint


def _check_translations(j: Joint) -> None:
    """OpenSim's translations are along fixed parent-frame axes; ours along axes moved by the
    rotations before them: equal when each such rotation is about the translation's axis."""
    for k, c in enumerate(j.coordinates):
        if c.kind != TRANSLATION:
            continue
        t = np.asarray(c.axis, dtype=float) / np.linalg.norm(c.axis)
        for r in j.coordinates[:k]:
            a = np.asarray(r.axis, dtype=float) / np.linalg.norm(r.axis)
            if r.kind == ROTATION and np.linalg.norm(np.cross(a, t)) > 1e-12:
                raise ExportError(f"joint {j.name!r}: translation {c.name!r} follows rotation {r.name!r} about "
                                  "another axis; an OpenSim CustomJoint cannot express that order")


def _custom(j: Joint, parent, child, maps: dict[str, CoordinateMap]) -> osim.Joint:
    _check_translations(j)
    st = osim.SpatialTransform()
    slots = {ROTATION: [st.upd_rotation1(), st.upd_rotation2(), st.upd_rotation3()],
             TRANSLATION: [st.upd_translation1(), st.upd_translation2(), st.upd_translation3()]}
    used = {ROTATION: 0, TRANSLATION: 0}
    for c in j.coordinates:
        axis = slots[c.kind][used[c.kind]]
        used[c.kind] += 1
        m = maps[c.name]
        names = osim.ArrayStr()
        names.append(m.name)
        axis.setCoordinateNames(names)
        axis.set_axis(_vec3(np.asarray(c.axis, dtype=float) / np.linalg.norm(c.axis)))
        # q = w·(θ - offset) with w = ±1
        axis.set_function(osim.LinearFunction(m.weight, -m.weight * m.offset))
    # unused slots: zero functions on axes independent of the used ones (Simbody needs a basis)
    for kind, start in ((ROTATION, 0), (TRANSLATION, 3)):
        if used[kind] < 3:
            st.constructIndependentAxes(used[kind], start)
    return osim.CustomJoint(j.name, *_frame_args(parent, j.parent_frame.p, j.parent_frame.R),
                            *_frame_args(child, j.child_frame.p, j.child_frame.R), st)


def _independent(coordinates) -> bool:
    """OpenSim needs a CustomJoint's rotation axes linearly independent (a Y-Z-Y gimbal's are not)."""
    axes = [np.asarray(c.axis, dtype=float) for c in coordinates if c.kind == ROTATION]
    return not axes or np.linalg.matrix_rank(np.array(axes), tol=1e-9) == len(axes)


def split(j: Joint) -> list[tuple[Joint, str | None]]:
    """A joint as a chain of joints, each with independent rotation axes (longest first), through
    massless bodies whose frames are the joint frame after their motions: [(joint, new body or None)]."""
    groups: list[list] = [[]]
    for c in j.coordinates:
        if not _independent(groups[-1] + [c]):
            groups.append([])
        groups[-1].append(c)
    if len(groups) == 1:
        return [(j, None)]
    pieces, n = [], len(groups)
    for k, group in enumerate(groups):
        parent = j.parent if k == 0 else f"{j.name}{k}_frame"
        child = j.child if k == n - 1 else f"{j.name}{k + 1}_frame"
        kinds = [c.kind for c in group]
        kind = {(ROTATION,): "revolute", (TRANSLATION,): "prismatic"}.get(tuple(kinds), j.type)
        pieces.append((Joint(f"{j.name}{k + 1}", kind, parent, child, j.parent_frame if k == 0 else Frame(),
                             j.child_frame if k == n - 1 else Frame(), tuple(group)),
                       None if k == n - 1 else child))
    return pieces


def _joint(j: Joint, frames: dict, maps: dict[str, CoordinateMap]) -> osim.Joint:
    parent, child = frames[j.parent], frames[j.child]
    if j.type == "weld":
        return osim.WeldJoint(j.name, *_frame_args(parent, j.parent_frame.p, j.parent_frame.R),
                              *_frame_args(child, j.child_frame.p, j.child_frame.R))
    if len(j.coordinates) == 1 and j.coordinates[0].kind == ROTATION:
        return _pin(j, parent, child, maps[j.coordinates[0].name])
    return _custom(j, parent, child, maps)


def _constraint(c, frames: dict) -> osim.Constraint:
    a, b = frames[c.body_a], frames[c.body_b]
    if c.type == "point":
        out = osim.PointConstraint(a, _vec3(c.frame_a.p), b, _vec3(c.frame_b.p))
    elif c.type == "point_on_line":
        out = osim.PointOnLineConstraint(a, _vec3(c.frame_a.R[:, 2]), _vec3(c.frame_a.p), b, _vec3(c.frame_b.p))
    elif c.type == "weld":
        out = osim.WeldConstraint(c.name, *_frame_args(a, c.frame_a.p, c.frame_a.R),
                                  *_frame_args(b, c.frame_b.p, c.frame_b.R))
    else:
        raise ExportError(f"constraint {c.name!r}: type {c.type!r} has no OpenSim counterpart here")
    out.setName(c.name)
    return out


def coupler(k: CoordinateCoupler, maps: dict[str, CoordinateMap]) -> osim.CoordinateCouplerConstraint:
    """``dependent = c0 + c1·independent`` in the exported coordinates θ = w·q + offset:
    θ_d = (w_d·c1/w_i)·θ_i + w_d·(c0 − c1·o_i/w_i) + o_d, as OpenSim's linear coupled-coordinate function."""
    d, i = maps[k.dependent], maps[k.independent]
    slope = d.weight * k.c1 / i.weight
    intercept = d.weight * (k.c0 - k.c1 * i.offset / i.weight) + d.offset
    out = osim.CoordinateCouplerConstraint()
    out.setName(k.name)
    names = osim.ArrayStr()
    names.append(i.name)
    out.setIndependentCoordinateNames(names)
    out.setDependentCoordinateName(d.name)
    out.setFunction(osim.LinearFunction(slope, intercept))
    return out


PASSIVE_MOMENT = "({k_low})*exp(-({rate})*(q-({q_low})))-({k_high})*exp(-({rate})*(({q_high})-q))-({damping})*qdot"
FRICTION = "-({viscous})*qdot-({coulomb})*tanh(qdot/({smoothing}))"


def in_exported_coordinate(element: PassiveMoment | JointFriction, m: CoordinateMap) -> PassiveMoment | JointFriction:
    """The same moment written in the exported coordinate θ = w·q + offset (w = ±1): M_θ = w·M(q)."""
    if m.weight == 1.0:
        return replace(element, coordinate=m.name, **({"q_low": element.q_low + m.offset,
                                                        "q_high": element.q_high + m.offset}
                                                       if isinstance(element, PassiveMoment) else {}))
    if isinstance(element, JointFriction):  # odd in the rate: unchanged
        return replace(element, coordinate=m.name)
    # M_θ = -M(offset - θ): the range ends and their stiffnesses swap
    return replace(element, coordinate=m.name, q_low=m.offset - element.q_high, q_high=m.offset - element.q_low,
                   k_low=element.k_high, k_high=element.k_low)


def force_expression(element: PassiveMoment | JointFriction) -> str:
    """The element's moment as an OpenSim expression in its coordinate's q, qdot (numbers exact)."""
    template = PASSIVE_MOMENT if isinstance(element, PassiveMoment) else FRICTION
    return template.format(**{k: repr(float(v)) for k, v in vars(element).items() if k not in ("name", "coordinate")})


def _set_coordinates(model: osim.Model, desc: ModelDescription, maps: dict[str, CoordinateMap],
                     values: dict[str, float]) -> None:
    coordinates = model.updCoordinateSet()
    for c in desc.coordinates:
        m = maps[c.name]
        oc = coordinates.get(m.name)
        oc.set_default_value(m.value(values[c.name]))
        if c.range is not None:
            lo, hi = sorted((m.value(c.range[0]), m.value(c.range[1])))
            oc.setRangeMin(lo)
            oc.setRangeMax(hi)
            oc.set_clamped(True)
        oc.set_locked(bool(c.locked))


def to_opensim(desc: ModelDescription) -> osim.Model:
    """The OpenSim model of `desc` (see the module docstring); defaults = the assembled neutral pose."""
    values = assembled_defaults(desc)
    maps = coordinate_maps(desc)
    model = osim.Model()
    model.setName(model_name(desc.name))
    model.setGravity(_vec3(desc.gravity))
    frames: dict[str, osim.PhysicalFrame] = {GROUND: model.getGround()}
    for b in desc.bodies:
        frames[b.name] = _body(desc, b.name)
        model.addBody(frames[b.name])
    for j in joint_order(desc):
        # a joint OpenSim cannot take in one piece: one-motion joints through massless bodies
        for piece, body in split(j):
            if body is not None:
                frames[body] = osim.Body(body, 0.0, osim.Vec3(0.0), osim.Inertia(0.0))
                model.addBody(frames[body])
            model.addJoint(_joint(piece, frames, maps))
    for c in desc.constraints:
        model.addConstraint(_constraint(c, frames))
    for k in desc.couplers:
        model.addConstraint(coupler(k, maps))
    for a in desc.actuators:
        act = osim.CoordinateActuator(maps[a.coordinate].name)
        act.setName(actuator_name(desc, a.name))
        act.setOptimalForce(1.0)
        act.setMinControl(-np.inf)
        act.setMaxControl(np.inf)
        model.addForce(act)
    for e in desc.passive_moments + desc.frictions:
        e = in_exported_coordinate(e, maps[e.coordinate])
        f = osim.ExpressionBasedCoordinateForce(e.coordinate, force_expression(e))
        f.setName(e.name)
        model.addForce(f)
    model.finalizeConnections()
    _set_coordinates(model, desc, maps, values)
    return model


def export_osim(desc: ModelDescription, out: str | Path, force: bool = False) -> Path:
    """Write `desc` as an OpenSim 4 model file; an existing file is kept unless `force`."""
    out = Path(out)
    refuse_overwrite(out, force)
    try:
        model = to_opensim(desc)
        model.initSystem()  # OpenSim checks the model (names, connections) before it is written
    except RuntimeError as e:
        raise ExportError(f"model {desc.name!r}: OpenSim refuses the model: {opensim_message(e)}") from None
    # OpenSim writes the file itself: into a temporary beside `out` (its folders created), renamed when complete
    with atomic_write(out, ".osim") as partial, writing(out):
        try:
            written = model.printToXML(str(partial))
        except RuntimeError:  # Simbody's Xml::writeToFile: a multi-line exception, no reason given
            written = False
        if not written:
            raise ExportError(f"{out}: cannot write: OpenSim could not write the model to {out.parent}")
        exact_coupler_coefficients(partial, model)
    return out


def exact_coupler_coefficients(path: Path, model: osim.Model) -> None:
    """Rewrite the couplers' LinearFunction coefficients in `path` with every digit: OpenSim 4.6
    writes a function's coefficient array with 6 significant digits (−6.08319 for 0.2 − 2π, a
    coupler on a mirrored motor), which would move OpenSim's model by ~1e-6. OpenSim reads the
    full numbers back; coefficients that 6 digits hold exactly keep OpenSim's own text."""
    text = path.read_text()
    for c in model.getConstraintSet():
        coupler = osim.CoordinateCouplerConstraint.safeDownCast(c)
        line = None if coupler is None else osim.LinearFunction.safeDownCast(coupler.getFunction())
        if line is None:
            continue
        values = (line.getSlope(), line.getIntercept())
        if all(float(f"{v:.6g}") == v for v in values):
            continue
        start = text.index(f'<CoordinateCouplerConstraint name="{c.getName()}">')
        a = text.index("<coefficients>", start)
        b = text.index("</coefficients>", a)
        text = text[:a] + "<coefficients> " + " ".join(repr(float(v)) for v in values) + text[b:]
    path.write_text(text)

