"""armrobot.plant.hermite against scipy's CubicHermiteSpline (the oracle it replaces on the
engine's import path): the same bits, at the breakpoints, between them, beyond both ends and at NaN."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline

from armrobot.plant.hermite import hermite


def _scipy(x, y, dydx, at):
    spline = CubicHermiteSpline(x, y, dydx, axis=0)
    return spline(at), spline.derivative()(at)


@pytest.mark.parametrize("seed", range(20))
def test_values_and_rates_are_scipys_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(2, 1500)), int(rng.integers(1, 6))
    x = np.cumsum(rng.uniform(1e-4, 2e-3, n)) + rng.uniform(-5, 5)
    scale = 10 ** rng.uniform(-6, 3)
    y, dydx = rng.normal(size=(n, k)) * scale, rng.normal(size=(n, k)) * scale
    at = np.concatenate([x, rng.uniform(x[0] - 0.01, x[-1] + 0.01, 400), np.linspace(x[0], x[-1], 333)])
    ours, theirs = hermite(x, y, dydx, at), _scipy(x, y, dydx, at)
    for a, b in zip(ours, theirs):
        assert a.shape == b.shape and np.array_equal(a, b)  # equal bits, not only close


def test_one_dimensional_values_a_cubic_and_nan():
    x = np.array([0.0, 0.5, 2.0])
    f, df = (lambda t: t**3 - 2 * t), (lambda t: 3 * t**2 - 2)  # a cubic is reproduced exactly (to rounding)
    at = np.array([-0.3, 0.0, 0.25, 0.5, 1.7, 2.0, 2.4, np.nan])
    values, rates = hermite(x, f(x), df(x), at)
    for a, b in zip((values, rates), _scipy(x, f(x), df(x), at)):
        assert np.array_equal(a, b, equal_nan=True)
    assert np.allclose(values[:-1], f(at[:-1]), rtol=0, atol=1e-12) and np.isnan(values[-1]) and np.isnan(rates[-1])
    assert np.allclose(rates[:-1], df(at[:-1]), rtol=0, atol=1e-12)
