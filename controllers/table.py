"""Sampled tables of a controller: references and torques, linear between samples.

A table has strictly increasing times (s) and named columns by variable name
(``robot.motor1.phi`` rad, ``robot.motor1.w`` rad/s, ``robot.motor1.tau`` N·m, …).
Between samples values are linear, outside them the end samples are held — the
same rule (``numpy.interp``) in the Python controllers and the controller FMUs' C code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from armrobot.data import csvfile
from armrobot.data.files import read_trial
from armrobot.data.trial import check_samples
from armrobot.errors import ArmrobotError
from armrobot.plant.motion import DEFAULT_CUTOFF_HZ, differentiate

MOTORS = ("motor1", "motor2")
KINARM_ANGLES = {"motor1": "L1Ang", "motor2": "L2Ang"}


@dataclass(frozen=True)
class Table:
    """Times (s) and columns by variable name, equally long; `source` (the file it was read
    from, or a label) starts its messages."""

    times: np.ndarray
    columns: dict[str, np.ndarray]
    source: str = field(default="controller table", compare=False)

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise ArmrobotError(f"{self.source}: times must be finite and strictly increasing")
        for name, values in self.columns.items():
            v = np.asarray(values, dtype=float)
            if v.shape != t.shape:
                raise ArmrobotError(f"{self.source}: column {name!r} must have {t.size} samples, has {v.size}")
            check_samples(self.source, name, v, t)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "columns", {k: np.asarray(v, dtype=float) for k, v in self.columns.items()})

    def value(self, name: str, t: float) -> float:
        """Column `name` at time `t` (s), linear between samples, end samples held."""
        return float(np.interp(t, self.times, self.columns[name]))

    def get(self, name: str, t: float, default: float = 0.0) -> float:
        """Column `name` at `t`, or `default` when the table has no such column."""
        return self.value(name, t) if name in self.columns else default


def reference_from_trial(path: str | Path, feedforward: str | Path | None = None,
                         cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> Table:
    """A motor reference from a trial file: its recorded angles (Kinarm L1Ang, L2Ang, rad),
    its recorded rates (or the smoothing spline's when it has none) and, optionally, the
    torques of a CSV written by ``armrobot inverse`` (``motorN_torque``, N·m) as feedforward."""
    trial = read_trial(path)
    columns = {}
    for m, angle in KINARM_ANGLES.items():
        q = trial.side_channel(angle)
        rate = angle.replace("Ang", "Vel")
        columns[f"robot.{m}.phi"] = q
        columns[f"robot.{m}.w"] = trial.side_channel(rate) if trial.has(rate) else differentiate(trial.time, q,
                                                                                                  cutoff_hz)[1]
    if feedforward is not None:
        torques = torque_table(feedforward)
        for m in MOTORS:
            name = f"robot.{m}.tau"
            if name not in torques.columns:
                raise ArmrobotError(f"{feedforward}: no {m}_torque column for the feedforward")
            columns[name] = np.interp(trial.time, torques.times, torques.columns[name])
    return Table(trial.time, columns, str(path))


def minimum_jerk_reference(start: tuple[float, float], goal: tuple[float, float], duration: float = 1.0,
                           rate_hz: float = 1000.0, side: str = "right") -> Table:
    """A minimum-jerk reach from (shoulder, elbow) `start` to `goal` (rad) as a motor reference."""
    from armrobot.data.reach import kinarm_reach
    from armrobot.data.trial import channel

    reach = kinarm_reach(tuple(np.degrees([start[0], goal[0]])), tuple(np.degrees([start[1], goal[1]])),
                         duration, rate_hz, side)
    columns = {}
    for m, angle in KINARM_ANGLES.items():
        columns[f"robot.{m}.phi"] = reach[channel(side, angle)]
        columns[f"robot.{m}.w"] = reach[channel(side, angle.replace("Ang", "Vel"))]
    return Table(reach["time"], columns)


def joined(first: Table, second: Table) -> Table:
    """`second` after `first`: its times shifted to start at `first`'s end, its first sample
    (equal to `first`'s last, as for consecutive reaches) dropped; the columns of both."""
    if set(first.columns) != set(second.columns):
        raise ArmrobotError("controller tables to join must have the same columns")
    times = np.concatenate([first.times, first.times[-1] + (second.times[1:] - second.times[0])])
    return Table(times, {k: np.concatenate([v, second.columns[k][1:]]) for k, v in first.columns.items()})


def torque_table(path: str | Path) -> Table:
    """Torques by input name from a CSV of ``armrobot inverse`` or the verification chain:
    ``motorN_torque`` → ``robot.motorN.tau``, ``arm.<coordinate>.torque`` → ``arm.<coordinate>.tau``;
    columns already named ``….tau`` are taken as they are; other columns are ignored."""
    trial = csvfile.read(path)
    columns = {}
    for name, values in trial.channels.items():
        if name.endswith(".tau"):
            columns[name] = values
        elif name in (f"{m}_torque" for m in MOTORS):
            columns[f"robot.{name[:-len('_torque')]}.tau"] = values
        elif name.startswith("arm.") and name.endswith(".torque"):
            columns[name[:-len(".torque")] + ".tau"] = values
        else:
            continue
        check_samples(str(path), name, np.asarray(values, dtype=float), trial.time)  # the file's own column name
    if not columns:
        raise ArmrobotError(f"{path}: no torque columns (motor1_torque, …, arm.<coordinate>.torque or ….tau)")
    return Table(trial.time, columns, str(path))
