"""The plant as a Modelica package built from the Modelica Standard Library 4.0.0 MultiBody.

Package layout (folder = package name): ``package.mo`` (``uses(Modelica(version="4.0.0"))``),
``Interfaces.mo`` (the signal connectors), ``Components.mo`` (a weld cut-joint, the coordinate couplers, the passive
joint moment and the joint friction), ``Plant.mo`` and ``Examples.mo`` (``ConstantTorque``).

``Plant`` (every item from the description):

* ``World`` with the description's gravity (−Y);
* each body a ``Parts.Body`` (mass, centre of mass, inertia about it in body axes) with its
  drawing polylines as ``Visualizers.FixedShape`` cylinders;
* each tree joint: its frame on the parent and on the child as ``Parts.FixedTranslation`` /
  ``Parts.FixedRotation``, and each of its motions as a ``Joints.Revolute`` / ``Joints.Prismatic``
  (a turn and a slide about one axis: ``Joints.Cylindrical``) in the joint's order; a locked
  motion is a ``FixedRotation`` / ``FixedTranslation`` by its value;
* point loops as ``Joints.Constraints.Spherical`` cut-joints, a weld as ``Components.WeldConstraint``
  (MSL 4.0 has no 6-constraint cut-joint); a coordinate coupler as ``Components.RotationalCoupler``
  / ``TranslationalCoupler`` on the two joints' axis and support flanges (MSL has no such element;
  two coordinates of different kinds are refused);
* motors: ``Rotational.Sources.Torque`` on the joint's axis flange, the rotor as a
  ``Rotational.Components.Inertia``; passive moments and friction: ``Components`` models;
* the signals with the FMU's names (``robot.motor1.tau``, ``robot.motor1.phi``, ...), as
  top-level connectors (:func:`signals`).

Each component's description string names the description item it comes from (``body 'U1'``,
``joint 'motor1' frame on the parent``, ...), so tools and tests can map them back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from armrobot.errors import OutputExistsError, make_folder, write_file, written_together
from armrobot.models.description import ModelDescription
from armrobot.models.interfaces import GROUND, Frame
from armrobot.models.joints import ROTATION, TRANSLATION, Coordinate, Joint
from armrobot.plant import channels
from armrobot.plant.system import joint_order

from .naming import CoordinateMap, ExportError, actuator_name, coordinate_maps, motor_name
from .neutral import assembled_defaults

MB = "Modelica.Mechanics.MultiBody"
WORLD, BODY = f"{MB}.World", f"{MB}.Parts.Body"
FIXED_TRANSLATION, FIXED_ROTATION = f"{MB}.Parts.FixedTranslation", f"{MB}.Parts.FixedRotation"
REVOLUTE, PRISMATIC, CYLINDRICAL = f"{MB}.Joints.Revolute", f"{MB}.Joints.Prismatic", f"{MB}.Joints.Cylindrical"
POINT_CONSTRAINT = f"{MB}.Joints.Constraints.Spherical"
RELATIVE_POSITION, SHAPE = f"{MB}.Sensors.RelativePosition", f"{MB}.Visualizers.FixedShape"
TORQUE, INERTIA = "Modelica.Mechanics.Rotational.Sources.Torque", "Modelica.Mechanics.Rotational.Components.Inertia"
FORCE = "Modelica.Mechanics.Translational.Sources.Force"
REAL_INPUT, REAL_OUTPUT = "Modelica.Blocks.Interfaces.RealInput", "Modelica.Blocks.Interfaces.RealOutput"
CONSTANT = "Modelica.Blocks.Sources.Constant"
SHAPE_WIDTH = 0.02  # m, diameter of the animation cylinders drawn along the description's polylines


def num(x: float) -> str:
    """A Real literal that reads back to the same double."""
    x = float(x)
    if not math.isfinite(x):
        raise ExportError(f"a non-finite number ({x!r}) cannot be written to Modelica")
    return repr(x + 0.0)


def linear(terms: list[tuple[float, str]], constant: float = 0.0) -> str:
    """``constant + Σ coefficient·expression`` as Modelica source (no ``+ -``, which the grammar refuses)."""
    parts = [(c, e) for c, e in terms if c != 0.0]
    out = num(constant) if constant or not parts else ""
    for c, e in parts:
        term = e if abs(c) == 1.0 else f"{num(abs(c))}*{e}"
        out = (f"-{term}" if c < 0 else term) if not out else f"{out} {'-' if c < 0 else '+'} {term}"
    return out


def vec(v) -> str:
    """A Modelica array literal of numbers."""
    return "{" + ", ".join(num(x) for x in v) + "}"


def ident(name: str) -> str:
    """A Modelica identifier for a description name (``robot.L1`` -> ``robot_L1``)."""
    out = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in name)
    return out if out[:1].isalpha() else "x" + out


@dataclass
class Declaration:
    """One component declaration of a model."""

    type: str
    name: str
    modifiers: dict[str, str] = field(default_factory=dict)
    comment: str = ""
    prefix: str = ""

    def text(self) -> str:
        """The declaration as Modelica source (one line)."""
        mods = "(" + ", ".join(f"{k}={v}" if not v.startswith("(") else f"{k}{v}"
                               for k, v in self.modifiers.items()) + ")" if self.modifiers else ""
        return f"  {self.prefix}{self.type} {self.name}{mods} \"{self.comment}\";"


@dataclass(frozen=True)
class Signal:
    """One top-level signal: dotted FMU name, causality, unit, and the Plant expression it equals
    (outputs) or the Plant variable it drives (inputs)."""

    path: str
    causality: str  # "input" | "output"
    unit: str
    expression: str
    comment: str


class _Plant:
    """Builds the declarations, connections and equations of ``Plant``."""

    def __init__(self, desc: ModelDescription):
        self.desc = desc
        self.values = assembled_defaults(desc)
        self.decls: list[Declaration] = []
        self.connects: list[tuple[str, str]] = []
        self.equations: list[str] = []
        self.taken: set[str] = set()
        self.frame: dict[str, str] = {GROUND: "world.frame_b"}  # body -> its frame_a connector
        self.coordinate: dict[str, tuple[str, str, str | None]] = {}  # name -> (value, rate, element)
        self.param_name: dict[str, str] = {}  # independent coordinate -> its start parameter
        self._sensors: dict[str, str] = {}
        self.loops: dict[str, str] = {}  # constraint -> its component
        self.maps: dict[str, CoordinateMap] = {}  # coordinate -> its exported map, set by forces()

    def name(self, wanted: str, kind: str) -> str:
        """A unique component name: `wanted`, or with `kind` appended when taken."""
        out = ident(wanted)
        while out in self.taken:
            out = f"{out}_{kind}"
        self.taken.add(out)
        return out

    def add(self, type_: str, wanted: str, kind: str, comment: str, **modifiers: str) -> str:
        """Declare a component; returns its name."""
        name = self.name(wanted, kind)
        self.decls.append(Declaration(type_, name, modifiers, comment))
        return name

    # -- parts ---------------------------------------------------------------------------------
    def bodies(self) -> None:
        for b in self.desc.bodies:
            I = b.I
            name = self.add(BODY, b.name, "body", f"body '{b.name}'", m=num(b.mass), r_CM=vec(b.com),
                            I_11=num(I[0, 0]), I_22=num(I[1, 1]), I_33=num(I[2, 2]), I_21=num(I[1, 0]),
                            I_31=num(I[2, 0]), I_32=num(I[2, 1]), animation="false")
            self.frame[b.name] = f"{name}.frame_a"
            for k, line in enumerate(b.visual):
                for i, (p0, p1) in enumerate(zip(line[:-1], line[1:])):
                    d = np.asarray(p1, float) - np.asarray(p0, float)
                    if np.linalg.norm(d) < 1e-9:
                        continue
                    shape = self.add(SHAPE, f"{name}_shape{k + 1}_{i + 1}", "shape",
                                     f"body '{b.name}' drawing, line {k}, segment {i}",
                                     shapeType='"cylinder"', r_shape=vec(p0), lengthDirection=vec(d),
                                     length=num(np.linalg.norm(d)), width=num(SHAPE_WIDTH), height=num(SHAPE_WIDTH))
                    self.connects.append((f"{name}.frame_a", f"{shape}.frame_a"))

    def offset(self, frame: Frame, wanted: str, comment: str, start: str) -> str:
        """A fixed frame `frame` (position, rotation) from connector `start`; returns its frame_b (or
        `start` itself for the identity)."""
        R = frame.R
        if np.allclose(R, np.eye(3), rtol=0.0, atol=0.0):
            if not np.any(frame.p):
                return start
            name = self.add(FIXED_TRANSLATION, wanted, "frame", comment, r=vec(frame.p), animation="false")
        else:
            name = self.add(FIXED_ROTATION, wanted, "frame", comment, r=vec(frame.p),
                            rotationType=f"{MB}.Types.RotationTypes.TwoAxesVectors", n_x=vec(R[:, 0]),
                            n_y=vec(R[:, 1]), animation="false")
        self.connects.append((start, f"{name}.frame_a"))
        return f"{name}.frame_b"

    # -- joints --------------------------------------------------------------------------------
    def joints(self) -> None:
        for j in joint_order(self.desc):  # parents first, so that every parent frame exists
            self.joint(j)

    def joint(self, j: Joint) -> None:
        at = self.offset(j.parent_frame, f"{j.name}_frame_a", f"joint '{j.name}' frame on the parent",
                         self.frame[j.parent])
        motions = list(j.coordinates)
        while motions:
            c = motions.pop(0)
            if (c.kind == ROTATION and not c.locked and motions and motions[0].kind == TRANSLATION
                    and not motions[0].locked and _parallel(c.axis, motions[0].axis)):
                at = self.cylindrical(j, c, motions.pop(0), at)
            else:
                at = self.motion(j, c, at)
        inverse = Frame.make(-j.child_frame.R.T @ j.child_frame.p, j.child_frame.R.T)
        end = self.offset(inverse, f"{j.name}_frame_b", f"joint '{j.name}' frame on the child (inverse)", at)
        self.connects.append((end, self.frame[j.child]))

    def _start(self, c: Coordinate) -> tuple[str, str]:
        """Start modifiers of a coordinate and of its rate: the independent ones fixed (at their
        parameters, at rest), the others start values for the loops' initialisation."""
        fixed = "true" if c.name in self.param_name else "false"
        return (f"(start={self.param_name.get(c.name, num(self.values[c.name]))}, fixed={fixed})",
                f"(start=0.0, fixed={fixed})")

    def motion(self, j: Joint, c: Coordinate, at: str) -> str:
        axis = np.asarray(c.axis, float) / np.linalg.norm(c.axis)
        comment = f"coordinate '{c.name}' of joint '{j.name}'"
        if c.locked:
            comment += f" (locked at {self.values[c.name]!r})"
            if c.kind == ROTATION:
                name = self.add(FIXED_ROTATION, c.name, "joint", comment, rotationType=f"{MB}.Types.RotationTypes.RotationAxis",
                                n=vec(axis), angle=num(math.degrees(self.values[c.name])), animation="false")
            else:
                name = self.add(FIXED_TRANSLATION, c.name, "joint", comment, r=vec(axis * self.values[c.name]),
                                animation="false")
            self.coordinate[c.name] = (num(self.values[c.name]), "0.0", None)
        elif c.kind == ROTATION:
            flange = "true" if self.needs_flange(c) else "false"
            value, rate = self._start(c)
            name = self.add(REVOLUTE, c.name, "joint", comment, n=vec(axis), useAxisFlange=flange, phi=value, w=rate)
            self.coordinate[c.name] = (f"{name}.phi", f"{name}.w", name)
        else:
            flange = "true" if self.needs_flange(c) else "false"
            value, rate = self._start(c)
            name = self.add(PRISMATIC, c.name, "joint", comment, n=vec(axis), useAxisFlange=flange, s=value, v=rate)
            self.coordinate[c.name] = (f"{name}.s", f"{name}.v", name)
        self.connects.append((at, f"{name}.frame_a"))
        return f"{name}.frame_b"

    def cylindrical(self, j: Joint, turn: Coordinate, slide: Coordinate, at: str) -> str:
        if self.needs_flange(turn) or self.needs_flange(slide):
            raise ExportError(f"joint {j.name!r}: a force element on a cylindrical joint's coordinate is not exported")
        axis = np.asarray(turn.axis, float) / np.linalg.norm(turn.axis)
        sign = float(np.sign(np.dot(axis, slide.axis)))
        phi, w = self._start(turn)
        # Cylindrical slides along +n: a slide axis opposite to the turn's reads s = -q
        name = self.add(CYLINDRICAL, j.name, "joint", f"coordinates '{turn.name}', '{slide.name}' of joint '{j.name}'",
                        n=vec(axis), phi=phi, w=w,
                        s=f"(start={num(sign * self.values[slide.name])}, fixed=false)")
        self.coordinate[turn.name] = (f"{name}.phi", f"{name}.w", None)
        self.coordinate[slide.name] = (linear([(sign, f"{name}.s")]), linear([(sign, f"{name}.v")]), None)
        self.connects.append((at, f"{name}.frame_a"))
        return f"{name}.frame_b"

    def needs_flange(self, c: Coordinate) -> bool:
        return any(e.coordinate == c.name for e in self.desc.actuators + self.desc.passive_moments + self.desc.frictions) \
            or any(c.name in (k.dependent, k.independent) for k in self.desc.couplers)

    def couplers(self, package: str) -> None:
        """Each coupler on its two joints' axis flanges (relative to their supports)."""
        for k in self.desc.couplers:
            kinds = {self.desc.coordinate(n).kind for n in (k.independent, k.dependent)}
            if len(kinds) != 1:
                raise ExportError(f"coupler {k.name!r}: a rotation coupled to a translation is not exported to Modelica")
            a, b = (self.element(n, f"coupler {k.name!r}") for n in (k.independent, k.dependent))
            kind = "Rotational" if kinds == {ROTATION} else "Translational"
            name = self.add(f"{package}.Components.{kind}Coupler", k.name, "coupler",
                            f"coupler '{k.name}' ({k.dependent} = c0 + c1*{k.independent})", c0=num(k.c0), c1=num(k.c1))
            self.connects += [(f"{name}.flange_a", f"{a}.axis"), (f"{name}.support_a", f"{a}.support"),
                              (f"{name}.flange_b", f"{b}.axis"), (f"{name}.support_b", f"{b}.support")]

    # -- loops, forces -------------------------------------------------------------------------
    def constraints(self, package: str) -> None:
        for c in self.desc.constraints:
            a = self.offset(c.frame_a, f"{c.name}_frame_a", f"loop '{c.name}' frame on '{c.body_a}'", self.frame[c.body_a])
            b = self.offset(c.frame_b, f"{c.name}_frame_b", f"loop '{c.name}' frame on '{c.body_b}'", self.frame[c.body_b])
            if c.type == "point":
                # a point loop: 3 position equations, no orientation (a cut-joint, as the description's
                # point constraint); the coupler's cylindrical joint frees the out-of-plane slide, so
                # the planar loop is not over-determined and needs no planar cut-joint
                name = self.add(POINT_CONSTRAINT, c.name, "loop", f"loop '{c.name}' (point)", animation="false")
            elif c.type == "weld":
                # 6 equations: MSL 4.0's cut-joints (Constraints.*) take at most 5; the tree cannot
                # take the weld either (the arm and the robot are both rooted in the world)
                name = self.add(f"{package}.Components.WeldConstraint", c.name, "loop", f"loop '{c.name}' (weld)")
            else:
                raise ExportError(f"constraint {c.name!r}: type {c.type!r} is not exported to Modelica")
            self.connects += [(a, f"{name}.frame_a"), (b, f"{name}.frame_b")]
            self.loops[c.name] = name

    def element(self, coordinate: str, what: str) -> str:
        element = self.coordinate[coordinate][2]
        if element is None:
            raise ExportError(f"{what}: coordinate {coordinate!r} is locked or cylindrical; no flange to act on")
        return element

    def forces(self, package: str) -> None:
        self.maps = maps = coordinate_maps(self.desc)
        for a in self.desc.actuators:
            joint = self.element(a.coordinate, f"actuator {a.name!r}")
            rotation = self.desc.coordinate(a.coordinate).kind == ROTATION
            name = self.add(TORQUE if rotation else FORCE, f"{a.name}_drive", "drive", f"actuator '{a.name}'",
                            useSupport="true")
            self.connects += [(f"{name}.flange", f"{joint}.axis"), (f"{name}.support", f"{joint}.support")]
            # the FMU's torque is conjugate to its angle w·q + offset: the load on q is w times it
            self.equations.append(f"{name}.{'tau' if rotation else 'f'} = "
                                  + linear([(maps[a.coordinate].weight, f"{ident_path(actuator_name(self.desc, a.name))}.tau")])
                                  + ";")
            if a.rotor_inertia:
                rotor = self.add(INERTIA, f"{a.name}_rotor", "rotor", f"actuator '{a.name}' rotor", J=num(a.rotor_inertia))
                self.connects.append((f"{rotor}.flange_a", f"{joint}.axis"))
        for m in self.desc.passive_moments:
            joint = self.element(m.coordinate, f"passive moment {m.name!r}")
            name = self.add(f"{package}.Components.PassiveMoment", m.name, "moment", f"passive moment '{m.name}'",
                            q_low=num(m.q_low), q_high=num(m.q_high), k_low=num(m.k_low), k_high=num(m.k_high),
                            rate=num(m.rate), damping=num(m.damping))
            self.connects += [(f"{name}.flange_a", f"{joint}.support"), (f"{name}.flange_b", f"{joint}.axis")]
        for f in self.desc.frictions:
            joint = self.element(f.coordinate, f"friction {f.name!r}")
            name = self.add(f"{package}.Components.JointFriction", f.name, "friction", f"friction '{f.name}'",
                            viscous=num(f.viscous), coulomb=num(f.coulomb), smoothing=num(f.smoothing))
            self.connects += [(f"{name}.flange_a", f"{joint}.support"), (f"{name}.flange_b", f"{joint}.axis")]

    # -- signals -------------------------------------------------------------------------------
    def position_sensor(self, output) -> str:
        """A RelativePosition sensor from `output`'s reference frame to its point; returns its r_rel."""
        key = f"{output.body}_{output.relative_to}_{vec(output.point)}"
        if key not in self._sensors:
            point = self.offset(Frame.make(output.point), f"{output.name}_point",
                                f"output '{output.name}' point on '{output.body}'", self.frame[output.body])
            name = self.add(RELATIVE_POSITION, f"{output.name}_sensor", "sensor",
                            f"output '{output.name}' position relative to '{output.relative_to or GROUND}'",
                            resolveInFrame=f"{MB}.Types.ResolveInFrameAB.frame_a")
            self.connects += [(self.frame[output.relative_to or GROUND], f"{name}.frame_a"), (point, f"{name}.frame_b")]
            self._sensors[key] = f"{name}.r_rel"
        return self._sensors[key]


def _parallel(a, b) -> bool:
    return float(np.linalg.norm(np.cross(np.asarray(a, float), np.asarray(b, float)))) < 1e-12


def _rate_unit(kind: str) -> tuple[str, str, str]:
    return ("rad", "rad/s", "N.m") if kind == ROTATION else ("m", "m/s", "N")


def signals(desc: ModelDescription, plant: _Plant) -> list[Signal]:
    """The Plant's top-level signals, named as the FMU's variables.

    ``robot.motorN.tau|phi|w`` (Kinarm's angle and its torque), ``robot.shoulder|elbow.phi|w``
    and ``robot.hand.x|y`` from the description's outputs; every other actuator's
    ``<actuator>.tau``; ``arm.<coordinate>.phi|w`` of a coupled arm (a model without robot motors:
    every coordinate); a weld's force and torque on its body_a in world,
    ``<weld>.force|torque.x|y|z``.
    """
    maps = plant.maps
    out: list[Signal] = []
    motors = _motor_coordinates(desc)
    pre = channels.robot_prefix(desc)
    for a in desc.actuators:
        c = desc.coordinate(a.coordinate)
        unit, rate, load = _rate_unit(c.kind)
        path = actuator_name(desc, a.name)
        out.append(Signal(f"{path}.tau", "input", load, "", f"load of actuator '{a.name}' ({load})"))
        if c.name in motors:
            value, speed, _ = plant.coordinate[c.name]
            m = maps[c.name]
            out.append(Signal(f"{path}.phi", "output", unit, linear([(m.weight, value)], m.offset),
                              f"angle conjugate to {path}.tau (Kinarm's convention)"))
            out.append(Signal(f"{path}.w", "output", rate, linear([(m.weight, speed)]), f"rate of {path}.phi"))
    for joint in ("shoulder", "elbow"):
        o = next((o for o in desc.outputs if o.name == f"{pre}{joint}_angle"), None)
        if o is not None and motors:
            (c, w), = o.terms.items()
            value, speed, _ = plant.coordinate[c]
            out.append(Signal(f"robot.{joint}.phi", "output", "rad", linear([(w, value)], o.offset),
                              f"robot {joint} angle"))
            out.append(Signal(f"robot.{joint}.w", "output", "rad/s", linear([(w, speed)]), f"robot {joint} rate"))
    for axis, name in (("x", f"{pre}HandX"), ("y", f"{pre}HandY")):
        o = next((o for o in desc.outputs if o.name == name), None)
        if o is not None and motors:
            r = plant.position_sensor(o)
            d = np.asarray(o.direction, float)
            expression = linear([(float(d[k]), f"{r}[{k + 1}]") for k in range(3)])
            out.append(Signal(f"robot.hand.{axis}", "output", "m", expression, f"hand, Kinarm {axis} (robot's frame)"))
    taken = {s.path for s in out}
    for c in _signal_coordinates(desc):
        unit, rate, _ = _rate_unit(c.kind)
        value, speed, _ = plant.coordinate[c.name]
        for suffix, expression, u in (("phi", value, unit), ("w", speed, rate)):
            if f"{c.name}.{suffix}" not in taken:
                out.append(Signal(f"{c.name}.{suffix}", "output", u, expression, f"coordinate '{c.name}' {suffix}"))
    for c in desc.constraints:
        if c.type != "weld":
            continue
        weld = plant.loops[c.name]
        for quantity, unit in (("force", "N"), ("torque", "N.m")):
            for k, axis in enumerate("xyz"):
                out.append(Signal(f"{c.name}.{quantity}.{axis}", "output", unit, f"{weld}.{quantity}[{k + 1}]",
                                  f"weld {quantity} on '{c.body_a}', world {axis}"))
    return out


# -- package text ---------------------------------------------------------------------------------

def _connector_tree(signals: list[Signal]) -> dict:
    tree: dict = {}
    for s in signals:
        node, parts = tree, s.path.split(".")
        for p in parts[:-1]:
            node = node.setdefault(ident(p), {})
            if isinstance(node, Signal):
                raise ExportError(f"signal {s.path!r} clashes with another signal's name")
        node[ident(parts[-1])] = s
    return tree


def _connector_classes(tree: dict, prefix: str, classes: list[str]) -> None:
    """Connector classes for a signal tree (depth first); their names are ``<Prefix>Signals``."""
    lines = []
    for name, node in tree.items():
        if isinstance(node, Signal):
            kind = REAL_INPUT if node.causality == "input" else REAL_OUTPUT
            lines.append(f"    {kind} {name}(unit=\"{node.unit}\") \"{node.comment}\";")
        else:
            cls = f"{prefix}{name[:1].upper()}{name[1:]}"
            _connector_classes(node, cls, classes)
            lines.append(f"    {cls}Signals {name} \"signals of {name}\";")
    classes.append(f"  connector {prefix}Signals \"signal connector {prefix or 'of the plant'}\"\n" + "\n".join(lines)
                   + f"\n  end {prefix}Signals;")


def _interfaces(package: str, tree: dict) -> str:
    classes: list[str] = []
    for name, node in tree.items():
        _connector_classes(node, f"{name[:1].upper()}{name[1:]}", classes)
    return (f"within {package};\npackage Interfaces \"Signal connectors of the plant: the FMU's variable names\"\n"
            "  // A Modelica tool exports the top-level model's connectors as an FMU's variables; these\n"
            "  // hierarchical connectors make them robot.motor1.tau, robot.motor1.phi, ... as in armrobot's FMU\n"
            + "\n".join(classes) + "\nend Interfaces;\n")


COMPONENTS = '''within {package};
package Components "Small models the MSL does not have"
  model WeldConstraint "Weld cut-joint: frame_b held at frame_a (3 position + 3 orientation equations)"
    extends Modelica.Mechanics.MultiBody.Interfaces.PartialTwoFrames;
    Modelica.Blocks.Interfaces.RealOutput force[3](each unit="N")
      "force of the weld on the body at frame_a, resolved in world";
    Modelica.Blocks.Interfaces.RealOutput torque[3](each unit="N.m")
      "torque of the weld on the body at frame_a about frame_a's origin, resolved in world";
  protected
    Modelica.Mechanics.MultiBody.Frames.Orientation R_rel "orientation of frame_b relative to frame_a";
    Modelica.Units.SI.Position r_rel_a[3] "position of frame_b relative to frame_a, resolved in frame_a";
  equation
    // a cut-joint as MSL's Joints.Constraints: no Connections.branch, constraint forces from the equations
    R_rel = Modelica.Mechanics.MultiBody.Frames.relativeRotation(frame_a.R, frame_b.R);
    r_rel_a = Modelica.Mechanics.MultiBody.Frames.resolve2(frame_a.R, frame_b.r_0 - frame_a.r_0);
    r_rel_a = zeros(3);
    // orientation: the skew part of the relative rotation (2 sin(angle) times its axis) vanishes
    0 = R_rel.T[2, 3] - R_rel.T[3, 2];
    0 = R_rel.T[3, 1] - R_rel.T[1, 3];
    0 = R_rel.T[1, 2] - R_rel.T[2, 1];
    zeros(3) = frame_a.f + Modelica.Mechanics.MultiBody.Frames.resolve1(R_rel, frame_b.f);
    zeros(3) = frame_a.t + Modelica.Mechanics.MultiBody.Frames.resolve1(R_rel, frame_b.t) - cross(r_rel_a, frame_a.f);
    force = -Modelica.Mechanics.MultiBody.Frames.resolve1(frame_a.R, frame_a.f);
    torque = -Modelica.Mechanics.MultiBody.Frames.resolve1(frame_a.R, frame_a.t);
  end WeldConstraint;

{couplers}  model PassiveMoment "Passive joint moment: exponential stiffness near the range ends plus damping"
    // M = k_low*exp(-rate*(q - q_low)) - k_high*exp(-rate*(q_high - q)) - damping*der(q), acting on
    // flange_b (the joint's axis) against flange_a (its support); armrobot's PassiveMoment
    extends Modelica.Mechanics.Rotational.Interfaces.PartialCompliant;
    parameter Modelica.Units.SI.Angle q_low "lower end of the range";
    parameter Modelica.Units.SI.Angle q_high "upper end of the range";
    parameter Modelica.Units.SI.Torque k_low=1 "stiffness scale at the lower end";
    parameter Modelica.Units.SI.Torque k_high=1 "stiffness scale at the upper end";
    parameter Real rate(unit="1/rad")=10 "exponential rate";
    parameter Real damping(unit="N.m.s/rad")=0 "damping";
    Modelica.Units.SI.AngularVelocity w_rel "rate of the joint";
  equation
    w_rel = der(phi_rel);
    tau = -(k_low*exp(-rate*(phi_rel - q_low)) - k_high*exp(-rate*(q_high - phi_rel)) - damping*w_rel);
  end PassiveMoment;

  model JointFriction "Joint friction: viscous plus Coulomb smoothed by tanh"
    // M = -viscous*der(q) - coulomb*tanh(der(q)/smoothing) on flange_b against flange_a; armrobot's JointFriction
    extends Modelica.Mechanics.Rotational.Interfaces.PartialCompliant;
    parameter Real viscous(unit="N.m.s/rad")=0 "viscous coefficient";
    parameter Modelica.Units.SI.Torque coulomb=0 "Coulomb friction";
    parameter Modelica.Units.SI.AngularVelocity smoothing=0.05 "rate of the tanh smoothing";
    Modelica.Units.SI.AngularVelocity w_rel "rate of the joint";
  equation
    w_rel = der(phi_rel);
    tau = viscous*w_rel + coulomb*tanh(w_rel/smoothing);
  end JointFriction;
end Components;
'''


COUPLER = '''  model {kind}Coupler "Linear coupler of two joint {what}s: q_b = c0 + c1*q_a (armrobot's coordinate coupler)"
    // q_a, q_b: each joint's {what}, its axis flange relative to its support; the conjugate balance
    // {force}_a + c1*{force}_b = 0 (the supports take the reactions) makes the constraint workless
    parameter Real c0(unit="{unit}") "q_b at q_a = 0";
    parameter Real c1(unit="1") "q_b per unit q_a";
    Modelica.Mechanics.{kind}.Interfaces.Flange_a flange_a "axis of the independent joint";
    Modelica.Mechanics.{kind}.Interfaces.Flange_a support_a "support of the independent joint";
    Modelica.Mechanics.{kind}.Interfaces.Flange_b flange_b "axis of the dependent joint";
    Modelica.Mechanics.{kind}.Interfaces.Flange_b support_b "support of the dependent joint";
  equation
    flange_b.{position} - support_b.{position} = c0 + c1*(flange_a.{position} - support_a.{position});
    0 = flange_a.{force} + c1*flange_b.{force};
    0 = support_a.{force} + flange_a.{force};
    0 = support_b.{force} + flange_b.{force};
  end {kind}Coupler;

'''


def _couplers_text() -> str:
    """The package's two coupler models (rotational: angles and torques; translational: slides and forces)."""
    return "".join(COUPLER.format(kind=kind, what=what, unit=unit, position=position, force=force)
                   for kind, what, unit, position, force in (("Rotational", "angle", "rad", "phi", "tau"),
                                                            ("Translational", "slide", "m", "s", "f")))


def _plant_text(desc: ModelDescription, package: str) -> tuple[str, list[Signal], dict]:
    """Plant.mo's text, its signals and their connector tree (:func:`_connector_tree`)."""
    p = _Plant(desc)
    g = np.asarray(desc.gravity, float)
    gn = float(np.linalg.norm(g))
    roots = sorted({ident(s.split(".")[0]) for s in _signal_roots(desc)})
    p.taken.update(roots + ["world"])
    p.param_name = {c: ident(c) + "_start" for c in desc.independent_coordinates}
    p.taken.update(p.param_name.values())
    p.decls.append(Declaration(WORLD, "world", {"n": vec(g / gn if gn else (0.0, -1.0, 0.0)), "g": num(gn),
                                                "animateWorld": "false", "animateGravity": "false"},
                               "gravity of the description", "inner "))
    p.bodies()
    p.joints()
    p.constraints(package)
    p.couplers(package)
    p.forces(package)
    sigs = signals(desc, p)
    params = [f"  parameter Modelica.Units.SI.{'Angle' if desc.coordinate(c).kind == ROTATION else 'Position'} "
              f"{name} = {num(p.values[c])} \"initial value of coordinate '{c}' (the assembled neutral pose)\";"
              for c, name in p.param_name.items()]
    tree = _connector_tree(sigs)
    connectors = [f"  {package}.Interfaces.{n[:1].upper()}{n[1:]}Signals {n} \"{n} signals (FMU names)\";"
                  for n in tree]
    equations = list(p.equations)
    equations += [f"{ident_path(s.path)} = {s.expression};" for s in sigs if s.causality == "output"]
    body = "\n".join(params + connectors + [d.text() for d in p.decls])
    eqs = "\n".join([f"  connect({a}, {b});" for a, b in p.connects] + [f"  {e}" for e in equations])
    text = (f"within {package};\nmodel Plant \"{desc.name} ({desc.side}): MSL MultiBody plant exported by armrobot\"\n"
            f"{body}\nequation\n{eqs}\n  annotation(Documentation(info=\"<html><p>Generated from the armrobot model "
            f"description '{desc.name}' ({desc.side} side); do not edit by hand, re-export instead.</p></html>\"));\n"
            "end Plant;\n")
    return text, sigs, tree


def ident_path(path: str) -> str:
    """A dotted signal path as a Modelica component reference."""
    return ".".join(ident(p) for p in path.split("."))


def _motor_coordinates(desc: ModelDescription) -> set[str]:
    """Coordinates driven by a robot motor (exported as robot.motorN)."""
    return {a.coordinate for a in desc.actuators if motor_name(desc, a.name)}


def _signal_coordinates(desc: ModelDescription) -> list[Coordinate]:
    """Coordinates with phi / w signals: a coupled model's arm coordinates; without robot motors, all."""
    motors = _motor_coordinates(desc)
    return [c for c in desc.coordinates if not motors or c.name.startswith("arm.")]


def _signal_roots(desc: ModelDescription) -> set[str]:
    """Top-level connector names the signals take (reserved before the components are named)."""
    names = {actuator_name(desc, a.name) for a in desc.actuators} | {c.name for c in _signal_coordinates(desc)}
    names |= {c.name for c in desc.constraints if c.type == "weld"} | ({"robot"} if _motor_coordinates(desc) else set())
    return {n.split(".")[0] for n in names}


def _examples(desc: ModelDescription, package: str, sigs: list[Signal]) -> str:
    inputs = [s for s in sigs if s.causality == "input"]
    decls = "\n".join(f"    {CONSTANT} {ident(s.path)}(k={num(0.1 if s.path.startswith('robot.') else 0.0)}) "
                      f"\"constant {s.path}\";" for s in inputs)
    connects = "\n".join(f"    connect({ident(s.path)}.y, plant.{ident_path(s.path)});" for s in inputs)
    return (f"within {package};\npackage Examples \"Examples of the plant\"\n"
            "  model ConstantTorque \"The plant from its neutral pose under constant motor torques (0.1 N.m)\"\n"
            "    extends Modelica.Icons.Example;\n"
            f"    {package}.Plant plant \"the plant\";\n{decls}\n  equation\n{connects}\n"
            "    annotation(experiment(StartTime=0, StopTime=1, Interval=0.001, Tolerance=1e-08));\n"
            "  end ConstantTorque;\nend Examples;\n")


def package_files(desc: ModelDescription, package: str) -> dict[str, str]:
    """The package's files (relative path -> text) for `desc` under the name `package`."""
    if ident(package) != package:
        raise ExportError(f"package name {package!r} is not a Modelica identifier (letters, digits, _)")
    plant, sigs, tree = _plant_text(desc, package)
    files = {
        "package.mo": (f"package {package} \"{desc.name} ({desc.side}) as a Modelica MultiBody model (armrobot export)\"\n"
                       "  annotation(uses(Modelica(version=\"4.0.0\")), Documentation(info=\"<html><p>Exported by "
                       "armrobot from its model description. Plant: the multibody plant with the signal names of "
                       "armrobot's FMU; Examples.ConstantTorque: a run.</p></html>\"));\n"
                       f"end {package};\n"),
        "package.order": "Interfaces\nComponents\nPlant\nExamples\n",
        "Interfaces.mo": _interfaces(package, tree),
        "Components.mo": COMPONENTS.format(package=package, couplers=_couplers_text()),
        "Plant.mo": plant,
        "Examples.mo": _examples(desc, package, sigs),
    }
    return files


def export_modelica(desc: ModelDescription, out: str | Path, force: bool = False) -> list[Path]:
    """Write `desc` as a Modelica package into folder `out` (its name is the package's name);
    a non-empty folder is kept unless `force`."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputExistsError(f"{out}: is a file, not a folder")
    files = package_files(desc, out.resolve().name)
    if out.exists() and any(out.iterdir()) and not force:
        raise OutputExistsError(f"{out}: exists and is not empty; use --force to overwrite")
    make_folder(out)  # a file in the way or no permission: one line naming the folder
    with written_together():  # the package's files replace an earlier export's together or not at all
        for name, text in files.items():
            write_file(out / name, lambda temporary, text=text: temporary.write_text(text), force=True)
    return [out / name for name in files]
