"""The in-memory trial: time (s) and named channels in SI units (rad, rad/s, N·m, m)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from armrobot.errors import TrialError

SIDES = {"right": "Right", "left": "Left"}


def channel(side: str, name: str) -> str:
    """Dexterit-E channel label, e.g. channel('right', 'L1Ang') == 'Right_L1Ang'."""
    return f"{SIDES[side]}_{name}"


@dataclass
class Trial:
    """One trial: strictly increasing `time` (s) and equally long channels (SI units: rad,
    rad/s, rad/s², N·m, m). `condition` (1–4), `target` and `segment` ('out' / 'in') say
    what the trial is, when known; `metadata` holds e.g. the robot's parameters."""

    time: np.ndarray
    channels: dict[str, np.ndarray]
    source: str = "<trial>"
    side: str = "right"
    metadata: dict = field(default_factory=dict)
    condition: int | None = None
    target: int | None = None
    segment: str | None = None

    def __post_init__(self) -> None:
        self.time = np.asarray(self.time, dtype=float)
        check_samples(self.source, "time", self.time)
        if self.time.size < 2:
            raise TrialError(f"{self.source}: needs at least 2 samples, has {self.time.size}")
        steps = np.diff(self.time)
        if np.any(steps <= 0):
            k = int(np.flatnonzero(steps <= 0)[0]) + 1
            raise TrialError(f"{self.source}: time is not strictly increasing at sample {k} (t = {self.time[k]:g} s)")
        for name, values in self.channels.items():
            values = np.asarray(values, dtype=float)
            if values.shape != self.time.shape:
                raise TrialError(f"{self.source}: channel {name!r} has {values.size} samples, time has {self.time.size}")
            self.channels[name] = values

    def get(self, name: str) -> np.ndarray:
        """Channel `name`, checked for NaN / infinite samples and, for an angle, for degrees."""
        if name not in self.channels:
            raise TrialError(f"{self.source}: missing channel {name!r}{self._side_hint(name)}")
        values = self.channels[name]
        check_samples(self.source, name, values, self.time)
        if name.endswith("Ang"):
            check_radians(self.source, name, values)
        return values

    def _side_hint(self, name: str) -> str:
        """'; …use --side left' when the missing channel exists for the other side."""
        for side, prefix in SIDES.items():
            if name.startswith(f"{prefix}_"):
                for other, other_prefix in SIDES.items():
                    twin = other_prefix + name[len(prefix):]
                    if other != side and twin in self.channels:
                        return f"; the file has {twin}: is it a {other}-side trial? (use --side {other})"
        return ""

    def side_channel(self, name: str) -> np.ndarray:
        """Channel `name` of this trial's side (e.g. 'L1Ang' -> 'Right_L1Ang')."""
        return self.get(channel(self.side, name))

    @property
    def rate(self) -> float:
        """Sample rate (Hz) from the median sample spacing."""
        return float(1.0 / np.median(np.diff(self.time)))

    def has(self, name: str) -> bool:
        """Whether the side's channel `name` exists."""
        return channel(self.side, name) in self.channels


def recorded_angles(trial: Trial) -> tuple[dict, dict | None, dict | None]:
    """(angles, rates, accelerations) of a trial's robot keyed L1Ang / L2Ang, as recorded (rad,
    rad/s, rad/s²): its side's L1Ang, L2Ang (required), L1Vel, L2Vel and L1Acc, L2Acc (None when
    the pair is not there)."""

    def pair(kind: str, required: bool):
        if not required and not (trial.has(f"L1{kind}") and trial.has(f"L2{kind}")):
            return None
        return {"L1Ang": trial.side_channel(f"L1{kind}"), "L2Ang": trial.side_channel(f"L2{kind}")}

    return pair("Ang", True), pair("Vel", False), pair("Acc", False)


def check_samples(source: str, name: str, values: np.ndarray, time: np.ndarray | None = None) -> None:
    """Raise a TrialError naming the first NaN / infinite sample of `values`."""
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        k = int(bad[0])
        at = f" (t = {time[k]:g} s)" if time is not None and np.isfinite(time[k]) else ""
        raise TrialError(f"{source}: channel {name!r} sample {k}{at} is not a finite number")


# The smoothing spline's cut-off against the sample rate: below 2 cut-offs (its Nyquist rate) the
# samples cannot hold what the spline passes; below 5 the derivatives lose accuracy (a 1 s reach at
# cut-off 20 Hz: 17 % of its peak torque at 50 Hz, 3 % at 100 Hz, 0.8 % at 200 Hz).
RATE_REFUSED, RATE_WARNED = 2.0, 5.0  # sample rate / cut-off
LONGEST_TRIAL = 600.0  # s: a Kinarm trial lasts seconds to a minute or two; longer looks like time in ms


def check_sampling(source: str, time: np.ndarray, cutoff_hz: float) -> None:
    """Refuse (TrialError naming `source`) a trial sampled too slowly to differentiate with the
    smoothing cut-off `cutoff_hz` (Hz); warn (:class:`~armrobot.errors.ArmrobotWarning`) when it is
    only a little faster, or when its time span is implausible for a Kinarm trial (time in ms?)."""
    import warnings

    from armrobot.errors import ArmrobotWarning

    rate = float(1.0 / np.median(np.diff(time)))
    span = float(time[-1] - time[0])
    ms = (f"; the trial spans {span:g} s: is its time in ms?" if span > LONGEST_TRIAL else "")
    if rate < RATE_REFUSED * cutoff_hz:
        raise TrialError(f"{source}: sample rate {rate:.3g} Hz is below twice the smoothing cut-off {cutoff_hz:g} Hz "
                         f"(--cutoff): the derivatives, and the torques, would be wrong; record at "
                         f"{RATE_WARNED * cutoff_hz:g} Hz or more, or lower --cutoff to {rate / RATE_WARNED:.3g} Hz{ms}")
    if rate < RATE_WARNED * cutoff_hz:
        warnings.warn(f"{source}: sample rate {rate:.3g} Hz is less than {RATE_WARNED:g} times the smoothing cut-off "
                      f"{cutoff_hz:g} Hz: the derivatives lose accuracy (17 % of a reach's peak torque at 2.5 times)",
                      ArmrobotWarning, stacklevel=2)
    elif ms:
        warnings.warn(f"{source}: the trial spans {span:g} s, long for a Kinarm trial: is its time in ms?",
                      ArmrobotWarning, stacklevel=2)


TURN = 2 * np.pi  # rad: a Kinarm segment angle stays well within one turn


def check_radians(source: str, name: str, values: np.ndarray) -> None:
    """Raise a TrialError when angle channel `name` holds values beyond a turn, i.e. looks like degrees."""
    peak = float(np.max(np.abs(values))) if values.size else 0.0
    if peak > TURN + 0.5:
        raise TrialError(f"{source}: channel {name!r} reaches {peak:g}, more than a turn in rad: it looks like degrees "
                         f"(angles are read in rad; convert them, or use an OpenSim .mot file with inDegrees=yes)")


def numeric_rows(source, rows, width: int) -> np.ndarray:
    """Parse (line number, fields) pairs into a (rows, width) table; errors name the file and line."""
    data = []
    for k, fields in rows:
        if len(fields) != width:
            raise TrialError(f"{source}: line {k} has {len(fields)} fields, the header has {width}")
        try:
            data.append([float(x) for x in fields])
        except ValueError:
            raise TrialError(f"{source}: line {k} holds a field that is not a number") from None
    return np.array(data, dtype=float).reshape(-1, width)


def unit_of(name: str) -> str:
    """SI unit of a Dexterit-E channel from its name."""
    for suffix, unit in (("Ang", "rad"), ("Vel", "rad/s"), ("Acc", "rad/s^2"), ("TorCMD", "N*m"),
                         ("TorFRC", "N*m"), ("HandX", "m"), ("HandY", "m")):
        if name.endswith(suffix):
            return unit
    return ""


def infer_side(channels: dict, source: str) -> str:
    """The side whose L1Ang / L2Ang channels a trial holds."""
    sides = [s for s, pre in SIDES.items() if f"{pre}_L1Ang" in channels]
    if len(sides) != 1:
        raise TrialError(f"{source}: cannot tell the side: expected Right_L1Ang or Left_L1Ang "
                         f"(found {'both' if sides else 'neither'})")
    return sides[0]


def checked_series(source: str, time, series: dict | None, keys: tuple[str, ...], required: bool = True,
                   angles: bool = True) -> dict | None:
    """`series` ({key: samples at `time`}) checked as a trial's channels are: `time` (s)
    finite and strictly increasing, each of `keys` present (unless not `required`: then
    those given), as long as `time`, finite and, for angles (``…Ang`` keys, unless `angles` is
    false: rates or accelerations keyed by their angle), in rad. Unknown keys are refused.
    Errors name `source` (e.g. ``inverse: angles``), the key and sample."""
    if series is None:
        return None
    unknown = sorted(set(series) - set(keys))
    if unknown:
        raise TrialError(f"{source}: unknown key {unknown[0]!r} (expected {', '.join(keys)})")
    missing = [k for k in keys if k not in series]
    if required and missing:
        raise TrialError(f"{source}: missing key {missing[0]!r} (expected {', '.join(keys)})")
    present = {k: np.atleast_1d(np.asarray(series[k], dtype=float)) for k in keys if k in series}
    trial = Trial(time, present, source=source)
    if not angles:  # a rate of 10 rad/s is a fast reach, not degrees: finite is what is asked of it
        for k, values in trial.channels.items():
            check_samples(source, k, values, trial.time)
        return dict(trial.channels)
    return {k: trial.get(k) for k in present}


def checked_point(source: str, values: dict, keys: tuple[str, ...]) -> dict:
    """A single sample {key: float} (e.g. a start's angles, rad): every one of `keys`, finite."""
    missing = [k for k in keys if k not in values]
    if missing or set(values) - set(keys):
        raise TrialError(f"{source}: expected the keys {', '.join(keys)}, got {', '.join(map(str, values)) or 'none'}")
    for k in keys:
        check_samples(source, k, np.atleast_1d(np.asarray(values[k], dtype=float)))
    return {k: values[k] for k in keys}
