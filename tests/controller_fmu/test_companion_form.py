"""Controllable companion form (App. C.3-C.4) against the thesis' closed forms for the arm."""
import numpy as np
import pytest

from controller_fmu import NotControllableError, controllability_indices, controllable_companion_form


def arm_matrices(a, b, c, kd, kv):
    """A, B, C of Eq. B.24 / II.3.10-II.3.11 written out from the thesis' a, b, c, kd."""
    A = np.array(
        [
            [0, 0, 1, 0, 0, 0],
            [0, 0, 0, 1, 0, 0],
            [a, b, kd * a, kd * b, -a, -b],
            [b, c, kd * b, kd * c, -b, -c],
            [0, 0, 0, 0, 0, 0],
            [0, 0, 0, 0, 0, 0],
        ],
        dtype=float,
    )
    B = kv * np.array([[0, 0], [0, 0], [0, 0], [0, 0], [1, 0], [0, 1]], dtype=float)
    C = np.hstack([np.eye(2), np.zeros((2, 4))])
    return A, B, C, np.zeros((2, 2))


# a, b, c of the arm at theta20 = 0 (Table II.1), and a made-up second set
ARM_CASES = [(-3530.6, 5227.2, -9023.5, 0.2 / 949.2, 34.2), (-1200.0, 300.0, -2500.0, 2e-4, 0.684)]


@pytest.mark.parametrize("a, b, c, kd, kv", ARM_CASES)
def test_arm_companion_form_is_eqs_C_4_10_to_C_4_14(a, b, c, kd, kv):
    A, B, C, D = arm_matrices(a, b, c, kd, kv)
    form = controllable_companion_form(A, B, C, D)
    assert form.indices.tolist() == [3, 3]  # Eq. C.4.4
    gamma1 = a * c - b * b
    Q = (1 / kv) * np.array(  # Eq. C.4.10
        [
            [-c / gamma1, b / gamma1, 0, 0, 0, 0],
            [0, 0, -c / gamma1, b / gamma1, 0, 0],
            [-1, 0, -kd, 0, 1, 0],
            [b / gamma1, -a / gamma1, 0, 0, 0, 0],
            [0, 0, b / gamma1, -a / gamma1, 0, 0],
            [0, -1, 0, -kd, 0, 1],
        ]
    )
    np.testing.assert_allclose(form.transformation, Q, rtol=1e-9, atol=1e-15)
    A_hat = np.array(  # Eq. C.4.12
        [
            [0, 1, 0, 0, 0, 0],
            [0, 0, 1, 0, 0, 0],
            [0, a, kd * a, 0, b, kd * b],
            [0, 0, 0, 0, 1, 0],
            [0, 0, 0, 0, 0, 1],
            [0, b, kd * b, 0, c, kd * c],
        ]
    )
    np.testing.assert_allclose(form.A, A_hat, rtol=1e-9, atol=1e-9 * abs(c))
    np.testing.assert_allclose(form.B, [[0, 0], [0, 0], [1, 0], [0, 0], [0, 0], [0, 1]], atol=1e-12)
    np.testing.assert_allclose(  # Eq. C.4.14
        form.C, -kv * np.array([[a, 0, 0, b, 0, 0], [b, 0, 0, c, 0, 0]]), rtol=1e-9, atol=1e-9 * kv * abs(c)
    )


@pytest.mark.parametrize("seed", range(5))
def test_companion_form_keeps_the_transfer_matrix(seed):
    rng = np.random.default_rng(seed)
    n, m, p = 6, 2, 2
    A, B, C, D = rng.normal(size=(n, n)), rng.normal(size=(n, m)), rng.normal(size=(p, n)), rng.normal(size=(p, m))
    form = controllable_companion_form(A, B, C, D)
    assert form.indices.sum() == n
    np.testing.assert_allclose(np.diag(form.B_m), 1.0, rtol=1e-9)  # Eq. C.5.1
    for s in (0.7 + 1j, -2.0):
        T = C @ np.linalg.solve(s * np.eye(n) - A, B) + D
        T_hat = form.C @ np.linalg.solve(s * np.eye(n) - form.A, form.B) + form.D
        np.testing.assert_allclose(T_hat, T, rtol=1e-6)  # companion forms lose a few digits


def test_uncontrollable_pair_and_rank_deficient_B_are_refused():
    A = np.diag([1.0, 2.0])
    with pytest.raises(NotControllableError, match="rank 1, needed n = 2"):
        controllability_indices(A, np.array([[1.0], [0.0]]))
    with pytest.raises(NotControllableError, match="full column rank 2"):
        controllability_indices(A, np.array([[1.0, 2.0], [1.0, 2.0]]))
