"""The reduced plant as data for its C implementation (``plant/native/reduced.c``).

The C plant integrates the reduced equations with the same RK4 as
:class:`~armrobot.plant.reduced_plant.ReducedStepper` (operation for operation, so the
motion is the same to the last bit) and answers inputs and outputs by numeric id: the
standalone plant FMU gives them its value references. :func:`pack` turns a stepper and
the channels its user wants into a REDUCED blob, a flat float64 array (integers as
doubles) in sections:

- head: version, time (s), θ1, θ2 (rad), θ1', θ2' (rad/s), max_step (s), σ (2), M̄'s
  coefficients (9), gravity coefficients (14), the gravity vector (3);
- COORDS: count, then per full coordinate c0, s1, s2 (q = c0 + s1 θ1 + s2 θ2) and which θ
  it is (0, 1; -1: neither);
- FORCES: count, then per friction or passive moment its code, coordinate row, map (c0,
  s1, s2) and six parameters (see :func:`_forces`);
- INPUTS: count, then per input id, value, applied value, load per unit (gain),
  coordinate row, s1, s2;
- RANGES: count, then per ranged moving coordinate c0, s1, s2, low, high (rad or m, the
  range widened by 1e-9 as the stepper checks it);
- AFFINE: count, then per angle/rate output id, 0 angle / 1 rate, offset, term count and
  (coordinate row, weight) per term;
- TREE: count, then per elementary frame of the bodies the positions and the weld need
  (parents first) its parent, fixed rotation (9) and offset (3), motion (0 fixed, 1 turn,
  2 slide), axis (3), coordinate row, mass, centre of mass (3), inertia (6);
- POSITIONS: count, then per position output id, element, point (3), direction (3),
  element it is relative to (-1: ground);
- WRENCH: 0, or 1 then the weld's element, its frame_a origin (3) and rotation (9, row-major),
  the six output ids (force x y z, torque x y z; -1 for one not wanted), the six free
  moving path elements, then the count and the elements of every moving element on the path
  (locked ones too: inverse dynamics gives what acts at each of their joints).

The weld wrench comes from the arm side's inverse dynamics when that side is a tree
hanging from ground that only the weld closes, with exactly six free coordinates on the
path to the welded body (:func:`wrench_in_c`): then its six joint equations fix the six
wrench components.
"""

from __future__ import annotations

import ctypes
import functools
import importlib.machinery
import struct
import warnings
import weakref
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from armrobot.errors import ArmrobotError
from armrobot.models.forces import JointFriction
from armrobot.models.interfaces import GROUND
from armrobot.models.joints import ROTATION

from .control import affine_variables
from .reduced_plant import ReducedStepper
from .system import joint_order

VERSION = 2
# record codes, as plant/native/reduced.c's FORCE_* and MOTION_* (the blob carries them as doubles)
FRICTION, PASSIVE = 0, 1
FIXED, TURN, SLIDE = 0, 1, 2
HEAD = 35  # doubles in the head section; time at [1], the state at [2:6], max_step at [6]
NONE = -1  # an id, row or element that is not there


@dataclass
class Channels:
    """What the user of a C plant reads and writes, by numeric id (an FMU's value references).

    `inputs`: per input its id, the actuator it drives and the load per unit of input
    (plant.control.loads_from_outputs' gain); `affine`: the variables of
    :func:`~armrobot.plant.control.affine_variables` wanted, by name; `positions`: the
    description's position outputs wanted, by id; `weld`: the weld whose wrench is wanted
    (None: none), `wrench` the ids of its force x, y, z and torque x, y, z (NONE: not wanted).
    """

    inputs: list[tuple[int, str, float]] = field(default_factory=list)
    affine: dict[str, int] = field(default_factory=dict)
    positions: dict[int, str] = field(default_factory=dict)
    weld: str | None = None
    wrench: tuple[int, ...] = (NONE,) * 6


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

    Each tree joint becomes one element per coordinate (a rotation about, or a translation
    along, its axis in the frame moved so far; the first one after the joint's parent frame)
    and the child frame's inverse (fixed), whose frame is the child body's; as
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
            # the parent frame is the first coordinate's fixed transform (a joint without one: its own
            # element); the others move from where the last one left (identity, no offset): composing
            # with an identity is exact, so the poses are those of one element per transform
            fixed = (joint.parent_frame.R, joint.parent_frame.p)
            if not joint.coordinates:
                parent = self._add(_Element(parent, *fixed))
            for c in joint.coordinates:
                motion = TURN if c.kind == ROTATION else SLIDE
                axis = np.asarray(c.axis, dtype=float)
                axis = tuple(map(float, axis / np.linalg.norm(axis)))
                parent = self._add(_Element(parent, *fixed, motion, axis, plant.index[c.name]))
                fixed = (np.eye(3), np.zeros(3))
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


def _weld_side(plant, weld_name: str):
    """The weld and the bodies of its body_a's branch, when the weld wrench follows from that
    branch's inverse dynamics alone (see the module docstring); else None."""
    desc = plant.description
    weld = next((c for c in desc.constraints if c.name == weld_name and c.type == "weld"), None)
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


def _wrench_path(plant, tree: "Tree", weld) -> list[int]:
    """The moving, unlocked elements from ground to the weld's body_a."""
    return [k for k in tree.path(weld.body_a) if tree.elements[k].motion != FIXED
            and not plant.coordinates[tree.elements[k].row].locked]


def wrench_in_c(plant, weld_name: str) -> bool:
    """Whether the C plant gives weld `weld_name`'s wrench (see the module docstring)."""
    weld = _weld_side(plant, weld_name)
    if weld is None:
        return False
    tree = Tree(plant, weld[1], weld[1])
    return len(_wrench_path(plant, tree, weld[0])) == 6


def _forces(stepper: ReducedStepper) -> list[float]:
    """FORCES section: the count, then each force element's record (:func:`_force_record`)."""
    out = [len(stepper.reduced.forces.elements)]
    for element, i, c0, s1, s2 in stepper.reduced.forces.records():
        out += _force_record(element, i, c0, s1, s2)
    return out


def _force_record(element, i: int, c0: float, s1: float, s2: float) -> list[float]:
    """A friction's or passive moment's code, coordinate row and map (c0, s1, s2), then six
    parameters (friction: viscous N·m·s/rad, Coulomb N·m, smoothing rad/s; passive moment: its
    k_low, k_high N·m, rate 1/rad, q_low, q_high rad, damping N·m·s/rad)."""
    if isinstance(element, JointFriction):
        return [FRICTION, i, c0, s1, s2, element.viscous, element.coulomb, element.smoothing, 0.0, 0.0, 0.0]
    return [PASSIVE, i, c0, s1, s2, element.k_low, element.k_high, element.rate, element.q_low, element.q_high,
            element.damping]


def _affine(plant, wanted: dict[str, int]) -> list[float]:
    """AFFINE section: the wanted variables of :func:`affine_variables` (by id), each as id,
    0 angle (rad) / 1 rate (rad/s), offset and its terms."""
    out = [0]
    for name, kind, off, terms in affine_variables(plant):
        if name in wanted:
            out[0] += 1
            out += [wanted[name], 0 if kind == "phi" else 1, off, len(terms), *(x for t in terms for x in t)]
    return out


def _tree(plant, channels: Channels) -> list[float]:
    """TREE, POSITIONS and WRENCH sections."""
    desc = plant.description
    wanted = {i: desc.output(name) for i, name in channels.positions.items()}
    bodies = {o.body for o in wanted.values()} | {o.relative_to for o in wanted.values() if o.relative_to}
    weld = _weld_side(plant, channels.weld) if channels.weld and any(i != NONE for i in channels.wrench) else None
    side: set[str] = weld[1] if weld is not None else set()
    tree = Tree(plant, bodies | side, side)
    out = [len(tree.elements)] + [x for e in tree.elements for x in e.values()]
    out += [len(wanted)]
    for i, o in wanted.items():
        relative = NONE if o.relative_to is None else tree.body[o.relative_to]
        out += [i, tree.body[o.body], *o.point, *o.direction, relative]
    path = _wrench_path(plant, tree, weld[0]) if weld is not None else []
    if len(path) == 6:
        w = weld[0]
        joints = _joint_elements(tree, w)
        out += [1, tree.body[w.body_a], *w.frame_a.p, *np.asarray(w.frame_a.R, dtype=float).reshape(9),
                *channels.wrench, *path, len(joints), *joints]
    else:
        out += [0]
    return out


def _joint_elements(tree: "Tree", weld) -> list[int]:
    """Every moving element from ground to the weld's body_a (locked ones too)."""
    return [k for k in tree.path(weld.body_a) if tree.elements[k].motion != FIXED]


def pack(stepper: ReducedStepper, channels: Channels, time: float = 0.0, state=(0.0, 0.0, 0.0, 0.0),
         inputs: dict[int, tuple[float, float]] | None = None) -> bytes:
    """The REDUCED blob of `stepper`'s plant for `channels`, at `time` (s) and `state`
    (θ1, θ2, θ1', θ2'), with the inputs' current and applied values by id (default 0)."""
    plant, reduced = stepper.plant, stepper.reduced
    eq = reduced.equations
    offset = eq.offsets()
    independent = {plant.index[c]: k for k, c in enumerate(eq.coordinates)}
    head = [VERSION, time, *state, stepper.max_step, *eq.sigma, *(x for r in eq.mass for x in r),
            *(x for r in eq.gravity for x in r), *plant.description.gravity]
    assert len(head) == HEAD
    coords = [len(eq.names)] + [x for i, r in enumerate(eq.S) for x in (offset[i], *r, independent.get(i, NONE))]
    given = inputs or {}
    rows = [len(channels.inputs)]
    for i, actuator, gain in channels.inputs:
        value, applied = given.get(i, (0.0, 0.0))
        row = plant.index[plant.description.actuator(actuator).coordinate]
        rows += [i, value, applied, gain, row, *reduced.reduced_loads({actuator: 1.0})]
    ranges = [len(stepper.range_checks)] + [x for _, low, high, c0, s1, s2 in stepper.range_checks
                                             for x in (c0, s1, s2, low, high)]
    return _doubles([*head, *coords, *_forces(stepper), *rows, *ranges, *_affine(plant, channels.affine),
                     *_tree(plant, channels)])


def forces_section(stepper: ReducedStepper) -> tuple[int, int]:
    """Where the FORCES section lies in :func:`pack`'s doubles: (index of its count, index after it)."""
    at = HEAD + 1 + 4 * len(stepper.reduced.equations.names)
    return at, at + 1 + 11 * len(stepper.reduced.forces.elements)


def friction_record(stepper: ReducedStepper, friction: JointFriction) -> list[float]:
    """The FORCES record of `friction` (on one of the plant's coordinates) as :func:`_forces` writes one."""
    return _force_record(friction, *stepper.reduced.forces.map_of(friction.coordinate))


def _doubles(values: list[float]) -> bytes:
    """`values` as the blob's float64s (little-endian)."""
    return struct.pack(f"<{len(values)}d", *values)


# -- the binding: the C plant in this process ------------------------------------------------------
LIBRARY = "_reduced_c"  # built by pip install (setup.py) from plant/native/reduced.c
WELD = "interaction"  # the hand's weld of an arm model, whose wrench inverse dynamics gives


class StepOutcome(ctypes.Structure):
    """plant/native/reduced.h's StepOutcome."""

    _fields_ = [("kind", ctypes.c_int), ("index", ctypes.c_size_t), ("value", ctypes.c_double),
                ("time", ctypes.c_double), ("steps", ctypes.c_double)]


STEP_DONE, STEP_RANGE, STEP_DIVERGED, STEP_TOO_MANY = range(4)
_DOUBLES = ctypes.POINTER(ctypes.c_double)


@functools.lru_cache(maxsize=1)
def library() -> ctypes.CDLL | None:
    """The C plant's shared library, or None (with a warning, once) if armrobot was installed without it."""
    folder = Path(__file__).resolve().parent
    found = [p for suffix in importlib.machinery.EXTENSION_SUFFIXES for p in folder.glob(LIBRARY + suffix)]
    if not found:
        warnings.warn(f"armrobot's C plant ({LIBRARY}) is not built in {folder}: the reduced plant runs in Python "
                      "(reinstall armrobot with a C compiler: pip install .)", RuntimeWarning, stacklevel=2)
        return None
    lib = ctypes.CDLL(str(found[0]))
    lib.reduced_load.restype = ctypes.c_void_p
    lib.reduced_load.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_char_p, ctypes.c_size_t]
    lib.reduced_free.argtypes = [ctypes.c_void_p]
    lib.reduced_forward.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double, ctypes.c_double, _DOUBLES,
                                    _DOUBLES, _DOUBLES, ctypes.POINTER(StepOutcome)]
    lib.reduced_inverse.argtypes = [ctypes.c_void_p, ctypes.c_size_t, _DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES,
                                    _DOUBLES, _DOUBLES, _DOUBLES]
    lib.reduced_joint_count.restype = ctypes.c_size_t
    lib.reduced_joint_count.argtypes = [ctypes.c_void_p]
    return lib


def _pointer(a: np.ndarray | None):
    return None if a is None else a.ctypes.data_as(_DOUBLES)


class CPlant:
    """The C implementation of a reduced plant, in this process: forward steps and inverse dynamics.

    Its inputs are the description's actuators in order (generalised loads, N·m or N); with the
    arm's weld (:data:`WELD`), inverse dynamics also gives the weld's wrench, frame_a's rotation
    and what acts at each joint of the arm's path (:attr:`joints`: coordinate names).
    """

    def __init__(self, stepper: ReducedStepper, lib: ctypes.CDLL):
        plant = stepper.plant
        desc = plant.description
        self.actuators = [a.name for a in desc.actuators]
        weld = WELD if any(c.name == WELD and c.type == "weld" for c in desc.constraints) else None
        wanted = tuple(range(1001, 1007)) if weld and wrench_in_c(plant, weld) else (NONE,) * 6
        channels = Channels(inputs=[(k + 1, a, 1.0) for k, a in enumerate(self.actuators)],
                            weld=weld if wanted[0] != NONE else None, wrench=wanted)
        blob = pack(stepper, channels)
        why = ctypes.create_string_buffer(512)
        self._lib = lib
        self._handle = lib.reduced_load(blob, len(blob), why, len(why))
        if not self._handle:
            raise ArmrobotError(f"{desc.label}: the C plant refused its data: {why.value.decode()}")
        self._finalizer = weakref.finalize(self, lib.reduced_free, self._handle)
        self.has_wrench = wanted[0] != NONE
        self.joints = []
        if self.has_wrench:
            tree = Tree(plant, _weld_side(plant, weld)[1], _weld_side(plant, weld)[1])
            w = _weld_side(plant, weld)[0]
            self.joints = [plant.coordinates[tree.elements[k].row].name for k in _joint_elements(tree, w)]
            assert len(self.joints) == lib.reduced_joint_count(self._handle)

    def forward(self, x0, h: float, t0: float, ends: np.ndarray, middles: np.ndarray
                ) -> tuple[np.ndarray, StepOutcome]:
        """RK4 steps of `h` (s) from state x0 at t0 with the reduced loads at each step's ends
        ((steps+1) × 2) and middles (steps × 2): the states ((steps+1) × 4) and how it ended."""
        steps = len(middles)
        X = np.empty((steps + 1, 4))
        X[0] = x0
        ends, middles = np.ascontiguousarray(ends, dtype=float), np.ascontiguousarray(middles, dtype=float)
        outcome = StepOutcome()
        self._lib.reduced_forward(self._handle, steps, h, t0, _pointer(ends), _pointer(middles), _pointer(X),
                                  ctypes.byref(outcome))
        return X, outcome

    def inverse(self, x: np.ndarray, a: np.ndarray, applied: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Inverse dynamics at states x (n × 4) with θ'' = a (n × 2) and the actuators' applied loads
        (n × actuators, or None: none): ``u`` the reduced load the others must give (n × 2) and, with
        the weld, ``wrench`` (n × 6), ``frame`` (n × 3 × 3) and ``joints`` (n × len(joints))."""
        n = len(x)
        x, a = np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(a, dtype=float)
        applied = None if applied is None else np.ascontiguousarray(applied, dtype=float)
        out = {"u": np.empty((n, 2))}
        if self.has_wrench:
            out |= {"wrench": np.empty((n, 6)), "frame": np.empty((n, 3, 3)), "joints": np.empty((n, len(self.joints)))}
        self._lib.reduced_inverse(self._handle, n, _pointer(x), _pointer(a), _pointer(applied), _pointer(out["u"]),
                                  *(_pointer(out.get(k)) for k in ("wrench", "frame", "joints")))
        return out
