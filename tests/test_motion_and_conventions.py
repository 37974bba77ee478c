"""Differentiation of prescribed motion and the recorded-data conventions."""

from __future__ import annotations

import numpy as np
import pytest

from armrobot.data import conventions as cv
from armrobot.plant.motion import differentiate


def test_spline_half_gain_is_at_the_documented_cutoff():
    t = np.arange(0.0, 4.0, 1e-3)
    for fc in (10.0, 20.0):
        smoothed, _, _ = differentiate(t, np.sin(2 * np.pi * fc * t), fc)
        assert np.abs(smoothed[1000:3000]).max() == pytest.approx(0.5, abs=0.01)


def test_spline_derivatives_of_a_slow_motion_are_accurate_to_the_ends():
    t = np.arange(0.0, 1.0 + 1e-9, 1e-3)
    w = 2 * np.pi * 1.3
    y, yd, ydd = np.sin(w * t + 0.4), w * np.cos(w * t + 0.4), -w * w * np.sin(w * t + 0.4)
    s, d, dd = differentiate(t, y, 20.0)
    assert np.abs(s - y).max() < 1e-4 and np.abs(d - yd).max() < 2e-3 and np.abs(dd - ydd).max() < 0.5
    # far from the ends the filter is almost exact
    assert np.abs(dd - ydd)[100:-100].max() < 0.01


def test_spline_is_better_than_raw_finite_differences_on_quantised_angles():
    t = np.arange(0.0, 1.0 + 1e-9, 1e-3)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    q = 0.5 * s
    true_acc = 0.5 * (60 * t - 180 * t**2 + 120 * t**3)
    quantised = np.round(q / 1e-4) * 1e-4  # a 0.1 mrad encoder resolution
    _, _, dd = differentiate(t, quantised, 20.0)
    fd = np.gradient(np.gradient(quantised, t), t)
    inner = slice(50, -50)
    assert np.sqrt(np.mean((dd - true_acc)[inner] ** 2)) < 0.1 * np.sqrt(np.mean((fd - true_acc)[inner] ** 2))


def test_study_and_kinarm_conventions_are_inverse_and_keep_joint_quantities():
    rng = np.random.default_rng(3)
    m1, m2 = rng.normal(size=5), rng.normal(size=5)
    l1, l2 = cv.study_to_kinarm_angles(m1, m2)
    np.testing.assert_allclose(cv.kinarm_to_study_angles(l1, l2), (m1, m2))
    # study Eq. 3: shoulder = m1 + m2, elbow = m2; Kinarm: shoulder = L1Ang, elbow = L2Ang - L1Ang
    np.testing.assert_allclose(l1, m1 + m2)
    np.testing.assert_allclose(l2 - l1, m2)
    t1, t2 = cv.study_to_kinarm_torques(m1, m2)
    np.testing.assert_allclose(cv.kinarm_to_study_torques(t1, t2), (m1, m2))
    np.testing.assert_allclose(t1 - t2, m1 + m2)  # TSHO = T1 - T2 = τ_m1 + τ_m2 (study Eq. 4)
    np.testing.assert_allclose(t2, m2)
