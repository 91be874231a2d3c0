"""The arm without its fast elastic mode, and the compensator designed on it (Ch. VI's question)."""
import math

import numpy as np
import pytest

from controller_fmu import InvalidPoleSetError, InvalidSystemError, THESIS_OBSERVER_POLES
from controller_fmu.reduced_order import REDUCED_POLES, fourth_order_design, fourth_order_model, modal_truncation
from plant_fmu.linearization import linearize

from ..error_bounds import assert_eigenvalues, gamma, solve_error_bound

THETA2 = (0.0, 30.0, 90.0, 135.0, -45.0)  # the equilibria of Table V.8 [deg]


def _transfer(A, B, C, D, s):
    return C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D


@pytest.mark.parametrize("theta2", THETA2)
def test_truncation_removes_exactly_the_fast_modes_partial_fractions(theta2):
    """T_full(s) - T_reduced(s) = sum over the dropped eigenvalues of C v w^T B / (s - lambda), with
    the eigenvectors of numpy's eig (a second route to the modal decomposition)."""
    A, B, C, D = linearize(0.0, math.radians(theta2))
    reduced = fourth_order_model(0.0, math.radians(theta2))
    values, vectors = np.linalg.eig(A)
    left = np.linalg.inv(vectors)
    dropped = np.argsort(np.abs(values))[4:]
    for s in (2.0, 1j, 10j, 50j, 150j):
        fast = sum(np.outer(C @ vectors[:, k], left[k] @ B) / (s - values[k]) for k in dropped)
        expected = _transfer(A, B, C, D, s) - fast
        np.testing.assert_allclose(_transfer(*reduced, s), expected, rtol=1e-8, atol=1e-10 * np.abs(expected).max())


@pytest.mark.parametrize("theta2", THETA2)
def test_the_model_keeps_the_integrators_and_the_slow_elastic_pair(theta2):
    """Each eigenvalue w of the reduced A (the Schur form's leading block) is an eigenvalue of A + E with
    ||E|| within the backward errors of the real Schur form and its reordering (gamma(n) ||A|| each,
    LAPACK gees and trsen) and of eig on the 4 x 4 block: sigma_min(A - w I), the smallest such E (to
    the SVD's own gamma(n) ||A - w I||), is at most that; and the four are the slowest."""
    A = linearize(0.0, math.radians(theta2))[0]
    magnitudes = np.sort(np.abs(np.linalg.eigvals(A)))
    reduced = fourth_order_model(0.0, math.radians(theta2))
    kept = np.linalg.eigvals(reduced[0])
    n = A.shape[0]
    allowed = (2 * gamma(n) * (np.linalg.norm(A, 2) + np.linalg.norm(np.abs(A), 2))
               + gamma(4) * (np.linalg.norm(reduced[0], 2) + np.linalg.norm(np.abs(reduced[0]), 2)))
    for w in kept:
        shifted = A - w * np.eye(n)
        assert np.linalg.svd(shifted, compute_uv=False)[-1] <= allowed + gamma(n) * np.linalg.norm(shifted, 2)
    assert np.all(np.abs(kept) < 0.5 * (magnitudes[3] + magnitudes[4]))
    assert np.array_equal(reduced[3], np.zeros((2, 2)))  # truncation: strictly proper, as the arm


@pytest.mark.parametrize("theta2", THETA2)
def test_the_design_places_its_poles_on_the_model_and_keeps_the_arm_stable(theta2):
    design = fourth_order_design(math.radians(theta2))
    model = fourth_order_model(0.0, math.radians(theta2))
    A, B, C, D = design.compensator.closed_loop_system(*model)
    # the poles within their conditioning (tests/error_bounds.py), the DC gain within LU's rounding
    assert_eigenvalues(A, np.concatenate([REDUCED_POLES, THESIS_OBSERVER_POLES]).astype(complex))
    gain, bound = solve_error_bound(-A, B, C)
    assert np.all(np.abs(gain + D - np.eye(2)) <= bound)  # unit DC gain
    # Figure IV.1's structure: four states, inputs [u, y], no direct u path
    Ac, Bc, Cc, Dc = design.compensator.state_space()
    assert Ac.shape == (4, 4) and Bc.shape == (4, 4) and not np.any(Dc[:, :2])
    full = design.compensator.closed_loop_system(*linearize(0.0, math.radians(theta2)))[0]
    assert np.max(np.linalg.eigvals(full).real) < 0


def test_bad_input_is_refused_by_name():
    A, B, C, D = linearize(0.0, 0.0)
    with pytest.raises(InvalidSystemError, match="order must be a whole number"):
        modal_truncation(A, B, C, D, 6)
    with pytest.raises(InvalidSystemError, match="does not split the spectrum"):
        modal_truncation(A, B, C, D, 3)  # between the two halves of the slow elastic pair
    with pytest.raises(InvalidSystemError, match="shapes"):
        modal_truncation(A, B[:3], C, D, 4)
    with pytest.raises(InvalidPoleSetError, match="poles: expected 4 values"):
        fourth_order_design(0.0, poles=REDUCED_POLES[:2])
    with pytest.raises(ValueError, match="theta2_eq must be a finite angle"):
        fourth_order_design(float("nan"))
