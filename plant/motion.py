"""Differentiation of prescribed motion.

Recorded angles are smoothed and differentiated with a penalised cubic
smoothing spline rather than finite differences: the natural cubic spline g that
minimises Σ (y_i − g(x_i))² + lam ∫ g''², the function scipy's
``make_smoothing_spline`` returns, found here by Reinsch's algorithm (one banded
solve for the second derivatives at the knots; Green & Silverman, *Nonparametric
Regression and Generalized Linear Models*, 1994, §2.3), which is O(n) in numpy. For uniformly sampled data with spacing dt the spline acts as a
low-pass filter with gain 1 / (1 + lam·dt·ω⁴); choosing
lam = 1 / (dt·(2π f_c)⁴) puts its half-gain point at the cut-off f_c (Hz).
A natural spline would force zero curvature at the ends of the record, so
the record is first extended at each end by two cut-off periods of a cubic
fitted (least squares) to the samples of the last half cut-off period there;
the extension only keeps the end samples away from the spline's boundary.
"""

from __future__ import annotations

import numpy as np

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
    pad = (t_ext.size - times.size) // 2
    g, d1, d2 = smoothing_spline(t_ext, v_ext, smoothing_lambda(dt, cutoff_hz))
    inside = slice(pad, pad + times.size)  # the record's own samples are knots of the extended one
    return g[inside], d1[inside], d2[inside]


def smoothing_spline(x: np.ndarray, y: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The penalised cubic smoothing spline of samples y at increasing knots x (module docstring):
    its values, first and second derivatives at the knots.

    With h_i = x_{i+1} − x_i, the second derivatives γ at the interior knots solve
    (R + lam QᵀQ) γ = Qᵀ y (Q: the divided-difference matrix, R: the tridiagonal matrix of
    the h_i), a symmetric positive definite pentadiagonal system; then g = y − lam Q γ.
    """
    h = np.diff(x)
    A, C = 1.0 / h[:-1], 1.0 / h[1:]  # column k of Q: A at row k, B at k + 1, C at k + 2
    B = -A - C
    banded = np.zeros((3, A.size))  # upper form: the diagonal last
    banded[2] = (h[:-1] + h[1:]) / 3.0 + lam * (A * A + B * B + C * C)
    banded[1, 1:] = h[1:-1] / 6.0 + lam * (B[:-1] * A[1:] + C[:-1] * B[1:])
    banded[0, 2:] = lam * (C[:-2] * A[2:])
    from scipy.linalg import solveh_banded  # here: importing scipy costs a process ~0.5 s

    gamma = solveh_banded(banded, A * y[:-2] + B * y[1:-1] + C * y[2:])
    q_gamma = np.zeros_like(y)
    q_gamma[:-2] += A * gamma
    q_gamma[1:-1] += B * gamma
    q_gamma[2:] += C * gamma
    g = y - lam * q_gamma
    second = np.concatenate([[0.0], gamma, [0.0]])  # natural: no curvature at the ends
    first = np.empty_like(y)
    first[:-1] = (g[1:] - g[:-1]) / h - h * (2.0 * second[:-1] + second[1:]) / 6.0
    first[-1] = (g[-1] - g[-2]) / h[-1] + h[-1] * (second[-2] + 2.0 * second[-1]) / 6.0
    return g, first, second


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
