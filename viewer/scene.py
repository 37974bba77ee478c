"""The 3-D scene of a model: its bodies' visual polylines and marked points, posed at every frame.

Geometry comes from the description alone (``Body.visual`` polylines, loop-constraint points,
the hand's position output), posed by the description's tree kinematics
(:func:`armrobot.models.kinematics.body_poses`) at coordinates that close every loop: the exact
affine map of the reduced plant where its check passes, else the assembly
(:class:`armrobot.plant.assembly.Assembler`), started at each frame from the one before.

Display axes (what the report shows): x the subject's right, y forward, z up, i.e. ground
(x, -z, y), as :mod:`armrobot.models.drawing` draws the top view (x, -z).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from armrobot.models.description import ModelDescription
from armrobot.models.kinematics import body_poses
from armrobot.plant import channels

if TYPE_CHECKING:  # the engine where a model is posed: drawing a scene posed elsewhere needs no Exudyn
    from armrobot.plant.system import Plant

# ground (x, y, z) -> display (x, -z, y): a proper rotation (determinant +1), so nothing is mirrored
TO_DISPLAY = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True)
class Polyline:
    """One visual polyline of a body: its name (the body's), the body it is drawn on and its points (body frame, m)."""

    body: str
    points: np.ndarray


@dataclass(frozen=True)
class Marker:
    """A marked point (m, in `body`'s frame): a loop constraint (``kind`` "loop", or "weld" for a weld such as
    the hand's on the hand rest) or the hand (``kind`` "hand")."""

    name: str
    kind: str
    body: str
    point: np.ndarray


@dataclass(frozen=True)
class Scene:
    """What is drawn of a model: polylines and markers; :meth:`pose` places them at one set of coordinates."""

    model: str
    side: str
    polylines: tuple[Polyline, ...]
    markers: tuple[Marker, ...]

    @staticmethod
    def of(desc: ModelDescription) -> "Scene":
        """The scene of `desc`: every visual polyline, every loop constraint's point on its first
        body (as the top view marks them), and the hand (the position output whose name ends in X, as the top view marks it)."""
        lines = tuple(Polyline(b.name, np.array(line, dtype=float)) for b in desc.bodies for line in b.visual)
        loops = [Marker(c.name, "weld" if c.type == "weld" else "loop", c.body_a, np.array(c.frame_a.position, dtype=float))
                 for c in desc.constraints]
        hands = [Marker("hand", "hand", o.body, np.array(o.point, dtype=float))
                 for o in desc.outputs if o.kind == "position" and o.name.endswith("X")]
        return Scene(desc.name, desc.side, lines, tuple(loops + hands[:1]))

    @property
    def sizes(self) -> list[int]:
        """Number of points of each polyline, then 1 per marker: the layout of a :meth:`pose` row."""
        return [len(p.points) for p in self.polylines] + [1] * len(self.markers)

    def pose(self, desc: ModelDescription, values: dict[str, float]) -> np.ndarray:
        """Every polyline point, then every marker, in display axes (m): (points, 3)."""
        poses = body_poses(desc, values)
        parts = [p.points @ poses[p.body][0].T + poses[p.body][1] for p in self.polylines]
        parts += [(poses[m.body][0] @ m.point + poses[m.body][1])[None, :] for m in self.markers]
        return (np.vstack(parts) if parts else np.zeros((0, 3))) @ TO_DISPLAY.T

    def frames(self, plant: Plant, coordinates: np.ndarray) -> np.ndarray:
        """:meth:`pose` at each row of `coordinates` (frames, plant.n), in plant.names order:
        (frames, points, 3); all frames at once (the tree kinematics on arrays of samples)."""
        count = len(coordinates)
        poses = body_poses(plant.description, dict(zip(plant.names, np.asarray(coordinates, dtype=float).T)))
        placed = [(p.points, poses[p.body]) for p in self.polylines] + \
                 [(m.point[None, :], poses[m.body]) for m in self.markers]
        parts = [np.broadcast_to(np.einsum("...ij,kj->...ki", R, points) + np.asarray(o)[..., None, :],
                                 (count, len(points), 3)) for points, (R, o) in placed]
        return (np.concatenate(parts, axis=1) if parts else np.zeros((count, 0, 3))) @ TO_DISPLAY.T


def exact_map(plant: Plant):
    """The reduced equations of `plant` (their exact map q(θ)) where its check passes, else None;
    derived once per plant and kept (a report poses many runs on each plant)."""
    from armrobot.plant.reduced import NotReducible, derive

    if not hasattr(plant, "_viewer_map"):
        try:
            plant._viewer_map = derive(plant.description)[0]
        except NotReducible:
            plant._viewer_map = None
    return plant._viewer_map


def full_coordinates(plant: Plant, l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    """Every coordinate of `plant` (frames, plant.n; rad, m) at robot angles `l1`, `l2` (Kinarm
    L1Ang, L2Ang, rad, one per frame): every loop closed, on the branch the defaults lie on.

    The reduced plant's exact map q = q_ref + S (θ - θ_ref) where its equivalence check passes
    (:func:`armrobot.plant.reduced.derive`), else the assembly of each frame from the previous one.
    """
    desc = plant.description
    pre = channels.robot_prefix(desc)
    values = channels.coordinates_from_angles(desc, {pre + "L1Ang": np.atleast_1d(l1), pre + "L2Ang": np.atleast_1d(l2)})
    names = list(values)
    equations = exact_map(plant)
    if equations is not None and set(equations.coordinates) == set(names) and tuple(equations.names) == tuple(plant.names):
        return equations.coordinates_at(np.column_stack([values[n] for n in equations.coordinates]))
    from armrobot.plant.assembly import Assembler

    assembler = Assembler(plant, names)
    out, guess = [], None
    for k in range(len(values[names[0]])):
        guess, _ = assembler.positions(np.array([values[n][k] for n in names]), guess)
        out.append(guess)
    return np.array(out)


def neutral_coordinates(plant: Plant) -> np.ndarray:
    """The model's neutral pose: its independent coordinates at their defaults, the loops closed (as ``draw``)."""
    from armrobot.plant.assembly import Assembler

    assembler = Assembler(plant, plant.description.independent_coordinates)
    return assembler.positions(plant.default_coordinates()[assembler.prescribed])[0]
