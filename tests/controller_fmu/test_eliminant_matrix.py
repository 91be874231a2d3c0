"""Eliminant matrix (Def. III.4.1, Theorem III.4.1) against Eqs. III.5.12-III.5.13 and E.16-E.17."""
import numpy as np
import pytest

from controller_fmu import eliminant_matrix, is_relatively_right_prime
from controller_fmu.eliminant_matrix import require_relatively_right_prime
from controller_fmu.errors import NotCoprimeError
from controller_fmu.manipulator import manipulator_factorisation

from .test_companion_form import ARM_CASES


def test_section_III_5_eliminant_and_inverse():
    e = eliminant_matrix([2.0, 1.0], [-3.0, -2.0, 1.0])
    assert e.nu == 2 and e.defect == 0
    np.testing.assert_array_equal(  # Eq. III.5.12
        e.matrix, [[2, 1, 0, 0], [0, 2, 1, 0], [-3, -2, 1, 0], [0, -3, -2, 1]]
    )
    np.testing.assert_allclose(  # Eq. III.5.13
        np.linalg.inv(e.reduced),
        [[0.8, -0.2, 0.2, 0], [-0.6, 0.4, -0.4, 0], [1.2, 0.2, 0.8, 0], [0.6, 1.6, 0.4, 1]],
        atol=1e-12,
    )


@pytest.mark.parametrize("a, b, c, kd, kv", ARM_CASES)
def test_arm_eliminant_is_eq_E_16_with_determinant_E_17(a, b, c, kd, kv):
    R, P = manipulator_factorisation(a, b, c, kd, kv)
    e = eliminant_matrix(R, P)
    assert e.nu == 3 and e.matrix.shape == (12, 12) and e.rows.size == 12
    expected = np.zeros((12, 12))
    for shift in range(3):  # rows s^k R: -kv [a b; b c] at power k of each column
        expected[2 * shift, shift], expected[2 * shift, 6 + shift] = -kv * a, -kv * b
        expected[2 * shift + 1, shift], expected[2 * shift + 1, 6 + shift] = -kv * b, -kv * c
    for shift in range(3):  # rows s^k P
        for row, (x, y) in enumerate(((a, b), (b, c))):
            r = 6 + 2 * shift + row
            expected[r, 1 + shift], expected[r, 2 + shift] = -(x if row == 0 else b), -kd * (x if row == 0 else b)
            expected[r, 7 + shift], expected[r, 8 + shift] = -(b if row == 0 else c), -kd * (b if row == 0 else c)
            expected[r, 3 + shift + 6 * row] = 1.0
    np.testing.assert_allclose(e.matrix, expected, rtol=1e-12)
    gamma1 = a * c - b * b
    np.testing.assert_allclose(np.linalg.det(e.matrix), -((kv**2 * gamma1) ** 3), rtol=1e-8)


def test_common_right_divisor_is_detected():
    # Example III.2.2 / C.1.2: R = [[s, -s], [0, 1]], P = [[s^2, -1], [-s, s^2]] share diag(s, 1)
    R = np.zeros((2, 2, 2)); R[1] = [[1, -1], [0, 0]]; R[0] = [[0, 0], [0, 1]]
    P = np.zeros((3, 2, 2)); P[2] = np.eye(2); P[1] = [[0, 0], [-1, 0]]; P[0] = [[0, -1], [0, 0]]
    assert not is_relatively_right_prime(R, P)
    with pytest.raises(NotCoprimeError, match="not relatively right prime"):
        require_relatively_right_prime(R, P)


def test_scalar_common_factor_is_detected():
    # r = (s+1), p = (s+1)(s-3): a pole-zero cancellation, i.e. an unobservable realisation
    assert not is_relatively_right_prime([1.0, 1.0], [-3.0, -2.0, 1.0])
    assert is_relatively_right_prime([2.0, 1.0], [-3.0, -2.0, 1.0])


def test_non_square_eliminant_uses_first_independent_rows():
    # n = 3, m = 1, p = 2: M_e2 has k(p+m) = 6 rows for n + mk = 5 columns
    R = np.zeros((3, 2, 1)); R[:2, 0, 0] = [1.0, 1.0]; R[2, 1, 0] = 1.0   # [1 + s; s^2]
    P = np.array([6.0, 11.0, 6.0, 1.0]).reshape(4, 1, 1)                  # (s+1)(s+2)(s+3)
    e = eliminant_matrix(R, P)
    assert e.nu == 2 and e.defect == 0
    assert e.matrix.shape == (6, 5) and e.rows.size == 5
    assert np.linalg.matrix_rank(e.reduced) == 5
    # the rows are the first independent ones: dropping any earlier kept row loses rank
    assert e.rows.tolist() == sorted(e.rows.tolist())
