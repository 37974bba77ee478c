"""The model description: the single source of truth for plant, FMUs and exports.

A description is plain data (JSON): bodies, tree joints with their coordinates,
loop constraints, actuators and named outputs, plus the DOF the author intends.
:func:`load` validates a file against ``schema.json`` and then checks that every
name it references exists; errors name the file and the field.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

import numpy as np

from armrobot.errors import DescriptionError, write_file

from .constraints import CoordinateCoupler, LoopConstraint
from .forces import Actuator, JointFriction, PassiveMoment
from .interfaces import GROUND, Vector3, as_vector3
from .joints import JOINT_TYPES, Coordinate, Joint
from .parts import Body
from .sensors import Output


@dataclass(frozen=True)
class ModelDescription:
    """A complete, validated model description (SI units, angles in rad)."""

    name: str
    side: str
    intended_dof: int
    bodies: tuple[Body, ...]
    joints: tuple[Joint, ...]
    constraints: tuple[LoopConstraint, ...] = ()
    actuators: tuple[Actuator, ...] = ()
    passive_moments: tuple[PassiveMoment, ...] = ()
    frictions: tuple[JointFriction, ...] = ()
    outputs: tuple[Output, ...] = ()
    # angle maps that are zero (mod 2π) on the intended branch of the loops, e.g. a
    # parallelogram copying an angle; assembly rejects solutions that break one
    branch_checks: tuple[Output, ...] = ()
    independent_coordinates: tuple[str, ...] = ()
    gravity: Vector3 = (0.0, -9.81, 0.0)
    assembly_tolerance: float = 1e-10
    metadata: dict = field(default_factory=dict)
    couplers: tuple[CoordinateCoupler, ...] = ()  # linear coordinate couplings (one constraint each)
    source: str = field(default="", compare=False)  # file it was read from, for messages

    @property
    def label(self) -> str:
        """The model's name with the file it came from, for messages."""
        return f"{self.name} ({self.source})" if self.source else self.name

    # -- look-ups -------------------------------------------------------
    def body(self, name: str) -> Body:
        """The body called `name`."""
        return next(b for b in self.bodies if b.name == name)

    def output(self, name: str) -> Output:
        """The output called `name`."""
        for o in self.outputs:
            if o.name == name:
                return o
        raise DescriptionError(f"model {self.name!r}: no output named {name!r}")

    def actuator(self, name: str) -> Actuator:
        """The actuator called `name`."""
        for a in self.actuators:
            if a.name == name:
                return a
        raise DescriptionError(f"model {self.name!r}: no actuator named {name!r}")

    @property
    def coordinates(self) -> tuple[Coordinate, ...]:
        """All coordinates, in joint order."""
        return tuple(c for j in self.joints for c in j.coordinates)

    def coordinate(self, name: str) -> Coordinate:
        """The coordinate called `name`."""
        for c in self.coordinates:
            if c.name == name:
                return c
        raise DescriptionError(f"model {self.name!r}: no coordinate named {name!r}")

    def with_defaults(self, values: dict[str, float]) -> "ModelDescription":
        """A copy whose coordinate defaults are replaced by `values` (rad or m)."""
        unknown = set(values) - {c.name for c in self.coordinates}
        if unknown:
            raise DescriptionError(f"model {self.name!r}: unknown coordinate(s) {sorted(unknown)}")
        joints = tuple(replace(j, coordinates=tuple(replace(c, default=float(values.get(c.name, c.default)))
                                                    for c in j.coordinates)) for j in self.joints)
        return replace(self, joints=joints)

    # -- serialisation --------------------------------------------------
    def to_dict(self) -> dict:
        """JSON form; :func:`from_dict` reads it back to an equal description."""
        out = {
            "name": self.name, "side": self.side, "intended_dof": self.intended_dof,
            "gravity": list(self.gravity), "assembly_tolerance": self.assembly_tolerance,
            "independent_coordinates": list(self.independent_coordinates), "metadata": self.metadata,
            "bodies": [b.to_dict() for b in self.bodies], "joints": [j.to_dict() for j in self.joints],
            "constraints": [c.to_dict() for c in self.constraints],
            "actuators": [a.to_dict() for a in self.actuators],
            "passive_moments": [m.to_dict() for m in self.passive_moments],
            "frictions": [f.to_dict() for f in self.frictions],
            "outputs": [o.to_dict() for o in self.outputs],
            "branch_checks": [o.to_dict() for o in self.branch_checks],
        }
        if self.couplers:  # only when there are some: files without couplers keep their form
            out["couplers"] = [c.to_dict() for c in self.couplers]
        return out


# Read at import: an FMU's unpacked copy of this package may be deleted while it runs.
_SCHEMA = json.loads(resources.files("armrobot.models").joinpath("schema.json").read_text())


def _schema() -> dict:
    return _SCHEMA


def _field_path(error) -> str:
    """Where a jsonschema.ValidationError is, as ``joints[0].coordinates``."""
    path = "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in error.absolute_path)
    return path.lstrip(".") or "(top level)"


def from_dict(d: dict, source: str = "<description>", schema: bool = True) -> ModelDescription:
    """Validate a JSON-like dict and build the description; errors name `source` and the field.

    `schema` False skips the JSON-schema check (about 20 ms), for a dict known to be one this
    package wrote from a checked description (e.g. an FMU's embedded copy, unchanged); the
    construction rules are checked either way."""
    if schema:
        import jsonschema  # here: a process that only reads descriptions it wrote need not load it

        validator = jsonschema.Draft202012Validator(_schema())
        errors = sorted(validator.iter_errors(d), key=lambda e: list(e.absolute_path))
        if errors:
            e = errors[0]
            raise DescriptionError(f"{source}: field {_field_path(e)}: {e.message}")
    for i, j in enumerate(d["joints"]):
        need = len(JOINT_TYPES[j["type"]].motions)
        have = len(j.get("coordinates", []))
        if have != need:
            raise DescriptionError(f"{source}: field joints[{i}].coordinates: a {j['type']} joint needs "
                                   f"{need} coordinate(s), got {have}")
    desc = ModelDescription(
        name=d["name"], side=d["side"], intended_dof=int(d["intended_dof"]),
        bodies=tuple(Body.from_dict(b) for b in d["bodies"]),
        joints=tuple(Joint.from_dict(j) for j in d["joints"]),
        constraints=tuple(LoopConstraint.from_dict(c) for c in d.get("constraints", [])),
        couplers=tuple(CoordinateCoupler.from_dict(c) for c in d.get("couplers", [])),
        actuators=tuple(Actuator.from_dict(a) for a in d.get("actuators", [])),
        passive_moments=tuple(PassiveMoment.from_dict(m) for m in d.get("passive_moments", [])),
        frictions=tuple(JointFriction.from_dict(f) for f in d.get("frictions", [])),
        outputs=tuple(Output.from_dict(o) for o in d.get("outputs", [])),
        branch_checks=tuple(Output.from_dict({**o, "kind": "angle"}) for o in d.get("branch_checks", [])),
        independent_coordinates=tuple(d.get("independent_coordinates", [])),
        gravity=as_vector3(d.get("gravity", (0.0, -9.81, 0.0))),
        assembly_tolerance=float(d.get("assembly_tolerance", 1e-10)),
        metadata=dict(d.get("metadata", {})),
        source=source if source != "<description>" else "",
    )
    check_references(desc, source)
    return desc


def _check_tree(desc: ModelDescription, fail) -> None:
    """The joints form a tree rooted at ground: no body is its own parent or the child of two
    joints (a loop closes with a constraint), and every joint's parent leads back to ground."""
    parent_joint: dict[str, int] = {}
    for i, j in enumerate(desc.joints):
        if j.parent == j.child:
            fail(f"joints[{i}]", f"body {j.child!r} is its own parent")
        if j.child in parent_joint:
            fail(f"joints[{i}].child", f"body {j.child!r} is the child of two joints, {desc.joints[parent_joint[j.child]].name!r} "
                 f"and {j.name!r}; a tree joint has one parent (close a loop with a constraint)")
        parent_joint[j.child] = i
    for i, j in enumerate(desc.joints):
        seen, body = [j.child], j.parent
        while body != GROUND and body in parent_joint:
            if body in seen:
                fail(f"joints[{i}].parent", f"the joints form a cycle without ground: {' <- '.join(seen + [body])}")
            seen.append(body)
            body = desc.joints[parent_joint[body]].parent


def _check_couplers(desc: ModelDescription, fail) -> None:
    """Couplers tie two different, existing, unlocked coordinates by a finite, non-zero slope."""
    by_name = {c.name: c for c in desc.coordinates}
    for i, k in enumerate(desc.couplers):
        for end in ("dependent", "independent"):
            c = by_name.get(getattr(k, end))
            if c is None:
                fail(f"couplers[{i}].{end}", f"unknown coordinate {getattr(k, end)!r}")
            if c.locked:
                fail(f"couplers[{i}].{end}", f"coordinate {c.name!r} is locked; a coupler ties two free coordinates")
        if k.dependent == k.independent:
            fail(f"couplers[{i}]", "a coupler needs two different coordinates")
        if not (np.isfinite(k.c0) and np.isfinite(k.c1)) or k.c1 == 0.0:
            fail(f"couplers[{i}]", f"c0 must be finite and c1 finite and non-zero, got {k.c0!r}, {k.c1!r}")
    dependents = [k.dependent for k in desc.couplers]
    dup = sorted({n for n in dependents if dependents.count(n) > 1})
    if dup:
        fail("couplers", f"coordinate(s) {dup} are the dependent of several couplers")


def check_references(desc: ModelDescription, source: str = "<description>") -> None:
    """Check names: unique, and every body / coordinate / output referenced exists."""
    def fail(field_name: str, msg: str) -> None:
        raise DescriptionError(f"{source}: field {field_name}: {msg}")

    bodies = [b.name for b in desc.bodies]
    for i, b in enumerate(desc.bodies):
        if not np.isfinite(b.mass) or b.mass < 0:
            fail(f"bodies[{i}].mass", f"must be a finite number >= 0, got {b.mass!r}")
        I = b.I
        if not np.all(np.isfinite(I)) or np.abs(I - I.T).max() > 1e-12 * max(1.0, np.abs(I).max()) \
                or np.linalg.eigvalsh((I + I.T) / 2).min() < -1e-12:
            fail(f"bodies[{i}].inertia", "must be a finite, symmetric, positive semi-definite matrix")
        for name, f in b.frames.items():
            _check_frame(f, f"bodies[{i}].frames.{name}", fail)
    if not np.all(np.isfinite(desc.gravity)):
        fail("gravity", "must be finite")
    for i, j in enumerate(desc.joints):
        _check_frame(j.parent_frame, f"joints[{i}].parent_frame", fail)
        _check_frame(j.child_frame, f"joints[{i}].child_frame", fail)
        for k, c in enumerate(j.coordinates):
            if np.linalg.norm(c.axis) < 1e-9 or not np.all(np.isfinite(c.axis)):
                fail(f"joints[{i}].coordinates[{k}].axis", "must be a finite, non-zero vector")
            if c.range is not None and not c.range[0] < c.range[1]:
                fail(f"joints[{i}].coordinates[{k}].range", f"lower bound must be below the upper, got {list(c.range)}")
    for i, c in enumerate(desc.constraints):
        _check_frame(c.frame_a, f"constraints[{i}].frame_a", fail)
        _check_frame(c.frame_b, f"constraints[{i}].frame_b", fail)
    for kind, names in (("bodies", bodies), ("joints", [j.name for j in desc.joints]),
                        ("constraints", [c.name for c in desc.constraints + desc.couplers]),
                        ("coordinates", [c.name for c in desc.coordinates]),
                        ("actuators", [a.name for a in desc.actuators]),
                        ("passive_moments", [m.name for m in desc.passive_moments]),
                        ("frictions", [f.name for f in desc.frictions]),
                        ("outputs", [o.name for o in desc.outputs])):
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            fail(kind, f"duplicate name(s) {dup}")
    if GROUND in bodies:
        fail("bodies", f"{GROUND!r} is reserved for the ground frame")
    known = set(bodies) | {GROUND}
    for i, j in enumerate(desc.joints):
        for end in ("parent", "child"):
            if getattr(j, end) not in known:
                fail(f"joints[{i}].{end}", f"unknown body {getattr(j, end)!r}")
        if j.child == GROUND:
            fail(f"joints[{i}].child", "ground cannot be a joint's child")
    _check_tree(desc, fail)
    for i, c in enumerate(desc.constraints):
        for end in ("body_a", "body_b"):
            if getattr(c, end) not in known:
                fail(f"constraints[{i}].{end}", f"unknown body {getattr(c, end)!r}")
        if c.body_a == c.body_b:
            fail(f"constraints[{i}]", "a loop constraint needs two different bodies")
    coords = {c.name for c in desc.coordinates}
    _check_couplers(desc, fail)
    for i, a in enumerate(desc.actuators):
        if a.coordinate not in coords:
            fail(f"actuators[{i}].coordinate", f"unknown coordinate {a.coordinate!r}")
    for kind, elements in (("passive_moments", desc.passive_moments), ("frictions", desc.frictions)):
        for i, m in enumerate(elements):
            if m.coordinate not in coords:
                fail(f"{kind}[{i}].coordinate", f"unknown coordinate {m.coordinate!r}")
    outputs = {o.name for o in desc.outputs}
    for i, a in enumerate(desc.actuators):
        if a.conjugate_output and a.conjugate_output not in outputs:
            fail(f"actuators[{i}].conjugate_output", f"unknown output {a.conjugate_output!r}")
    actuators = {a.name for a in desc.actuators}
    for i, o in enumerate(desc.outputs):
        if o.kind == "position" and o.body not in known:
            fail(f"outputs[{i}].body", f"unknown body {o.body!r}")
        if o.kind == "position" and o.relative_to is not None and o.relative_to not in known:
            fail(f"outputs[{i}].relative_to", f"unknown body {o.relative_to!r}")
        pool = actuators if o.kind == "torque" else coords
        for t in o.terms:
            if o.kind != "position" and t not in pool:
                fail(f"outputs[{i}].terms", f"unknown {'actuator' if o.kind == 'torque' else 'coordinate'} {t!r}")
    for i, o in enumerate(desc.branch_checks):
        for t in o.terms:
            if t not in coords:
                fail(f"branch_checks[{i}].terms", f"unknown coordinate {t!r}")
    for n in desc.independent_coordinates:
        if n not in coords:
            fail("independent_coordinates", f"unknown coordinate {n!r}")
    from .rules import check_planar_loops  # rules reads descriptions: imported here, not at the top
    check_planar_loops(desc, fail)


LONGEST_OFFSET = 3.0  # m: a Kinarm with an arm spans about a metre; an offset this long looks like mm


def _check_scale(desc: ModelDescription, source: str) -> None:
    """Warn (ArmrobotWarning naming `source`) when a frame lies farther than :data:`LONGEST_OFFSET`
    from its body's origin or joint: lengths in mm read as m make every torque ~10⁵-10⁶ times too big."""
    import warnings

    from armrobot.errors import ArmrobotWarning

    offsets = [(f"bodies[{i}].frames.{n}", f.p) for i, b in enumerate(desc.bodies) for n, f in b.frames.items()]
    offsets += [(f"bodies[{i}].com", np.asarray(b.com, dtype=float)) for i, b in enumerate(desc.bodies)]
    offsets += [(f"joints[{i}].{end}", getattr(j, end).p) for i, j in enumerate(desc.joints)
                for end in ("parent_frame", "child_frame")]
    where, farthest = max(offsets, key=lambda o: float(np.linalg.norm(o[1])), default=("", np.zeros(3)))
    length = float(np.linalg.norm(farthest))
    if length > LONGEST_OFFSET:
        warnings.warn(f"{source}: field {where} lies {length:g} m from its body's origin, long for a Kinarm and an "
                      "arm (about 1 m): are the lengths in mm? (descriptions are in m)", ArmrobotWarning, stacklevel=2)


def read_json_object(path: str | Path) -> dict:
    """The JSON object in file `path`; unreadable files and other JSON values raise a DescriptionError."""
    path = Path(path)
    try:
        d = json.loads(path.read_text())
    except OSError as e:
        raise DescriptionError(f"{path}: cannot read: {e.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        # json's messages ending in "at" expect the position after them
        where = (f": {e.msg}{'' if e.msg.endswith(' at') else ' at'} line {e.lineno}, column {e.colno}"
                 if isinstance(e, json.JSONDecodeError) else "")
        raise DescriptionError(f"{path}: not valid JSON{where}") from None
    except RecursionError:
        raise DescriptionError(f"{path}: not valid JSON here: arrays or objects nested too deep for the reader "
                               "(a description nests a few levels)") from None
    except ValueError:  # Python's limit on an integer's digits
        raise DescriptionError(f"{path}: not valid JSON here: a number of more than {sys.get_int_max_str_digits()} "
                               "digits") from None
    if not isinstance(d, dict):
        raise DescriptionError(f"{path}: field (top level): expected a JSON object")
    return d


def _check_frame(frame, where: str, fail) -> None:
    R = frame.R
    if not np.all(np.isfinite(frame.p)) or not np.all(np.isfinite(R)):
        fail(where, "must be finite")
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
        fail(f"{where}.rotation", "must be a proper rotation matrix (orthonormal, determinant +1)")


def load(path: str | Path) -> ModelDescription:
    """Read and validate a description file (JSON); warn when its lengths look like mm."""
    desc = from_dict(read_json_object(path), str(path))
    _check_scale(desc, str(path))
    return desc


def save(desc: ModelDescription, path: str | Path, force: bool = False) -> None:
    """Write `desc` as JSON (:func:`armrobot.errors.write_file`: an existing file is kept unless
    `force`, missing folders are created, the file is complete or absent)."""
    text = json.dumps(desc.to_dict(), indent=1) + "\n"
    write_file(path, lambda temporary: temporary.write_text(text), force)
