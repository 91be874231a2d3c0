"""Polynomial-matrix helpers against Example III.2.1 and evaluation at points (a second method)."""
import numpy as np
import pytest

from controller_fmu import polynomial_matrix as pm


def example_III_2_1():
    """M(s) = [[s^2 - 3, 1, 2s], [4s + 2, 2, 0], [-s^2, s + 3, -3s + 2]] (Eq. III.2.1)."""
    M = np.zeros((3, 3, 3))
    M[0] = [[-3, 1, 0], [2, 2, 0], [0, 3, 2]]
    M[1] = [[0, 0, 2], [4, 0, 0], [0, 1, -3]]
    M[2] = [[1, 0, 0], [0, 0, 0], [-1, 0, 0]]
    return M


def test_example_III_2_1_degrees_and_gamma():
    M = example_III_2_1()
    assert pm.column_degrees(M).tolist() == [2, 1, 1]
    assert pm.row_degrees(M).tolist() == [2, 1, 2]  # Example C.1.1
    np.testing.assert_array_equal(pm.leading_column_matrix(M), [[1, 0, 2], [0, 0, 0], [-1, 1, -3]])
    np.testing.assert_array_equal(pm.leading_row_matrix(M), [[1, 0, 0], [4, 0, 0], [-1, 0, 0]])
    assert not pm.is_column_proper(M)  # |Gamma_c| = 0 (text after Eq. III.2.2)


@pytest.mark.parametrize("size", [1, 2, 3, 4])
def test_determinant_and_adjugate_agree_with_pointwise_evaluation(size):
    rng = np.random.default_rng(size)
    M = rng.normal(size=(3, size, size))
    determinant = pm.determinant(M)
    adjugate = pm.adjugate(M)
    for s in (0.3, -1.7 + 0.4j, 2.5j):
        value = pm.evaluate(M, s)
        np.testing.assert_allclose(
            np.polynomial.polynomial.polyval(s, determinant), np.linalg.det(value), rtol=1e-10
        )
        np.testing.assert_allclose(
            value @ pm.evaluate(adjugate, s), np.linalg.det(value) * np.eye(size), atol=1e-9
        )


def test_multiply_is_the_product_of_values():
    rng = np.random.default_rng(0)
    first, second = rng.normal(size=(3, 2, 3)), rng.normal(size=(2, 3, 4))
    product = pm.multiply(first, second)
    for s in (0.5, -2.0 + 1.0j):
        np.testing.assert_allclose(
            pm.evaluate(product, s), pm.evaluate(first, s) @ pm.evaluate(second, s), rtol=1e-12
        )


def test_polynomial_from_roots_gives_the_thesis_q():
    np.testing.assert_allclose(
        pm.polynomial_from_roots([-0.5, -1.0, -1.1, -1.5]), [0.825, 3.775, 6.05, 4.1, 1.0], rtol=1e-12
    )


def test_bad_shapes_are_rejected_with_the_shapes_named():
    with pytest.raises(ValueError, match="2x3 by a 2x2"):
        pm.multiply(np.zeros((1, 2, 3)), np.zeros((1, 2, 2)))
    with pytest.raises(ValueError, match="square"):
        pm.determinant(np.zeros((1, 2, 3)))
