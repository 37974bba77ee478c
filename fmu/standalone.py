"""The model data of the standalone plant FMU: ``resources/armrobot_plant.bin``, which its C
unit (``fmu/native/plant``) reads at instantiation and nothing else.

The file holds the FMU's variables and, for each side, the exact reduced plant as a REDUCED
blob (:mod:`armrobot.plant.c_plant`) with what the unit needs besides: which start angle
each θ is and the map between them, the motors' friction records, the ranges as shown in
messages, names. With the arm, every number also carries its dependence on the subject's
stature h and mass m: the arm's lengths scale with h and its masses with m, so each number
is exactly

    v = t0 + dh (t1 + dh t2) + dm (t3 + dh (t4 + dh t5)),   dh = h - h0, dm = m - m0

(h0, m0 the built subject). The coefficients come from the reduced plants derived at
h0 ± δ and m0 (+ Δ); :func:`model_data` checks them at two fresh subjects against plants
derived there and refuses (:class:`NotStandalone`) a model they do not reproduce.

Layout, all little-endian: ``ARMPLANT``, u32 format (1), u32 count of float64 values,
u32 count of string bytes, u32 FNV-1a checksum of what follows the header; the values; the strings, each NUL-terminated, referred to
by their index. The values: token, robot, arm, source file (strings); fixed structure (a
description file's FMU: side and subject fixed), has a subject; the built side (0 right,
1 left), stature (m), mass (kg); the statures allowed (m, low, high); the internal step
limit; the variables (count, then per variable its value reference, name, unit, causality,
type, tunable, role, start, has a range, low, high: see :data:`ROLES`); then per side
(right, left): available, and if so its label, the two θ names and whether each is a
rotation, the ranged coordinates (count, name and rotation each), the blob's size, where
its FORCES section starts and ends, the vector's size, the number of subject terms (0 or
5), the vector and the terms. The vector is the blob, then per θ its start angle (0 L1Ang,
1 L2Ang), offset and weight (θ = (angle - offset) / weight), per motor its friction record
(coordinate row, c0, s1, s2, smoothing), per ranged coordinate its range (rad or m).
"""

from __future__ import annotations

import math
import struct
from dataclasses import replace

import numpy as np

from armrobot.errors import ArmrobotError
from armrobot.models.arms.anthropometry import LIMITS
from armrobot.models.forces import JointFriction
from armrobot.models.joints import ROTATION
from armrobot.plant import channels
from armrobot.plant.control import affine_variables, loads_from_outputs
from armrobot.plant.c_plant import Channels, NONE, forces_section, pack, wrench_in_c
from armrobot.plant.reduced import NotReducible, ReducedEquations, derive
from armrobot.plant.reduced_plant import ReducedPlant, ReducedStepper
from armrobot.plant.system import Plant

from .unit import (HAND_OUTPUTS, MAX_INTERNAL_STEPS, SIDES, WELD, WRENCH_OUTPUTS, UnitError, Variable,
                   built_subject, description_for, motor_friction)

MODEL_FILE = "armrobot_plant.bin"
FORMAT = 1
# what each parameter is to the C unit (fmu/native/plant/model.h's ROLE_*); inputs and outputs are 0
ROLES = {"side": 1, "robot.shoulder.phi_start": 2, "robot.elbow.phi_start": 3, "robot.shoulder.w_start": 4,
         "robot.elbow.w_start": 5, "robot.friction.enabled": 6, "robot.motor1.friction.viscous": 7,
         "robot.motor1.friction.coulomb": 8, "robot.motor2.friction.viscous": 9,
         "robot.motor2.friction.coulomb": 10, "solver.step_size": 11, "solver.assembly_tolerance": 12,
         "arm.subject.height": 13, "arm.subject.mass": 14}
CAUSALITIES, TYPES = ("input", "output", "parameter"), ("real", "boolean", "string")
HEIGHT_STEP, MASS_STEP = 0.25, 10.0  # m, kg: the subjects the coefficients are derived from (about the built one)
# agreement of the coefficients with a plant derived at a fresh subject: relative, and absolute (rad, m, kg, kg·m²)
# for numbers that are zero but for the derivation's rounding noise
MATCH, NOISE_FLOOR = 1e-9, 1e-12
ANGLES = ("L1Ang", "L2Ang")


class NotStandalone(ArmrobotError):
    """The model has no standalone FMU: its FMU stays Python-hosted (the message says why)."""


class _Strings:
    """The file's string table."""

    def __init__(self):
        self.items: list[str] = []
        self.index: dict[str, int] = {}

    def __call__(self, text: str) -> int:
        if text not in self.index:
            self.index[text] = len(self.items)
            self.items.append(text)
        return self.index[text]

    def bytes(self) -> bytes:
        return b"".join(t.encode("utf-8") + b"\0" for t in self.items)


def _channels(plant: Plant, references: dict[int, Variable]) -> Channels:
    """The C plant's channels for the FMU's inputs and outputs (ids: value references)."""
    desc = plant.description
    pre = channels.robot_prefix(desc)
    vrs = {v.name: vr for vr, v in references.items()}
    inputs = []
    for vr, v in references.items():
        if v.causality == "input":
            (actuator, gain), = loads_from_outputs(plant, {v.name: 1.0}).items()
            inputs.append((vr, actuator, gain))
    affine = {name: vrs[name] for name, *_ in affine_variables(plant) if name in vrs}
    positions = {vrs[name]: pre + output for name, output in HAND_OUTPUTS.items() if name in vrs}
    wrench = tuple(vrs.get(n, NONE) for n in WRENCH_OUTPUTS)
    weld = WELD if any(i != NONE for i in wrench) else None
    covered = set(affine.values()) | set(positions) | {i for i in wrench if i != NONE}
    missing = [v.name for vr, v in references.items() if v.causality == "output" and vr not in covered]
    if missing:
        raise NotStandalone(f"{desc.label}: the C plant cannot give the output(s) {', '.join(missing)}")
    if weld and not wrench_in_c(plant, weld):
        raise NotStandalone(f"{desc.label}: the weld {weld!r} is not the only closure of an arm hanging from ground "
                            "with six free coordinates to the hand: its wrench needs the full plant")
    return Channels(inputs, affine, positions, weld, wrench)


def _side_vector(desc, references: dict[int, Variable], equations: ReducedEquations | None = None):
    """A side's vector (blob and extras, see the module docstring) of `desc` and its other
    parts: (vector, label, θ names and rotations, ranged coordinates, FORCES start and end, blob size)."""
    plant = Plant(desc)
    try:
        reduced = ReducedPlant(equations or derive(desc)[0], plant)
    except NotReducible as err:
        raise NotStandalone(str(err)) from None
    stepper = ReducedStepper(reduced, 1e-3)
    blob = np.frombuffer(pack(stepper, _channels(plant, references)), dtype="<f8").tolist()
    eq = reduced.equations
    pre = channels.robot_prefix(desc)
    start = []
    for name in eq.coordinates:
        which = [k for k, a in enumerate(ANGLES) if set(desc.output(pre + a).terms) == {name}]
        if len(which) != 1:
            raise NotStandalone(f"{desc.label}: the independent coordinate {name!r} is not one of the angles "
                                f"{pre}L1Ang, {pre}L2Ang")
        o = desc.output(pre + ANGLES[which[0]])
        start += [which[0], o.offset, o.terms[name]]
    frictions = []
    for m in ("motor1", "motor2"):
        f = motor_friction(desc, m, 0.0, 0.0)
        i, c0, s1, s2 = reduced.forces.map_of(f.coordinate)
        frictions += [i, c0, s1, s2, f.smoothing]
    ranged = [plant.coordinates[i] for i, *_ in stepper.range_checks]
    shown = [x for c in ranged for x in c.range]
    theta = [(n, desc.coordinate(n).kind == ROTATION) for n in eq.coordinates]
    at, end = forces_section(stepper)
    vector = blob + start + frictions + shown
    return vector, desc.label, theta, [(c.name, c.kind == ROTATION) for c in ranged], at, end, len(blob)


def _polynomial(samples: dict[tuple[float, float], list[float]], dh: float, dm: float) -> list[np.ndarray]:
    """t0 … t5 of the module docstring from the vectors at (dh, dm) = (0, 0), (±dh, 0), (0, dm), (±dh, dm);
    numbers equal at every sample (counts, indices, codes) get zero terms, exactly."""
    f0, fp, fm = (np.array(samples[(k * dh, 0.0)]) for k in (0, 1, -1))
    g0, gp, gm = (np.array(samples[(k * dh, dm)]) for k in (0, 1, -1))
    t1, t2 = (fp - fm) / (2 * dh), (fp - 2 * f0 + fm) / (2 * dh * dh)
    e0, ep, em = (g0 - f0) / dm, (gp - fp) / dm, (gm - fm) / dm
    t3, t4, t5 = e0, (ep - em) / (2 * dh), (ep - 2 * e0 + em) / (2 * dh * dh)
    constant = np.all(np.array(list(samples.values())) == f0, axis=0)
    return [f0] + [np.where(constant, 0.0, t) for t in (t1, t2, t3, t4, t5)]


def evaluate(terms: list[np.ndarray], dh: float, dm: float) -> np.ndarray:
    """The vector at (dh, dm), evaluated as the C unit does (model.c's model_vector)."""
    t0, t1, t2, t3, t4, t5 = terms
    if dh == 0.0 and dm == 0.0:
        return t0.copy()
    return t0 + dh * (t1 + dh * t2) + dm * (t3 + dh * (t4 + dh * t5))


def height_range(build: dict, embedded: dict) -> tuple[float, float]:
    """The statures (m) within the FMU's range [1, 2.5] for which its robot can be fitted to the
    subject (found by bisection on the model library's own check)."""
    h0 = built_subject(build).height
    mass = built_subject(build).mass

    def fits(h: float) -> bool:
        try:
            description_for(build, embedded, build["side"], h, mass)
            return True
        except ArmrobotError:
            return False

    def edge(inside: float, outside: float) -> float:
        if fits(outside):
            return outside
        for _ in range(40):
            middle = 0.5 * (inside + outside)
            inside, outside = (middle, outside) if fits(middle) else (inside, middle)
        return inside

    return edge(h0, 1.0), edge(h0, min(2.5, LIMITS["height"] - 1e-9))


def _subject_terms(build: dict, embedded: dict, side: str, references, base: list[float],
                   heights: tuple[float, float]) -> tuple[list[np.ndarray], tuple[float, float]]:
    """The side's vector's terms in the subject (see the module docstring), checked at fresh subjects
    near the built one and at the ends of the statures allowed, and those statures: `heights`
    narrowed to where the reduced plant is exact."""
    subject = built_subject(build)
    h0, m0 = subject.height, subject.mass

    def vector(h: float, m: float) -> list[float]:
        return _side_vector(description_for(build, embedded, side, h, m), references)[0]

    heights = tuple(_exact_end(vector, h0, end, m0) for end in heights)
    low, high = heights
    dh = min(HEIGHT_STEP, 0.9 * (h0 - low), 0.9 * (high - h0))
    dm = MASS_STEP if m0 + MASS_STEP <= 250.0 else -MASS_STEP
    if not dh > 1e-3:
        raise NotStandalone(f"{build['robot']}: the subject's stature {h0} m leaves no room to vary it "
                            f"(allowed [{low:.4g}, {high:.4g}] m)")
    samples = {(0.0, 0.0): base}
    for a in (-dh, 0.0, dh):
        for b in (0.0, dm):
            if (a, b) != (0.0, 0.0):
                samples[(a, b)] = vector(h0 + a, m0 + b)
    if len({len(v) for v in samples.values()}) != 1:
        raise NotStandalone(f"{build['robot']}: the reduced plant's structure changes with the subject")
    terms = _polynomial(samples, dh, dm)
    for a, b in ((0.55 * dh, -0.7 * dm), (-0.35 * dh, 1.6 * dm), (low - h0, 0.5 * dm), (high - h0, -dm)):
        fresh = np.array(vector(h0 + a, m0 + b))
        got = evaluate(terms, a, b)
        error = np.abs(got - fresh) - (MATCH * np.abs(fresh) + NOISE_FLOOR) if fresh.shape == got.shape else np.ones(1)
        if np.any(error > 0):
            k = int(np.argmax(error))
            raise NotStandalone(f"{build['robot']}: the arm's dependence on the subject is not the polynomial "
                                f"this FMU holds (value {k}: {got[k]!r} against {fresh[k]!r} at "
                                f"{h0 + a:.4g} m, {m0 + b:.4g} kg)")
    return terms, heights


def _exact_end(vector, h0: float, end: float, mass: float) -> float:
    """`end` if the reduced plant is exact there, else the stature between h0 and it where it stops
    being so (bisection)."""
    def exact(h: float) -> bool:
        try:
            vector(h, mass)
            return True
        except NotStandalone:
            return False

    if exact(end):
        return end
    inside = h0
    for _ in range(30):
        middle = 0.5 * (inside + end)
        inside, end = (middle, end) if exact(middle) else (inside, middle)
    return inside


def model_data(build: dict, references: dict[int, Variable], embedded: dict, equations: dict) -> bytes:
    """resources/armrobot_plant.bin of an FMU built with `build` (its variables `references`, its
    embedded description `embedded` and the reduced equations checked at build time
    `equations`); NotStandalone if the C unit cannot hold it. With an arm, `build` gains the
    statures allowed (``subject_heights``)."""
    strings = _Strings()
    arm = build["arm"] != "none"
    fixed = bool(build.get("source_file"))  # a description file: side and subject fixed
    subject = built_subject(build)
    heights = tuple(build.get("subject_heights") or (subject.height, subject.height))
    sides = []
    for side in SIDES:
        if fixed and side != build["side"]:
            sides.append(None)
            continue
        built = side == build["side"]
        desc = description_for(build, embedded, side, subject.height if arm else None, subject.mass if arm else None,
                               checked=True)
        part = _side_vector(desc, references, ReducedEquations.from_dict(equations) if built else None)
        terms = []
        if arm and not fixed:
            terms, heights = _subject_terms(build, embedded, side, references, part[0], heights)
        sides.append((part, terms))
    if arm and not fixed:
        build["subject_heights"] = list(heights)
    values: list[float] = [strings(build["token"]), strings(build["robot"]), strings(build["arm"]),
                           strings(build.get("source_file") or ""), float(fixed), float(arm),
                           float(SIDES.index(build["side"])), subject.height if arm else 0.0,
                           subject.mass if arm else 0.0, *heights, float(MAX_INTERNAL_STEPS)]
    values.append(len(references))
    for vr, v in references.items():
        role = ROLES.get(v.name, 0) if v.causality == "parameter" else 0
        if v.causality == "parameter" and not role:
            raise NotStandalone(f"the C unit has no parameter {v.name!r}")
        start = float(SIDES.index(v.start)) if v.kind == "string" else float(v.start or 0.0)
        values += [vr, strings(v.name), strings(v.unit), CAUSALITIES.index(v.causality), TYPES.index(v.kind),
                   float(v.tunable), role, start, float(v.low is not None),
                   0.0 if v.low is None else float(v.low), 0.0 if v.high is None else float(v.high)]
    for entry in sides:
        if entry is None:
            values.append(0.0)
            continue
        (vector, label, theta, ranged, at, end, size), terms = entry
        values += [1.0, strings(label)]
        for name, rotation in theta:
            values += [strings(name), float(rotation)]
        values.append(len(ranged))
        for name, rotation in ranged:
            values += [strings(name), float(rotation)]
        values += [size, at, end, len(vector), len(terms[1:]) if terms else 0]
        values += vector
        for t in terms[1:]:
            values += t.tolist()
    if not all(map(math.isfinite, values)):
        raise NotStandalone("the model data hold a number that is not finite")
    body = struct.pack(f"<{len(values)}d", *values) + strings.bytes()
    return b"ARMPLANT" + struct.pack("<4I", FORMAT, len(values), len(body) - 8 * len(values), checksum(body)) + body


def checksum(data: bytes) -> int:
    """The header's 32-bit FNV-1a checksum of everything after the header (model.c checks it)."""
    h = 2166136261
    for b in data:
        h = ((h ^ b) * 16777619) & 0xFFFFFFFF
    return h
