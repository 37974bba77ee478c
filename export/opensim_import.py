"""OpenSim 4 models (.osim) read into a model description, through OpenSim's own API.

Imported: bodies with mass properties; PinJoint, SliderJoint, UniversalJoint, GimbalJoint,
BallJoint, WeldJoint, FreeJoint, and CustomJoints whose transform axes are constants or
linear in single coordinates; PointConstraint, PointOnLineConstraint, WeldConstraint,
CoordinateCouplerConstraints with a LinearFunction of one coordinate (a description
coupler); CoordinateActuators (optimal force 1) and the ExpressionBasedCoordinateForces that
:mod:`.opensim_model` writes (passive moments, joint friction); coordinate defaults,
locks and (clamped) ranges; gravity. Everything else (muscles, other forces and joints,
non-linear coupler functions, controllers, markers, ...) is listed in one error and the
import refused: nothing is dropped silently.

CustomJoint axes: a constant translation is folded into the joint's parent frame (OpenSim's
translations are along the parent frame's axes, before the rotations), constant rotations
after the last driven rotation into the child frame; one before a driven rotation is
refused (OpenSim's own speeds of such a joint do not follow its positions). An axis
``a·q + b`` with a = ±1, b = 0 carries q itself (its first such axis); any other (or a
second axis of the same q) is an extra description coordinate ``<joint>.<axis>`` (e.g.
``knee.translation1``) tied to q by a coupler of the same name (``value = b + a·q``): one
coordinate and one constraint more, so OpenSim's DOF is kept. A q with no ±1·q axis is refused.
"""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np

from armrobot.errors import DescriptionError
from armrobot.models.constraints import CoordinateCoupler, LoopConstraint
from armrobot.models.description import ModelDescription, from_dict, save
from armrobot.models.forces import Actuator, JointFriction, PassiveMoment
from armrobot.models.interfaces import GROUND, Frame, rotation_about, z_to
from armrobot.models.joints import ROTATION, TRANSLATION, Coordinate, Joint
from armrobot.models.parts import Body
from armrobot.models.rules import grubler
from armrobot.models.sensors import Output

from .opensim_package import opensim
from .frames import rotation_xyz
from .naming import actuator_name, coordinate_maps
from .opensim_model import FRICTION, PASSIVE_MOMENT, opensim_message

osim = opensim()  # an optional dependency: a clear line when it is missing

X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
# Fixed-axis joints: (kind, axis) of each coordinate in the joint's own order, as OpenSim defines them
# (rotations body-fixed, translations along the parent frame's axes).
FIXED_JOINTS = {
    "PinJoint": ("revolute", ((ROTATION, Z),)),
    "SliderJoint": ("prismatic", ((TRANSLATION, X),)),
    "UniversalJoint": ("universal", ((ROTATION, X), (ROTATION, Y))),
    "GimbalJoint": ("gimbal", ((ROTATION, X), (ROTATION, Y), (ROTATION, Z))),
    "BallJoint": ("ball", ((ROTATION, X), (ROTATION, Y), (ROTATION, Z))),
    "FreeJoint": ("free", ((ROTATION, X), (ROTATION, Y), (ROTATION, Z),
                           (TRANSLATION, X), (TRANSLATION, Y), (TRANSLATION, Z))),
}
# A CustomJoint's (rotations, translations) -> description joint type
CUSTOM_TYPES = {(1, 0): "revolute", (0, 1): "prismatic", (2, 0): "universal", (3, 0): "gimbal",
                (1, 2): "planar", (3, 3): "free"}


class OsimImportError(DescriptionError):
    """An OpenSim model holds elements a description cannot take."""


def _v(v) -> tuple[float, float, float]:
    return (v.get(0), v.get(1), v.get(2))


def _frame(frame: osim.Frame) -> tuple[str, Frame]:
    """(body name, frame on it) of an OpenSim frame: a body, ground, or an offset frame on one."""
    offset = osim.PhysicalOffsetFrame.safeDownCast(frame)
    if offset is None:
        return frame.getName(), Frame()
    base = offset.getParentFrame()
    if osim.PhysicalOffsetFrame.safeDownCast(base) is not None:  # nested: compose in the base body
        T = offset.findTransformInBaseFrame()
        R = np.array([[T.R().get(i, j) for j in range(3)] for i in range(3)])
        return offset.findBaseFrame().getName(), Frame.make(_v(T.p()), R)
    return base.getName(), Frame.make(_v(offset.get_translation()), rotation_xyz(_v(offset.get_orientation())))


def _coordinate(c: osim.Coordinate, kind: str, axis) -> Coordinate:
    clamped = c.get_clamped()
    return Coordinate(c.getName(), kind, tuple(float(a) for a in axis),
                      (c.getRangeMin(), c.getRangeMax()) if clamped else None, c.get_default_value(),
                      bool(c.get_locked()))


def _linear(f: osim.Function) -> tuple[float, float] | None:
    """(slope, intercept) of an OpenSim LinearFunction, None for any other function."""
    lin = osim.LinearFunction.safeDownCast(f)
    return None if lin is None else (float(lin.getSlope()), float(lin.getIntercept()))


def _custom_motions(j: osim.CustomJoint, refused: list[str]) -> tuple[list, np.ndarray, np.ndarray]:
    """A CustomJoint's driven axes as (kind, coordinate, axis, slope, intercept, axis name), translations
    then rotations, and its constant axes to fold into its frames: (motions, translation
    (m, joint parent frame), rotation after the driven rotations). A constant rotation
    before a driven one is refused: OpenSim 4.6's speeds of such a joint do not follow its
    positions (its angular velocity ignores the constant; seen: ω along z where the
    positions turn about Ry(0.3)·z), so no description can move as OpenSim does."""
    st = j.getSpatialTransform()
    motions: dict[str, list] = {ROTATION: [], TRANSLATION: []}
    shift, turn, after = np.zeros(3), np.eye(3), False
    for k in range(6):
        ax = st.getTransformAxis(k)
        kind = ROTATION if k < 3 else TRANSLATION
        names = [ax.get_coordinates(i) for i in range(ax.getCoordinateNamesInArray().size())]
        f = ax.get_function()
        where = f"joint {j.getName()!r} axis {ax.getName()}"
        axis = np.array(_v(ax.getAxis()))
        if f.getConcreteClassName() == "Constant" and not names:
            value = osim.Constant.safeDownCast(f).getValue()
            if value == 0.0:
                continue
            if kind == TRANSLATION:  # along a parent-frame axis, before the rotations
                shift += value * axis
            else:  # body-fixed, in order: folded only after the last driven rotation
                after, turn = True, turn @ rotation_about(axis, value)
            continue
        line = _linear(f)
        if len(names) != 1 or line is None:
            refused.append(f"{where}: {f.getConcreteClassName()} of {names} (only linear in one coordinate)")
            continue
        if kind == ROTATION and after:
            refused.append(f"{where}: a driven rotation after a constant one (OpenSim's speeds of such a joint do "
                           "not follow its positions; only constants after the driven rotations are folded)")
            continue
        motions[kind].append((kind, names[0], tuple(float(a) for a in axis / np.linalg.norm(axis))) + line
                             + (ax.getName(),))
    return motions[TRANSLATION] + motions[ROTATION], shift, turn


def _carried(motions: list, joint: str, carried: set[str], couplers: list[CoordinateCoupler]) -> list:
    """Each motion's description coordinate: q itself on the first ±1·q axis of the model
    (axis signed by the slope; `carried` collects them), else an extra ``<joint>.<axis name>``
    tied to q by a coupler of that name appended to `couplers`: [(kind, name, axis)]."""
    out = []
    for kind, name, axis, slope, intercept, axis_name in motions:
        if abs(slope) == 1.0 and intercept == 0.0 and name not in carried:
            carried.add(name)
            out.append((kind, name, tuple(slope * a for a in axis)))
        else:
            extra = f"{joint}.{axis_name}"
            couplers.append(CoordinateCoupler(extra, extra, name, intercept, slope))
            out.append((kind, extra, axis))
    return out


def _coupled(k: CoordinateCoupler, source: osim.Coordinate, kind: str, axis) -> Coordinate:
    """The extra coordinate of a coupled axis: default from its source's, locked with it (then
    the coupler is dropped by :func:`from_opensim`), no range of its own (its source's holds)."""
    return Coordinate(k.dependent, kind, tuple(float(a) for a in axis), None, k.value(source.get_default_value()),
                      bool(source.get_locked()))


def _joint(j: osim.Joint, coordinates: dict[str, osim.Coordinate], refused: list[str], carried: set[str],
           couplers: list[CoordinateCoupler]) -> Joint | None:
    cls = j.getConcreteClassName()
    parent, pf = _frame(j.getParentFrame())
    child, cf = _frame(j.getChildFrame())
    if cls == "WeldJoint":
        return Joint(j.getName(), "weld", parent, child, pf, cf, ())
    if cls in FIXED_JOINTS:
        jtype, motions = FIXED_JOINTS[cls]
        coords = tuple(_coordinate(j.get_coordinates(k), kind, axis) for k, (kind, axis) in enumerate(motions))
        if cls == "FreeJoint":  # OpenSim: rotations, then translations in the parent frame; ours: in order
            coords = coords[3:] + coords[:3]
        return Joint(j.getName(), jtype, parent, child, pf, cf, coords)
    if cls == "CustomJoint":
        linear, shift, turn = _custom_motions(osim.CustomJoint.safeDownCast(j), refused)
        if shift.any():  # constant axes folded into the frames
            pf = Frame.make(pf.p + pf.R @ shift, pf.R)
        if not np.array_equal(turn, np.eye(3)):
            cf = Frame.make(cf.p, cf.R @ turn.T)
        motions = _carried(linear, j.getName(), carried, couplers)
        kinds = [m[0] for m in motions]
        count = (kinds.count(ROTATION), kinds.count(TRANSLATION))
        if count == (1, 1) and np.linalg.norm(np.cross(motions[0][2], motions[1][2])) < 1e-12:
            jtype, motions = "cylindrical", motions[::-1]  # parallel axes: the two commute; ours rotate first
        elif count in CUSTOM_TYPES:
            jtype = CUSTOM_TYPES[count]
        else:
            refused.append(f"joint {j.getName()!r}: CustomJoint with {count[0]} rotation(s) and {count[1]} "
                           "translation(s) matches no description joint type")
            return None
        sources = {k.dependent: k for k in couplers}
        coords = tuple(_coordinate(coordinates[name], kind, axis) if name not in sources else
                       _coupled(sources[name], coordinates[sources[name].independent], kind, axis)
                       for kind, name, axis in motions)
        return Joint(j.getName(), jtype, parent, child, pf, cf, coords)
    refused.append(f"joint {j.getName()!r}: {cls} is not imported")
    return None


def _coupler(c: osim.CoordinateCouplerConstraint, refused: list[str]) -> CoordinateCoupler | None:
    """A CoordinateCouplerConstraint with a LinearFunction of one coordinate (times its scale factor)."""
    names = c.getIndependentCoordinateNames()
    independent = [names.get(i) for i in range(names.size())]
    line = _linear(c.getFunction())
    if len(independent) != 1 or line is None:
        refused.append(f"constraint {c.getName()!r}: CoordinateCouplerConstraint with a "
                       f"{c.getFunction().getConcreteClassName()} of {independent} (only a LinearFunction of one "
                       "coordinate is imported)")
        return None
    scale = float(c.getPropertyByName("scale_factor").toString())
    return CoordinateCoupler(c.getName(), c.getDependentCoordinateName(), independent[0], scale * line[1],
                             scale * line[0])


def _constraint(c: osim.Constraint, refused: list[str]) -> LoopConstraint | None:
    cls = c.getConcreteClassName()
    if cls == "PointConstraint":
        p = osim.PointConstraint.safeDownCast(c)
        a, b = (p.getConnectee(s).getName() for s in ("body_1", "body_2"))
        return LoopConstraint(c.getName(), "point", a, b, Frame.make(_v(p.get_location_body_1())),
                              Frame.make(_v(p.get_location_body_2())))
    if cls == "WeldConstraint":
        w = osim.WeldConstraint.safeDownCast(c)
        (a, fa), (b, fb) = _frame(w.getFrame1()), _frame(w.getFrame2())
        return LoopConstraint(c.getName(), "weld", a, b, fa, fb)
    if cls == "PointOnLineConstraint":
        p = osim.PointOnLineConstraint.safeDownCast(c)
        a, b = (p.getConnectee(s).getName() for s in ("line_body", "follower_body"))
        return LoopConstraint(c.getName(), "point_on_line", a, b,
                              Frame.make(_v(p.get_point_on_line()), z_to(_v(p.get_line_direction_vec()))),
                              Frame.make(_v(p.get_point_on_follower())))
    refused.append(f"constraint {c.getName()!r}: {cls} is not imported")
    return None


def _pattern(template: str) -> re.Pattern:
    """A regular expression matching `template` with every {field} a parenthesised number."""
    parts, seen, rx = re.split(r"\{(\w+)\}", template), set(), ""
    for i, p in enumerate(parts):
        if i % 2 == 0:
            rx += re.escape(p)
        else:  # a field used twice must hold the same number twice
            rx += f"(?P={p})" if p in seen else f"(?P<{p}>[-+0-9.eEinfa]+)"
            seen.add(p)
    return re.compile(rx + r"\Z")


def _expression_force(f: osim.ExpressionBasedCoordinateForce, refused: list[str]):
    expression = f.get_expression().replace(" ", "")
    for template, cls in ((PASSIVE_MOMENT, PassiveMoment), (FRICTION, JointFriction)):
        match = _pattern(template).match(expression)
        if match:
            return cls(f.getName(), f.get_coordinate(), **{k: float(v) for k, v in match.groupdict().items()})
    refused.append(f"force {f.getName()!r}: expression {expression!r} is neither a passive moment nor a friction "
                   "in armrobot's form")
    return None


def _forces(model: osim.Model, refused: list[str]) -> tuple[list, list, list]:
    actuators, passive, friction = [], [], []
    for f in model.getForceSet():
        cls = f.getConcreteClassName()
        if cls == "CoordinateActuator":
            a = osim.CoordinateActuator.safeDownCast(f)
            if a.getOptimalForce() != 1.0:
                refused.append(f"actuator {f.getName()!r}: optimal force {a.getOptimalForce()!r} (only 1 is imported)")
            actuators.append(Actuator(f.getName(), a.get_coordinate()))
        elif cls == "ExpressionBasedCoordinateForce":
            e = _expression_force(osim.ExpressionBasedCoordinateForce.safeDownCast(f), refused)
            (passive if isinstance(e, PassiveMoment) else friction).append(e) if e else None
        else:
            refused.append(f"force {f.getName()!r}: {cls} is not imported")
    return actuators, passive, friction


def _others(model: osim.Model, refused: list[str]) -> None:
    for what, items in (("controller", model.getControllerSet()), ("marker", model.getMarkerSet()),
                        ("contact geometry", model.getContactGeometrySet()), ("probe", model.getProbeSet())):
        refused += [f"{what} {x.getName()!r} ({x.getConcreteClassName()}) is not imported" for x in items]


def from_opensim(model: osim.Model, source: str = "<opensim model>") -> ModelDescription:
    """The description of an OpenSim model; unsupported elements raise one :class:`OsimImportError`."""
    try:
        model.finalizeFromProperties()
        model.finalizeConnections()
    except RuntimeError as e:
        raise OsimImportError(f"{source}: OpenSim cannot build the model: {opensim_message(e)}") from None
    refused: list[str] = []
    coordinates = {c.getName(): c for c in model.getCoordinateSet()}
    bodies = []
    for b in model.getBodySet():
        I = b.getInertia()
        (xx, yy, zz), (xy, xz, yz) = _v(I.getMoments()), _v(I.getProducts())
        bodies.append(Body(b.getName(), b.getMass(), _v(b.getMassCenter()),
                           ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))))
    carried, couplers = set(), []
    joints = [j for j in (_joint(j, coordinates, refused, carried, couplers) for j in model.getJointSet()) if j]
    refused += [f"coordinate {k.independent!r} drives no CustomJoint axis with slope ±1 and intercept 0"
                for k in couplers if k.independent not in carried]
    couplers = [k for k in couplers if not coordinates[k.independent].get_locked()]  # a locked source: constant
    constraints = []
    for c in model.getConstraintSet():
        if c.getConcreteClassName() == "CoordinateCouplerConstraint":
            couplers.append(_coupler(osim.CoordinateCouplerConstraint.safeDownCast(c), refused))
        else:
            constraints.append(_constraint(c, refused))
    constraints, couplers = [c for c in constraints if c], [k for k in couplers if k]
    actuators, passive, friction = _forces(model, refused)
    _others(model, refused)
    if refused:
        raise OsimImportError(f"{source}: cannot import {len(refused)} element(s): " + "; ".join(refused))
    desc = ModelDescription(model.getName(), "right", 0, tuple(bodies), tuple(joints), tuple(constraints),
                            tuple(actuators), tuple(passive), tuple(friction), gravity=_v(model.getGravity()),
                            metadata={"imported_from": "OpenSim"}, couplers=tuple(couplers))
    dof = grubler(desc).dof
    dependent = {k.dependent for k in desc.couplers}  # set by their couplers, never prescribed
    free = [c.name for c in desc.coordinates if not c.locked and c.name not in dependent]
    driven = [a.coordinate for a in actuators if a.coordinate in free]
    independent = (driven + [c for c in free if c not in driven])[:max(dof, 0)]
    d = desc.to_dict()
    d.update(intended_dof=dof, independent_coordinates=independent)
    return from_dict(d, source)


def with_outputs_of(desc: ModelDescription, reference: ModelDescription) -> ModelDescription:
    """An imported `desc` with what OpenSim cannot hold taken from `reference`, the description
    its .osim was exported from: the named outputs (Kinarm's L1Ang, L2Ang, shoulder and elbow
    angles, hand position, joint torques), branch checks, the motors' names and channels, the
    independent coordinates and the side, rewritten for the exported coordinates
    (θ = w·q + offset, :mod:`.naming`); and, for a file with none, `reference`'s passive joint
    moments (of the arm: exported under their own coordinates' names), so that
    ``import-osim --model ROBOT+arm --passive-moments`` gives the passive arm of the bundled model."""
    maps = coordinate_maps(reference)
    where = f"{desc.label}: outputs of {reference.label}"
    have_coordinates = {c.name for c in desc.coordinates}
    have_bodies = {b.name for b in desc.bodies} | {GROUND}
    for c in reference.coordinates:
        if maps[c.name].name not in have_coordinates and not c.locked:
            raise OsimImportError(f"{where}: no coordinate {maps[c.name].name!r} (exported from {c.name!r})")
    renamed = {actuator_name(reference, a.name): a for a in reference.actuators}

    def angle(o: Output) -> Output:
        terms = {maps[c].name: w / maps[c].weight for c, w in o.terms.items()}
        offset = o.offset - sum(w * maps[c].offset / maps[c].weight for c, w in o.terms.items())
        return replace(o, terms=terms, offset=offset)

    def output(o: Output) -> Output:
        if o.kind == "angle":
            return angle(o)
        if o.kind == "position" and not {o.body, o.relative_to or GROUND} <= have_bodies:
            raise OsimImportError(f"{where}: output {o.name!r} needs body {o.body!r}")
        return o  # positions keep their bodies; torques their actuators (renamed back below)

    actuators = []
    for a in desc.actuators:
        ref = renamed.get(a.name)
        actuators.append(a if ref is None else replace(a, name=ref.name, channel=ref.channel,
                                                       conjugate_output=ref.conjugate_output))
    passive = desc.passive_moments
    if not passive and reference.passive_moments:
        moved = [m.coordinate for m in reference.passive_moments if maps[m.coordinate].name != m.coordinate
                 or m.coordinate not in have_coordinates]
        if moved:
            raise OsimImportError(f"{where}: passive moment on {moved[0]!r}, which the file does not hold as it is")
        passive = reference.passive_moments
    return from_dict(replace(desc, side=reference.side, actuators=tuple(actuators), passive_moments=passive,
                             outputs=tuple(output(o) for o in reference.outputs),
                             branch_checks=tuple(angle(o) for o in reference.branch_checks),
                             independent_coordinates=tuple(maps[c].name for c in reference.independent_coordinates)
                             ).to_dict(), desc.source or desc.name)


def arm_note(path: str | Path, desc: ModelDescription, like: str | None) -> str:
    """Why an FMU of imported `desc` has an active arm (torque inputs) where ``build-fmu --model
    like`` (a ROBOT+arm) has a passive one: the file holds no passive joint moments; "" otherwise."""
    has_arm = any(c.name.startswith("arm.") for c in desc.coordinates)
    if not has_arm or desc.passive_moments:
        return ""
    how = f"give --model {like} --passive-moments to take {like}'s" if like else \
        "give --model ROBOT+arm --passive-moments to take the bundled model's"
    return (f"{path}: the arm has no passive joint moments (the file holds none), so an FMU of this description "
            f"has an active arm (torque inputs), not the passive arm `build-fmu --model ROBOT+arm` builds; {how}, "
            "or export the .osim with --passive-moments")


def import_osim(path: str | Path, out: str | Path | None = None, force: bool = False,
                like: ModelDescription | None = None) -> ModelDescription:
    """Read an .osim file into a description; with `out`, also write it as JSON (kept unless `force`).
    `like`: the description the file was exported from, whose outputs and channels OpenSim
    cannot hold (:func:`with_outputs_of`); with them a Kinarm robot runs in the plant FMU again."""
    path = Path(path)
    if not path.is_file():
        raise OsimImportError(f"{path}: no such file")
    try:
        model = osim.Model(str(path))
    except RuntimeError as e:
        raise OsimImportError(f"{path}: OpenSim cannot read it: {opensim_message(e)}") from None
    desc = from_opensim(model, str(path))
    if like is not None:
        desc = with_outputs_of(desc, like)
    if out is not None:
        save(desc, out, force)
    return desc
