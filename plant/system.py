"""Build the Exudyn system of a model description and evaluate its equations.

The tree joints become one Exudyn ``ObjectKinematicTree`` in minimal
coordinates: each elementary motion of a joint is one tree link (massless
links in between), so every description coordinate is one Exudyn ODE2
coordinate. Loop constraints are ``ObjectJointGeneric`` between
``MarkerKinematicTreeRigid`` markers, locked coordinates are
``CoordinateConstraint`` s, actuators are ``LoadCoordinate`` s whose rotor inertia
is added to the link the coordinate turns.

Equations (Exudyn's form): M(q) q'' + C_q(q)^T λ = f(q, q') + B u, C(q) = 0.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import import_exudyn

exu = import_exudyn()  # before exudyn's submodules: the fast build, no banner
from exudyn.itemInterface import (CoordinateConstraint, LoadCoordinate, MarkerBodyRigid, MarkerKinematicTreeRigid,
                                  MarkerNodeCoordinate, NodeGenericODE2, NodePointGround, ObjectGround,
                                  ObjectJointGeneric, ObjectKinematicTree)

from armrobot.errors import DescriptionError
from armrobot.models.constraints import CONSTRAINT_AXES, CoordinateCoupler
from armrobot.models.description import ModelDescription
from armrobot.models.interfaces import GROUND, z_to
from armrobot.models.joints import ROTATION, Coordinate, Joint

PRIMITIVE = {ROTATION: exu.JointType.RevoluteZ, "translation": exu.JointType.PrismaticZ}
AXIS_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def shown_in(c: Coordinate) -> tuple[float, str]:
    """How messages show a value of coordinate `c`: (factor from rad or m, unit), degrees for a rotation."""
    return (180 / np.pi, " deg") if c.kind == ROTATION else (1.0, " m")


def rotation_angle(R: np.ndarray) -> float:
    """Angle (rad) of a rotation matrix, accurate for small angles too."""
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    return float(np.arctan2(np.linalg.norm(skew), (np.trace(R) - 1.0) / 2.0))


@contextmanager
def quiet():
    """Silence Exudyn's console banners; its errors still raise Python exceptions."""
    before = exu.config.printToConsole
    exu.config.printToConsole = False
    try:
        yield
    finally:
        exu.config.printToConsole = before


def position_output_markers(description: ModelDescription, marker: Callable[[str, np.ndarray, np.ndarray], int]
                            ) -> dict[str, tuple[int, np.ndarray, int | None]]:
    """The description's position outputs as markers: name -> (marker of the point, direction,
    marker of the `relative_to` body's frame or None); `marker(body, point, rotation)` adds one."""
    out = {}
    for o in description.outputs:
        if o.kind == "position":
            frame = None if o.relative_to is None else marker(o.relative_to, np.zeros(3), np.eye(3))
            out[o.name] = (marker(o.body, np.asarray(o.point), np.eye(3)), np.asarray(o.direction, dtype=float), frame)
    return out


def coupler_constraint(k: CoordinateCoupler, dependent: int, independent: int) -> CoordinateConstraint:
    """Exudyn's constraint of coupler `k` between the coordinate markers of its dependent and
    independent coordinates: c1·q_independent − q_dependent − (−c0) = 0."""
    return CoordinateConstraint(markerNumbers=[dependent, independent], factor1=k.c1, offset=-k.c0)


def marker_pose(mbs, marker: int) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and position (m) in ground of a marker's frame at the system's current state."""
    R = np.asarray(mbs.GetMarkerOutput(marker, exu.OutputVariableType.RotationMatrix)).reshape(3, 3)
    return R, np.asarray(mbs.GetMarkerOutput(marker, exu.OutputVariableType.Position))


def frame_errors(mbs, a: int, b: int) -> tuple[float, float]:
    """Position (m) and orientation (rad) error between the frames of markers a and b at the current state."""
    (Ra, pa), (Rb, pb) = marker_pose(mbs, a), marker_pose(mbs, b)
    return float(np.linalg.norm(pb - pa)), rotation_angle(Ra.T @ Rb)


def read_positions(mbs, outputs: dict[str, tuple[int, np.ndarray, int | None]]) -> dict[str, float]:
    """Position outputs (m) at the system's current state, from :func:`position_output_markers`."""
    out = {}
    for name, (m, d, frame) in outputs.items():
        p = np.asarray(mbs.GetMarkerOutput(m, exu.OutputVariableType.Position))
        if frame is not None:
            R, origin = marker_pose(mbs, frame)
            p = R.T @ (p - origin)
        out[name] = float(d @ p)
    return out


def joint_order(description: ModelDescription) -> list[Joint]:
    """The tree joints, each after the joint that places its parent body."""
    placed, order, pending = {GROUND}, [], list(description.joints)
    while pending:
        ready = [j for j in pending if j.parent in placed]
        if not ready:
            names = ", ".join(j.name for j in pending)
            raise DescriptionError(f"{description.label}: joints not connected to ground: {names}")
        for j in ready:
            order.append(j)
            placed.add(j.child)
            pending.remove(j)
    return order


@dataclass(frozen=True)
class ConstraintRow:
    """One scalar position-level constraint equation of the Exudyn system."""

    name: str      # e.g. "loop_a.x" or "base_x.locked"
    ae_index: int  # index among Exudyn's algebraic equations


@dataclass
class _Link:
    parent: int
    joint_type: object
    rotation: np.ndarray
    offset: np.ndarray
    mass: float = 0.0
    com: np.ndarray | None = None
    inertia: np.ndarray | None = None


class Plant:
    """The Exudyn system of one description, with evaluators of M, f, C and C_q.

    State lives in the Exudyn system; the evaluators set the *current*
    configuration, so callers pass q (rad, m) and q' explicitly.
    """

    def __init__(self, description: ModelDescription):
        self.description = description
        self.system_container = exu.SystemContainer()
        self.mbs = self.system_container.AddSystem()
        self.coordinates: list[Coordinate] = []
        self._body_link: dict[str, tuple[int, np.ndarray, np.ndarray]] = {}
        self._build()

    # -- construction ----------------------------------------------------
    def _build(self) -> None:
        desc, mbs = self.description, self.mbs
        links: list[_Link] = []
        hidden_locks: list[int] = []  # coordinates standing in for weld joints
        rotor = {a.coordinate: a.rotor_inertia for a in desc.actuators}
        self.joint_coordinates: dict[str, list[int]] = {}
        for j in joint_order(desc):
            if j.parent == GROUND:
                parent, R_pL, p_pL = -1, np.eye(3), np.zeros(3)
            else:
                parent, R_pL, p_pL = self._body_link[j.parent]
            motions = list(j.coordinates) or [Coordinate(f"{j.name}.weld", ROTATION, (0.0, 0.0, 1.0), None, 0.0, True)]
            if not j.coordinates:
                hidden_locks.append(len(links))
            previous_align = None
            self.joint_coordinates[j.name] = list(range(len(links), len(links) + len(motions)))
            for k, c in enumerate(motions):
                align = z_to(c.axis)
                if k == 0:
                    rot = R_pL @ j.parent_frame.R @ align
                    off = R_pL @ j.parent_frame.p + p_pL
                else:
                    rot, off = previous_align.T @ align, np.zeros(3)
                link = _Link(parent if k == 0 else len(links) - 1, PRIMITIVE[c.kind], rot, off,
                             inertia=np.zeros((3, 3)), com=np.zeros(3))
                if c.kind == ROTATION and rotor.get(c.name, 0.0) > 0.0:
                    link.inertia = link.inertia + rotor[c.name] * np.outer([0, 0, 1.0], [0, 0, 1.0])
                links.append(link)
                self.coordinates.append(c)
                previous_align = align
            # body frame -> link frame of the joint's last motion
            R_LB = previous_align.T @ j.child_frame.R.T
            p_LB = -R_LB @ j.child_frame.p
            body = desc.body(j.child)
            last = links[-1]
            last.mass = body.mass
            last.com = R_LB @ np.asarray(body.com) + p_LB
            last.inertia = last.inertia + R_LB @ body.I @ R_LB.T
            self._body_link[j.child] = (len(links) - 1, R_LB, p_LB)
        self.n = len(links)
        self.index = {c.name: i for i, c in enumerate(self.coordinates)}
        q0 = [c.default for c in self.coordinates]
        self.node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * self.n, initialCoordinates=q0,
                                                initialCoordinates_t=[0.0] * self.n, numberOfODE2Coordinates=self.n))
        self.tree = mbs.AddObject(ObjectKinematicTree(
            nodeNumber=self.node, gravity=list(desc.gravity), baseOffset=[0.0, 0.0, 0.0],
            jointTypes=[l.joint_type for l in links], linkParents=[l.parent for l in links],
            jointTransformations=exu.Matrix3DList([l.rotation for l in links]),
            jointOffsets=exu.Vector3DList([l.offset for l in links]),
            linkInertiasCOM=exu.Matrix3DList([l.inertia for l in links]),
            linkCOMs=exu.Vector3DList([l.com for l in links]), linkMasses=[l.mass for l in links],
            jointForceVector=[0.0] * self.n))
        self.ground = mbs.AddObject(ObjectGround())
        ground_node = mbs.AddNode(NodePointGround())
        ground_coordinate = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=ground_node, coordinate=0))
        self._coordinate_markers = [mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=self.node, coordinate=i))
                                    for i in range(self.n)]
        rows: list[tuple[str, int, int]] = []  # (name, object, local AE index)
        self.constraint_markers: dict[str, tuple[int, int]] = {}
        for c in desc.constraints:
            ma = self._marker(c.body_a, c.frame_a.p, c.frame_a.R)
            mb = self._marker(c.body_b, c.frame_b.p, c.frame_b.R)
            self.constraint_markers[c.name] = (ma, mb)
            axes = CONSTRAINT_AXES[c.type]
            obj = mbs.AddObject(ObjectJointGeneric(markerNumbers=[ma, mb], constrainedAxes=list(axes)))
            rows += [(f"{c.name}.{AXIS_NAMES[k]}", obj, k) for k, on in enumerate(axes) if on]
        for k in desc.couplers:
            obj = mbs.AddObject(coupler_constraint(k, self._coordinate_markers[self.index[k.dependent]],
                                                   self._coordinate_markers[self.index[k.independent]]))
            rows.append((f"{k.name}.coupler", obj, 0))
        self.locked = [i for i, c in enumerate(self.coordinates) if c.locked]
        for i in self.locked:
            obj = mbs.AddObject(CoordinateConstraint(markerNumbers=[ground_coordinate, self._coordinate_markers[i]],
                                                     offset=self.coordinates[i].default))
            rows.append((f"{self.coordinates[i].name}.locked", obj, 0))
        self.loads = {a.name: mbs.AddLoad(LoadCoordinate(markerNumber=self._coordinate_markers[self.index[a.coordinate]],
                                                         load=0.0)) for a in desc.actuators}
        for m in desc.passive_moments + desc.frictions:  # state-dependent loads: moment(q, q')
            i = self.index[m.coordinate]
            mbs.AddLoad(LoadCoordinate(markerNumber=self._coordinate_markers[i], load=0.0,
                                       loadUserFunction=self._state_load_function(m, i)))
        self._outputs = position_output_markers(desc, self._marker)
        self.recorded = None  # the last forward dynamics' steps (see recorded_motion), or what computes them
        # the exact reduced plant forward dynamics integrates instead, when chosen (reduced_plant.use)
        self.reduced = None
        mbs.Assemble()
        self.rows = [ConstraintRow(name, int(mbs.systemData.GetObjectLTGAE(obj)[k])) for name, obj, k in rows]
        self._ae_rows = np.array([r.ae_index for r in self.rows], dtype=int)
        self.settings = exu.SimulationSettings()
        self.settings.solution.file.write = False
        self._solver = exu.MainSolverStatic()
        with quiet():
            self._solver.InitializeSolver(self.mbs, self.settings)
        self.n_ae = self._solver.GetAEsize()

    def _state_load_function(self, moment, i: int):
        """Exudyn load user function of a state-dependent moment (passive moment, friction) on coordinate i."""
        node, current = self.node, exu.ConfigurationType.Current

        def load(mbs, t, value):
            q = mbs.GetNodeOutput(node, exu.OutputVariableType.Coordinates, current)
            qd = mbs.GetNodeOutput(node, exu.OutputVariableType.Coordinates_t, current)
            return moment.moment(float(q[i]), float(qd[i]))

        return load

    def _marker(self, body: str, point: np.ndarray, rotation: np.ndarray) -> int:
        """A rigid marker whose frame is (`point`, `rotation`) given in `body` coordinates."""
        if body == GROUND:
            return self.mbs.AddMarker(MarkerBodyRigid(bodyNumber=self.ground,
                                                      localHT=exu.HT(rotation=rotation, translation=list(point))))
        link, R_LB, p_LB = self._body_link[body]
        frame = exu.HT(rotation=R_LB @ rotation, translation=list(R_LB @ point + p_LB))
        return self.mbs.AddMarker(MarkerKinematicTreeRigid(objectNumber=self.tree, linkNumber=link, localHT=frame))

    # -- state -------------------------------------------------------------
    @property
    def names(self) -> list[str]:
        """Coordinate names in Exudyn order."""
        return [c.name for c in self.coordinates]

    @property
    def described_names(self) -> list[str]:
        """Names of the description's coordinates (without the stand-ins of weld joints), in Exudyn order."""
        described = {c.name for c in self.description.coordinates}
        return [n for n in self.names if n in described]

    def default_coordinates(self) -> np.ndarray:
        """The description's default coordinates (rad, m)."""
        return np.array([c.default for c in self.coordinates])

    def set_state(self, q: np.ndarray, v: np.ndarray | None = None,
                  configuration=exu.ConfigurationType.Current) -> None:
        """Write coordinates q (rad, m) and rates v into the Exudyn system."""
        self.mbs.systemData.SetODE2Coordinates(np.asarray(q, dtype=float).tolist(), configuration)
        self.mbs.systemData.SetODE2Coordinates_t(np.zeros(self.n).tolist() if v is None else
                                                 np.asarray(v, dtype=float).tolist(), configuration)

    def set_loads(self, loads: dict[str, float]) -> None:
        """Constant actuator loads (N·m or N) by actuator name; unnamed actuators get zero."""
        unknown = set(loads) - set(self.loads)
        if unknown:
            raise DescriptionError(f"{self.description.label}: unknown actuator(s) {sorted(unknown)}")
        for name, load in self.loads.items():
            self.mbs.SetLoadParameter(load, "load", float(loads.get(name, 0.0)))

    def recorded_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates and rates at the integrator's steps of the last forward dynamics: rows
        (t from its start, values...)."""
        if self.recorded is None:
            raise DescriptionError(f"{self.description.label}: no forward dynamics has run on this plant")
        if callable(self.recorded):  # kept as what computes them: most runs never ask
            self.recorded = self.recorded()
        return self.recorded

    # -- evaluators --------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) (kg, kg·m, kg·m²), including rotor inertias."""
        self.set_state(q)
        self._solver.ComputeMassMatrix(self.mbs)
        return np.array(self._solver.GetSystemMassMatrix())

    def generalized_forces(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """f(q, q') of Exudyn: gravity, velocity-dependent terms and the current loads."""
        self.set_state(q, v)
        self._solver.ComputeODE2RHS(self.mbs)
        return np.array(self._solver.GetSystemResidual()[: self.n])

    def constraint_residual(self, q: np.ndarray) -> np.ndarray:
        """C(q) (m, rad), one entry per :attr:`rows`."""
        self.set_state(q)
        self._solver.ComputeAlgebraicEquations(self.mbs)
        return np.array(self._solver.GetSystemResidual())[self.n + self._ae_rows]

    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """C_q(q), shape (len(rows), n)."""
        self.set_state(q)
        size = self.n + self.n_ae
        self._solver.SetSystemJacobian(np.zeros((size, size)))
        self._solver.ComputeJacobianAE(self.mbs, scalarFactor_ODE2=1.0, scalarFactor_ODE2_t=0.0,
                                       scalarFactor_ODE1=1.0, velocityLevel=False)
        J = np.array(self._solver.GetSystemJacobian())
        return J[self.n + self._ae_rows, : self.n]

    def frame_pose(self, marker: int) -> tuple[np.ndarray, np.ndarray]:
        """Rotation and position (m) in ground of a marker's frame at the current state."""
        return marker_pose(self.mbs, marker)

    def constraint_errors(self, q: np.ndarray, name: str) -> tuple[float, float]:
        """Position (m) and orientation (rad) error between the two frames of constraint `name`."""
        self.set_state(q)
        return frame_errors(self.mbs, *self.constraint_markers[name])

    def output_positions(self, q: np.ndarray) -> dict[str, float]:
        """Position outputs (m) at coordinates q, in ground or in their `relative_to` body's frame."""
        self.set_state(q)
        return read_positions(self.mbs, self._outputs)
