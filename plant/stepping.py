"""The stepping plant: the description's system rebuilt for speed, advanced by one persistent solver.

Same equations as :class:`~armrobot.plant.system.Plant` (which stays the system of the
evaluators, the assembly, the DOF audit and inverse / mixed dynamics), fewer coordinates:

* one Exudyn ``ObjectKinematicTree`` per branch: every joint that leaves a ground-fixed
  body starts a tree of its own, so a marker evaluation walks only its branch;
* locked coordinates (the base placement, the arm's locked shoulder elevation) and
  joints without coordinates (the torso's weld to ground) are folded into constant
  transforms: no coordinate, no constraint row;
* loop constraints ``ObjectJointGeneric`` (their multipliers give the weld wrench); a loop
  the description calls planar keeps only its in-plane rows, and the slides along its
  normal that the 3-D closure fixes (the couplers' cylindrical joints) are folded at their
  value like locked coordinates (``planar=False``: every closure in 3-D);
  actuators ``LoadCoordinate`` whose load value is written before each step; passive
  moments and friction ``CoordinateSpringDamper`` with symbolic user functions (no
  Python on the step path), friction coefficients in the element's parameters, so
  they are tunable in place.

Solver: one ``MainSolverImplicitSecondOrder`` per instance (generalized-α with spectral
radius 1, i.e. the trapezoidal rule, on the index-3 DAE; the Newton tolerances of the
reference integration), modified Newton with the Jacobian kept across steps and
refreshed when Newton stalls, dense Eigen LU. Consistent initial accelerations are
computed where the state is set from outside (:meth:`SteppingPlant.set_state`), never
on an ordinary step.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import import_exudyn

exu = import_exudyn()  # before exudyn's submodules: the fast build, no banner
from exudyn.advancedUtilities import CreateSymbolicUserFunction
from exudyn.itemInterface import (CoordinateSpringDamper, LoadCoordinate, MarkerBodyRigid, MarkerKinematicTreeRigid,
                                  MarkerNodeCoordinate, NodeGenericODE2, NodePointGround, ObjectGround,
                                  ObjectJointGeneric, ObjectKinematicTree)

from armrobot.errors import ArmrobotError
from armrobot.models.constraints import CONSTRAINT_AXES
from armrobot.models.forces import JointFriction, PassiveMoment
from armrobot.models.interfaces import GROUND, z_to
from armrobot.models.joints import ROTATION
from armrobot.models.rules import planar_slides

from .system import (PRIMITIVE, Plant, coupler_constraint, frame_errors, joint_order, marker_pose,
                     position_output_markers, quiet, read_positions)

NEWTON_RELATIVE, NEWTON_ABSOLUTE = 1e-10, 1e-12  # those of the reference integration
# The weld's rotational rows (Exudyn's generic joint) are conjugate to the frame_a components of
# the angular velocity with these signs: identified against the finite-difference route of
# armrobot.plant.dynamics.weld_wrench (tests/test_stepping.py); the second row carries no load in
# the bundled models.
WELD_ROTATION_ROW_SIGNS = np.array([1.0, 1.0, -1.0])


def weld_wrench_of(R: np.ndarray, multipliers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Force (N) and moment (N·m, about frame_a's origin) in ground of a weld from its six
    multipliers (the translational rows, ground-frame position differences, then the rotational
    rows, in frame_a) and frame_a's rotation R in ground."""
    return multipliers[:3].copy(), R @ (WELD_ROTATION_ROW_SIGNS * multipliers[3:])


def equal_steps(span: float, max_step: float) -> int:
    """The fewest equal steps of at most `max_step` covering `span` (s)."""
    return max(1, math.ceil(span / max_step - 1e-9))  # 0.01 / 0.001 is 10.000000000000002


def _ht(R: np.ndarray | None = None, p=None) -> np.ndarray:
    """Homogeneous transform (4×4) of rotation R and translation p (m)."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


def _motion(kind: str, value: float) -> np.ndarray:
    """The transform of one elementary joint motion about / along local z by `value` (rad, m)."""
    if kind == ROTATION:
        c, s = np.cos(value), np.sin(value)
        return _ht(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))
    return _ht(p=(0.0, 0.0, value))


@dataclass
class _Tree:
    """One kinematic tree under construction: its links and the full-system index of each coordinate."""

    parents: list[int] = field(default_factory=list)
    types: list = field(default_factory=list)
    rotations: list[np.ndarray] = field(default_factory=list)
    offsets: list[np.ndarray] = field(default_factory=list)
    masses: list[float] = field(default_factory=list)
    coms: list[np.ndarray] = field(default_factory=list)
    inertias: list[np.ndarray] = field(default_factory=list)
    coordinates: list[int] = field(default_factory=list)

    def add_link(self, parent: int, joint_type, pre: np.ndarray, coordinate: int, rotor: float) -> int:
        self.parents.append(parent)
        self.types.append(joint_type)
        self.rotations.append(pre[:3, :3].copy())
        self.offsets.append(pre[:3, 3].copy())
        self.masses.append(0.0)
        self.coms.append(np.zeros(3))
        self.inertias.append(rotor * np.outer([0, 0, 1.0], [0, 0, 1.0]))
        self.coordinates.append(coordinate)
        return len(self.parents) - 1

    def add_body(self, link: int, mass: float, com: np.ndarray, inertia: np.ndarray) -> None:
        """Lump a body (mass kg, centre of mass m and inertia about it kg·m², link frame) into a link."""
        m0, c0 = self.masses[link], self.coms[link]
        total = m0 + mass
        if total == 0.0:
            self.inertias[link] = self.inertias[link] + inertia
            return
        c = (m0 * c0 + mass * com) / total
        shift = lambda m, d: m * (float(d @ d) * np.eye(3) - np.outer(d, d))  # noqa: E731 (parallel axes)
        self.inertias[link] = self.inertias[link] + shift(m0, c0 - c) + inertia + shift(mass, com - c)
        self.masses[link], self.coms[link] = total, c


def _passive_force(m: PassiveMoment):
    """Spring force of a passive moment's coordinate spring (displacement = q, rad): -M(q, q');
    damping comes from the element's `damping` parameter."""
    def force(mbs, t, itemNumber, u, v, k, d, offset):
        return (-m.k_low * exu.symbolic.exp(-m.rate * (u - m.q_low))
                + m.k_high * exu.symbolic.exp(-m.rate * (m.q_high - u)) + d * v)
    return force


def _friction_force(smoothing: float):
    """Spring force of a friction element: -M(q') with viscous = `damping`, Coulomb = `stiffness`."""
    def force(mbs, t, itemNumber, u, v, k, d, offset):
        return d * v + k * exu.symbolic.tanh(v / smoothing)
    return force


def convective_term(rate_residual: Callable[[np.ndarray, np.ndarray], np.ndarray], q: np.ndarray, v: np.ndarray,
                    size: int) -> np.ndarray:
    """(C_q q')_q q' by a central difference of the constraints' velocity-level residual C_q q'
    (`rate_residual(q, v)`) along q' (step scaled to 1e-5 of a radian); `size` zeros at rest."""
    speed = float(np.abs(v).max())
    if speed == 0.0:
        return np.zeros(size)
    eps = 1e-5 / speed
    ahead, behind = rate_residual(q + eps * v, v), rate_residual(q - eps * v, v)
    return (ahead - behind) / (2 * eps)


def _release(system_container: exu.SystemContainer) -> None:
    """Empty a dead stepping plant's container: its systems, their items and user functions go."""
    system_container.Reset()


def _saddle_solve(M: np.ndarray, C: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """[M Cᵀ; C 0] x = [top; bottom] (accelerations, then multipliers)."""
    n, k = M.shape[0], C.shape[0]
    K = np.zeros((n + k, n + k))
    K[:n, :n], K[:n, n:], K[n:, :n] = M, C.T, C
    return np.linalg.solve(K, np.concatenate([top, bottom]))


class SteppingPlant:
    """The fast system of a plant's description and its persistent solver.

    State in and out is in the full coordinates of `plant` (:attr:`Plant.names`);
    locked coordinates stay at their defaults.
    """

    def __init__(self, plant: Plant, max_step: float = 1e-3, planar: bool = True):
        """Build the fast system of `plant`'s description; internal steps of at most `max_step` (s).
        With `planar`, the loops the description calls planar are closed in their plane (only
        the in-plane rows; their slides along the normal, which the 3-D closure fixes, folded at
        their defaults); without it every loop is closed in 3-D, as in the reference Plant."""
        self.plant = plant
        self.description = plant.description
        self.max_step = float(max_step)
        planar_loops = [c for c in self.description.constraints if planar and c.planar]
        self.axes = {c.name: c.planar_axes if c in planar_loops else CONSTRAINT_AXES[c.type]
                     for c in self.description.constraints}  # constrained axes of frame_a, by constraint
        self.folded = {plant.index[n] for c in planar_loops for n in planar_slides(self.description, c)}
        self.system_container = exu.SystemContainer()
        self.mbs = self.system_container.AddSystem()
        self._symbolic = []  # the expression trees must live as long as the system
        # Exudyn (1.13) never frees a system whose items hold symbolic user functions (a reference cycle
        # through C++ that the garbage collector cannot see: ~140 KB per passive-arm FMU instance);
        # emptying the container when this plant dies breaks it
        release = weakref.finalize(self, _release, self.system_container)
        release.atexit = False  # the process frees everything at exit anyway
        self._static = None  # the evaluators' solver, made when first needed
        self._build()
        self._solver = exu.MainSolverImplicitSecondOrder()
        self.settings = self._settings()
        self.time = 0.0
        self._clock_offset = 0.0  # Exudyn's time = self.time - this (<= 0): see set_state
        self._initialized = False
        self._map: tuple[np.ndarray, np.ndarray] | None = None  # restart's acceleration map: (its pose, G)

    # -- construction ----------------------------------------------------------
    def _build(self) -> None:
        plant, desc, mbs = self.plant, self.description, self.mbs
        rotor = {a.coordinate: a.rotor_inertia for a in desc.actuators}
        trees: list[_Tree] = []
        # body -> (tree index or None when fixed to ground, link index, body frame in the link's / ground frame)
        attached: dict[str, tuple[int | None, int, np.ndarray]] = {GROUND: (None, -1, np.eye(4))}
        for j in joint_order(desc):
            tree, link, T_parent = attached[j.parent]
            pending = T_parent @ _ht(j.parent_frame.R, j.parent_frame.p)
            previous = np.eye(3)
            for c in j.coordinates:
                align = z_to(c.axis)
                pre = pending @ _ht(previous.T @ align)
                if c.locked or plant.index[c.name] in self.folded:  # a constant transform: the motion at its value
                    pending = pre @ _motion(c.kind, c.default)
                else:
                    if tree is None:  # a branch leaves a ground-fixed body: a tree of its own
                        trees.append(_Tree())
                        tree = len(trees) - 1
                    i = plant.index[c.name]
                    link = trees[tree].add_link(link, PRIMITIVE[c.kind], pre, i,
                                                rotor.get(c.name, 0.0) if c.kind == ROTATION else 0.0)
                    pending = np.eye(4)
                previous = align
            cf = _ht(j.child_frame.R, j.child_frame.p)
            T_body = pending @ _ht(previous.T) @ np.linalg.inv(cf)
            attached[j.child] = (tree, link, T_body)
            if tree is not None:
                body = desc.body(j.child)
                R, p = T_body[:3, :3], T_body[:3, 3]
                trees[tree].add_body(link, body.mass, R @ np.asarray(body.com) + p, R @ body.I @ R.T)
        self._attached = attached
        ground = mbs.AddObject(ObjectGround())
        self._ground = ground
        ground_coordinate = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=mbs.AddNode(NodePointGround()), coordinate=0))
        self.trees, self.free, markers = [], [], {}
        for t in trees:
            n = len(t.parents)
            q0 = [plant.coordinates[i].default for i in t.coordinates]
            node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * n, initialCoordinates=q0,
                                               initialCoordinates_t=[0.0] * n, numberOfODE2Coordinates=n))
            obj = mbs.AddObject(ObjectKinematicTree(
                nodeNumber=node, gravity=list(desc.gravity), baseOffset=[0.0, 0.0, 0.0], jointTypes=t.types,
                linkParents=t.parents, jointTransformations=exu.Matrix3DList(t.rotations),
                jointOffsets=exu.Vector3DList(t.offsets), linkInertiasCOM=exu.Matrix3DList(t.inertias),
                linkCOMs=exu.Vector3DList(t.coms), linkMasses=t.masses, jointForceVector=[0.0] * n))
            self.trees.append(obj)
            for k, i in enumerate(t.coordinates):
                markers[i] = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=k))
            self.free += t.coordinates
        self.free = np.array(self.free, dtype=int)  # full index of each fast coordinate, in Exudyn's order
        self.n = self.free.size
        self.joints, self.markers = {}, {}
        for c in desc.constraints:
            pair = [self._marker(c.body_a, c.frame_a.p, c.frame_a.R), self._marker(c.body_b, c.frame_b.p, c.frame_b.R)]
            self.markers[c.name] = tuple(pair)
            # Exudyn's rows: with all three translations constrained, the ground axes; with fewer (a planar
            # closure), frame_a's axes; rotations in frame_a
            self.joints[c.name] = (mbs.AddObject(ObjectJointGeneric(markerNumbers=pair,
                                                                    constrainedAxes=list(self.axes[c.name]))),
                                   pair[0])
        # couplers tie free coordinates only (the description refuses locked ones), as in the Plant
        self.couplers = {k.name: mbs.AddObject(coupler_constraint(k, markers[plant.index[k.dependent]],
                                                                  markers[plant.index[k.independent]]))
                         for k in desc.couplers}
        self.loads = {a.name: mbs.AddLoad(LoadCoordinate(markerNumber=markers[plant.index[a.coordinate]], load=0.0))
                      for a in desc.actuators}
        self._held = {name: 0.0 for name in self.loads}
        fast_index = {int(i): k for k, i in enumerate(self.free)}
        self._load_coordinate = {a.name: fast_index[plant.index[a.coordinate]] for a in desc.actuators}
        self.frictions = {}
        for m in desc.passive_moments + desc.frictions:
            i = plant.index[m.coordinate]
            if i not in markers:
                raise ArmrobotError(f"{desc.label}: {m.name!r} acts on the locked coordinate {m.coordinate!r}")
            if isinstance(m, JointFriction):
                k, d, function = m.coulomb, m.viscous, _friction_force(m.smoothing)
            else:
                k, d, function = 0.0, m.damping, _passive_force(m)
            symbolic = CreateSymbolicUserFunction(mbs, function, "springForceUserFunction",
                                                  itemTypeName="ObjectConnectorCoordinateSpringDamper")
            self._symbolic.append(symbolic)
            obj = mbs.AddObject(CoordinateSpringDamper(markerNumbers=[ground_coordinate, markers[i]], stiffness=k,
                                                       damping=d, springForceUserFunction=symbolic))
            if isinstance(m, JointFriction):
                self.frictions[m.name] = obj
        self._outputs = position_output_markers(desc, self._marker)
        mbs.Assemble()

    def _marker(self, body: str, point, rotation) -> int:
        """A rigid marker at (`point`, `rotation`) in `body`'s frame, on its tree link or on ground."""
        tree, link, T = self._attached[body]
        H = T @ _ht(np.asarray(rotation, dtype=float), np.asarray(point, dtype=float))
        frame = exu.HT(rotation=H[:3, :3], translation=list(H[:3, 3]))
        if tree is None:
            return self.mbs.AddMarker(MarkerBodyRigid(bodyNumber=self._ground, localHT=frame))
        return self.mbs.AddMarker(MarkerKinematicTreeRigid(objectNumber=self.trees[tree], linkNumber=link,
                                                           localHT=frame))

    def _settings(self) -> exu.SimulationSettings:
        s = exu.SimulationSettings()
        ti = s.timeIntegration
        ti.endTime, ti.numberOfSteps = 1e9, 1  # the solver is advanced step by step, never to the end
        ti.generalizedAlpha.spectralRadius = 1.0
        ti.newton.relativeTolerance = NEWTON_RELATIVE
        ti.newton.absoluteTolerance = NEWTON_ABSOLUTE
        ti.newton.useModifiedNewton = True
        # A Jacobian per step: kept across steps (refreshed when Newton stalls), modified Newton needs
        # ~6 residuals a step instead of 2 to reach the tolerance, which costs more than the Jacobian
        # of these small trees (measured: 12-link 173 vs 102 µs a step)
        ti.newton.modifiedNewtonJacUpdatePerStep = True
        ti.adaptiveStep = False  # equal steps, as the reference integration
        ti.verboseMode = 0
        s.linearSolver.solverType = exu.LinearSolverType.EigenDense
        s.show.computationTime = False
        s.show.statistics = False
        s.solution.file.write = False
        s.solution.sensors.writePeriod = 1e9
        return s

    # -- state -------------------------------------------------------------------
    def set_state(self, q: np.ndarray, v: np.ndarray, time: float = 0.0, a: np.ndarray | None = None) -> None:
        """Start from the full state (q, q') at `time` (s). The solver computes consistent
        accelerations under the loads set, unless `a` gives the accelerations of a state
        this plant reached itself (:meth:`state` with ``accelerations=True``), which makes a
        rollback exact: with spectral radius 1 the integrator's algorithmic accelerations
        are the accelerations."""
        data = self.mbs.systemData
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        initial = exu.ConfigurationType.Initial  # the solver's initialisation copies it to the current state
        data.SetODE2Coordinates(q[self.free].tolist(), initial)
        data.SetODE2Coordinates_t(v[self.free].tolist(), initial)
        if a is not None:
            data.SetODE2Coordinates_tt(np.asarray(a, dtype=float)[self.free].tolist(), initial)
        self.settings.timeIntegration.generalizedAlpha.computeInitialAccelerations = a is None
        # Exudyn's clock cannot go below 0: a negative start runs it from 0 (the plant is time-invariant)
        self._clock_offset = min(0.0, float(time))
        self.settings.timeIntegration.startTime = float(time) - self._clock_offset
        self.settings.timeIntegration.endTime = float(time) - self._clock_offset + 1e9
        with quiet():
            if self._initialized:  # only the initial conditions (about a quarter of a full initialisation)
                self._solver.InitializeSolverInitialConditions(self.mbs, self.settings)
            else:
                self._solver.InitializeSolver(self.mbs, self.settings)
        self.time = float(time)
        self._initialized = True

    def restart(self, before: dict[str, float] | None = None) -> None:
        """Start accelerations for the loads set now, after a jump of held inputs (the
        accelerations carried over belong to the old loads). Without `before` (the loads held
        until now, by actuator): consistent accelerations recomputed by the solver. With it:
        the carried accelerations plus the jump G·Δu, G the accelerations per unit load of each
        actuator ([M C_qᵀ; C_q 0] [G; ·] = [B; 0]), kept while the coordinates move less than
        :attr:`ACCELERATION_MAP_REFRESH` (rad, m), which costs less than the solver's recomputation."""
        q, v, a = self.state(accelerations=True)
        if before is None:
            self.set_state(q, v, self.time)
            return
        G = self._acceleration_map(q)
        du = np.array([self._held.get(name, 0.0) - before.get(name, 0.0) for name in self.loads])
        a[self.free] += G @ du
        self.set_state(q, v, self.time, a)

    ACCELERATION_MAP_REFRESH = 2e-3  # rad or m: at 1e-2 the FMU test against a finer integration fails

    def _acceleration_map(self, q: np.ndarray) -> np.ndarray:
        """G (fast accelerations per unit load, one column per actuator) at q, refreshed when stale."""
        cached = self._map
        if cached is not None and np.abs(q - cached[0]).max() <= self.ACCELERATION_MAP_REFRESH:
            return cached[1]
        M, C = self._mass_and_constraints()
        B = np.zeros((self.n, len(self.loads)))
        for k, a in enumerate(self.loads):
            B[self._load_coordinate[a], k] = 1.0
        G = _saddle_solve(M, C, B, np.zeros((C.shape[0], B.shape[1])))[: self.n]
        self._map = (q.copy(), G)
        return G

    def memory(self) -> dict | None:
        """What the coming steps depend on besides the state (time, q, q', q'' and the loads): the
        acceleration map of :meth:`restart` (G, accelerations per unit load) and the pose it was
        computed at (rad, m), or None before the first. A state saved to resume from exactly (an FMU
        state) holds it: resumed with the map of a later pose, the same steps end elsewhere (~1e-7
        rad after 2 s)."""
        if self._map is None:
            return None
        return {"q": self._map[0].tolist(), "G": self._map[1].tolist()}

    def set_memory(self, memory: dict | None) -> None:
        """Take back :meth:`memory`'s result (None: no map yet, the next restart computes it)."""
        if memory is None:
            self._map = None
            return
        G = np.array(memory["G"], dtype=float).reshape(self.n, len(self.loads))
        self._map = (np.array(memory["q"], dtype=float), G)

    def state(self, accelerations: bool = False) -> tuple[np.ndarray, ...]:
        """The current full coordinates (rad, m) and rates, and with `accelerations` the accelerations."""
        data = self.mbs.systemData
        q, v = self.plant.default_coordinates(), np.zeros(self.plant.n)
        q[self.free] = data.GetODE2Coordinates()
        v[self.free] = data.GetODE2Coordinates_t()
        if not accelerations:
            return q, v
        a = np.zeros(self.plant.n)
        a[self.free] = data.GetODE2Coordinates_tt()
        return q, v, a

    def set_loads(self, loads: dict[str, float]) -> None:
        """Actuator loads (N·m or N) by actuator name, held until changed; unnamed ones are zero."""
        unknown = set(loads) - set(self.loads)
        if unknown:
            raise ArmrobotError(f"{self.description.label}: unknown actuator(s) {sorted(unknown)}")
        self._held = {name: float(loads.get(name, 0.0)) for name in self.loads}
        for name, load in self.loads.items():
            self.mbs.SetLoadParameter(load, "load", self._held[name])

    def set_friction(self, name: str, viscous: float, coulomb: float) -> None:
        """Retune friction element `name` in place (N·m·s/rad, N·m)."""
        obj = self.frictions[name]
        self.mbs.SetObjectParameter(obj, "damping", float(viscous))
        self.mbs.SetObjectParameter(obj, "stiffness", float(coulomb))

    # -- stepping ----------------------------------------------------------------
    def advance(self, duration: float, steps: int | None = None) -> None:
        """Integrate `duration` (s) with the loads held, in `steps` equal steps (default: the
        fewest of at most :attr:`max_step`), in one call of the persistent solver."""
        if not self._initialized:
            raise ArmrobotError(f"{self.description.label}: the stepping plant has no state (set_state first)")
        steps = steps or equal_steps(duration, self.max_step)
        it = self._solver.it
        # Exudyn's step times are start + k·h within one call: the call starts at the current time
        start = self.time - self._clock_offset
        it.startTime, it.endTime, it.maxStepSize = start, start + duration, duration / steps
        with quiet():
            ok = self._solver.SolveSteps(self.mbs, self.settings)
        if not ok:  # the next set_state initialises afresh
            raise ArmrobotError(f"{self.description.label}: forward dynamics failed at t = {self.time:.4g} s: Newton "
                                "did not converge (has the linkage reached a dead centre or left its coordinate "
                                "ranges?)")
        self.time += duration

    # -- outputs -----------------------------------------------------------------
    def _evaluator(self) -> exu.MainSolverStatic:
        """A second solver on this system for the evaluators (M, f, C_q), so that the stepping
        solver's own data stay untouched; its initialisation copies the initial state to the
        current one, so the current state is written back afterwards."""
        if self._static is None:
            q, v, a = self.state(accelerations=True)
            self._static = exu.MainSolverStatic()
            settings = exu.SimulationSettings()
            settings.solution.file.write = False
            with quiet():
                self._static.InitializeSolver(self.mbs, settings)
            self._write(q, v)
            self.mbs.systemData.SetODE2Coordinates_tt(a[self.free].tolist(), exu.ConfigurationType.Current)
        return self._static

    def _write(self, q: np.ndarray, v: np.ndarray) -> None:
        data = self.mbs.systemData
        data.SetODE2Coordinates(q[self.free].tolist(), exu.ConfigurationType.Current)
        data.SetODE2Coordinates_t(v[self.free].tolist(), exu.ConfigurationType.Current)

    def _constraint_jacobian(self, solver) -> np.ndarray:
        """C_q at the current state over every Exudyn algebraic equation (rows of free axes are zero)."""
        size = self.n + solver.GetAEsize()
        if getattr(self, "_zeros", None) is None or self._zeros.shape[0] != size:
            self._zeros = np.zeros((size, size))
        solver.SetSystemJacobian(self._zeros)  # the evaluation adds into it
        solver.ComputeJacobianAE(self.mbs, scalarFactor_ODE2=1.0, scalarFactor_ODE2_t=0.0, scalarFactor_ODE1=1.0,
                                 velocityLevel=False)
        return np.array(solver.GetSystemJacobian())[self.n:, : self.n]

    def _mass_and_constraints(self) -> tuple[np.ndarray, np.ndarray]:
        """M and the constrained rows of C_q at the current state."""
        solver = self._evaluator()
        solver.ComputeMassMatrix(self.mbs)
        return np.array(solver.GetSystemMassMatrix()), self._constraint_jacobian(solver)[self.constrained_rows()]

    def multipliers(self) -> np.ndarray:
        """The DAE's multipliers (one per Exudyn algebraic equation) at the current state under the
        loads set: [M C_qᵀ; C_q 0] [q''; λ] = [f; γ], γ = -(C_q q')_q q' by a central difference
        of the velocity-level constraint residual along q'. Not the integrator's own multipliers: those of the index-3 trapezoidal rule are
        off by percents, more at smaller steps."""
        solver = self._evaluator()
        q, v = self.state()
        n, m = self.n, solver.GetAEsize()
        M, C = self._mass_and_constraints()
        solver.ComputeODE2RHS(self.mbs)
        f = np.array(solver.GetSystemResidual())[:n]
        rows = self.constrained_rows()  # the axes a joint leaves free have no equation

        def rate_residual(at: np.ndarray, rates: np.ndarray) -> np.ndarray:
            self._write(at, rates)
            solver.ComputeAlgebraicEquations(self.mbs, velocityLevel=True)
            return np.array(solver.GetSystemResidual())[n + rows]

        gamma = -convective_term(rate_residual, q, v, len(rows))
        self._write(q, v)
        lam = np.zeros(m)
        lam[rows] = _saddle_solve(M, C, f, gamma)[n:]
        return lam

    def constrained_rows(self) -> np.ndarray:
        """Exudyn's algebraic-equation indices of the constrained axes, in the description's
        order of constraints and axes (the plant's loop-constraint rows; of a planar closure
        only its in-plane ones)."""
        if getattr(self, "_rows", None) is None:
            rows = []
            for c in self.description.constraints:
                indices = self.mbs.systemData.GetObjectLTGAE(self.joints[c.name][0])
                rows += [int(indices[k]) for k, on in enumerate(self.axes[c.name]) if on]
            rows += [int(self.mbs.systemData.GetObjectLTGAE(obj)[0]) for obj in self.couplers.values()]
            self._rows = np.array(rows, dtype=int)
        return self._rows

    def weld_wrench(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Force (N) and moment (N·m, about frame_a's origin) that weld `name` exerts on its body_a,
        in ground, read from the DAE's multipliers at the current state (as
        :func:`armrobot.plant.dynamics.weld_reaction`)."""
        obj, marker = self.joints[name]
        lam = self.multipliers()[np.array(self.mbs.systemData.GetObjectLTGAE(obj), dtype=int)]
        R, _ = marker_pose(self.mbs, marker)
        return weld_wrench_of(R, lam)

    def output_positions(self) -> dict[str, float]:
        """Position outputs (m) at the current state, in ground or in their `relative_to` body's frame."""
        return read_positions(self.mbs, self._outputs)


class LoopConstraints:
    """The loop constraints of a plant evaluated on a fast system of its own (never stepped):
    C(q), C_q(q) and the constraint frames' errors, in the plant's full coordinates.

    Rows are the plant's loop-constraint rows in order (:attr:`rows`, no lock rows: locked
    coordinates are constants here), columns the plant's coordinates (zero at locked ones).
    The assembly uses it; it is several times cheaper than the full system's evaluators.
    """

    def __init__(self, plant: Plant):
        self.plant = plant
        self.system = SteppingPlant(plant, planar=False)  # the plant's rows: every closure in 3-D
        self._solver = self.system._evaluator()
        self.rows = [r for r in plant.rows if not r.name.endswith(".locked")]
        self._ae = self.system.n + self.system.constrained_rows()
        self._q = None

    def _set(self, q: np.ndarray) -> None:
        q = np.asarray(q, dtype=float)
        if self._q is None or not np.array_equal(q, self._q):
            self.system.mbs.systemData.SetODE2Coordinates(q[self.system.free].tolist(), exu.ConfigurationType.Current)
            self._q, self._jacobian = q.copy(), None

    def rate_residual(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C_q(q) q' (m/s, rad/s), one entry per :attr:`rows`: the constraints' velocity-level residual."""
        self._set(q)
        v = np.asarray(v, dtype=float)
        self.system.mbs.systemData.SetODE2Coordinates_t(v[self.system.free].tolist(), exu.ConfigurationType.Current)
        self._solver.ComputeAlgebraicEquations(self.system.mbs, velocityLevel=True)
        return np.array(self._solver.GetSystemResidual())[self._ae]

    def residual(self, q: np.ndarray) -> np.ndarray:
        """C(q) (m, rad), one entry per :attr:`rows`."""
        self._set(q)
        self._solver.ComputeAlgebraicEquations(self.system.mbs)
        return np.array(self._solver.GetSystemResidual())[self._ae]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """C_q(q), shape (len(rows), plant.n); kept while q does not change."""
        self._set(q)
        if self._jacobian is None:
            J = np.zeros((len(self.rows), self.plant.n))
            J[:, self.system.free] = self.system._constraint_jacobian(self._solver)[self.system.constrained_rows()]
            self._jacobian = J
        return self._jacobian

    def frame_errors(self, q: np.ndarray, name: str) -> tuple[float, float]:
        """Position (m) and orientation (rad) error between the two frames of constraint `name`."""
        self._set(q)
        return frame_errors(self.system.mbs, *self.system.markers[name])
