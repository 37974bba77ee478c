"""Mirror a description to the other side (left ↔ right) across the sagittal plane.

The reflection S = diag(-1, 1, 1) (ground X is the subject's right) is applied
to every body's geometry and every frame (R -> S R S keeps rotations proper).
Rotation axes, being pseudo-vectors, map to -S a so that each coordinate keeps
its anatomical sense (flexion stays positive); translation axes map to S a.
A global segment angle a becomes pi - a.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .description import ModelDescription
from .interfaces import Frame, as_matrix3, as_vector3
from .joints import ROTATION, Joint
from .parts import Body

S = np.diag([-1.0, 1.0, 1.0])
OTHER_SIDE = {"right": "left", "left": "right"}


def _v(v) -> tuple[float, float, float]:
    return as_vector3(S @ np.asarray(v, dtype=float))


def _frame(f: Frame) -> Frame:
    return Frame(_v(f.position), as_matrix3((S @ f.R @ S).tolist()))


def _body(b: Body) -> Body:
    return replace(b, com=_v(b.com), inertia=as_matrix3((S @ b.I @ S).tolist()),
                   frames={k: _frame(f) for k, f in b.frames.items()},
                   visual=tuple(tuple(_v(p) for p in line) for line in b.visual))


def _joint(j: Joint) -> Joint:
    coords = tuple(replace(c, axis=as_vector3((-S if c.kind == ROTATION else S) @ np.asarray(c.axis)))
                   for c in j.coordinates)
    return replace(j, parent_frame=_frame(j.parent_frame), child_frame=_frame(j.child_frame), coordinates=coords)


def mirror(desc: ModelDescription) -> ModelDescription:
    """The same model for the other side; mirroring twice gives back `desc`."""
    outputs = []
    for o in desc.outputs:
        if o.kind == "position":
            o = replace(o, point=_v(o.point))
        elif o.kind == "angle" and o.global_angle:
            o = replace(o, offset=float(np.pi - o.offset), terms={k: -v for k, v in o.terms.items()})
        outputs.append(o)
    return replace(
        desc, side=OTHER_SIDE[desc.side], bodies=tuple(_body(b) for b in desc.bodies),
        joints=tuple(_joint(j) for j in desc.joints),
        constraints=tuple(replace(c, frame_a=_frame(c.frame_a), frame_b=_frame(c.frame_b)) for c in desc.constraints),
        outputs=tuple(outputs), gravity=_v(desc.gravity))
