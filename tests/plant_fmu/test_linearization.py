"""Linearised model (Eqs. II.3.8-II.3.12, B.24-B.25) against Jacobians of the nonlinear model."""

import math

import numpy as np
import pytest

from plant_fmu.dynamics import state_derivative
from plant_fmu.errors import InvalidParameterError
from plant_fmu.linearization import linear_coefficients, linearize
from plant_fmu.parameters import TABLE_II_1

# the thesis' design equilibria (Tables V.1-V.7), degrees
THESIS_EQUILIBRIA_DEG = [(0.0, 0.0), (0.0, 30.0), (0.0, 90.0), (0.0, 135.0), (0.0, -45.0),
                         (133.95, 32.61)]
EXTRA_EQUILIBRIA_DEG = [(-57.3, 30.0), (170.0, -45.0), (45.0, 180.0)]


def _equilibrium_state(theta1, theta2):
    return np.array([theta1, theta2, 0.0, 0.0, theta1, theta2])  # Eq. B.23


def complex_step_jacobians(x0, u0, params=TABLE_II_1):
    """df/dx, df/du by complex-step differentiation (exact to rounding, no subtraction)."""
    h = 1e-30
    ja = np.empty((6, 6))
    for k in range(6):
        dx = np.zeros(6, dtype=complex)
        dx[k] = 1j * h
        ja[:, k] = state_derivative(x0 + dx, u0, params).imag / h
    jb = np.empty((6, 2))
    for k in range(2):
        du = np.zeros(2, dtype=complex)
        du[k] = 1j * h
        jb[:, k] = state_derivative(x0.astype(complex), u0 + du, params).imag / h
    return ja, jb


def central_difference_jacobian(x0, u0, eps=1e-6, params=TABLE_II_1):
    """A second, real-arithmetic check: fourth-order central differences."""
    ja = np.empty((6, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = eps
        f = [state_derivative(x0 + m * e, u0, params) for m in (-2, -1, 1, 2)]
        ja[:, k] = (f[0] - 8 * f[1] + 8 * f[2] - f[3]) / (12 * eps)
    return ja


@pytest.mark.parametrize("theta_deg", THESIS_EQUILIBRIA_DEG + EXTRA_EQUILIBRIA_DEG)
def test_a_and_b_equal_jacobians_of_the_nonlinear_model(theta_deg):
    th1, th2 = np.radians(theta_deg)
    A, B, C, D = linearize(th1, th2)
    x0 = _equilibrium_state(th1, th2)
    ja, jb = complex_step_jacobians(x0, np.zeros(2))
    # entries are up to ~1e4 1/s^2; complex step is exact to rounding
    np.testing.assert_allclose(A, ja, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(B, jb, rtol=1e-14, atol=0)
    np.testing.assert_allclose(A, central_difference_jacobian(x0, np.zeros(2)), rtol=1e-7, atol=1e-5)
    np.testing.assert_array_equal(C, [[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0]])  # Eq. II.3.11
    np.testing.assert_array_equal(D, np.zeros((2, 2)))  # Eq. II.3.12


@pytest.mark.parametrize("theta2_deg", [0.0, 30.0, 90.0, 135.0, -45.0])
def test_a_is_independent_of_theta1(theta2_deg):
    th2 = math.radians(theta2_deg)
    A0 = linearize(0.0, th2)[0]
    for th1 in (1.0, -2.5, math.radians(133.95)):
        np.testing.assert_array_equal(linearize(th1, th2)[0], A0)


@pytest.mark.parametrize("theta_deg", THESIS_EQUILIBRIA_DEG)
def test_structure_of_a_from_b11_to_b22(theta_deg):
    a, b, c, kd = linear_coefficients(math.radians(theta_deg[1]))
    A = linearize(*np.radians(theta_deg))[0]
    np.testing.assert_array_equal(A[2], [a, b, kd * a, kd * b, -a, -b])
    np.testing.assert_array_equal(A[3], [b, c, kd * b, kd * c, -b, -c])
    assert kd == TABLE_II_1.kf / TABLE_II_1.ktau


@pytest.mark.parametrize("theta_deg", THESIS_EQUILIBRIA_DEG)
def test_controllability_matrix_closed_form_c_4_2(theta_deg):
    th1, th2 = np.radians(theta_deg)
    A, B, _, _ = linearize(th1, th2)
    a, b, c, kd = linear_coefficients(th2)
    d, e, f = -kd * (a * a + b * b), -kd * (a + c) * b, -kd * (b * b + c * c)  # Eq. C.4.3
    expected = TABLE_II_1.kv * np.array(  # Eq. C.4.2
        [
            [0, 0, 0, 0, -a, -b],
            [0, 0, 0, 0, -b, -c],
            [0, 0, -a, -b, d, e],
            [0, 0, -b, -c, e, f],
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
        ]
    )
    cbar = np.hstack([B, A @ B, A @ A @ B])
    np.testing.assert_allclose(cbar, expected, rtol=1e-13, atol=1e-9)
    assert np.linalg.matrix_rank(cbar) == 6  # state controllable, d1 = d2 = 3


@pytest.mark.parametrize("theta2_deg", [0.0, 30.0, 32.61, 90.0, 135.0, -45.0, 180.0])
def test_gamma1_positive(theta2_deg):
    p = TABLE_II_1
    th2 = math.radians(theta2_deg)
    a, b, c, _ = linear_coefficients(th2)
    gamma1 = a * c - b * b
    assert gamma1 > 0  # Section IV.1, Eq. II.2.6
    # gamma1 = (ktau H1)^2 (a1 k3 - a2^2) = ktau^2 H1
    det = (p.k2 + 2 * p.k1 * math.cos(th2)) * p.k3 - (p.k3 + p.k1 * math.cos(th2)) ** 2
    assert gamma1 == pytest.approx(p.ktau**2 / det, rel=1e-12)


def test_open_loop_poles_two_integrators_and_two_damped_oscillations():
    A = linearize(0.0, 0.0)[0]
    lam = np.linalg.eigvals(A)
    assert np.sum(np.abs(lam) < 1e-9) == 2  # the drive angles integrate u
    osc = lam[np.abs(lam) > 1e-9]
    assert np.all(osc.real < 0)
    np.testing.assert_allclose(sorted(np.abs(osc.imag)), [21.39, 21.39, 111.12, 111.12], rtol=1e-3)


def test_bad_angles_all_reported():
    with pytest.raises(InvalidParameterError) as info:
        linearize(float("nan"), "x")
    assert len(info.value.problems) == 2
    assert "theta1_eq" in str(info.value) and "theta2_eq" in str(info.value)
    with pytest.raises(InvalidParameterError, match="theta2_eq.*inf"):
        linear_coefficients(float("inf"))
