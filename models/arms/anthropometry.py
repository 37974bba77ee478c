"""Segment parameters of the arm from de Leva (1996), scaled to a subject.

P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia
parameters", Journal of Biomechanics 29(9):1223-1230, 1996, Table 4.
Lengths are joint-centre to joint-centre (upper arm: shoulder to elbow joint
centre; forearm: elbow to wrist joint centre; hand: wrist joint centre to the
third metacarpale, MET3). Masses are fractions of body mass; centres of mass
are fractions of segment length from the proximal end; radii of gyration are
fractions of segment length about the sagittal, transverse and longitudinal
axes through the centre of mass.

Scaling: lengths ∝ stature / reference stature (de Leva's reference subjects:
males 1741 mm, 73.0 kg; females 1735 mm, 61.9 kg), masses = fraction × body
mass, inertias = mass × (radius fraction × length)². A measured length replaces
the scaled one (and scales that segment's inertia through its length).
"""

from __future__ import annotations

from dataclasses import dataclass

from armrobot.errors import DescriptionError

REFERENCE_STATURE = {"male": 1.741, "female": 1.735}  # m


@dataclass(frozen=True)
class SegmentTable:
    """One row of de Leva's Table 4."""

    length: float          # m, reference subject
    mass_fraction: float   # of body mass
    com_fraction: float    # of length, from the proximal joint centre
    radii: tuple[float, float, float]  # sagittal, transverse, longitudinal (fractions of length)


DE_LEVA_1996 = {
    "male": {
        "upper_arm": SegmentTable(0.2817, 0.0271, 0.5772, (0.285, 0.269, 0.158)),
        "forearm": SegmentTable(0.2689, 0.0162, 0.4574, (0.276, 0.265, 0.121)),
        "hand": SegmentTable(0.0862, 0.0061, 0.7900, (0.628, 0.513, 0.401)),
    },
    "female": {
        "upper_arm": SegmentTable(0.2751, 0.0255, 0.5754, (0.278, 0.260, 0.148)),
        "forearm": SegmentTable(0.2643, 0.0138, 0.4559, (0.261, 0.257, 0.094)),
        "hand": SegmentTable(0.0780, 0.0056, 0.7474, (0.531, 0.454, 0.335)),
    },
}
SEGMENTS = ("upper_arm", "forearm", "hand")
LIMITS = {"height": 3.0, "mass": 400.0}  # m, kg: exclusive upper bounds of a subject (the lower is 0)


@dataclass(frozen=True)
class Segment:
    """A scaled segment: length (m), mass (kg), COM distance from proximal joint (m),
    principal moments of inertia about the COM (kg·m²: sagittal, transverse, longitudinal)."""

    length: float
    mass: float
    com: float
    inertia: tuple[float, float, float]


@dataclass(frozen=True)
class Subject:
    """A subject: sex, stature (m), body mass (kg) and optional measured lengths (m) by segment."""

    sex: str = "male"
    height: float = 1.82
    mass: float = 82.0
    lengths: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if self.sex not in DE_LEVA_1996:
            raise DescriptionError(f"subject: sex must be one of {sorted(DE_LEVA_1996)}, got {self.sex!r}")
        for name, value, unit in (("height", self.height, "m"), ("mass", self.mass, "kg")):
            high = LIMITS[name]
            if not (isinstance(value, (int, float)) and 0 < value < high):
                raise DescriptionError(f"subject: {name} {value!r} {unit} is outside its range 0 < {name} < {high:g} "
                                       f"{unit} (--{name})")
        for seg, value in self.lengths:
            if seg not in SEGMENTS:
                raise DescriptionError(f"subject: unknown segment {seg!r} (known: {', '.join(SEGMENTS)})")
            if not 0.02 < value < 1.0:
                raise DescriptionError(f"subject: {seg} length out of range: {value!r} m")


def segment(subject: Subject, name: str) -> Segment:
    """The scaled parameters of segment `name` for `subject`."""
    row = DE_LEVA_1996[subject.sex][name]
    measured = dict(subject.lengths)
    length = measured.get(name, row.length * subject.height / REFERENCE_STATURE[subject.sex])
    mass = row.mass_fraction * subject.mass
    return Segment(length, mass, row.com_fraction * length, tuple(mass * (r * length) ** 2 for r in row.radii))
