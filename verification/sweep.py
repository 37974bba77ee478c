"""Parameter sweeps: the verification pipeline over a grid of model variants (``armrobot sweep``).

A sweep file (JSON) names the trials and a grid::

    {"trials": ["my_session/"],              # files or folders; default: the bundled set
     "conditions": [1, 2],                   # default: all four
     "model": "kinarm-exo", "robot": "own",  # as verify --model / --robot
     "grid": {"robot.L1": [0.28, 0.30],      # a parameter of the robot the trial runs on
              "subject.height": [1.65, 1.82], "subject.mass": [60, 82], "subject.sex": ["male"],
              "friction.motor1.viscous": [0.0, 0.03], "friction.motor2.coulomb": [0.0, 0.05]}}

Every point of the grid (the Cartesian product of its lists, in the file's order) is a
:class:`Variant` of the nominal model: robot parameters laid over the trial's own set
(or the bundled one), the subject's sex, stature (m) and mass (kg) for the arm, joint
friction on the motors (N·m·s/rad, N·m). Each point × trial is one job of
:mod:`.batch` (local processes or Dask, pure and retried), and the results are one table.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from armrobot.errors import ArmrobotError, write_file
from armrobot.models.arms.anthropometry import Subject
from armrobot.models.description import ModelDescription, read_json_object
from armrobot.models.forces import JointFriction
from armrobot.names import did_you_mean

from . import batch
from .verification import TrialResult, check_robot, crashed_trial, evaluate

SUBJECT_FIELDS = {"sex": str, "height": float, "mass": float}
FRICTION_KINDS = ("viscous", "coulomb")
MOTORS = ("motor1", "motor2")
SPEC_KEYS = {"trials", "conditions", "model", "robot", "grid", "_comment"}


@dataclass(frozen=True)
class Variant:
    """One grid point: changes to a trial's nominal model, by variable name (see the module)."""

    values: tuple[tuple[str, object], ...] = ()

    @classmethod
    def of(cls, variant: "Variant | dict | None") -> "Variant":
        """A Variant from a dict of grid values (or None: no change)."""
        if isinstance(variant, Variant):
            return variant
        return cls(tuple((variant or {}).items()))

    def _group(self, prefix: str) -> dict:
        return {k[len(prefix):]: v for k, v in self.values if k.startswith(prefix)}

    def robot_parameters(self, parameters: dict | None) -> dict | None:
        """`parameters` (None: the bundled set) with this point's robot parameters laid over it."""
        changes = self._group("robot.")
        if not changes:
            return parameters
        return {**(parameters or {}), **changes}

    def subject(self, base: Subject | None) -> Subject | None:
        """`base` (None: the default subject) with this point's sex, stature and mass."""
        changes = self._group("subject.")
        if not changes:
            return base
        base = base or Subject()
        return Subject(changes.get("sex", base.sex), float(changes.get("height", base.height)),
                       float(changes.get("mass", base.mass)), base.lengths)

    def with_friction(self, desc: ModelDescription) -> ModelDescription:
        """`desc` with this point's joint friction on the robot's motors (none asked: unchanged)."""
        friction = self._group("friction.")
        if not friction:
            return desc
        pre = "robot." if any(a.name == "robot.motor1" for a in desc.actuators) else ""
        added = tuple(JointFriction(f"{pre}{m}_friction", desc.actuator(pre + m).coordinate,
                                    float(friction.get(f"{m}.viscous", 0.0)), float(friction.get(f"{m}.coulomb", 0.0)))
                      for m in MOTORS if any(f"{m}.{k}" in friction for k in FRICTION_KINDS))
        return replace(desc, frictions=desc.frictions + added)


@dataclass
class SweepSpec:
    """A checked sweep file: trial paths, conditions, robot choice and the grid (name -> values)."""

    trials: list[str] | None  # None: the bundled synthetic set
    conditions: tuple[int, ...]
    model: str
    robot: str
    grid: dict[str, list] = field(default_factory=dict)

    def points(self) -> list[dict]:
        """The grid's points (dicts name -> value), in the file's order."""
        names = list(self.grid)
        return [dict(zip(names, values)) for values in itertools.product(*(self.grid[n] for n in names))]


def _check_name(where: str, name: str, values) -> None:
    """Refuse a grid variable that is not robot.X, subject.sex|height|mass or friction.motorN.viscous|coulomb."""
    if not isinstance(values, list) or not values:
        raise ArmrobotError(f"{where}: grid {name!r}: expected a non-empty list of values")
    part, _, rest = name.partition(".")
    if part == "robot" and rest:
        kinds = (int, float)
    elif part == "subject" and rest in SUBJECT_FIELDS:
        kinds = (str,) if rest == "sex" else (int, float)
    elif part == "friction" and rest in {f"{m}.{k}" for m in MOTORS for k in FRICTION_KINDS}:
        kinds = (int, float)
    else:
        raise ArmrobotError(f"{where}: grid {name!r}: expected robot.<parameter>, subject.sex|height|mass or "
                            f"friction.motor1|motor2.viscous|coulomb")
    for v in values:
        if isinstance(v, bool) or not isinstance(v, kinds) or (kinds != (str,) and not math.isfinite(v)):
            raise ArmrobotError(f"{where}: grid {name!r}: value {v!r} is not a "
                                f"{'name' if kinds == (str,) else 'finite number'}")


def read_spec(path: str | Path) -> SweepSpec:
    """Read and check a sweep file; errors name the file and the field."""
    raw = read_json_object(path)
    where = str(path)
    unknown = sorted(set(raw) - SPEC_KEYS)
    if unknown:
        raise ArmrobotError(f"{where}: unknown field(s) {unknown}; expected {sorted(SPEC_KEYS - {'_comment'})}")
    grid = raw.get("grid", {})
    if not isinstance(grid, dict):
        raise ArmrobotError(f"{where}: grid: expected an object of variable -> list of values")
    for name, values in grid.items():
        _check_name(where, name, values)
    trials = raw.get("trials")  # no field: the bundled synthetic set; an empty list: refused
    if trials is not None and (not isinstance(trials, list) or not all(isinstance(t, str) for t in trials)):
        raise ArmrobotError(f"{where}: trials: expected a list of file or folder names")
    if trials == []:
        raise ArmrobotError(f"{where}: trials: an empty list; name trial files or folders, or leave the field out "
                            "for the bundled synthetic set")
    conditions = raw.get("conditions", [1, 2, 3, 4])
    if not isinstance(conditions, list) or not conditions or not set(conditions) <= {1, 2, 3, 4}:
        raise ArmrobotError(f"{where}: conditions: expected a list of numbers from 1 to 4")
    model, robot = str(raw.get("model", "kinarm-exo")), str(raw.get("robot", "own"))
    _check_robot_names(where, grid, model, robot)
    _check_values(where, grid, model, robot)
    base = Path(path).parent  # trial paths are relative to the sweep file
    return SweepSpec(None if trials is None else [str(base / t) for t in trials], tuple(conditions), model, robot,
                     grid)


def _check_robot_names(where: str, grid: dict, model: str, robot: str) -> None:
    """Refuse, before any trial runs, a model / robot field that names no bundled robot and a
    grid robot.<name> that is not a parameter of the robot(s) the trials can run on (with
    ``robot: own``: the files' own 4-link robot or `model`), suggesting close names."""
    from armrobot.models import library
    from armrobot.models.robots import kinarm_exo_4link

    if model not in library.ROBOTS:
        raise ArmrobotError(f"{where}: model {model!r}: expected a bundled robot ({', '.join(library.ROBOTS)})")
    check_robot(robot, f"{where}: robot")
    robots = [kinarm_exo_4link.NAME, model] if robot == "own" else [robot]
    robots = list(dict.fromkeys(robots))
    known = set().union(*(library.ROBOTS[r].SPECS for r in robots))
    for name in grid:
        part, _, rest = name.partition(".")
        if part == "robot" and rest not in known:
            hint = did_you_mean(rest, known, "robot.")
            raise ArmrobotError(f"{where}: grid {name!r}: {rest!r} is not a parameter of {' or '.join(robots)} "
                                f"(`armrobot params {robots[0]}` lists them){hint}")


def _check_values(where: str, grid: dict, model: str, robot: str) -> None:
    """Refuse, before the first run, a grid value no run could take, naming the variable and the
    value: negative friction, a subject out of range, a robot parameter outside its allowed range;
    then every point's bundled robot (`robot`, or `model` for files without parameters) is built,
    so a combination that breaks its construction (e.g. a dead centre) is refused too. (The files'
    own parameter sets, ``robot: own``, are checked per trial, with their recorded motion.)"""
    from armrobot.errors import DescriptionError
    from armrobot.models import library
    from armrobot.models.robots import kinarm_exo_4link

    robots = [kinarm_exo_4link.NAME, model] if robot == "own" else [robot]
    for name, values in grid.items():
        part, _, rest = name.partition(".")
        for v in values:
            if part == "friction" and v < 0:
                raise ArmrobotError(f"{where}: grid {name!r}: value {v!r} is negative; friction takes energy out "
                                    "(viscous N·m·s/rad, coulomb N·m, both >= 0)")
            if part == "subject":
                try:
                    Subject(**{rest: v})
                except DescriptionError as e:
                    raise ArmrobotError(f"{where}: grid {name!r}: value {v!r}: {str(e).removeprefix('subject: ')}"
                                        ) from None
            for r in (r for r in robots if part == "robot" and rest in library.ROBOTS[r].SPECS):
                spec = library.ROBOTS[r].SPECS[rest]
                if not spec.low <= v <= spec.high:
                    raise ArmrobotError(f"{where}: grid {name!r}: value {v:g} {spec.unit} is outside the allowed range "
                                        f"{spec.range_text()} of {r}'s {rest} ({spec.description})")
    bundled = model if robot == "own" else robot
    names = [n for n in grid if n.startswith("robot.") and n[len("robot."):] in library.ROBOTS[bundled].SPECS]
    for values in itertools.product(*(grid[n] for n in names)):
        point = Variant(tuple(zip(names, values)))
        try:
            library.model(bundled, "right", point.robot_parameters(None))
        except DescriptionError as e:
            shown = ", ".join(f"{n}={v}" for n, v in point.values)
            raise ArmrobotError(f"{where}: grid point ({shown}): {bundled}: {str(e).partition(': ')[2] or e}") from None


def evaluate_point(job: tuple) -> TrialResult | None:
    """One job ``(path, model, conditions, robot, point)``: a trial under one grid point (pure)."""
    path, model, conditions, robot, point = job
    return evaluate(path, model, None, conditions, None, robot=robot, variant=Variant.of(dict(point)))


def run(spec: SweepSpec, files: list[Path], processes: int = 1, dask: str | None = None,
        progress=None) -> list[tuple[dict, TrialResult]]:
    """Every (point, trial result) of the sweep, in point-then-file order (errors kept, with their message)."""
    points = spec.points()  # an empty grid gives one point, {}: the nominal model
    jobs = [(str(f), spec.model, spec.conditions, spec.robot, tuple(p.items())) for p in points for f in files]
    results = batch.run(evaluate_point, jobs, processes, dask, progress, crashed_trial)
    return [(dict(job[4]), r) for job, r in zip(jobs, results) if r is not None]


def write_table(path: Path, names: list[str], rows: list[tuple[dict, TrialResult]], force: bool = False) -> int:
    """sweep.csv: one row per point × trial × kind × joint (point index, the grid values, file,
    condition, kind, joint, rmse, pct_rmse, r); returns the number of rows."""
    index: dict[str, int] = {}
    table = []
    for point, result in rows:
        k = index.setdefault(json.dumps(point, sort_keys=True), len(index))
        table += [[k, *(point.get(n, "") for n in names), result.file, result.condition, row["kind"], row["joint"],
                   repr(row["rmse"]), repr(row["pct_rmse"]), repr(row["r"])] for row in result.rows]

    def write(temporary: Path) -> None:
        with temporary.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["point", *names, "file", "condition", "kind", "joint", "rmse", "pct_rmse", "r"])
            w.writerows(table)

    write_file(path, write, force)  # whole or not at all: an earlier sweep.csv stays until the new one is complete
    return len(table)


def summary_lines(names: list[str], rows: list[tuple[dict, TrialResult]]) -> list[str]:
    """One line per grid point and condition (conditions differ in what they run: never pooled):
    its values, the trials run, mean RMSE per kind and joint."""
    groups: dict[tuple[str, int], tuple[dict, list[TrialResult]]] = {}
    for point, result in rows:
        groups.setdefault((json.dumps(point, sort_keys=True), result.condition), (point, []))[1].append(result)
    index = {key: k for k, key in enumerate(dict.fromkeys(key for key, _ in groups))}
    lines = []
    for (key, condition), (point, results) in sorted(groups.items(), key=lambda kv: (index[kv[0][0]], kv[0][1])):
        values = ", ".join(f"{n}={point[n]}" for n in names) or "nominal"
        parts = []
        for kind, unit in (("angle", "deg"), ("torque", "N·m")):
            means = []
            for joint in ("shoulder", "elbow"):
                x = [row["rmse"] for r in results for row in r.rows if row["kind"] == kind and row["joint"] == joint]
                means.append(f"{sum(x) / len(x):.4f}" if x else "")
            if any(means):
                parts.append(f"{'verification' if kind == 'angle' else 'validation'} RMSE {' / '.join(means)} {unit}")
        lines.append(f"point {index[key]} ({values}), condition {condition}: {len(results)} trial(s); "
                     + "; ".join(parts))
    return lines
