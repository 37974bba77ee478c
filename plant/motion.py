"""Differentiation of prescribed motion.

Recorded angles are smoothed and differentiated with a penalised cubic
smoothing spline (scipy's ``make_smoothing_spline``) rather than finite
differences. For uniformly sampled data with spacing dt the spline acts as a
low-pass filter with gain 1 / (1 + lam·dt·ω⁴); choosing
lam = 1 / (dt·(2π f_c)⁴) puts its half-gain point at the cut-off f_c (Hz).
A natural spline would force zero curvature at the ends of the record, so
the record is first extended at each end by two cut-off periods of a cubic
fitted (least squares) to the samples of the last half cut-off period there;
the extension only keeps the end samples away from the spline's boundary.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import make_smoothing_spline

from armrobot.errors import ArmrobotError

DEFAULT_CUTOFF_HZ = 20.0


def smoothing_lambda(dt: float, cutoff_hz: float) -> float:
    """Spline penalty for sample spacing `dt` (s) and half-gain cut-off `cutoff_hz` (Hz)."""
    return 1.0 / (dt * (2.0 * np.pi * cutoff_hz) ** 4)


def differentiate(times: np.ndarray, values: np.ndarray, cutoff_hz: float = DEFAULT_CUTOFF_HZ
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smoothed values, first and second time derivatives of samples `values` at `times` (s)."""
    if not (np.isfinite(cutoff_hz) and cutoff_hz > 0):
        raise ArmrobotError(f"smoothing cut-off must be a positive number of Hz, got {cutoff_hz!r}")
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.size < 5:
        raise ArmrobotError(f"differentiating a record needs at least 5 samples, got {times.size}")
    dt = float(np.median(np.diff(times)))
    t_ext, v_ext = _extend(times, values, max(4, int(np.ceil(2.0 / (cutoff_hz * dt)))),
                           max(8, int(np.ceil(0.5 / (cutoff_hz * dt)))))
    spline = make_smoothing_spline(t_ext, v_ext, lam=smoothing_lambda(dt, cutoff_hz))
    return spline(times), spline.derivative(1)(times), spline.derivative(2)(times)


def _extend(times: np.ndarray, values: np.ndarray, pad: int, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Extend the record by `pad` samples at each end with a cubic fitted to `window` end samples."""
    window = min(window, times.size)
    dt = float(np.median(np.diff(times)))
    degree = min(3, window - 1)
    head = np.polynomial.Polynomial.fit(times[:window], values[:window], degree)
    tail = np.polynomial.Polynomial.fit(times[-window:], values[-window:], degree)
    t_head = times[0] - dt * np.arange(pad, 0, -1)
    t_tail = times[-1] + dt * np.arange(1, pad + 1)
    return (np.concatenate([t_head, times, t_tail]),
            np.concatenate([head(t_head), values, tail(t_tail)]))
