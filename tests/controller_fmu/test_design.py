"""controller_fmu.design: place() (Section III.5's numbers and, for random plants, the poles of the
assembled loop), the decoupled denominator of Chapter IV in general, Q of either row degree."""
import math

import numpy as np
import pytest

from controller_fmu import (
    THESIS_POLES,
    DesignError,
    InvalidPoleSetError,
    NotCoprimeError,
    decoupled_denominator,
    digital_design,
    eliminant_matrix,
    manipulator_design,
    observer_denominator,
    place,
    structure_theorem,
)
from controller_fmu import polynomial_matrix as pm
from controller_fmu.companion_form import controllable_companion_form
from controller_fmu.manipulator import manipulator_factorisation
from plant_fmu.linearization import linear_coefficients
from plant_fmu.parameters import TABLE_II_1

from ..error_bounds import (
    assert_eigenvalues,
    backward_errors,
    balance,
    balancing_scale,
    determinant_error_bound,
    eigensolver_perturbation,
    gamma,
    identity_residual_effect,
    solve_error_bound,
)
from .random_systems import random_plant, random_pole_set

SISO_A = np.array([[2.0, 3.0], [1.0, 0.0]])  # T(s) = (s+2)/(s^2-2s-3), controllable form
SISO_B = np.array([[1.0], [0.0]])
SISO_C = np.array([[1.0, 2.0]])
SISO_D = np.zeros((1, 1))


def test_section_III_5_compensator():
    c = place(SISO_A, SISO_B, SISO_C, SISO_D, [-3, -4], [-5])
    assert c.nu == 2
    np.testing.assert_allclose(c.H[:, 0, 0], [-34.8, -10.8], atol=1e-10)  # Eq. III.5.21
    np.testing.assert_allclose(c.K[:, 0, 0], [1.8, 0.0], atol=1e-10)
    np.testing.assert_allclose(c.Q[:, 0, 0], [5.0, 1.0], atol=1e-12)  # Eq. III.5.15
    np.testing.assert_allclose(c.beta, [[-75, -60, -9, 0]], atol=1e-10)  # Eq. III.5.18
    np.testing.assert_allclose(c.P_F[:, 0, 0], [12, 7, 1], atol=1e-12)  # Eq. III.5.11
    # closed loop poles -3, -4 and the cancelled -5 (text after Eq. III.5.22)
    A, _, _, _ = c.closed_loop_system(SISO_A, SISO_B, SISO_C, SISO_D)
    assert_eigenvalues(A, [-5, -4, -3], 2 * eigensolver_perturbation(A))  # the design exact to rounding


def _random_cases(count=40, seed=2024):
    """Random controllable, observable plants, n <= 8, m, p <= 3, that are numerically sane.

    The companion-form route of the thesis is ill-conditioned for some random plants (nearly
    cancelling poles and zeros give huge gains); checking eigenvalues of such a loop says more
    about floating point than about the design, so those draws are skipped: companion
    transformation condition <= 1e3, eliminant condition <= 1e4, loop norm <= 1e5.
    """
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < count:
        A, B, C, D = random_plant(rng, 8, 3, 3)
        n, m = B.shape
        form = controllable_companion_form(A, B, C, D)
        R, P, _ = structure_theorem(A, B, C, D)
        e = eliminant_matrix(R, P)
        if np.linalg.cond(form.transformation) > 1e3 or np.linalg.cond(e.reduced) > 1e4:
            continue
        if n + m * (e.nu - 1) > 16:
            continue
        poles, observer = random_pole_set(rng, n), random_pole_set(rng, m * (e.nu - 1))
        compensator = place(A, B, C, D, poles, observer)
        loop = compensator.closed_loop_system(A, B, C, D)
        if np.linalg.norm(loop[0]) > 1e5:
            continue
        conditioning = np.linalg.cond(form.transformation) * np.linalg.cond(e.reduced)
        cases.append((A, B, C, D, poles, observer, compensator, loop, conditioning))
    return cases


CASES = _random_cases()


@pytest.mark.parametrize("case", CASES, ids=[f"n{c[0].shape[0]}m{c[1].shape[1]}p{c[2].shape[0]}" for c in CASES])
def test_assembled_loop_has_exactly_the_requested_poles(case):
    A, B, C, D, poles, observer, compensator, (A_loop, B_loop, C_loop, D_loop), conditioning = case
    wanted = np.concatenate([poles, observer])
    size = wanted.size
    assert A_loop.shape == (size, size)
    # Second method: det(sI - A_loop) of the state-space assembly equals prod(s - wanted) on a
    # circle enclosing the spectrum (size + 1 points fix a monic polynomial of degree size), to the
    # rounding of det (LU) and of the design's solve of H R + K P = Q F.
    radius = 2 * np.max(np.abs(wanted)) + 1
    points = radius * np.exp(2j * np.pi * (np.arange(size + 1) + 0.5) / (size + 1))
    _, design_bound = identity_residual_effect(compensator, points)
    for s, allowed in zip(points, design_bound):
        ratio = np.linalg.det(s * np.eye(size) - A_loop) / np.prod(s - wanted)
        np.testing.assert_allclose(ratio, 1.0, rtol=determinant_error_bound(s * np.eye(size) - A_loop) + allowed)
    # Forward check: each eigenvalue within what its conditioning allows (a cluster by its
    # characteristic polynomial and eps^(1/k)). The design reaches R(s), P(s) through the companion
    # transformation and [H, K] through the eliminant: each solve magnifies the rounding by its
    # condition number, so the loop may be off by cond(T) cond(eliminant) times its rounding (that
    # product is at most 1e7 here: the draws above), which each wanted pole's backward error shows.
    rounding = eigensolver_perturbation(A_loop)
    design = conditioning * rounding
    assert np.max(backward_errors(A_loop, wanted)) <= design
    assert_eigenvalues(A_loop, wanted, rounding + design)
    if C.shape[0] == B.shape[1]:  # p = m: unit DC gain by default
        # -C A^-1 B + D to the rounding of LU and, to first order, ||C A^-1|| ||E|| ||A^-1 B|| for
        # the design's error E (in the balanced coordinates, where ||E|| is bounded)
        dc_gain, bound = solve_error_bound(-A_loop, B_loop, C_loop)
        scale = balancing_scale(A_loop)
        inverse = np.linalg.inv(-balance(A_loop))
        bound = bound + np.linalg.norm((C_loop * scale) @ inverse, 2) * design * np.linalg.norm(inverse @ (B_loop / scale[:, None]), 2)
        assert np.all(np.abs(dc_gain + D_loop - np.eye(B.shape[1])) <= bound), (dc_gain + D_loop, bound)


def test_complex_pair_that_cannot_be_split_over_the_columns():
    # n = 2, m = 2: column degrees (1, 1); the pair -1 +- 2j needs the coupled P_F(s)
    A = np.array([[0.0, 1.0], [-2.0, 0.5]])
    B, C, D = np.eye(2), np.array([[1.0, 0.0], [0.0, 1.0]]), np.zeros((2, 2))
    c = place(A, B, C, D, [-1 + 2j, -1 - 2j], [])
    A_loop = c.closed_loop_system(A, B, C, D)[0]
    assert_eigenvalues(A_loop, [-1 - 2j, -1 + 2j], 2 * eigensolver_perturbation(A_loop))


def test_arm_complex_pairs_across_triples():
    # the arm has d = (3, 3); two pairs plus two reals in any order must work
    from controller_fmu.manipulator import manipulator_factorisation
    from controller_fmu.design import closed_loop_denominator
    from controller_fmu import polynomial_matrix as pm

    _, P = manipulator_factorisation(-3530.6, 5227.2, -9023.5, 2e-4, 34.2)
    poles = [-1 + 1j, -1 - 1j, -2 + 1j, -2 - 1j, -5, -6]
    P_F = closed_loop_denominator(P, poles)
    # |P_F| = det(Gamma_c[P]) prod(s - p): its coefficients (the well-conditioned form of its
    # roots), to the rounding of the products that form them: P_F's entries (sums of m products of
    # W's coefficients), the determinant's two products, and prod(s - p) (positive coefficients,
    # so its rounding is relative), gamma(4 (d + 1) m) of the same products of absolute values
    determinant = pm.determinant(P_F)
    leading = np.linalg.det(pm.leading_column_matrix(P))
    expected = leading * pm.polynomial_from_roots(poles).real
    magnitude = pm.add(pm.multiply(np.abs(P_F[:, :1, :1]), np.abs(P_F[:, 1:, 1:])), pm.multiply(np.abs(P_F[:, :1, 1:]), np.abs(P_F[:, 1:, :1])))[:, 0, 0]
    bound = gamma(4 * P_F.shape[0] * 2) * (magnitude + np.abs(expected))
    assert np.all(np.abs(determinant - expected) <= bound), (determinant - expected, bound)


@pytest.mark.parametrize(
    "poles, observer, message",
    [
        ([-3], [-5], "poles: expected 2 values, got 1"),
        ([-3, 4], [-5], r"negative real part .* got 4"),
        ([-3 + 1j, -4], [-5], "self-conjugate; no conjugate for -3\\+1j"),
        ([-3, np.nan], [-5], "finite"),
        ([-3, -4], [-5, -6], "observer_poles: expected 1 values, got 2"),
        ([-3, -4], [0.5], "observer_poles: every pole must have a negative real part"),
    ],
)
def test_bad_pole_sets_name_the_parameter(poles, observer, message):
    with pytest.raises(InvalidPoleSetError, match=message):
        place(SISO_A, SISO_B, SISO_C, SISO_D, poles, observer)


def test_all_problems_are_reported_at_once():
    with pytest.raises(InvalidPoleSetError) as info:
        place(SISO_A, SISO_B, SISO_C, SISO_D, [-3 + 1j, 2, -1], [-5])
    assert len(info.value.problems) == 3  # count, unstable, not self-conjugate
    assert isinstance(info.value, ValueError)


def test_unobservable_plant_is_refused():
    # (s+1)/((s+1)(s-3)) realised in controllable form: a cancellation
    A = np.array([[2.0, 3.0], [1.0, 0.0]])
    with pytest.raises(NotCoprimeError, match="not observable"):
        place(A, SISO_B, np.array([[1.0, 1.0]]), SISO_D, [-3, -4], [-5])


# --- the decoupled choice of Chapter IV, in general (decoupled_denominator) --------------------


TABLE_V7_POLES = (-3.2 - 0.2j, -3.2 + 0.2j, -90.0, -3.0 - 1.0j, -3.0 + 1.0j, -80.0)


TABLE_CASES = (
    ("V.1", 0.0, 34.2, THESIS_POLES),
    ("V.2", 30.0, 0.684, THESIS_POLES),
    ("V.3", 90.0, 0.684, THESIS_POLES),
    ("V.4", 135.0, 0.684, THESIS_POLES),
    ("V.5", -45.0, 0.684, THESIS_POLES),
    ("V.6", 32.61, 34.2, THESIS_POLES),
    ("V.7", 0.0, 34.2, TABLE_V7_POLES),
)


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


# --- Q of any row degree, state_space of Q^-1 [K H] -------------------------------------------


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
