"""The reduced plant as data for the FMU binary's native kernel (``fmu/native/kernel.c``).

A plant FMU built with the reduced plant steps in C: the binary integrates the reduced
equations with the same RK4 as :class:`~armrobot.plant.reduced_plant.ReducedStepper`
(operation for operation, so the motion is the same to the last bit) and answers the real
inputs and outputs itself, with no call into Python per step. Python stays the reference
and owns everything else (parameters, initialisation, FMU states, error messages): before
any other call the binary hands its state back (:func:`apply_sync`) and after it reloads
the kernel (:func:`pack`).

The kernel is a flat float64 array (integers as doubles), in sections: the reduced
equations, the coordinates as affine maps of θ, the force elements, the inputs, the range
checks, the affine outputs, the kinematic tree of the bodies the position outputs and the
weld's arm side need (for forward kinematics and inverse dynamics), the position outputs
and the weld wrench. The weld wrench is computed in C from the arm side's inverse dynamics
when that side is a tree hanging from ground that only the weld closes, with exactly six
free coordinates on the path to the welded body: then its six joint equations fix the six
wrench components. Otherwise the wrench stays a Python output (read through the slave).

Set ``ARMROBOT_FMU_KERNEL=0`` (or false, no, off, in any case) in the importer's environment
to run every call in Python; 1, true, yes, on or no variable: the kernel runs; any other value
leaves it on, and each instance logs a warning naming it (:func:`setting`). The binary asks
once per instance: an instance without a kernel (disabled, or the full plant) answers
:data:`NEVER` and is not asked again.
"""

from __future__ import annotations

import os
import struct
import weakref
from dataclasses import dataclass

import numpy as np

from armrobot.models.forces import JointFriction
from armrobot.models.interfaces import GROUND
from armrobot.models.joints import ROTATION
from armrobot.plant import channels
from armrobot.plant.control import affine_variables, loads_from_outputs
from armrobot.plant.reduced_plant import ReducedStepper
from armrobot.plant.system import joint_order

from .unit import HAND_OUTPUTS, WRENCH_OUTPUTS, find_weld

VERSION = 1
ENVIRONMENT = "ARMROBOT_FMU_KERNEL"
NEVER = b"\0"  # pack's answer for an instance that can have no kernel (full plant, disabled): the binary stops asking
# record codes, as fmu/native/kernel.c's FORCE_* and MOTION_* (the blob carries them as doubles)
FRICTION, PASSIVE = 0, 1
FIXED, TURN, SLIDE = 0, 1, 2
OFF, ON = ("0", "false", "no", "off"), ("1", "true", "yes", "on")  # ENVIRONMENT's values, any case


def setting() -> tuple[bool, str]:
    """Whether the native kernel may run, from the environment variable ARMROBOT_FMU_KERNEL (unset
    or empty, as a shell's `VAR=` leaves it: on), and a warning for a value that is neither
    :data:`ON` nor :data:`OFF` (then on), else ''."""
    raw = os.environ.get(ENVIRONMENT)
    if raw is None or not raw.strip() or raw.strip().lower() in ON:
        return True, ""
    if raw.strip().lower() in OFF:
        return False, ""
    return True, (f"{ENVIRONMENT}={raw!r} is neither on ({', '.join(ON)}) nor off ({', '.join(OFF)}, any case): "
                  "the native kernel stays on")


def enabled() -> bool:
    """Whether the native kernel may run (:func:`setting`)."""
    return setting()[0]


@dataclass
class _Element:
    """One elementary frame of the flattened tree: a fixed transform then one motion (or none)."""

    parent: int
    R: np.ndarray
    p: np.ndarray
    motion: int = FIXED
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    row: int = -1
    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, ...] = (0.0,) * 6

    def values(self) -> list[float]:
        """The element's TREE record (see fmu/native/kernel.c)."""
        return [self.parent, *self.R.reshape(9), *self.p, self.motion, *self.axis, self.row, self.mass, *self.com,
                *self.inertia]


class Tree:
    """The bodies some outputs need, flattened into elementary frames (parents first).

    Each tree joint becomes its parent frame (fixed), one element per coordinate (a rotation
    about, or a translation along, its axis in the frame moved so far) and the child frame's
    inverse (fixed), whose frame is the child body's; as
    :func:`armrobot.models.kinematics.body_poses` composes them.
    """

    def __init__(self, plant, bodies: set[str], massive: set[str]):
        desc = plant.description
        self.elements: list[_Element] = []
        self.body: dict[str, int] = {}  # body name -> the element that is its frame
        needed = _with_ancestors(desc, bodies)
        by_name = {b.name: b for b in desc.bodies}
        for joint in joint_order(desc):
            if joint.child not in needed:
                continue
            parent = -1 if joint.parent == GROUND else self.body[joint.parent]
            parent = self._add(_Element(parent, joint.parent_frame.R, joint.parent_frame.p))
            for c in joint.coordinates:
                motion = TURN if c.kind == ROTATION else SLIDE
                axis = np.asarray(c.axis, dtype=float)
                axis = tuple(map(float, axis / np.linalg.norm(axis)))
                parent = self._add(_Element(parent, np.eye(3), np.zeros(3), motion, axis, plant.index[c.name]))
            Rc, pc = joint.child_frame.R, joint.child_frame.p
            body = by_name[joint.child]
            element = _Element(parent, Rc.T, -Rc.T @ pc)
            if joint.child in massive:
                I = body.I
                element.mass, element.com = float(body.mass), tuple(map(float, body.com))
                element.inertia = (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])
            self.body[joint.child] = self._add(element)

    def _add(self, element: _Element) -> int:
        self.elements.append(element)
        return len(self.elements) - 1

    def path(self, body: str) -> list[int]:
        """The elements from ground to `body`'s frame."""
        out, k = [], self.body[body]
        while k >= 0:
            out.append(k)
            k = self.elements[k].parent
        return out[::-1]


def _with_ancestors(desc, bodies: set[str]) -> set[str]:
    """`bodies` and every body between them and ground."""
    parent = {j.child: j.parent for j in desc.joints}
    out = set()
    for b in bodies:
        while b != GROUND and b not in out:
            out.add(b)
            b = parent[b]
    return out


def _branch(desc, body: str) -> set[str]:
    """The bodies of the tree branch `body` hangs on: everything under ground's child on its path."""
    parent = {j.child: j.parent for j in desc.joints}
    root = body
    while parent[root] != GROUND:
        root = parent[root]
    children: dict[str, list[str]] = {}
    for j in desc.joints:
        children.setdefault(j.parent, []).append(j.child)
    out, todo = set(), [root]
    while todo:
        b = todo.pop()
        out.add(b)
        todo += children.get(b, [])
    return out


def _weld_side(plant) -> tuple[object, set[str]] | None:
    """The weld and the bodies of its body_a's branch, when the weld wrench follows from that
    branch's inverse dynamics alone (see the module docstring); else None."""
    desc = plant.description
    weld = find_weld(desc)
    if weld is None:
        return None
    side = _branch(desc, weld.body_a)
    if weld.body_b in side:
        return None
    if any(c is not weld and (c.body_a in side or c.body_b in side) for c in desc.constraints):
        return None
    coordinates = {c.name for j in desc.joints if j.child in side for c in j.coordinates}
    if any(k.dependent in coordinates or k.independent in coordinates for k in desc.couplers):
        return None
    return weld, side


class Kernel:
    """The static part of one unit's kernel (built once per plant and friction tuning)."""

    def __init__(self, unit):
        plant, fast, vrs = unit.plant, unit.fast, unit.value_reference
        eq = fast.reduced.equations
        # the stepper by a weak reference, not by id(): CPython gives a new object the address of
        # a freed one (a stepper released by terminate, then one of another side after reset)
        self.stepper = weakref.ref(fast)
        self.frictions = _frictions(unit)
        self.inputs = list(unit.inputs)
        offset = eq.offsets()
        independent = {plant.index[c]: k for k, c in enumerate(eq.coordinates)}
        head = [*eq.sigma, *(x for r in eq.mass for x in r), *(x for r in eq.gravity for x in r),
                *plant.description.gravity]
        coords = [len(eq.names)] + [x for i, r in enumerate(eq.S) for x in (offset[i], *r, independent.get(i, -1))]
        self.input_rows = []
        for name in self.inputs:
            (actuator, gain), = loads_from_outputs(plant, {name: 1.0}).items()
            row = plant.index[plant.description.actuator(actuator).coordinate]
            self.input_rows.append([vrs[name], gain, row, *fast.reduced.reduced_loads({actuator: 1.0})])
        ranges = [len(fast.range_checks)] + [x for _, low, high, c0, s1, s2 in fast.range_checks
                                              for x in (c0, s1, s2, low, high)]
        # packed once: the sections before the inputs and those after them (the inputs' values move)
        self.before_inputs = _doubles([*head, *coords, *_forces(fast)])
        self.after_inputs = _doubles([*ranges, *_affine(plant, vrs), *self._tree(unit)])

    def _tree(self, unit) -> list[float]:
        """TREE, POSITIONS and WRENCH sections."""
        plant, vrs = unit.plant, unit.value_reference
        desc = plant.description
        pre = channels.robot_prefix(desc)
        wanted = {name: desc.output(pre + out) for name, out in HAND_OUTPUTS.items() if name in vrs}
        bodies = {o.body for o in wanted.values()} | {o.relative_to for o in wanted.values() if o.relative_to}
        weld = _weld_side(plant) if any(n in vrs for n in WRENCH_OUTPUTS) else None
        side: set[str] = set()
        if weld is not None:
            side = weld[1]
            bodies |= side
        tree = Tree(plant, bodies, side)
        out = [len(tree.elements)] + [x for e in tree.elements for x in e.values()]
        out += [len(wanted)]
        for name, o in wanted.items():
            relative = -1 if o.relative_to is None else tree.body[o.relative_to]
            out += [vrs[name], tree.body[o.body], *o.point, *o.direction, relative]
        path = []
        if weld is not None:
            w = weld[0]
            path = [k for k in tree.path(w.body_a) if tree.elements[k].motion != FIXED
                    and not plant.coordinates[tree.elements[k].row].locked]
        if len(path) == 6:
            out += [1, tree.body[w.body_a], *w.frame_a.p, *(vrs.get(n, -1) for n in WRENCH_OUTPUTS), *path]
        else:
            out += [0]
        return out


def _forces(fast: ReducedStepper) -> list[float]:
    """FORCES section: per force element its code, coordinate row and map (c0, s1, s2), then six
    parameters (friction: viscous N·m·s/rad, Coulomb N·m, smoothing rad/s; passive moment: its
    k_low, k_high N·m, rate 1/rad, q_low, q_high rad, damping N·m·s/rad)."""
    out = [len(fast.reduced.forces.elements)]
    for element, i, c0, s1, s2 in fast.reduced.forces.records():
        if isinstance(element, JointFriction):
            out += [FRICTION, i, c0, s1, s2, element.viscous, element.coulomb, element.smoothing, 0.0, 0.0, 0.0]
        else:
            out += [PASSIVE, i, c0, s1, s2, element.k_low, element.k_high, element.rate, element.q_low,
                    element.q_high, element.damping]
    return out


def _affine(plant, vrs: dict[str, int]) -> list[float]:
    """AFFINE section: the FMU's variables among :func:`affine_variables` (by value reference
    `vrs`), each as value reference, 0 angle (rad) / 1 rate (rad/s), offset and its terms."""
    out = [0]
    for name, kind, off, terms in affine_variables(plant):
        if name in vrs:
            out[0] += 1
            out += [vrs[name], 0 if kind == "phi" else 1, off, len(terms), *(x for t in terms for x in t)]
    return out


def _frictions(unit) -> tuple:
    """The force elements' values, which the static part depends on besides the stepper (its plant)."""
    return tuple(unit.fast.reduced.forces.elements.values())


def pack(unit, cache: dict) -> bytes:
    """The kernel of `unit` at its current state; b'' when it has none now (not initialised, a
    parameter change pending), :data:`NEVER` when it can have none (the full plant, or the
    kernel disabled when the binary first asks); `cache` keeps the static part between calls."""
    if unit.build.get("plant") != "reduced" or not enabled():
        return NEVER
    # a tunable parameter changed: Python takes the next step (it retunes first); retuned here,
    # the outputs read before that step (the weld wrench) would already be the new friction's
    if not (unit.started and unit.plant is not None and isinstance(unit.fast, ReducedStepper)
            and unit.fast.x is not None) or unit.dirty:
        return b""
    kernel = cache.get("kernel")
    if kernel is None or kernel.stepper() is not unit.fast or kernel.frictions != _frictions(unit):
        kernel = cache["kernel"] = Kernel(unit)
    fast = unit.fast
    inputs = [len(kernel.inputs)]
    applied = unit.applied_inputs
    for name, (vr, gain, row, s1, s2) in zip(kernel.inputs, kernel.input_rows):
        inputs += [vr, float(unit.values[name]), float(applied.get(name, 0.0)), gain, row, s1, s2]
    return (_doubles([VERSION, unit.time, *fast.x, fast.max_step]) + kernel.before_inputs + _doubles(inputs)
            + kernel.after_inputs)


def _doubles(values: list[float]) -> bytes:
    """`values` as the blob's float64s."""
    return struct.pack(f"{len(values)}d", *values)


def apply_sync(unit, data: bytes) -> None:
    """Make `unit`'s state the binary's: time (s), θ, θ' and the inputs' current and applied values."""
    n = len(unit.inputs)
    values = struct.unpack(f"{len(data) // 8}d", data)
    if len(values) != 5 + 2 * n or len(data) % 8:
        raise ValueError(f"kernel sync: {len(data)} bytes, expected {8 * (5 + 2 * n)}")
    time, x = values[0], tuple(values[1:5])
    current = dict(zip(unit.inputs, values[5::2]))
    applied = dict(zip(unit.inputs, values[6::2]))
    unit.resume(time, x, current, applied)
