"""place(): Section III.5's numbers and, for random plants, the poles of the assembled loop."""
import numpy as np
import pytest

from controller_fmu import InvalidPoleSetError, NotCoprimeError, eliminant_matrix, place, structure_theorem
from controller_fmu.companion_form import controllable_companion_form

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


def _random_pole_set(rng, count):
    poles = []
    while len(poles) < count:
        if count - len(poles) >= 2 and rng.random() < 0.5:
            pair = complex(-rng.uniform(0.5, 2.0), rng.uniform(0.3, 1.5))
            poles += [pair, pair.conjugate()]
        else:
            poles.append(-rng.uniform(0.5, 2.0))
    return poles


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
        n = int(rng.integers(1, 9))
        m = int(rng.integers(1, min(3, n) + 1))
        p = int(rng.integers(1, 4))
        A = rng.normal(size=(n, n)) / np.sqrt(n)
        B, C = rng.normal(size=(n, m)), rng.normal(size=(p, n))
        D = rng.normal(size=(p, m)) if rng.random() < 0.3 else np.zeros((p, m))
        form = controllable_companion_form(A, B, C, D)
        R, P, _ = structure_theorem(A, B, C, D)
        e = eliminant_matrix(R, P)
        if np.linalg.cond(form.transformation) > 1e3 or np.linalg.cond(e.reduced) > 1e4:
            continue
        if n + m * (e.nu - 1) > 16:
            continue
        poles, observer = _random_pole_set(rng, n), _random_pole_set(rng, m * (e.nu - 1))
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
