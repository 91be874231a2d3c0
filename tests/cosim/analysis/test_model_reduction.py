"""The closed loop from v to theta: minimal order, Hankel singular values, the fourth-order model.

The independent computation: the decoupled design makes the loop diag(c1/w1(s), c2/w2(s)) (Eq.
IV.1.4), so each channel is realised here from its partial fractions (A = diag(poles), a
well-conditioned basis), its Gramians solved with scipy's ``solve_continuous_lyapunov`` and its
Hankel singular values taken as sqrt(eig(Wc Wo)); the loop's are the union of the channels'.
"""
import math

import control
import numpy as np
import pytest
import scipy.linalg

from controller_fmu import THESIS_POLES, manipulator_design
from cosim.analysis.model_reduction import (
    command_to_angle_loop,
    hankel_singular_values,
    minimal_loop,
    reduce_loop,
    step_response,
)
from cosim.errors import InputError

PAIRS = ((-90.0, -80.0), (-900.0, -800.0), (-9000.0, -8000.0))


def _poles(pair):
    poles = list(THESIS_POLES)
    poles[2], poles[5] = pair
    return poles


def _gramian_hsv(A, B, C):
    """sqrt(eig(Wc Wo)) with scipy's Lyapunov solver (A may be complex)."""
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.conj().T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.conj().T, -C.conj().T @ C)
    return np.sort(np.sqrt(np.abs(np.linalg.eigvals(Wc @ Wo))))[::-1]


def channel_hankel_singular_values(poles):
    """c/w(s), w with the given roots and c = w(0): A = diag(poles), B = 1, C = the residues."""
    poles = np.asarray(poles, dtype=complex)
    gain = np.prod(-poles).real
    residues = [gain / np.prod([poles[k] - poles[j] for j in range(poles.size) if j != k]) for k in range(poles.size)]
    return _gramian_hsv(np.diag(poles), np.ones((poles.size, 1)), np.array([residues]))


def _loop(pair):
    return minimal_loop(command_to_angle_loop((0.0, 0.0), manipulator_design(0.0, poles=_poles(pair))), order=6)


@pytest.mark.parametrize("pair", PAIRS)
def test_the_minimal_loop_has_the_six_designed_poles(pair):
    loop = _loop(pair)
    np.testing.assert_allclose(np.sort_complex(loop.poles()), np.sort_complex(np.array(_poles(pair), dtype=complex)),
                               rtol=1e-7)


@pytest.mark.parametrize("pair", PAIRS)
def test_hankel_singular_values_against_the_decoupled_loop_with_scipy(pair):
    poles = _poles(pair)
    expected = np.sort(np.concatenate([channel_hankel_singular_values(poles[:3]), channel_hankel_singular_values(poles[3:])]))[::-1]
    np.testing.assert_allclose(hankel_singular_values(_loop(pair)), expected, rtol=1e-7)


@pytest.mark.parametrize("pair", PAIRS)
def test_balanced_residualisation_keeps_the_first_four_values_and_the_dc_gain(pair):
    loop = _loop(pair)
    values = hankel_singular_values(loop)
    reduced = reduce_loop(loop, 4)
    # the singular perturbation of a balanced realisation is balanced with the same first values
    np.testing.assert_allclose(_gramian_hsv(reduced.A, reduced.B, reduced.C), values[:4], rtol=1e-7)
    np.testing.assert_allclose(reduced.C @ np.linalg.solve(-reduced.A, reduced.B) + reduced.D, np.eye(2), atol=1e-8)
    # and its step response stays within the error bound of balanced reduction, 2 (hsv_5 + hsv_6)
    # per unit input, summed over the two inputs
    times = np.linspace(0.0, 6.0, 301)
    step = math.radians(10.0)
    deviation = np.abs(step_response(loop, times, [step, step]) - step_response(reduced, times, [step, step]))
    assert deviation.max() <= 2 * 2 * (values[4] + values[5]) * step


def test_control_hsvd_agrees_within_the_roundoff_of_its_gramian_product():
    """``control.hsvd`` takes eig(Wc Wo): an absolute error of about eps hsv_1^2 in hsv_i^2, i.e. a relative
    one of eps (hsv_1 / hsv_i)^2 in hsv_i -- 1e-2 for hsv_6 at -9000/-8000, where it is 1e-11 for hsv_1."""
    loop = _loop(PAIRS[2])
    ours, theirs = hankel_singular_values(loop), np.sort(np.real(control.hsvd(loop)))[::-1]
    bound = 1e-9 + 100 * np.finfo(float).eps * (ours[0] / ours) ** 2  # two decades of slack
    assert np.all(np.abs(theirs - ours) / ours <= bound)


def test_step_response_is_the_exact_solution():
    """A second-order lag: y = 1 - e^(-t) (cos t + sin t) for 2 / (s^2 + 2 s + 2)."""
    system = control.ss(control.tf([2.0], [1.0, 2.0, 2.0]))
    times = np.array([0.0, 0.1, 0.5, 1.0, 3.7])
    expected = 1.0 - np.exp(-times) * (np.cos(times) + np.sin(times))
    np.testing.assert_allclose(step_response(system, times, [1.0])[:, 0], expected, atol=1e-12)


def test_bad_input_is_refused_by_name():
    loop = _loop(PAIRS[1])
    with pytest.raises(InputError, match="order must be a whole number in 1..5"):
        reduce_loop(loop, 6)
    with pytest.raises(InputError, match="method must be one of matchdc, truncate"):
        reduce_loop(loop, 4, "optimal")
    with pytest.raises(InputError, match="minimal realisation has 10 states where 6"):
        minimal_loop(control.ss(np.diag(-np.arange(1.0, 11.0)), np.ones((10, 1)), np.ones((1, 10)), 0), order=6)
    with pytest.raises(InputError, match="stable"):
        hankel_singular_values(control.ss([[1.0]], [[1.0]], [[1.0]], [[0.0]]))
    with pytest.raises(InputError, match="one value per input"):
        step_response(loop, [0.0, 1.0], [1.0])
