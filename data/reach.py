"""Generated reaches: minimum-jerk joint trajectories (synthetic test motion)."""

from __future__ import annotations

import numpy as np


def minimum_jerk(start: np.ndarray, end: np.ndarray, duration: float = 1.0, rate_hz: float = 1000.0
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Times (s) and positions, rates, accelerations of a minimum-jerk move (Flash & Hogan 1985).

    `start` and `end` are arrays of joint values; the outputs have shape (samples, joints).
    """
    t = np.arange(int(round(duration * rate_hz)) + 1) / rate_hz
    s = t / duration
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    d_shape = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    dd_shape = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    delta = np.asarray(end, dtype=float) - np.asarray(start, dtype=float)
    q = np.asarray(start, dtype=float) + np.outer(shape, delta)
    return t, q, np.outer(d_shape, delta), np.outer(dd_shape, delta)


def kinarm_reach(shoulder_deg: tuple[float, float] = (0.0, 30.0), elbow_deg: tuple[float, float] = (90.0, 65.0),
                 duration: float = 1.0, rate_hz: float = 1000.0, side: str = "right") -> dict[str, np.ndarray]:
    """A minimum-jerk reach as Kinarm channels: time, {Side}_L1Ang, {Side}_L2Ang (rad) and their rates.

    Angles are anatomical (shoulder, elbow); the left side's global angles are
    mirrored (L1Ang = pi - shoulder, L2Ang = pi - shoulder - elbow).
    """
    start = np.radians([shoulder_deg[0], elbow_deg[0]])
    end = np.radians([shoulder_deg[1], elbow_deg[1]])
    t, q, v, a = minimum_jerk(start, end, duration, rate_hz)
    sign, offset = (1.0, 0.0) if side == "right" else (-1.0, np.pi)
    pre = "Right" if side == "right" else "Left"
    l1 = offset + sign * q[:, 0]
    l2 = offset + sign * (q[:, 0] + q[:, 1])
    return {"time": t, f"{pre}_L1Ang": l1, f"{pre}_L2Ang": l2,
            f"{pre}_L1Vel": sign * v[:, 0], f"{pre}_L2Vel": sign * (v[:, 0] + v[:, 1]),
            f"{pre}_L1Acc": sign * a[:, 0], f"{pre}_L2Acc": sign * (a[:, 0] + a[:, 1])}
