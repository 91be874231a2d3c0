"""Tests of controller_fmu.discretization (exact polynomial-hold step maps, Van Loan)."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controller_fmu.discretization import InvalidDiscretizationError, polynomial_hold_discretization
from controller_fmu.errors import DesignError


def _step(Phi, Gammas, x0, coeffs):
    x = Phi @ x0
    for G, c in zip(Gammas, coeffs):
        x = x + G @ c
    return x


def _reference(A, B, x0, coeffs, h):
    def rhs(tau, x):
        w = sum(c * tau**k for k, c in enumerate(coeffs))
        return A @ x + B @ w

    sol = solve_ivp(rhs, (0.0, h), x0, method="DOP853", rtol=1e-12, atol=1e-14)
    assert sol.success
    return sol.y[:, -1]


@pytest.mark.parametrize("order", [0, 1, 2])
@pytest.mark.parametrize("h", [1e-4, 2.5e-3, 0.3])
def test_matches_solve_ivp(order, h):
    rng = np.random.default_rng(1234 + order)
    n, m = 4, 3
    A = rng.normal(size=(n, n)) * 3.0 - 2.0 * np.eye(n)
    A[0, 0] = -900.0  # a fast mode, as in the compensator
    B = rng.normal(size=(n, m))
    x0 = rng.normal(size=n)
    # coefficients scaled so that every term matters over the step
    coeffs = [rng.normal(size=m) / h**k for k in range(order + 1)]
    Phi, Gammas = polynomial_hold_discretization(A, B, h, order)
    assert len(Gammas) == order + 1
    exact = _step(Phi, Gammas, x0, coeffs)
    reference = _reference(A, B, x0, coeffs, h)
    scale = np.max(np.abs(reference))
    assert np.max(np.abs(exact - reference)) <= 1e-10 * scale


@pytest.mark.parametrize("a", [-3.0, -0.7, 0.4, 2.0])
@pytest.mark.parametrize("h", [1e-3, 0.25, 1.0])
def test_scalar_closed_form(a, h):
    b = 1.7
    Phi, Gammas = polynomial_hold_discretization([[a]], [[b]], h, 2)
    assert Phi[0, 0] == pytest.approx(math.exp(a * h), rel=1e-14)
    for k, G in enumerate(Gammas):
        # int_0^h e^(a (h - s)) s^k ds = k! (e^(ah) - sum_{j<=k} (ah)^j / j!) / a^(k+1),
        # evaluated by its series to avoid the cancellation for small a h
        series = sum(
            math.factorial(k) * (a * h) ** j / math.factorial(j) for j in range(k + 1, k + 40)
        ) * h ** (k + 1) / (a * h) ** (k + 1)
        assert G[0, 0] == pytest.approx(b * series, rel=1e-13)


def test_zero_matrix_integrates_the_polynomial():
    h = 0.2
    Phi, Gammas = polynomial_hold_discretization(np.zeros((1, 1)), [[1.0]], h, 2)
    assert Phi[0, 0] == 1.0
    for k, G in enumerate(Gammas):
        assert G[0, 0] == pytest.approx(h ** (k + 1) / (k + 1), rel=1e-15)


def test_lower_order_blocks_agree_with_higher_order_call():
    rng = np.random.default_rng(7)
    A = rng.normal(size=(3, 3))
    B = rng.normal(size=(3, 2))
    Phi0, G0 = polynomial_hold_discretization(A, B, 0.01, 0)
    Phi2, G2 = polynomial_hold_discretization(A, B, 0.01, 2)
    np.testing.assert_allclose(Phi0, Phi2, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(G0[0], G2[0], rtol=1e-14, atol=1e-18)


def test_one_dimensional_B_is_a_column():
    Phi, (G0,) = polynomial_hold_discretization([[-1.0, 0.0], [0.0, -2.0]], [1.0, 1.0], 0.1, 0)
    assert G0.shape == (2, 1)


def test_invalid_input_lists_every_problem():
    with pytest.raises(InvalidDiscretizationError) as info:
        polynomial_hold_discretization([[1.0, 2.0]], [[1.0]], -1.0, 1.5)
    message = str(info.value)
    assert "A must be a square matrix" in message
    assert "h must be a finite number > 0" in message
    assert "order must be an integer" in message
    assert isinstance(info.value, ValueError) and isinstance(info.value, DesignError)
    with pytest.raises(InvalidDiscretizationError, match="B must have 2 rows"):
        polynomial_hold_discretization(np.eye(2), np.ones((3, 1)), 0.1, 0)
    with pytest.raises(InvalidDiscretizationError, match="A must be finite"):
        polynomial_hold_discretization([[math.nan]], [[1.0]], 0.1, 0)
    with pytest.raises(InvalidDiscretizationError, match="h must be"):
        polynomial_hold_discretization([[1.0]], [[1.0]], math.inf, 0)
