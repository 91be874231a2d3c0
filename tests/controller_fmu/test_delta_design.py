"""The delta-operator design for any plant (controller_fmu.delta_design).

The second method throughout is the sampled loop assembled by hand
(:mod:`tests.controller_fmu.sampled_loop_by_hand`): the plant sampled with a zero-order hold straight
from scipy.linalg.expm, closed with the controller's difference equation.
"""
import math

import numpy as np
import pytest

from controller_fmu import DesignError, InvalidPoleSetError, digital_design, eliminant_matrix, structure_theorem
from controller_fmu import polynomial_matrix as pm
from controller_fmu.companion_form import controllable_companion_form
from controller_fmu.delta_design import delta_sampling, digital_place, left_coprime_factors
from controller_fmu.manipulator import manipulator_factorisation
from plant_fmu.linearization import linear_coefficients, linearize
from plant_fmu.parameters import TABLE_II_1

from ..error_bounds import solve_error_bound
from .random_systems import random_plant, random_pole_set
from .sampled_loop_by_hand import arm, assert_exact_poles, characteristic_ratio, sampled_loop, zoh


def test_sampled_plant_tends_to_the_thesis_factorisation_eq_IV_1_1():
    theta2 = math.radians(30.0)
    R_closed, P_closed = manipulator_factorisation(*linear_coefficients(theta2, TABLE_II_1), TABLE_II_1.kv)
    A, B, C, D = linearize(0.0, theta2, TABLE_II_1)
    previous = np.inf
    for T in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        R, P, indices = structure_theorem(*delta_sampling(A, B, T), C, D)
        assert indices.tolist() == [3, 3]
        R_error = np.max(np.abs(pm.subtract(R, R_closed))) / np.max(np.abs(R_closed))
        P_error = np.max(np.abs(pm.subtract(P, P_closed))) / np.max(np.abs(P_closed))
        error = max(R_error, P_error)
        # first order in T: measured 1.9 T/s at 1 ms, 1.06 T/s below 0.1 ms
        assert error < previous and error < 3.0 * T
        previous = error


def test_delta_sampling_has_no_cancellation():
    A, B, _, _ = arm(0.0)
    for T in (1e-2, 1e-5, 1e-8):
        A_d, B_d = delta_sampling(A, B, T)
        Phi, Gamma = zoh(A, B, T)
        np.testing.assert_allclose(T * B_d, Gamma, rtol=1e-12, atol=1e-14 * np.max(np.abs(Gamma)))
        if T >= 1e-5:  # (Phi - I)/T itself has lost digits below
            np.testing.assert_allclose(A_d, (Phi - np.eye(6)) / T, rtol=1e-6, atol=1e-9 * np.max(np.abs(A)))
    # T -> 0: A_d -> A to first order, without the noise of (Phi - I)/T
    A_d, _ = delta_sampling(A, B, 1e-10)
    np.testing.assert_allclose(A_d, A, rtol=0, atol=1e-5 * np.max(np.abs(A)))


def test_difference_equation_forms_agree():
    design = digital_design(0.2, 2e-3)
    T = design.sample_period
    np.testing.assert_allclose(design.Phi, np.eye(design.state_size) + T * design.A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(design.Gamma, T * design.B, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(design.C, np.hstack([np.zeros((2, 8)), np.eye(2)]))
    rng = np.random.default_rng(3)
    state = design.initial_state()
    for _ in range(5):
        e = rng.normal(size=4)
        np.testing.assert_allclose(design.update(state, e), design.Phi @ state + design.Gamma @ e, rtol=1e-10)
        state = design.update(state, e)
    assert np.all(design.output(design.initial_state()) == 0.0)


def test_left_coprime_factors_of_section_III_5():
    """r(s) = s + 2, p(s) = s^2 - 2s - 3 (nu = 2): P~ = p, R~ = r (scalar, monic)."""
    P_left, R_left = left_coprime_factors([2.0, 1.0], [-3.0, -2.0, 1.0], 2)
    np.testing.assert_allclose(P_left[:, 0, 0], [-3.0, -2.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(R_left[:, 0, 0], [2.0, 1.0, 0.0], atol=1e-12)


# --- random plants: digital_place -------------------------------------------------------------


def _random_cases(count=30, seed=2024):
    """Random controllable, observable plants, n <= 6, m, p <= 2, T in [0.01, 0.3] s.

    As in test_design.py, draws whose companion transformation (condition > 1e3) or eliminant
    (> 1e4) of the sampled plant is ill-conditioned, or whose loop is huge (norm > 1e6), are
    skipped: their eigenvalues say more about floating point than about the design.
    """
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        A, B, C, D = random_plant(rng, 6, 2, 2)
        n, m = B.shape
        T = float(rng.uniform(0.01, 0.3))
        A_d, B_d = delta_sampling(A, B, T)
        form = controllable_companion_form(A_d, B_d, C, D)
        eliminant = eliminant_matrix(*structure_theorem(A_d, B_d, C, D)[:2])
        if eliminant.defect or np.linalg.cond(form.transformation) > 1e3 or np.linalg.cond(eliminant.reduced) > 1e4:
            continue
        poles, observer = random_pole_set(rng, n), random_pole_set(rng, m * (eliminant.nu - 1))
        delay = rng.uniform(-0.5, 0.5, size=m) if rng.random() < 0.5 else None
        design = digital_place(A, B, C, D, T, poles, observer, delay_observer_poles=delay)
        if np.linalg.norm(sampled_loop(design, A, B, C, D)[0]) > 1e6:
            continue
        cases.append((A, B, C, D, design))
    return cases


RANDOM_CASES = _random_cases()


@pytest.mark.parametrize(
    "case", RANDOM_CASES, ids=[f"n{c[0].shape[0]}m{c[1].shape[1]}p{c[2].shape[0]}" for c in RANDOM_CASES]
)
def test_random_plant_loop_has_exactly_the_discrete_poles(case):
    A, B, C, D, design = case
    n, m = B.shape
    nu = design.compensator.nu
    assert design.discrete_poles.size == n + m * (nu + 1)
    # the characteristic polynomial, well-conditioned, within the rounding of det and the design ...
    assert characteristic_ratio(design, A, B, C, D)[1] <= 1.0
    # ... and the eigenvalues, which repeated poles (z = 0 delay and held-u poles) make sensitive,
    # each within what its conditioning allows (a cluster by its characteristic polynomial)
    assert_exact_poles(design, A, B, C, D)
    if C.shape[0] == m:  # unit DC gain (at z = 1) by default
        L, L_v, L_y = sampled_loop(design, A, B, C, D)
        dc_gain, bound = solve_error_bound(np.eye(L.shape[0]) - L, L_v, L_y, entries=np.abs(L))
        assert np.all(np.abs(dc_gain - np.eye(m)) <= bound), (dc_gain, bound)


def test_digital_place_section_III_5():
    A = np.array([[2.0, 3.0], [1.0, 0.0]])
    B, C, D = np.array([[1.0], [0.0]]), np.array([[1.0, 2.0]]), np.zeros((1, 1))
    design = digital_place(A, B, C, D, 0.1, [-3, -4], [-5], delay_observer_poles=[0.3])
    np.testing.assert_allclose(
        np.sort(design.discrete_poles.real), np.sort([0.0, 0.3, *np.exp(np.array([-3.0, -4.0, -5.0]) * 0.1)]), atol=1e-15
    )
    assert_exact_poles(design, A, B, C, D)


def test_digital_place_validation():
    A, B, C, D = np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    with pytest.raises(DesignError) as info:
        digital_place(A, B, C, D, -0.1, [-1], [-2], delay_observer_poles=[1.5])
    assert len(info.value.problems) == 3
    with pytest.raises(InvalidPoleSetError, match="observer_poles: expected 1 values, got 2"):
        digital_place(A, B, C, D, 0.1, [-1, -2], [-2, -3])
