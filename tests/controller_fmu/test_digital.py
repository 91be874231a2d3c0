"""The digital pole-placement controller (controller_fmu.digital).

The second method throughout is the sampled loop assembled by hand: the linear arm (or a random
plant) sampled with a zero-order hold straight from scipy.linalg.expm, closed with the controller's
difference equation ``s_(k+1) = s_k + T (A s_k + B e_k)``, ``u_k = C s_k``. Nothing of the design's
code path (delta_sampling, structure theorem, eliminant, realisation) enters it.

Run as a script (``python -m tests.controller_fmu.test_digital``) to print the numbers
behind the assertions: pole errors against their bounds, the step-response deviations per sample
period for every method, and their stability.

Tolerances on the loop's poles come from their conditioning (``tests/error_bounds.py``): the
sampled loop ``L`` has a six-fold defective eigenvalue at z = 0 and slow poles whose condition
numbers reach 1e8, so its eigenvalues are compared within the error floating point allows each
(``kappa ||E||``, the eps^(1/k) of the cluster), and the exact result is guarded by the
well-conditioned forms: the characteristic polynomial, and each wanted pole's backward error.
"""
import itertools
import math

import control
import numpy as np
import pytest
import scipy.linalg

from controller_fmu import (
    THESIS_POLES,
    DesignError,
    DigitalDesign,
    InvalidPoleSetError,
    InvalidSamplingError,
    decoupled_denominator,
    digital_design,
    digital_place,
    eliminant_matrix,
    manipulator_design,
    observer_denominator,
    structure_theorem,
)
from controller_fmu import polynomial_matrix as pm
from controller_fmu.companion_form import controllable_companion_form
from controller_fmu.digital import (
    delta_from_s,
    delta_from_z,
    delta_sampling,
    disturbance_response,
    left_coprime_factors,
)
from controller_fmu.manipulator import manipulator_factorisation
from plant_fmu.linearization import linear_coefficients, linearize
from plant_fmu.parameters import TABLE_II_1

from ..error_bounds import (
    backward_errors,
    determinant_error_bound,
    eigenvalue_check,
    eigensolver_perturbation,
    identity_residual_effect,
    solve_error_bound,
)

ARM_ANGLES_DEG = (0.0, 30.0, 90.0, 135.0, -45.0)
ARM_PERIODS = (1e-4, 1e-3, 1e-2)
STEP_PERIODS = (10e-3, 5e-3, 2e-3, 1e-3, 0.5e-3, 0.2e-3, 0.1e-3)
STEP_DEG = 10.0
STEP_DURATION = 5.0
TABLE_V7_POLES = (-3.2 - 0.2j, -3.2 + 0.2j, -90.0, -3.0 - 1.0j, -3.0 + 1.0j, -80.0)
#: (name, theta20 [deg], kv, poles) of Tables V.1-V.7 (V.2-V.5 were computed with kv = 0.684).
TABLE_CASES = (
    ("V.1", 0.0, 34.2, THESIS_POLES),
    ("V.2", 30.0, 0.684, THESIS_POLES),
    ("V.3", 90.0, 0.684, THESIS_POLES),
    ("V.4", 135.0, 0.684, THESIS_POLES),
    ("V.5", -45.0, 0.684, THESIS_POLES),
    ("V.6", 32.61, 34.2, THESIS_POLES),
    ("V.7", 0.0, 34.2, TABLE_V7_POLES),
)


# --- the second method: the sampled loop by hand ----------------------------------------------


def _zoh(A, B, T):
    """Phi = e^(AT), Gamma = int_0^T e^(A tau) d tau B, from one expm (independent of the design)."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A * T, B * T
    exponential = scipy.linalg.expm(block)
    return exponential[:n, :n], exponential[:n, n:]


def _sampled_loop(design, A, B, C, D):
    """The z-form loop of the ZOH-sampled plant and the controller's difference equation.

    Plant ``x_(k+1) = Phi_p x_k + Gamma_p u_k``, ``y_k = C x_k + D u_k``; controller
    ``s_(k+1) = s_k + T (A_c s_k + B_c [y_k; v_k])``, ``u_k = C_c s_k``. Returns the matrices of
    ``[x; s]_(k+1) = L [x; s]_k + L_v v_k`` and ``y_k = L_y [x; s]_k``.
    """
    T = design.sample_period
    Phi_p, Gamma_p = _zoh(A, B, T)
    p = C.shape[0]
    B_y, B_v = design.B[:, :p], design.B[:, p:]
    identity = np.eye(design.state_size)
    L = np.block(
        [
            [Phi_p, Gamma_p @ design.C],
            [T * B_y @ C, identity + T * (design.A + B_y @ D @ design.C)],
        ]
    )
    L_v = np.vstack([np.zeros((A.shape[0], B_v.shape[1])), T * B_v])
    L_y = np.hstack([C, D @ design.C])
    return L, L_v, L_y


def _delta_loop(design, A, B, C, D):
    """(L - I)/T: eigenvalues (z - 1)/T. The slow poles, a cluster within 4e-4 of z = 1 at
    T = 1e-4, keep their relative size there."""
    L, _, _ = _sampled_loop(design, A, B, C, D)
    return (L - np.eye(L.shape[0])) / design.sample_period


def _pole_check(design, A, B, C, D):
    """The delta loop's eigenvalues against the wanted (e^(pT) - 1)/T, grouped as
    :func:`tests.error_bounds.eigenvalue_check` does; and each wanted pole's backward error.

    The perturbation allowed: twice the eigensolver's and the rounding of the loop's entries
    (:func:`~tests.error_bounds.eigensolver_perturbation`): once for them, once for the design's own
    error, which each wanted pole's backward error must show to be no larger.

    Returns
    -------
    groups : list of dict
        From eigenvalue_check.
    backward_ratio : float
        max_i sigma_min(M_b - w_i I) over the rounding allowance: <= 1 when the loop is, up to the
        rounding of its entries, one with exactly the wanted poles.
    """
    M = _delta_loop(design, A, B, C, D)
    wanted = (design.discrete_poles - 1.0) / design.sample_period
    rounding = eigensolver_perturbation(M)
    backward = backward_errors(M, wanted)
    return eigenvalue_check(M, wanted, 2.0 * rounding), float(np.max(backward) / rounding)


def _worst(groups):
    """The largest error-over-bound ratio of a pole check (<= 1: within the bounds)."""
    return max(max(g["coefficient_ratio"], g["radius_ratio"]) for g in groups)


def _assert_exact_poles(design, A, B, C, D):
    groups, backward_ratio = _pole_check(design, A, B, C, D)
    assert backward_ratio <= 1.0, backward_ratio
    assert _worst(groups) <= 1.0, [g for g in groups if max(g["coefficient_ratio"], g["radius_ratio"]) > 1.0]
    return groups


def _identity_effect(design, points):
    """:func:`tests.error_bounds.identity_residual_effect` in the loop's variable sigma = T delta
    = z - 1 at the points z."""
    return identity_residual_effect(design.compensator, np.asarray(points) - 1.0, design.sample_period)


def _circle(size):
    """size + 1 points on |z| = 1.5: they fix a monic polynomial of degree size."""
    return 1.5 * np.exp(2j * np.pi * (np.arange(size + 1) + 0.5) / (size + 1))


def _characteristic_ratio(design, A, B, C, D):
    """max |det(zI - L) / prod(z - wanted) - 1| on the circle |z| = 1.5 (size + 1 points), over
    its bound there.

    The characteristic polynomial, free of the eigenvalues' sensitivity to repeated poles; a
    z-plane check (it sees a pole's error in z, not relative to its distance from z = 1). The bound
    at each z: the rounding of det by LU (:func:`tests.error_bounds.determinant_error_bound`), plus
    the design's (:func:`tests.error_bounds.identity_residual_effect`).

    Returns
    -------
    ratio, over_bound : float
        The largest |ratio - 1|, and the largest |ratio - 1| / bound (<= 1: within the bound).
    """
    L, _, _ = _sampled_loop(design, A, B, C, D)
    wanted = design.discrete_poles
    points = _circle(wanted.size)
    _, design_bound = _identity_effect(design, points)
    errors, over = [], []
    for z, allowed in zip(points, design_bound):
        shifted = z * np.eye(wanted.size) - L
        error = abs(np.linalg.det(shifted) / np.prod(z - wanted) - 1.0)
        errors.append(error)
        over.append(error / (determinant_error_bound(shifted) + allowed))
    return max(errors), max(over)


def _arm(theta2_deg):
    return linearize(0.0, math.radians(theta2_deg), TABLE_II_1)


# --- a. the arm's sampled loop has exactly the discrete poles ---------------------------------


@pytest.mark.parametrize("T", ARM_PERIODS)
@pytest.mark.parametrize("theta2_deg", ARM_ANGLES_DEG)
def test_sampled_arm_loop_has_exactly_the_discrete_poles(theta2_deg, T):
    design = digital_design(math.radians(theta2_deg), T)
    plant = _arm(theta2_deg)
    assert design.discrete_poles.size == 16 and design.state_size == 10
    # the characteristic polynomial, well-conditioned: within the rounding of det and of the design
    assert _characteristic_ratio(design, *plant)[1] <= 1.0
    # each wanted pole an exact eigenvalue of a loop within the rounding of this one's entries
    groups, backward_ratio = _pole_check(design, *plant)
    assert backward_ratio <= 1.0
    # the eigenvalues, each within what its conditioning allows: the slow ones (|delta| < 10 1/s,
    # condition numbers up to 1e8) by kappa ||E||, the cluster at z = 0 (six roots; at T = 10 ms
    # e^(-900 T) = 1.2e-4 and e^(-800 T) join it) by its characteristic polynomial and eps^(1/k)
    slow = [g for g in groups if np.all(np.abs(g["wanted"]) < 10.0)]
    assert slow and _worst(slow) <= 1.0, slow
    assert _worst(groups) <= 1.0, groups
    assert np.max(np.abs(design.discrete_poles)) < 1.0


def test_discrete_poles_are_the_documented_set():
    T = 2e-3
    delay = (0.1, -0.2, 0.3 + 0.2j, 0.3 - 0.2j)
    design = digital_design(0.3, T, delay_observer_poles=delay)
    expected = np.concatenate(
        [np.exp(np.array(THESIS_POLES) * T), np.exp(np.array([-0.5, -1.0, -1.1, -1.5]) * T), delay, [0, 0]]
    )
    np.testing.assert_allclose(design.discrete_poles, expected, rtol=0, atol=1e-15)
    plant = linearize(0.0, 0.3, TABLE_II_1)
    assert _characteristic_ratio(design, *plant)[1] <= 1.0
    groups = _assert_exact_poles(design, *plant)
    assert max(len(g["members"]) for g in groups) == 2  # only two roots at z = 0 now


def test_delta_compensator_is_strictly_proper_with_Q_of_degree_nu_plus_1():
    design = digital_design(0.0, 1e-3)
    compensator = design.compensator
    assert compensator.nu == 3 and compensator.q_degree == 4
    assert eliminant_matrix(compensator.R, compensator.P).matrix.shape == (12, 12)
    determinant = pm.determinant(compensator.Q)  # degree 8, monic (coefficients up to 1e20: no tolerance test)
    assert determinant.size == 9 and determinant[-1] == pytest.approx(1.0, rel=1e-12)
    _, _, _, D_w = compensator.state_space()
    assert np.all(D_w == 0.0)
    # the polynomial identity of Theorem III.2.1, in delta, to the design's rounding where the loop
    # lives (|z| = 1.5; its terms are 1e3 times larger than Q F, which is why the scale is theirs)
    effect, bound = _identity_effect(design, _circle(16))
    assert np.all(effect <= bound), effect / bound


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
    A, B, _, _ = _arm(0.0)
    for T in (1e-2, 1e-5, 1e-8):
        A_d, B_d = delta_sampling(A, B, T)
        Phi, Gamma = _zoh(A, B, T)
        np.testing.assert_allclose(T * B_d, Gamma, rtol=1e-12, atol=1e-14 * np.max(np.abs(Gamma)))
        if T >= 1e-5:  # (Phi - I)/T itself has lost digits below
            np.testing.assert_allclose(A_d, (Phi - np.eye(6)) / T, rtol=1e-6, atol=1e-9 * np.max(np.abs(A)))
    # T -> 0: A_d -> A to first order, without the noise of (Phi - I)/T
    A_d, _ = delta_sampling(A, B, 1e-10)
    np.testing.assert_allclose(A_d, A, rtol=0, atol=1e-5 * np.max(np.abs(A)))


def test_unit_dc_gain_of_the_sampled_loop():
    design = digital_design(math.radians(90.0), 5e-3)
    L, L_v, L_y = _sampled_loop(design, *_arm(90.0))
    # L_y (I - L)^-1 L_v at z = 1, next to the slow poles: to LU's rounding and that of L's entries
    # (each ~1 on the diagonal: an absolute eps against 1 - L_ii ~ T)
    dc_gain, bound = solve_error_bound(np.eye(L.shape[0]) - L, L_v, L_y, entries=np.abs(L))
    assert np.all(np.abs(dc_gain - np.eye(2)) <= bound), (dc_gain, bound)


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


def test_Q_is_two_delay_factors_times_the_thesis_observer_Q():
    """Q = Z2 Z1 Q_o with Q_o of Eq. III.4.13; deadbeat: Z_i = (delta + 1/T) I = (z/T) I."""
    T = 1e-3
    design = digital_design(0.0, T)
    Q_o, _ = observer_denominator(delta_from_s([-0.5, -1.0, -1.1, -1.5], T).real, 2, 3)
    np.testing.assert_array_equal(Q_o[0, 1, 0], -1.0)  # Eq. III.4.13: -1 below the diagonal
    delay = np.array([1.0 / T**2, 2.0 / T, 1.0])  # (delta + 1/T)^2
    expected = np.einsum("a,bij->abij", delay, Q_o)  # coefficient a + b of the product
    expected = np.array([sum(expected[a, k - a] for a in range(3) if 0 <= k - a < 3) for k in range(5)])
    np.testing.assert_allclose(design.compensator.Q, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))
    roots = (0.1 + 0.1j, 0.1 - 0.1j, 0.2, -0.3)
    complex_pair = digital_design(0.0, T, delay_observer_poles=roots)
    np.testing.assert_allclose(
        pm.determinant(complex_pair.compensator.Q),
        pm.polynomial_from_roots(np.concatenate([delta_from_s([-0.5, -1.0, -1.1, -1.5], T), delta_from_z(roots, T)])),
        rtol=1e-10,
    )
    assert _characteristic_ratio(complex_pair, *_arm(0.0))[1] <= 1.0


def test_compensator_with_the_fitted_M_solves_theorem_III_2_1():
    """H R + K P = Q F (Theorem III.2.1, in delta) holds for the fitted M: [M P~, -M R~] adds zero."""
    design = digital_design(0.5, 2e-3)
    compensator = design.compensator
    effect, bound = _identity_effect(design, _circle(16))  # as in the test above
    assert np.all(effect <= bound), effect / bound
    P_left, R_left = left_coprime_factors(compensator.R, compensator.P, compensator.nu)
    np.testing.assert_array_equal(P_left[-1], np.eye(2))
    for point in (-3.0 + 2.0j, 40.0j, 700.0):  # P~^-1 R~ = R P^-1
        np.testing.assert_allclose(
            np.linalg.solve(pm.evaluate(P_left, point), pm.evaluate(R_left, point)),
            pm.evaluate(compensator.R, point) @ np.linalg.inv(pm.evaluate(compensator.P, point)),
            # a requirement, not a rounding bound: the factors found in delta itself (coefficients
            # spanning 1e-3..1e9) gave 3.8e-8 here; in the scaled variable of
            # left_coprime_factors 3e-12. The rounding the identity P~ R = R~ P is owed is checked
            # through the loop it builds (the identity test above and the loop polynomial).
            rtol=1e-6,
        )


def test_left_coprime_factors_of_section_III_5():
    """r(s) = s + 2, p(s) = s^2 - 2s - 3 (nu = 2): P~ = p, R~ = r (scalar, monic)."""
    P_left, R_left = left_coprime_factors([2.0, 1.0], [-3.0, -2.0, 1.0], 2)
    np.testing.assert_allclose(P_left[:, 0, 0], [-3.0, -2.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(R_left[:, 0, 0], [2.0, 1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("theta2_deg", (0.0, 90.0))
def test_disturbance_response_follows_the_continuous_design(theta2_deg):
    """The fitted M makes the sampled loop reject joint accelerations as the continuous loop does.

    The continuous loop's response comes from manipulator_design's compensator closed around the
    linear arm (state space, s-plane), the sampled one from the hand-built ZOH loop of this file.
    """
    A, B, C, D = _arm(theta2_deg)
    E = np.zeros((6, 2))
    E[2, 0] = E[3, 1] = 1.0
    A_c, _, C_c, _ = manipulator_design(math.radians(theta2_deg)).compensator.closed_loop_system(A, B, C, D)
    E_c = np.vstack([E, np.zeros((A_c.shape[0] - 6, 2))])
    omegas = np.logspace(-1.0, 1.0, 7)
    continuous = np.array([C_c @ np.linalg.solve(1j * w * np.eye(A_c.shape[0]) - A_c, E_c) for w in omegas])
    mismatch = []
    for T in (2e-3, 1e-3, 1e-4):
        design = digital_design(math.radians(theta2_deg), T)
        L, _, L_y = _sampled_loop(design, A, B, C, D)
        Phi_E = _zoh(A, E, T)[1]
        into = np.vstack([Phi_E, np.zeros((design.state_size, 2))])
        sampled = np.array(
            [L_y @ np.linalg.solve(np.exp(1j * w * T) * np.eye(L.shape[0]) - L, into) * np.exp(0.5j * w * T) for w in omegas]
        )
        np.testing.assert_allclose(sampled, disturbance_response(design, A, B, C, E, omegas), rtol=1e-8)
        mismatch.append(np.max(np.abs(sampled - continuous)) / np.max(np.abs(continuous)))
    # first order in T: measured 3.1e-2, 1.8e-2, 2.0e-3
    assert mismatch[0] > mismatch[1] > mismatch[2] and mismatch[1] < 0.03, mismatch


# --- b. random plants: digital_place ----------------------------------------------------------


def _random_pole_set(rng, count):
    poles = []
    while len(poles) < count:
        if count - len(poles) >= 2 and rng.random() < 0.5:
            pair = complex(-rng.uniform(0.5, 2.0), rng.uniform(0.3, 1.5))
            poles += [pair, pair.conjugate()]
        else:
            poles.append(-rng.uniform(0.5, 2.0))
    return poles


def _random_cases(count=30, seed=2024):
    """Random controllable, observable plants, n <= 6, m, p <= 2, T in [0.01, 0.3] s.

    As in test_design.py, draws whose companion transformation (condition > 1e3) or eliminant
    (> 1e4) of the sampled plant is ill-conditioned, or whose loop is huge (norm > 1e6), are
    skipped: their eigenvalues say more about floating point than about the design.
    """
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        n = int(rng.integers(1, 7))
        m = int(rng.integers(1, min(2, n) + 1))
        p = int(rng.integers(1, 3))
        A = rng.normal(size=(n, n)) / np.sqrt(n)
        B, C = rng.normal(size=(n, m)), rng.normal(size=(p, n))
        D = rng.normal(size=(p, m)) if rng.random() < 0.3 else np.zeros((p, m))
        T = float(rng.uniform(0.01, 0.3))
        A_d, B_d = delta_sampling(A, B, T)
        form = controllable_companion_form(A_d, B_d, C, D)
        eliminant = eliminant_matrix(*structure_theorem(A_d, B_d, C, D)[:2])
        if eliminant.defect or np.linalg.cond(form.transformation) > 1e3 or np.linalg.cond(eliminant.reduced) > 1e4:
            continue
        poles, observer = _random_pole_set(rng, n), _random_pole_set(rng, m * (eliminant.nu - 1))
        delay = rng.uniform(-0.5, 0.5, size=m) if rng.random() < 0.5 else None
        design = digital_place(A, B, C, D, T, poles, observer, delay_observer_poles=delay)
        if np.linalg.norm(_sampled_loop(design, A, B, C, D)[0]) > 1e6:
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
    assert _characteristic_ratio(design, A, B, C, D)[1] <= 1.0
    # ... and the eigenvalues, which repeated poles (z = 0 delay and held-u poles) make sensitive,
    # each within what its conditioning allows (a cluster by its characteristic polynomial)
    _assert_exact_poles(design, A, B, C, D)
    if C.shape[0] == m:  # unit DC gain (at z = 1) by default
        L, L_v, L_y = _sampled_loop(design, A, B, C, D)
        dc_gain, bound = solve_error_bound(np.eye(L.shape[0]) - L, L_v, L_y, entries=np.abs(L))
        assert np.all(np.abs(dc_gain - np.eye(m)) <= bound), (dc_gain, bound)


def test_digital_place_section_III_5():
    A = np.array([[2.0, 3.0], [1.0, 0.0]])
    B, C, D = np.array([[1.0], [0.0]]), np.array([[1.0, 2.0]]), np.zeros((1, 1))
    design = digital_place(A, B, C, D, 0.1, [-3, -4], [-5], delay_observer_poles=[0.3])
    np.testing.assert_allclose(
        np.sort(design.discrete_poles.real), np.sort([0.0, 0.3, *np.exp(np.array([-3.0, -4.0, -5.0]) * 0.1)]), atol=1e-15
    )
    _assert_exact_poles(design, A, B, C, D)


# --- c. the step response tends to the continuous thesis design -------------------------------


def _simulate(L, L_v, L_y, v, steps, chunk=64, start=None):
    """y_0..y_steps of ``x_(k+1) = L x_k + L_v v``, ``y_k = L_y x_k``, x_0 = start (default 0), for
    constant v.

    The same recursion, ``chunk`` samples per numpy call: y_(k+j) = L_y (L^j x_k + sum_(i<j) L^i
    L_v v) for j < chunk (a plain loop over 50 000 samples takes a second).
    """
    size = L.shape[0]
    drive = L_v @ v
    powers, sums = np.empty((chunk, size, size)), np.empty((chunk, size))
    powers[0], sums[0] = np.eye(size), 0.0
    for j in range(1, chunk):
        powers[j], sums[j] = L @ powers[j - 1], L @ sums[j - 1] + drive
    output_map, output_drive = L_y @ powers, sums @ L_y.T
    advance, advance_drive = L @ powers[-1], L @ sums[-1] + drive
    state = np.zeros(size) if start is None else np.asarray(start, dtype=float)
    blocks = []
    for _ in range(steps // chunk + 1):
        blocks.append(output_map @ state + output_drive)
        state = advance @ state + advance_drive
    return np.concatenate(blocks)[: steps + 1]


def _continuous_step(theta2_deg, T, steps):
    """The continuous closed loop of manipulator_design at the sample instants (exact for a step)."""
    plant = _arm(theta2_deg)
    A, B, C, D = manipulator_design(math.radians(theta2_deg)).compensator.closed_loop_system(*plant)
    Phi, Gamma = _zoh(A, B, T)
    step = np.radians([STEP_DEG, STEP_DEG])
    outputs = _simulate(Phi, Gamma, C, step, steps)
    return outputs + (D @ step)[None, :]


def step_deviation(method, T, theta2_deg=0.0):
    """max |theta_sampled - theta_continuous| [deg] over 5 s of a 10 deg step on both joints; and
    the spectral radius of the sampled loop.

    The command is known in advance: at t_k the controller is given v(t_(k+1)) = theta_eq + 10 deg,
    and at the start (t_0, an FMU's initialisation) v(t_0): the controller starts from
    ``s_0 = S0 e_0``, so its first output already answers the step, as the continuous design does.
    """
    design = digital_design(math.radians(theta2_deg), T, method=method)
    plant = _arm(theta2_deg)
    L, L_v, L_y = _sampled_loop(design, *plant)
    steps = round(STEP_DURATION / T)
    radius = float(np.max(np.abs(np.linalg.eigvals(L))))
    v = np.radians([STEP_DEG, STEP_DEG])
    start = np.concatenate([np.zeros(plant[0].shape[0]), design.initial_state(np.concatenate([np.zeros(2), v]))])
    with np.errstate(over="ignore", invalid="ignore"):
        sampled = _simulate(L, L_v, L_y, v, steps, start=start)
    deviation = np.max(np.abs(sampled - _continuous_step(theta2_deg, T, steps)))
    return math.degrees(deviation) if np.isfinite(deviation) else math.inf, radius


def test_delta_step_response_tends_to_the_continuous_design():
    deviations = []
    for T in STEP_PERIODS:
        deviation, radius = step_deviation("delta", T)
        assert radius < 1.0, (T, radius)
        deviations.append(deviation)
    assert all(later < earlier for earlier, later in itertools.pairwise(deviations)), deviations
    assert deviations[STEP_PERIODS.index(1e-3)] < 0.002  # measured 8.8e-4 deg (goal 0.02)
    assert deviations[0] < 0.2  # stable and close at T = 10 ms: measured 0.047 deg


# --- d. the continuous special case of decoupled_denominator ----------------------------------


def _closed_form_E4_IV_1_10(a, b, c, kv, poles):
    """P_F(s) of Eq. E.4 and G of Eq. IV.1.10, written out as the thesis does."""
    w1, w2 = pm.polynomial_from_roots(poles[:3]), pm.polynomial_from_roots(poles[3:])
    gamma1 = a * c - b * b
    P_F = np.zeros((4, 2, 2))
    P_F[:, 0, 0] = (a * c * w1 - b * b * w2) / gamma1
    P_F[:, 0, 1] = b * c * (w1 - w2) / gamma1
    P_F[:, 1, 0] = a * b * (w2 - w1) / gamma1
    P_F[:, 1, 1] = (a * c * w2 - b * b * w1) / gamma1
    c1, c2 = -np.prod(poles[:3]).real, -np.prod(poles[3:]).real  # Eqs. D.2.7-D.2.8
    G = np.array([[-c * c1, b * c2], [b * c1, -a * c2]]) / (kv * gamma1)
    return P_F, G


@pytest.mark.parametrize("name, theta2_deg, kv, poles", TABLE_CASES, ids=[c[0] for c in TABLE_CASES])
def test_decoupled_denominator_is_the_thesis_choice(name, theta2_deg, kv, poles):
    a, b, c, kd = linear_coefficients(math.radians(theta2_deg), TABLE_II_1)
    R, P = manipulator_factorisation(a, b, c, kd, kv)
    w = [pm.polynomial_from_roots(poles[:3]), pm.polynomial_from_roots(poles[3:])]
    P_F, G = decoupled_denominator(R, P, w)
    P_F_thesis, G_thesis = _closed_form_E4_IV_1_10(a, b, c, kv, np.asarray(poles))
    np.testing.assert_allclose(P_F, P_F_thesis, rtol=1e-12, atol=1e-12 * np.max(np.abs(P_F_thesis)))
    np.testing.assert_allclose(G, G_thesis, rtol=1e-12)
    design = manipulator_design(math.radians(theta2_deg), poles=poles, kv=kv)
    np.testing.assert_allclose(design.compensator.P_F, P_F, rtol=1e-12, atol=1e-12 * np.max(np.abs(P_F)))
    np.testing.assert_allclose(design.G, G, rtol=1e-12)
    if name == "V.1":  # printed .5335, .1486, .1718, .0689
        np.testing.assert_allclose(G.ravel(), [0.5335, 0.1486, 0.1718, 0.0689], rtol=5e-3, atol=5e-4)


def test_decoupled_denominator_refuses_what_it_cannot_decouple():
    R, P = manipulator_factorisation(*linear_coefficients(0.0, TABLE_II_1), 34.2)
    w = pm.polynomial_from_roots([-1, -2, -3])
    with pytest.raises(DesignError) as info:
        decoupled_denominator(np.zeros((1, 2, 2)), P, [w, w[:3], 2 * w])
    message = str(info.value)
    assert "R(0) must be nonsingular" in message
    assert "w_polynomials[1] must be monic of degree 3" in message
    assert "w_polynomials[2] must be monic of degree 3" in message
    with pytest.raises(DesignError, match="expected 2 polynomials, got 1"):
        decoupled_denominator(R, P, [w])


# --- generalised design.py: Q of any row degree, state_space of Q^-1 [K H] ----------------------


def test_observer_denominator_of_degree_nu_has_the_roots():
    roots = [-0.5, -1.0, -1.1, -1.5, -7.0, -8.0]
    Q, _ = observer_denominator(roots, 2, 3, q_degree=3)
    assert Q.shape == (4, 2, 2)
    np.testing.assert_allclose(pm.determinant(Q), pm.polynomial_from_roots(roots), rtol=1e-13)
    np.testing.assert_array_equal(pm.leading_row_matrix(Q), np.eye(2))


def test_state_space_realises_Q_inverse_K_H():
    compensator = digital_design(0.4, 5e-3).compensator
    A_w, B_w, C_w, D_w = compensator.state_space()
    assert A_w.shape == (8, 8) and np.all(D_w == 0.0)
    N = np.concatenate([compensator.K, compensator.H], axis=2)
    for point in (-7.0 + 3.0j, 50.0j, 300.0):
        realised = C_w @ np.linalg.solve(point * np.eye(8) - A_w, B_w)
        fraction = np.linalg.solve(pm.evaluate(compensator.Q, point), pm.evaluate(N, point))
        np.testing.assert_allclose(realised, fraction, rtol=1e-8)


def test_continuous_state_space_unchanged_for_the_thesis_degree():
    compensator = manipulator_design(0.0).compensator
    assert compensator.q_degree == compensator.nu - 1 == 2
    A_c, _, _, D_c = compensator.state_space()
    assert A_c.shape == (4, 4) and np.any(D_c[:, 2:] != 0)


def test_q_degree_outside_nu_minus_1_and_nu_is_refused():
    from controller_fmu import compensator_from_denominator

    compensator = manipulator_design(0.0).compensator
    with pytest.raises(DesignError, match="q_degree must be nu - 1 = 2 .* or nu = 3"):
        compensator_from_denominator(
            compensator.R, compensator.P, compensator.P_F, compensator.G, [-1] * 8, q_degree=4
        )


# --- e. validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "arguments, error, message",
    [
        ({"sample_period": math.nan}, InvalidSamplingError, r"sample_period must be a finite number > 0 \[s\]; got nan"),
        ({"sample_period": -1e-3}, InvalidSamplingError, "sample_period must be a finite number > 0 .* got -0.001"),
        ({"sample_period": math.inf}, InvalidSamplingError, "sample_period must be a finite number > 0"),
        ({"sample_period": 0.0}, InvalidSamplingError, "sample_period must be a finite number > 0"),
        ({"method": "euler"}, InvalidSamplingError, "method must be one of 'delta', 'zoh', 'tustin'; got 'euler'"),
        ({"poles": THESIS_POLES[:5]}, InvalidPoleSetError, "poles: expected 6 values, got 5"),
        (
            {"poles": (-3.2 - 0.2j, -3.2 + 0.2j, 900, -3 - 1j, -3 + 1j, -800)},
            InvalidPoleSetError,
            r"poles: every pole must have a negative real part \(Re\(s\) < 0\); got 900",
        ),
        ({"poles": (-1, -2, math.nan, -1, -2, -3)}, InvalidPoleSetError, "poles: every pole must be finite"),
        ({"observer_poles": (-1, -2, -3)}, InvalidPoleSetError, "observer_poles: expected 4 values, got 3"),
        (
            {"delay_observer_poles": (0.0, 0.0, 0.0, 1.0)},
            InvalidPoleSetError,
            r"delay_observer_poles: every pole must lie inside the unit circle \(\|z\| < 1\); got 1",
        ),
        (
            {"delay_observer_poles": (0.5j, 0.2, 0.0, 0.0)},
            InvalidPoleSetError,
            "delay_observer_poles: the set must be self-conjugate",
        ),
        (
            {"delay_observer_poles": (0.5j, 0.2, -0.5j, 0.0)},
            InvalidPoleSetError,
            r"delay_observer_poles\[0:2\] must be self-conjugate",
        ),
        ({"delay_observer_poles": (0.0, 0.0)}, InvalidPoleSetError, "delay_observer_poles: expected 4 values, got 2"),
        ({"kv": -1.0}, DesignError, "kv must be a positive finite number"),
    ],
)
def test_bad_arguments_raise_a_typed_error_naming_the_parameter(arguments, error, message):
    call = {"theta2_eq": 0.0, "sample_period": 1e-3} | arguments
    with pytest.raises(error, match=message) as info:
        digital_design(**call)
    assert isinstance(info.value, ValueError)


def test_every_problem_is_reported_at_once():
    with pytest.raises(DesignError) as info:
        digital_design(math.nan, -1.0, poles=(-1, -2), method="bilinear", delay_observer_poles=(2.0, 0.0, 0.0, 0.0))
    problems = info.value.problems
    assert len(problems) == 5, problems  # theta2_eq, sample_period, method, poles, delay poles
    assert type(info.value) is DesignError  # problems of several kinds: their common base
    with pytest.raises(InvalidSamplingError) as info:
        digital_design(0.0, math.nan, method="bilinear")
    assert len(info.value.problems) == 2


def test_digital_place_validation():
    A, B, C, D = np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    with pytest.raises(DesignError) as info:
        digital_place(A, B, C, D, -0.1, [-1], [-2], delay_observer_poles=[1.5])
    assert len(info.value.problems) == 3
    with pytest.raises(InvalidPoleSetError, match="observer_poles: expected 1 values, got 2"):
        digital_place(A, B, C, D, 0.1, [-1, -2], [-2, -3])


# --- f. emulation: zoh and tustin -------------------------------------------------------------


@pytest.mark.parametrize("method", ["zoh", "tustin", "delta"])
def test_difference_equation_is_the_sampled_compensator_with_one_sample_delay(method):
    """u from the DigitalDesign equals the sampled compensator's recursion with one sample of delay, run
    here on python-control's matrices (emulation) or on the delta compensator's realisation."""
    T = 1e-3
    design = digital_design(0.0, T, method=method)
    if method == "delta":  # the delta compensator in z form
        A_w, B_w, C_w, D_w = design.compensator.state_space()
        Ad, Bd, Cd, Dd = np.eye(A_w.shape[0]) + T * A_w, T * B_w, C_w, D_w
        G = design.G
    else:
        continuous = design.continuous_design
        sampled = control.sample_system(control.ss(*continuous.compensator.state_space()), T, method=method)
        Ad, Bd, Cd, Dd = sampled.A, sampled.B, sampled.C, sampled.D
        G = continuous.G
    rng = np.random.default_rng(11)
    inputs = rng.normal(size=(30, 4)) * 0.01  # [y; v] deviations
    xi, u = np.zeros(Ad.shape[0]), np.zeros(2)
    state = design.initial_state()
    for e in inputs:
        np.testing.assert_allclose(design.output(state), u, rtol=1e-9, atol=1e-12 * max(1.0, np.max(np.abs(u))))
        y, v = e[:2], e[2:]
        xi = Ad @ xi + Bd[:, :2] @ u + Bd[:, 2:] @ y
        u = np.linalg.solve(np.eye(2) - Dd[:, :2], G @ v + Cd @ xi + Dd[:, 2:] @ y)
        state = design.update(state, e)
    assert np.any(u != 0.0)


def test_emulation_discrete_poles_and_type():
    T = 1e-4
    design = digital_design(0.0, T, method="tustin")
    assert isinstance(design, DigitalDesign) and design.compensator is None
    assert design.discrete_poles.size == 12 and design.state_size == 6
    continuous = design.continuous_design
    np.testing.assert_allclose(
        design.discrete_poles[:10],
        np.exp(np.concatenate([continuous.poles, continuous.observer_poles]) * T),
        rtol=1e-15,
    )


# --- the numbers behind the assertions --------------------------------------------------------


def report():
    """Print the pole errors against their bounds, the deviation table and the stability of every method."""
    print("a. arm, hand-built sampled loop: poles (worst error/bound; backward error/rounding), characteristic polynomial:")
    for theta2_deg in ARM_ANGLES_DEG:
        for T in ARM_PERIODS:
            plant = _arm(theta2_deg)
            design = digital_design(math.radians(theta2_deg), T)
            groups, backward_ratio = _pole_check(design, *plant)
            ratio, over_bound = _characteristic_ratio(design, *plant)
            print(
                f"   theta20 = {theta2_deg:6.1f} deg  T = {T * 1e3:5.1f} ms:  poles {_worst(groups):.1e} "
                f"(backward {backward_ratio:.1e}; clusters {sorted(len(g['members']) for g in groups if len(g['members']) > 1)})  "
                f"char. poly {ratio:.0e} ({over_bound:.1e} of its bound)"
            )
    worst_poles = max(_worst(_pole_check(c[4], *c[:4])[0]) for c in RANDOM_CASES)
    worst_ratio = max(_characteristic_ratio(c[4], *c[:4])[1] for c in RANDOM_CASES)
    print(f"b. {len(RANDOM_CASES)} random plants: poles {worst_poles:.1e} of their bounds, char. poly {worst_ratio:.1e} of its bound")
    print(f"c./f. 10 deg step, theta20 = 0, {STEP_DURATION:g} s: max |theta - theta_continuous| [deg], spectral radius")
    for method in ("delta", "zoh", "tustin"):
        for T in STEP_PERIODS:
            deviation, radius = step_deviation(method, T)
            verdict = "stable" if radius < 1 else "UNSTABLE"
            print(f"   {method:6s} T = {T * 1e3:4.1f} ms: {deviation:10.3e} deg  rho = {radius:.6f}  {verdict}")


if __name__ == "__main__":
    report()


@pytest.mark.parametrize("T", [1e-300, 1e-6, 10.0])
def test_sample_periods_outside_the_designs_range_are_refused_by_name(T):
    """1e-300 s ended in numpy's 'Array must not contain infs or NaNs'; 1e-6 s and 10 s in errors of the
    polynomial design that do not name the sample period."""
    with pytest.raises(InvalidSamplingError, match=r"sample_period must lie in \[1e-05, 1\] s for the arm's design"):
        digital_design(0.0, T)
