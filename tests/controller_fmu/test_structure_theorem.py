"""Structure theorem T(s) = R(s)P^-1(s) (Theorem C.5.1) against C(sI-A)^-1 B + D."""
import numpy as np
import pytest

from controller_fmu import polynomial_matrix as pm
from controller_fmu import structure_theorem

from .test_companion_form import ARM_CASES, arm_matrices


@pytest.mark.parametrize("n, m, p", [(2, 1, 1), (4, 2, 1), (6, 2, 2), (7, 3, 2), (5, 2, 3)])
def test_R_P_inverse_is_the_transfer_matrix(n, m, p):
    rng = np.random.default_rng(n * 100 + m * 10 + p)
    A, B, C, D = rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m))
    R, P, d = structure_theorem(A, B, C, D)
    assert pm.is_column_proper(P)
    assert pm.column_degrees(P).tolist() == d.tolist()
    assert np.all(pm.column_degrees(R) <= d)
    for s in (0.3 + 0.9j, -1.5, 4.0j):
        T = C @ np.linalg.solve(s * np.eye(n) - A, B) + D
        np.testing.assert_allclose(pm.evaluate(R, s) @ np.linalg.inv(pm.evaluate(P, s)), T, rtol=1e-7)


@pytest.mark.parametrize("a, b, c, kd, kv", ARM_CASES)
def test_arm_factorisation_is_eq_IV_1_1(a, b, c, kd, kv):
    R, P, d = structure_theorem(*arm_matrices(a, b, c, kd, kv))
    assert d.tolist() == [3, 3]
    np.testing.assert_allclose(pm.trim(R)[0], -kv * np.array([[a, b], [b, c]]), rtol=1e-9)
    expected = np.zeros((4, 2, 2))
    expected[3] = np.eye(2)
    expected[2] = -kd * np.array([[a, b], [b, c]])
    expected[1] = -np.array([[a, b], [b, c]])
    np.testing.assert_allclose(P, expected, rtol=1e-9, atol=1e-9)


def test_section_III_5_example_from_any_realisation():
    # T(s) = (s+2)/(s^2-2s-3) in observable form, a different realisation from the docstring's
    A = np.array([[2.0, 1.0], [3.0, 0.0]])
    B = np.array([[1.0], [2.0]])
    C = np.array([[1.0, 0.0]])
    R, P, d = structure_theorem(A, B, C, np.zeros((1, 1)))
    np.testing.assert_allclose(R[:, 0, 0], [2.0, 1.0, 0.0], atol=1e-12)  # r(s) = s + 2
    np.testing.assert_allclose(P[:, 0, 0], [-3.0, -2.0, 1.0], atol=1e-12)  # Eq. III.5.2
