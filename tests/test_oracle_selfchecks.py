"""The self-checks of the sympy oracle (tests/oracles/kinarm4link_sympy.py) under pytest: the oracle
that the 4-link's dynamics are tested against is itself checked against what it does not share
with its derivation (the power balance, a numpy kinetic energy with numerical Euler-Lagrange,
the textbook 2-link arm it reduces to, the mirror image), with bounds near what each measures
(SELF_CHECK_BOUNDS, measured values beside them)."""

from __future__ import annotations

import numpy as np
import pytest

from .oracles import kinarm4link_sympy as oracle

BOUND = oracle.SELF_CHECK_BOUNDS


@pytest.mark.parametrize("side", ["right", "left"])
@pytest.mark.parametrize("seed", [1, 2])
def test_power_balance_of_the_oracle_torques(side, seed):
    err, power = oracle.power_balance_error(side, seed)
    assert power > 1.0  # a motion that does work (2-6 W)
    assert err <= BOUND["power balance"] * power


def test_the_power_balance_would_see_a_missing_velocity_product_term():
    """The check has teeth: the same balance on torques without their velocity-product part
    (the mass-matrix part alone, M q'') misses by hundreds of times the bound."""
    p = oracle._example_params(np.random.default_rng(11))
    t = np.linspace(0.0, 2.0, 4001)
    q1, q2, w1, w2, a1, a2 = oracle._motion(t, 1)
    M = np.array([oracle.mass_matrix(p, x, y) for x, y in zip(q1, q2)])
    T1 = M[:, 0, 0] * a1 + M[:, 0, 1] * a2
    T2 = M[:, 1, 0] * a1 + M[:, 1, 1] * a2
    dke = np.gradient(oracle.kinetic_energy(p, q1, q2, w1, w2), t, edge_order=2)
    power = T1 * w1 + T2 * w2
    # measured 0.16 W, 850 times the bound
    assert np.max(np.abs(dke - power)[5:-5]) > 100 * BOUND["power balance"] * np.max(np.abs(power))


def test_numpy_kinetic_energy_and_numerical_euler_lagrange_agree_with_the_oracle():
    worst_ke, worst_tau = oracle.euler_lagrange_errors()
    assert worst_ke <= BOUND["numpy KE"]
    assert worst_tau <= BOUND["Euler-Lagrange"]


def test_the_oracle_reduces_to_the_textbook_two_link_arm():
    with_crank, bare, peak = oracle.two_link_reduction_errors()
    assert peak > 1.0
    assert with_crank <= BOUND["2-link reduction"] and bare <= BOUND["2-link reduction"]


def test_the_left_oracle_is_the_mirror_image_of_the_right():
    torques, energy, hand = oracle.mirror_errors()
    assert torques <= BOUND["mirror torques"]
    assert energy <= BOUND["mirror energy"]
    assert hand <= BOUND["mirror hand"]


def test_kinetic_energy_is_half_the_mass_matrix_form_and_inputs_broadcast():
    err, symmetric, shape = oracle.consistency()
    assert err <= BOUND["KE vs qd'Mqd"] and symmetric and shape == (3, 4)
