"""Cubic Hermite interpolation of sampled values and their rates, computed as scipy's
``CubicHermiteSpline`` computes it: the same coefficients and the same evaluation (a power sum
from the constant term up), so the same bits, without importing ``scipy.interpolate`` (about
half a second of every worker process's start, for a few array operations).
"""

from __future__ import annotations

import numpy as np


def hermite(x: np.ndarray, y: np.ndarray, dydx: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(values, first derivatives) at `at` of the piecewise cubic through `y` at the increasing
    breakpoints `x` with slopes `dydx` (both along axis 0); outside `x` the end pieces extrapolate,
    a NaN gives NaN."""
    x, y, dydx = np.asarray(x, dtype=float), np.asarray(y, dtype=float), np.asarray(dydx, dtype=float)
    at = np.asarray(at, dtype=float)
    dx = np.diff(x).reshape((-1,) + (1,) * (y.ndim - 1))
    slope = np.diff(y, axis=0) / dx
    t = (dydx[:-1] + dydx[1:] - 2 * slope) / dx
    c0, c1, c2, c3 = t / dx, (slope - dydx[:-1]) / dx - t, dydx[:-1], y[:-1]  # c0 s³ + c1 s² + c2 s + c3
    piece = np.clip(np.searchsorted(x, at, side="right") - 1, 0, x.size - 2)
    s = (at - x[piece]).reshape(at.shape + (1,) * (y.ndim - 1))
    s2 = s * s
    values = 0.0 + c3[piece] + c2[piece] * s + c1[piece] * s2 + c0[piece] * (s2 * s)
    rates = 0.0 + c2[piece] + (c1[piece] * 2.0) * s + (c0[piece] * 3.0) * s2
    unknown = np.isnan(at)
    if unknown.any():
        values[unknown], rates[unknown] = np.nan, np.nan
    return values, rates
