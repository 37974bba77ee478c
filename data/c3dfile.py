"""Kinarm (Dexterit-E) c3d exports, read and written with ezc3d.

Analog samples are stored as 32-bit floats (the c3d format), so a first write rounds
them to float32 (about 1e-7 relative); later round trips are exact. Declared units
(``ANALOG:UNITS``) are honoured: degrees are converted to radians, an unknown unit for a
channel's kind is an error.

Analog channels carry Dexterit-E labels (``Right_L1Ang``, ``Right_M1TorCMD`` …, SI
units); the robot's parameters are the groups ``RIGHT_KINARM`` / ``LEFT_KINARM``
(``L1_M`` … ``MOTOR2_I``) and ``CALIBRATION`` (``RIGHT_L1``, ``RIGHT_L2``). The group
``ARMROBOT`` holds what armrobot adds: condition, target, segment and a
``SYNTHETIC`` flag with a description of how the data were made.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from armrobot.errors import TrialError, refuse_overwrite, write_file

from .trial import Trial, infer_side, unit_of

# Units an analog channel may declare, as factors to SI (Dexterit-E writes SI)
UNIT_FACTORS = {"": 1.0, "rad": 1.0, "rad/s": 1.0, "rad/s^2": 1.0, "rad/s2": 1.0, "deg": math.pi / 180,
                "deg/s": math.pi / 180, "deg/s^2": math.pi / 180, "deg/s2": math.pi / 180, "n*m": 1.0, "nm": 1.0,
                "n.m": 1.0, "n m": 1.0, "m": 1.0, "mm": 1e-3}
KIND_UNITS = {"rad": {"", "rad", "deg"}, "rad/s": {"", "rad/s", "deg/s"}, "rad/s^2": {"", "rad/s^2", "rad/s2", "deg/s^2", "deg/s2"},
              "N*m": {"", "n*m", "nm", "n.m", "n m"}, "m": {"", "m", "mm"}}

ROBOT_PARAMETERS = tuple(f"L{i}_{k}" for i in (1, 2, 3, 4) for k in ("M", "I", "C_AXIAL", "C_ANTERIOR")) + (
    "L3_L", "L2_L5_ANGLE", "MOTOR1_I", "MOTOR2_I")


def _value(group: dict, name: str):
    v = group[name]["value"]
    return v[0] if isinstance(v, (list, np.ndarray)) and len(v) else v


def declared_frames(path: Path) -> int | None:
    """Frame count the c3d header declares (first and last frame, words 4–5), or None if unreadable.

    ezc3d reads a truncated file without complaint and fixes up its header in
    memory, so the raw header is read here to tell a truncated file from a short one.
    """
    import struct

    raw = path.read_bytes()[:512]
    if len(raw) < 12:
        return None
    block = raw[0]
    params = path.read_bytes()[(block - 1) * 512:(block - 1) * 512 + 4] if block >= 1 else b""
    big_endian = len(params) == 4 and params[3] == 86  # 84 Intel, 85 DEC, 86 MIPS
    first, last = struct.unpack(">HH" if big_endian else "<HH", raw[6:10])
    return last - first + 1 if last >= first else None


def read(path: str | Path, side: str | None = None) -> Trial:
    """Read a Kinarm c3d export; the side is inferred from the channels unless given."""
    import ezc3d

    path = Path(path)
    if not path.is_file():
        raise TrialError(f"{path}: no such file")
    try:
        c = ezc3d.c3d(str(path))
        params = c["parameters"]
        labels = [str(x).strip() for x in params["ANALOG"]["LABELS"]["value"]]
        rate = float(params["ANALOG"]["RATE"]["value"][0])
        analogs = np.asarray(c["data"]["analogs"], dtype=float)
    except Exception as e:  # ezc3d raises plain RuntimeError / IndexError on damaged files
        raise TrialError(f"{path}: not a readable c3d file ({type(e).__name__}: {e})") from None
    if analogs.ndim != 3 or analogs.shape[1] != len(labels) or analogs.shape[2] < 2 or rate <= 0:
        raise TrialError(f"{path}: c3d analog data do not match its {len(labels)} labels or rate {rate:g} Hz")
    declared = declared_frames(path)
    point_rate = float(params["POINT"]["RATE"]["value"][0]) if len(params["POINT"]["RATE"]["value"]) else rate
    per_frame = max(1, int(round(rate / point_rate))) if point_rate > 0 else 1
    if declared is not None and declared * per_frame != analogs.shape[2]:
        raise TrialError(f"{path}: truncated c3d: the header declares {declared * per_frame} analog samples, "
                         f"the file holds {analogs.shape[2]}")
    units = [str(u).strip() for u in params["ANALOG"]["UNITS"]["value"]] if "UNITS" in params["ANALOG"] else []
    channels = {}
    for i, label in enumerate(labels):
        declared = units[i].lower() if i < len(units) else ""
        expected = unit_of(label)
        if expected and declared not in KIND_UNITS[expected]:
            raise TrialError(f"{path}: channel {label!r} declares unit {units[i]!r}; expected {expected}")
        channels[label] = analogs[0, i] * UNIT_FACTORS.get(declared, 1.0)
    side = side or infer_side(channels, str(path))
    meta: dict = {}
    group = f"{side.upper()}_KINARM"
    if group in params:
        g = params[group]
        missing = [k for k in ROBOT_PARAMETERS if k not in g]
        if missing:
            raise TrialError(f"{path}: parameter group {group} lacks {missing}")
        robot = {k: _number(path, f"{group}:{k}", _value(g, k)) for k in ROBOT_PARAMETERS}
        cal = params["CALIBRATION"] if "CALIBRATION" in params else {}
        for k in ("L1", "L2"):
            key = f"{side.upper()}_{k}"
            if key not in cal:
                raise TrialError(f"{path}: parameter CALIBRATION:{key} is missing")
            robot[k] = _number(path, f"CALIBRATION:{key}", _value(cal, key))
        meta["robot_parameters"] = robot
    extra = {}
    if "ARMROBOT" in params:
        g = params["ARMROBOT"]
        extra = {k: g[k]["value"] for k in g if k not in ("__METADATA__",)}
        meta["armrobot"] = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in extra.items()}

    def number(key):
        v = extra.get(key)
        if v is None or len(v) == 0:
            return None
        x = _number(path, f"ARMROBOT:{key}", v[0])
        return None if x < 0 else int(x)

    seg = extra.get("SEGMENT")
    segment = str(seg[0]).strip() if seg is not None and len(seg) and str(seg[0]).strip() else None
    start = extra.get("START_TIME")
    t0 = _number(path, "ARMROBOT:START_TIME", start[0]) if start is not None and len(start) else 0.0
    time = t0 + np.arange(analogs.shape[2]) / rate
    return Trial(time, channels, str(path), side, meta, number("CONDITION"), number("TARGET"), segment)


def _number(path, field: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TrialError(f"{path}: parameter {field} is not a number: {value!r}") from None
    if not math.isfinite(x):
        raise TrialError(f"{path}: parameter {field} is not finite")
    return x


def write(path: str | Path, trial: Trial, force: bool = False, description: str = "") -> None:
    """Write `trial` as a Kinarm-style c3d; its robot parameters and armrobot metadata go along."""
    import ezc3d

    path = Path(path)
    if path.suffix != ".c3d":
        raise TrialError(f"{path}: a c3d file name must end with .c3d")
    refuse_overwrite(path, force)
    steps = np.diff(trial.time)
    if np.abs(steps - steps.mean()).max() > 1e-9 * max(1.0, trial.time[-1]):
        raise TrialError(f"{trial.source}: c3d needs uniformly sampled time")
    c = ezc3d.c3d()
    labels = list(trial.channels)
    rate = 1.0 / float(steps.mean())
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = []
    c["parameters"]["ANALOG"]["LABELS"]["value"] = labels
    c["parameters"]["ANALOG"]["RATE"]["value"] = [rate]
    c["parameters"]["ANALOG"]["UNITS"]["value"] = [unit_of(k) or "" for k in labels]
    c["data"]["points"] = np.zeros((4, 0, trial.time.size))
    c["data"]["analogs"] = np.array([[trial.channels[k] for k in labels]], dtype=float)
    robot = trial.metadata.get("robot_parameters")
    if robot:
        group = f"{trial.side.upper()}_KINARM"
        for k in ROBOT_PARAMETERS:
            c.add_parameter(group, k, [float(robot[k])])
        c.add_parameter(group, "VERSION", "KINARM_EXO")
        for k in ("L1", "L2"):
            c.add_parameter("CALIBRATION", f"{trial.side.upper()}_{k}", [float(robot[k])])
    c.add_parameter("ARMROBOT", "CONDITION", [float(trial.condition if trial.condition is not None else -1)])
    c.add_parameter("ARMROBOT", "TARGET", [float(trial.target if trial.target is not None else -1)])
    c.add_parameter("ARMROBOT", "SEGMENT", trial.segment or " ")
    c.add_parameter("ARMROBOT", "START_TIME", [float(trial.time[0])])
    synthetic = trial.metadata.get("armrobot", {}).get("SYNTHETIC")
    if synthetic:
        c.add_parameter("ARMROBOT", "SYNTHETIC", [str(x) for x in synthetic] if isinstance(synthetic, list) else str(synthetic))
    if description:
        c.add_parameter("ARMROBOT", "DESCRIPTION", description)
    write_file(path, lambda tmp: c.write(str(tmp)), force, ".c3d")
