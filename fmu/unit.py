"""The plant as a co-simulation unit, independent of the FMI version.

Interface (Modelica-style names ``<part>.<joint>.phi|w|tau``, SI units): inputs
``robot.motor1.tau``, ``robot.motor2.tau`` and, with an active arm,
``arm.elv_angle.tau``, ``arm.elbow_flexion.tau`` (N·m); outputs the motor angles and
speeds in Kinarm's convention, shoulder and elbow angles and speeds, the hand position,
and with an arm the arm's coordinates ``arm.<coordinate>.phi|w`` and the weld's force and
moment on the hand (ground frame). Where they overlap, the outputs are exactly the
in-process controller variables of :func:`armrobot.plant.control.variables`.
Inputs are held constant over a communication step (zero-order hold); the plant
integrates the step with internal steps of at most ``solver.step_size``.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from armrobot.errors import ArmrobotError
from armrobot.models import from_dict, library
from armrobot.models.arms.anthropometry import Subject
from armrobot.models.forces import JointFriction
# imported here, not lazily: another FMU's runtime may shadow the package later in the process
from armrobot.plant import channels
from armrobot.plant.control import loads_from_outputs, variables
from armrobot.plant.reduced import NotReducible, ReducedEquations
from armrobot.plant.reduced_plant import ReducedPlant, ReducedStepper
from armrobot.plant.replay import initial_state
from armrobot.plant.stepping import SteppingPlant, equal_steps
from armrobot.plant.system import Plant, shown_in

BUILD_FILE, DESCRIPTION_FILE = "armrobot_build.json", "armrobot_description.json"
REDUCED_FILE = "armrobot_reduced.json"  # the reduced equations checked at build time (plant: reduced)
SIDES = ("right", "left")
HAND_OUTPUTS = {"robot.hand.x": "HandX", "robot.hand.y": "HandY"}  # FMU output -> description output (unprefixed)
WRENCH_OUTPUTS = tuple(f"interaction.{kind}.{a}" for kind in ("force", "torque") for a in "xyz")


class UnitError(ArmrobotError):
    """A co-simulation call that cannot be honoured; the FMU returns an error status."""


@dataclass(frozen=True)
class Variable:
    """One interface variable."""

    name: str
    causality: str         # input, output, parameter
    unit: str = ""
    start: float | str | bool | None = None
    kind: str = "real"     # real, string, boolean
    description: str = ""
    low: float | None = None
    high: float | None = None
    tunable: bool = False  # a parameter that may change between steps


def interface(build: dict) -> list[Variable]:
    """The variables of a unit built with `build` (see :func:`armrobot.fmu.builder.build_fmu`)."""
    arm = build["arm"] != "none"
    out = [Variable("robot.motor1.tau", "input", "N.m", 0.0, description="motor 1 torque (Kinarm's convention)"),
           Variable("robot.motor2.tau", "input", "N.m", 0.0, description="motor 2 torque (Kinarm's convention)")]
    if build["arm"] == "active":
        out += [Variable(f"arm.{c}.tau", "input", "N.m", 0.0, description=f"arm torque on {c}")
                for c in ARM_ACTUATED]
    for m in ("motor1", "motor2"):
        out += [Variable(f"robot.{m}.phi", "output", "rad", description=f"{m} angle (Kinarm L{m[-1]}Ang)"),
                Variable(f"robot.{m}.w", "output", "rad/s", description=f"{m} speed")]
    for j in ("shoulder", "elbow"):
        out += [Variable(f"robot.{j}.phi", "output", "rad", description=f"robot {j} angle"),
                Variable(f"robot.{j}.w", "output", "rad/s", description=f"robot {j} speed")]
    out += [Variable("robot.hand.x", "output", "m", description="hand rest, Kinarm x (subject's right)"),
            Variable("robot.hand.y", "output", "m", description="hand rest, Kinarm y (forward)")]
    if arm:
        for c in ARM_COORDINATES:
            out += [Variable(f"arm.{c}.phi", "output", "rad", description=f"arm coordinate {c}"),
                    Variable(f"arm.{c}.w", "output", "rad/s", description=f"arm coordinate {c}, rate")]
        out += [Variable(f"interaction.force.{a}", "output", "N", description="weld force on the hand, ground")
                for a in "xyz"]
        out += [Variable(f"interaction.torque.{a}", "output", "N.m", description="weld moment on the hand, ground")
                for a in "xyz"]
    out += [
        Variable("side", "parameter", start=build["side"], kind="string", description="right or left"),
        Variable("robot.shoulder.phi_start", "parameter", "rad", 0.0, description="initial shoulder angle",
                 low=-1.0, high=2.5),
        Variable("robot.elbow.phi_start", "parameter", "rad", math.pi / 2, description="initial elbow angle",
                 low=0.0, high=2.7),
        Variable("robot.shoulder.w_start", "parameter", "rad/s", 0.0, low=-20.0, high=20.0,
                 description="initial shoulder speed (the assembly makes every rate consistent with it)"),
        Variable("robot.elbow.w_start", "parameter", "rad/s", 0.0, low=-20.0, high=20.0,
                 description="initial elbow speed (the assembly makes every rate consistent with it)"),
        Variable("robot.friction.enabled", "parameter", start=False, kind="boolean", description="joint friction on"),
        Variable("robot.motor1.friction.viscous", "parameter", "N.m.s/rad", 0.03, low=0.0, high=10.0, tunable=True,
                 description="motor1 viscous friction (with robot.friction.enabled)"),
        Variable("robot.motor1.friction.coulomb", "parameter", "N.m", 0.06, low=0.0, high=10.0, tunable=True,
                 description="motor1 Coulomb friction (with robot.friction.enabled)"),
        Variable("robot.motor2.friction.viscous", "parameter", "N.m.s/rad", 0.02, low=0.0, high=10.0, tunable=True,
                 description="motor2 viscous friction (with robot.friction.enabled)"),
        Variable("robot.motor2.friction.coulomb", "parameter", "N.m", 0.045, low=0.0, high=10.0, tunable=True,
                 description="motor2 Coulomb friction (with robot.friction.enabled)"),
        Variable("solver.step_size", "parameter", "s", 1e-3, description="largest internal step", low=1e-6, high=0.1),
        Variable("solver.assembly_tolerance", "parameter", "m", 1e-10, low=1e-14, high=1e-3,
                 description="largest loop-constraint residual accepted when assembling the initial pose"),
    ]
    if arm:
        subject = built_subject(build)
        out += [Variable("arm.subject.height", "parameter", "m", subject.height, low=1.0, high=2.5,
                         description="subject's stature; the arm's segments are scaled from it"),
                Variable("arm.subject.mass", "parameter", "kg", subject.mass, low=20.0, high=250.0,
                         description="subject's body mass; the arm's segment masses are scaled from it")]
    return out


def description_digest(text: str) -> str:
    """The build file's ``description_sha256`` of the embedded description's text: recorded by the
    builder, which validated it, and compared at start, where an unchanged copy skips the schema check."""
    return hashlib.sha256(text.encode()).hexdigest()


def built_subject(build: dict) -> Subject:
    """The subject the FMU's arm was built for: sex, stature (m), mass (kg), measured lengths (m)."""
    given = build.get("subject") or {}
    default = Subject()
    return Subject(sex=given.get("sex") or default.sex, height=float(given.get("height") or default.height),
                   mass=float(given.get("mass") or default.mass),
                   lengths=tuple(sorted((given.get("measured") or {}).items())))


def value_references(build: dict) -> dict[int, Variable]:
    """Value reference -> variable, equal in FMI 2.0 and 3.0 (where 0 is ``time``)."""
    return {k + 1: v for k, v in enumerate(interface(build))}


ARM_COORDINATES = ("elv_angle", "shoulder_elv", "shoulder_rot", "elbow_flexion", "pro_sup", "deviation", "flexion")
ARM_ACTUATED = ("elv_angle", "elbow_flexion")  # the arm's actuators, named after their coordinates
WELD = "interaction"  # the weld whose wrench the interaction outputs are


def find_weld(desc):
    """`desc`'s weld :data:`WELD` between the hand and the robot (a LoopConstraint), or None."""
    return next((c for c in desc.constraints if c.name == WELD and c.type == "weld"), None)


def check_runnable(plant: Plant, arm: str) -> None:
    """Raise ArmrobotError naming what the unit's interface needs and `plant`'s description lacks
    (its outputs: motor angles L1Ang / L2Ang, which initialisation starts from, robot shoulder and
    elbow angles, hand position; the motors' channels; with an arm its coordinates and the weld),
    read at the default pose without assembling it: what initialisation would refuse in the
    importer, said when the FMU is built. `arm`: none, passive or active."""
    desc = plant.description
    variables(plant, plant.default_coordinates(), np.zeros(plant.n))
    pre = channels.robot_prefix(desc)
    for output in HAND_OUTPUTS.values():
        desc.output(pre + output)
    inputs = ["robot.motor1.tau", "robot.motor2.tau"] + [f"arm.{c}.tau" for c in ARM_ACTUATED if arm == "active"]
    loads_from_outputs(plant, dict.fromkeys(inputs, 0.0))
    if arm == "none":
        return
    missing = [f"arm.{c}" for c in ARM_COORDINATES if f"arm.{c}" not in plant.index]
    if missing:
        raise ArmrobotError(f"model {desc.name!r}: no arm coordinate(s) {', '.join(missing)}")
    if find_weld(desc) is None:
        raise ArmrobotError(f"model {desc.name!r}: no weld {WELD!r} between the hand and the robot")


MAX_INTERNAL_STEPS = 1_000_000  # internal steps one doStep may take (1000 s at the default 1 ms): more is refused


def reduced_start(stepper: ReducedStepper, angles: dict[str, float], rates: dict[str, float]):
    """The reduced state (θ1, θ2, θ1', θ2') of the start angles and rates (rad, rad/s; Kinarm's
    L1Ang and L2Ang) through the exact map, refused (ArmrobotError) where it puts a coordinate
    out of its range: the C unit's start, operation for operation."""
    desc = stepper.description
    pre = channels.robot_prefix(desc)
    values = channels.coordinates_from_angles(desc, {pre + k: v for k, v in angles.items()})
    speeds = channels.coordinate_rates(desc, {pre + k: v for k, v in rates.items()})
    names = stepper.reduced.equations.coordinates
    x = tuple(float(values[c]) for c in names) + tuple(float(speeds[c]) for c in names)
    for i, low, high, c0, s1, s2 in stepper.range_checks:
        q = c0 + s1 * x[0] + s2 * x[1]
        if not low <= q <= high:
            c = stepper.plant.coordinates[i]
            scale, unit = shown_in(c)
            raise ArmrobotError(f"{desc.label}: the start angles put coordinate {c.name!r} at {q * scale:.4g}{unit}, "
                                f"outside its range [{c.range[0] * scale:.4g}, {c.range[1] * scale:.4g}]")
    return x


def as_built(build: dict, side: str, height: float | None = None, mass: float | None = None) -> bool:
    """Whether `side` and, with an arm, the subject's stature `height` (m) and mass `mass` (kg)
    are those the FMU was built for (its embedded description holds)."""
    if side != build["side"]:
        return False
    if build["arm"] == "none":
        return True
    subject = built_subject(build)
    return height == subject.height and mass == subject.mass


def description_for(build: dict, embedded: dict, side: str, height: float | None = None, mass: float | None = None,
                    checked: bool = False):
    """The description of an FMU built with `build` (its embedded description `embedded`, whose
    schema check `checked` says is done) for `side` and, with an arm, a subject of stature
    `height` (m) and mass `mass` (kg), without friction; refused (UnitError) for a description
    file's FMU at another side or subject."""
    if as_built(build, side, height, mass):
        return from_dict(embedded, "embedded description", schema=not checked)
    if build["robot"] not in library.ROBOTS:
        raise UnitError(f"initialisation: this FMU was built from the description file {build['robot']!r}; its side "
                        "and subject are fixed (build another FMU for another side or subject)")
    if build["arm"] == "none":
        return library.model(build["robot"], side, build["parameters"])
    # the built subject's sex and measured lengths, at the new stature and mass
    subject = replace(built_subject(build), height=float(height), mass=float(mass))
    low, high = build.get("subject_heights") or (-math.inf, math.inf)
    if not low <= subject.height <= high:
        raise UnitError(f"initialisation: arm.subject.height = {subject.height!r} m is outside [{low:.4g}, "
                        f"{high:.4g}] m, the statures {build['robot']} can be fitted to")
    return library.coupled(build["robot"], side, build["parameters"], subject, build["arm"] == "passive",
                           fit=build["fit_to_subject"])


def motor_friction(desc, motor: str, viscous: float, coulomb: float) -> JointFriction:
    """The joint friction `robot.friction.enabled` adds on `motor`'s coordinate (N·m·s/rad, N·m)."""
    pre = "robot." if any(a.name.startswith("robot.") for a in desc.actuators) else ""
    return JointFriction(f"{pre}{motor}_friction", desc.actuator(pre + motor).coordinate, viscous, coulomb)


class PlantUnit:
    """State, initialisation and stepping of the plant behind an FMU instance."""

    def __init__(self, resources: str | Path):
        resources = Path(resources)
        self.build = json.loads((resources / BUILD_FILE).read_text())
        text = (resources / DESCRIPTION_FILE).read_text()
        self._description = json.loads(text)
        # unchanged since the build validated it (its hash recorded then): no schema check at start
        self._description_checked = description_digest(text) == self.build.get("description_sha256")
        reduced = resources / REDUCED_FILE
        self._reduced_equations = json.loads(reduced.read_text()) if self.build.get("plant") == "reduced" else None
        self.references = value_references(self.build)  # value reference -> variable (the slave's too)
        self.variables = {v.name: v for v in self.references.values()}
        self.value_reference = {v.name: vr for vr, v in self.references.items()}
        self.inputs = [n for n, v in self.variables.items() if v.causality == "input"]
        self.reset()

    # -- values --------------------------------------------------------------
    def reset(self) -> None:
        """Back to the state after instantiation."""
        self.values = {n: v.start for n, v in self.variables.items()}
        self.values.update({n: 0.0 for n, v in self.variables.items() if v.causality == "output"})
        self.plant = None
        self._built_for = None  # the structural parameters of the plant (see _structure)
        self.started = False  # out of Initialization Mode
        self.dirty = False    # a parameter changed since the plant was built
        self.time = 0.0
        self.q = self.v = None
        self.applied_inputs: dict[str, float] = {}  # the inputs held over the last step (by name)
        self._hand_due = self._wrench_due = False  # outputs computed when read (get), see _update_outputs

    def set(self, name: str, value) -> None:
        """Set an input or, before initialisation, a parameter; bad values raise UnitError."""
        var = self.variables.get(name)
        if var is None or var.causality == "output":
            raise UnitError(f"{name!r} is not an input or parameter of this FMU")
        if var.causality == "parameter" and self.started and not var.tunable:
            raise UnitError(f"parameter {name!r} is fixed after initialisation")
        if var.kind == "real":
            value = float(value)
            if not math.isfinite(value):
                raise UnitError(f"{name} = {value!r} is not a finite number")
            if var.low is not None and not var.low <= value <= var.high:
                raise UnitError(f"parameter {name} = {value!r} is outside [{var.low:g}, {var.high:g}] {var.unit}")
        if name == "side" and value not in SIDES:
            raise UnitError(f"parameter side = {value!r}: expected 'right' or 'left'")
        self.values[name] = value
        self.dirty = self.dirty or var.causality == "parameter"

    def get(self, name: str):
        """The current value of any variable."""
        if self._hand_due and name.startswith("robot.hand.") and self.plant is not None:
            self._hand()
        if self._wrench_due and name.startswith("interaction.") and self.plant is not None:
            self._interaction()
        return self.values[name]

    # -- initialisation ---------------------------------------------------------
    def description(self):
        """The model description for the current parameters (the embedded one when they are the defaults)."""
        b, v = self.build, self.values
        subject = (v["arm.subject.height"], v["arm.subject.mass"]) if b["arm"] != "none" else (None, None)
        desc = description_for(b, self._description, v["side"], *subject, checked=self._description_checked)
        desc = replace(desc, assembly_tolerance=float(v["solver.assembly_tolerance"]))
        if v["robot.friction.enabled"]:
            desc = replace(desc, frictions=desc.frictions + tuple(
                motor_friction(desc, m, float(v[f"robot.{m}.friction.viscous"]), float(v[f"robot.{m}.friction.coulomb"]))
                for m in ("motor1", "motor2")))
        return desc

    def _as_built(self) -> bool:
        """Whether side and subject are those the FMU was built for (its embedded description holds)."""
        b, v = self.build, self.values
        subject = (v["arm.subject.height"], v["arm.subject.mass"]) if b["arm"] != "none" else (None, None)
        return as_built(b, v["side"], *subject)

    def _structure(self) -> tuple:
        """The values of the parameters the plant is built for (all but the tunable ones)."""
        return tuple(self.values[n] for n, v in self.variables.items() if v.causality == "parameter" and not v.tunable)

    def start(self) -> None:
        """Leave Initialization Mode: build the plant unless it is current, then fix the parameters."""
        if self.plant is None or self.dirty:
            self.initialize()
        self.started = True

    def release(self) -> None:
        """Free the Exudyn system (terminate); the last values stay readable."""
        self._complete_outputs()
        self.plant, self.fast, self.started = None, None, False

    def _build_plant(self) -> None:
        """The plant of the current parameters and what steps it: the exact reduced plant (RK4) when
        the FMU was built with it, else the stepping plant (one persistent solver)."""
        self.plant, self.dirty = Plant(self.description()), False
        self._built_for = self._structure()
        step = float(self.values["solver.step_size"])
        if self.build.get("plant") == "reduced":
            self.fast = ReducedStepper(self._reduced_plant(), step)
        else:
            self.fast = SteppingPlant(self.plant, step)

    def _reduced_plant(self) -> ReducedPlant:
        """The reduced plant of the current description: the equations checked at build time when
        the description is the embedded one (friction is not fitted: it may differ), else derived and
        checked again for the new side or subject."""
        try:
            if self._as_built():
                return ReducedPlant(ReducedEquations.from_dict(self._reduced_equations), self.plant)
            return ReducedPlant.of(self.plant)
        except NotReducible as err:
            self.plant = None
            raise UnitError(f"initialisation: {err}; this FMU holds the reduced plant: build it with --plant full "
                            "for these parameters") from None

    def retune(self) -> None:
        """Friction coefficients from the tunable parameters, in place (no rebuild)."""
        for m in ("motor1", "motor2") if self.values["robot.friction.enabled"] else ():
            name = next(f for f in self.fast.frictions if f.endswith(f"{m}_friction"))
            self.fast.set_friction(name, self.values[f"robot.{m}.friction.viscous"],
                                   self.values[f"robot.{m}.friction.coulomb"])
        self.dirty = False

    def _restart(self, a: np.ndarray | None = None) -> None:
        """Start the stepping plant at the unit's state: consistent accelerations under the
        held loads, unless `a` brings those of a state the plant reached itself."""
        self.fast.set_loads(self._loads)
        self.fast.set_state(self.q, self.v, self.time, a)

    def initialize(self) -> None:
        """Build the plant and assemble it at the initial angles and speeds (outputs then valid)."""
        self._build_plant()
        s, e = float(self.values["robot.shoulder.phi_start"]), float(self.values["robot.elbow.phi_start"])
        ws, we = float(self.values["robot.shoulder.w_start"]), float(self.values["robot.elbow.w_start"])
        sign, offset = (1.0, 0.0) if self.values["side"] == "right" else (-1.0, math.pi)
        angles = {"L1Ang": offset + sign * s, "L2Ang": offset + sign * (s + e)}
        rates = {"L1Ang": sign * ws, "L2Ang": sign * (ws + we)}
        self._loads, self.applied_inputs = {}, {}
        try:
            if isinstance(self.fast, ReducedStepper):  # the exact map of the start angles, as the C unit's
                self.fast.set_reduced_state(reduced_start(self.fast, angles, rates), self.time)
            else:
                self.q, self.v = initial_state(self.plant, angles, rates)
                self._restart()
        except ArmrobotError as err:
            self.plant = None
            raise UnitError(f"initialisation: {err}") from None
        # the state as the stepper holds it: the reduced plant's is the exact map of the motor
        # angles, not the assembly's Newton result (equal within its tolerance), as later steps
        self.q, self.v = self.fast.state()
        self._update_outputs()

    # -- stepping ---------------------------------------------------------------
    def do_step(self, current_time: float, step_size: float) -> None:
        """Integrate over [current_time, current_time + step_size] with the inputs held: one
        call of the persistent solver; consistent start accelerations are recomputed only when
        the inputs changed (zero-order hold: the accelerations jump with them)."""
        if not self.started or self.plant is None:
            raise UnitError("doStep refused: the FMU is not initialised")
        if self.dirty:  # a tunable parameter changed: retuned in place, the motion goes on
            self.retune()
        if not (math.isfinite(step_size) and step_size > 0):
            raise UnitError(f"communication step size {step_size!r} must be positive")
        internal = equal_steps(step_size, float(self.values["solver.step_size"]))
        if internal > MAX_INTERNAL_STEPS:
            raise UnitError(f"doStep over {step_size!r} s needs {internal:g} internal steps of at most solver.step_size "
                            f"= {self.values['solver.step_size']!r} s, more than this FMU takes in one step "
                            f"({MAX_INTERNAL_STEPS:g}): take shorter communication steps")
        inputs = {n: self.values[n] for n in self.inputs}
        bad = [n for n, x in inputs.items() if not math.isfinite(x)]
        if bad:
            raise UnitError(f"input {bad[0]} = {inputs[bad[0]]!r} is not finite")
        loads = loads_from_outputs(self.plant, inputs)
        before, held = self._loads, self.applied_inputs
        self._loads, self.applied_inputs = loads, inputs
        self.fast.set_loads(loads)
        try:
            if loads != before:  # held inputs changed: the start accelerations jump with them
                self.fast.restart(before)
            self.fast.advance(step_size)
        except ArmrobotError as err:
            # the solver's state is undefined after a failed step: back to the last good one, with its
            # inputs, so that outputs read now (the weld wrench too) are those before the refused step
            self._loads, self.applied_inputs = before, held
            self.values.update({n: held.get(n, 0.0) for n in self.inputs})
            self._restart()
            given = ", ".join(f"{n} = {x!r}" for n, x in inputs.items()) + f" {self.variables[self.inputs[-1]].unit}"
            raise UnitError(f"{err}; the step from t = {current_time!r} s with {given} is refused, the state and "
                            f"inputs stay those at t = {current_time!r} s") from None
        self.q, self.v = self.fast.state()
        self.time = current_time + step_size
        self._update_outputs()

    def _update_outputs(self) -> None:
        self.values.update(variables(self.plant, self.q, self.v))  # motors, robot joints, arm coordinates
        # the outputs that need the full model: computed when read (get), or before a state is taken
        self._hand_due, self._wrench_due = True, self.build["arm"] != "none"

    def _hand(self) -> None:
        """The hand position outputs, computed when first read after a step (on the full model)."""
        pre = channels.robot_prefix(self.plant.description)
        hand = self.fast.output_positions()
        for name, output in HAND_OUTPUTS.items():
            self.values[name] = hand[pre + output]
        self._hand_due = False

    def _complete_outputs(self) -> None:
        """Every output computed (before the plant goes or a state is taken)."""
        if self.plant is not None:
            if self._hand_due:
                self._hand()
            if self._wrench_due:
                self._interaction()

    def _interaction(self) -> None:
        """The weld wrench outputs, computed when first read after a step, from the exact
        multipliers of the DAE at the state (the integrator's own index-3 multipliers are off by
        up to percents, more at smaller steps), on the stepping plant's system (the reduced plant
        keeps one for it)."""
        force, torque = self.fast.weld_wrench(WELD)
        for k, a in enumerate("xyz"):
            self.values[f"interaction.force.{a}"] = float(force[k])
            self.values[f"interaction.torque.{a}"] = float(torque[k])
        self._wrench_due = False

    # -- state ------------------------------------------------------------------
    def get_state(self) -> dict:
        """Everything needed to resume exactly: time, the plant's coordinates, rates and accelerations,
        all values, and the stepping plant's memory (its acceleration map, :meth:`SteppingPlant.memory`)."""
        self._complete_outputs()
        a = None if self.q is None or self.plant is None else self.fast.state(accelerations=True)[2]
        as_list = lambda x: None if x is None else list(map(float, x))  # noqa: E731
        memory = self.fast.memory() if self.plant is not None else None
        return {"time": self.time, "q": as_list(self.q), "v": as_list(self.v), "a": as_list(a),
                "values": dict(self.values), "loads": dict(getattr(self, "_loads", {})),
                "applied_inputs": dict(self.applied_inputs), "initialized": self.started, "memory": memory}

    def set_state(self, state: dict) -> None:
        """Resume from :meth:`get_state`'s result exactly (the plant is rebuilt if needed)."""
        self.values = dict(state["values"])
        self.time = float(state["time"])
        self._loads = dict(state.get("loads", {}))
        self.applied_inputs = dict(state.get("applied_inputs", {}))
        self.started = bool(state["initialized"])
        if self.started:
            if self.plant is None or self._structure() != self._built_for:  # another side, subject, solver
                self._build_plant()
            self.retune()
            self.q, self.v = np.array(state["q"]), np.array(state["v"])
            self._restart(None if state.get("a") is None else np.array(state["a"]))
            self.fast.set_memory(state.get("memory"))  # what its next steps depend on besides the state
        else:
            self.plant, self.q, self.v = None, None, None
