"""The closed loop from v to theta: minimal order, Hankel singular values, the fourth-order model.

The independent computation: the decoupled design makes the loop diag(c1/w1(s), c2/w2(s)) (Eq.
IV.1.4), so each channel is realised here from its partial fractions (A = diag(poles), a
well-conditioned basis), its Gramians solved with scipy's ``solve_continuous_lyapunov`` and its
Hankel singular values taken from them; the loop's are the union of the channels'. The same
Gramians are also written in closed form (a diagonal A makes them Cauchy matrices) and evaluated in
50-digit arithmetic (mpmath).

Tolerances (``tests/error_bounds.py``): the computed loop is not exactly diag(c1/w1, c2/w2) -- the
design and ``minreal`` round -- and Hankel singular values move by at most the Hankel norm of the
change (Weyl's inequality for the Hankel operator: ``|sigma_i(G) - sigma_i(G')| <= ||G - G'||_H``),
which is computed (the largest Hankel singular value of the difference system, by the square-root
method: absolute accuracy ``n gamma(n) ||S_o|| ||S_c||``). To it come the rounding of our square-root
computation (same form) and, against scipy, the bound :func:`tests.error_bounds.hankel_values_from_gramians`
derives for the Gramian route. That route squares the values: sigma_6 = 6e-8 at -9000/-8000 has
sigma_6^2 = 20 eps sigma_1^2, below what double-precision Gramians certify, so there the 50-digit
Gramians carry the check.
"""
import math

import control
import mpmath
import numpy as np
import pytest
import scipy.linalg
from slycot import ab09ad

from controller_fmu import THESIS_POLES, manipulator_design
from cosim.analysis.model_reduction import (
    command_to_angle_loop,
    hankel_singular_values,
    minimal_loop,
    reduce_loop,
    step_response,
)
from cosim.errors import InputError

from ...error_bounds import (
    balancing_condition,
    gamma,
    gramians,
    hankel_values_from_gramians,
    modal_gramians,
    solve_error_bound,
    square_root_rounding,
)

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


def _partial_fractions(poles):
    """The residues of c/w(s), w with the given roots and c = w(0) (unit DC gain)."""
    poles = np.asarray(poles, dtype=complex)
    gain = np.prod(-poles).real
    return np.array([gain / np.prod([poles[k] - poles[j] for j in range(poles.size) if j != k])
                     for k in range(poles.size)])


def channel_hankel_singular_values(poles):
    """The Hankel singular values of c/w(s) by scipy's Gramians and their error bounds, largest first.

    A = diag(poles), B_k = sqrt|r_k|, C_k = r_k / sqrt|r_k| (r the residues: the two Gramians of one
    size)."""
    poles = np.asarray(poles, dtype=complex)
    residues = _partial_fractions(poles)
    scale = np.sqrt(np.abs(residues))
    return hankel_values_from_gramians(*modal_gramians(poles, scale[:, None], (residues / scale)[None, :]))


def channel_hankel_singular_values_exact(poles, digits=50):
    """The same Gramians in closed form, ``Wc_jk = -b_j conj(b_k) / (l_j + conj(l_k))`` and
    ``Wo_jk = -conj(c_j) c_k / (conj(l_j) + l_k)``, and sqrt(eig(Wc Wo)) in ``digits``-digit arithmetic."""
    with mpmath.workdps(digits):
        poles = [mpmath.mpc(complex(p)) for p in poles]
        gain = mpmath.re(mpmath.fprod(-p for p in poles))
        residues = [gain / mpmath.fprod(poles[k] - poles[j] for j in range(len(poles)) if j != k)
                    for k in range(len(poles))]
        n = len(poles)
        Wc = mpmath.matrix(n, n)
        Wo = mpmath.matrix(n, n)
        for j in range(n):
            for k in range(n):
                Wc[j, k] = -1 / (poles[j] + mpmath.conj(poles[k]))
                Wo[j, k] = -mpmath.conj(residues[j]) * residues[k] / (mpmath.conj(poles[j]) + poles[k])
        values = mpmath.eig(Wc * Wo, left=False, right=False)
        return np.sort([float(mpmath.sqrt(abs(v))) for v in values])[::-1]


def decoupled_loop_hankel_values(pair):
    """The union of the two channels' values (scipy), their bounds, and the 50-digit values; largest first."""
    poles = _poles(pair)
    (v1, b1), (v2, b2) = channel_hankel_singular_values(poles[:3]), channel_hankel_singular_values(poles[3:])
    values, bounds = np.concatenate([v1, v2]), np.concatenate([b1, b2])
    order = np.argsort(values)[::-1]
    exact = np.sort(np.concatenate([channel_hankel_singular_values_exact(poles[:3]),
                                    channel_hankel_singular_values_exact(poles[3:])]))[::-1]
    return values[order], bounds[order], exact


def _real_modal_channel(poles):
    """A real realisation of c/w(s) from its partial fractions: a 2 x 2 block [[a, b], [-b, a]] per
    complex pair a +- jb (residue r = |r| e^(j phi): B = sqrt(2 |r|) [cos phi, -sin phi], C = sqrt(2 |r|)
    [1, 0]), a 1 x 1 block per real pole (B = sqrt|r|, C = r / sqrt|r|): Gramians of one size."""
    poles = np.asarray(poles, dtype=complex)
    residues = _partial_fractions(poles)
    blocks, inputs, outputs = [], [], []
    for p, r in zip(poles, residues):
        if p.imag > 0:
            blocks.append(np.array([[p.real, p.imag], [-p.imag, p.real]]))
            size = math.sqrt(2 * abs(r))
            inputs += [size * r.real / abs(r), -size * r.imag / abs(r)]
            outputs += [size, 0.0]
        elif p.imag == 0:
            blocks.append(np.array([[p.real]]))
            inputs.append(math.sqrt(abs(r.real)))
            outputs.append(r.real / math.sqrt(abs(r.real)))
    return scipy.linalg.block_diag(*blocks), np.array(inputs)[:, None], np.array(outputs)[None, :]


def _power_of_two_balanced(A, B, C):
    """``(D^-1 A D, D^-1 B, C D)``, D a diagonal of powers of 2 (exact) with which the Gramians'
    diagonals are of one size: the square-root method's rounding, ``||S_o|| ||S_c||``, is smallest
    near a balanced realisation."""
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    D = 2.0 ** np.round(0.25 * np.log2(np.abs(np.diag(Wc)) / np.abs(np.diag(Wo))))
    return A * D[None, :] / D[:, None], B / D[:, None], C * D[None, :]


def distance_to_the_decoupled_loop(loop, pair):
    """An upper bound on ``||loop - diag(c1/w1, c2/w2)||_H``: the difference system's largest Hankel
    singular value (SLICOT's square-root method) plus its rounding."""
    poles = _poles(pair)
    channels = [_real_modal_channel(poles[:3]), _real_modal_channel(poles[3:])]
    A_loop, B_loop, C_loop = _power_of_two_balanced(loop.A, loop.B, loop.C)
    A = scipy.linalg.block_diag(A_loop, *(c[0] for c in channels))
    B = np.vstack([B_loop, scipy.linalg.block_diag(*(c[1] for c in channels))])
    C = np.hstack([C_loop, -scipy.linalg.block_diag(*(c[2] for c in channels))])
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    values = ab09ad("C", "B", "N", n, m, p, A.copy(), B.copy(), C.copy(), nr=n, tol=0.0)[-1]
    return float(np.max(values)) + square_root_rounding(A, B, C)


def hankel_singular_value_tolerances(loop, pair):
    """The bound on |ours - the decoupled loop's exact values|: the Hankel-norm distance and our rounding
    (first order: ``n gamma(n) ||S_o|| ||S_c||`` of the realisation SLICOT is given)."""
    # our square-root computation works on the realisation scaled by powers of 2 towards balance
    return distance_to_the_decoupled_loop(loop, pair) + square_root_rounding(*_power_of_two_balanced(loop.A, loop.B,
                                                                                                    loop.C))


def _loop(pair):
    return minimal_loop(command_to_angle_loop((0.0, 0.0), manipulator_design(0.0, poles=_poles(pair))), order=6)


@pytest.mark.parametrize("pair", PAIRS)
def test_the_minimal_loop_has_the_six_designed_poles(pair):
    loop = _loop(pair)
    np.testing.assert_allclose(np.sort_complex(loop.poles()), np.sort_complex(np.array(_poles(pair), dtype=complex)),
                               rtol=1e-7)


@pytest.mark.parametrize("pair", PAIRS)
def test_hankel_singular_values_against_the_decoupled_loop_with_scipy(pair):
    loop = _loop(pair)
    ours = hankel_singular_values(loop)
    expected, expected_bounds, exact = decoupled_loop_hankel_values(pair)
    tolerance = hankel_singular_value_tolerances(loop, pair)
    assert np.all(np.abs(ours - expected) <= tolerance + expected_bounds), (ours - expected, tolerance, expected_bounds)
    # the 50-digit Gramians: every value, the smallest included, within the Hankel-norm distance
    assert np.all(np.abs(ours - exact) <= tolerance), (ours - exact, tolerance)
    assert np.all(tolerance <= 1e-2 * exact)  # a check of every value to 1 % at least (1e-3 at -9000/-8000)
    # and the scipy route is as good as its bound says, where it certifies anything
    assert np.all(np.abs(expected - exact) <= expected_bounds)


def _dc_gain(system):
    """G(0) = D - C A^-1 B by LU, and its rounding bound (tests/error_bounds.solve_error_bound)."""
    A, B, C, D = (np.asarray(x, dtype=float) for x in (system.A, system.B, system.C, system.D))
    gain, bound = solve_error_bound(-A, B, C)
    return gain + D, bound + gamma(1) * np.abs(D)


def _dc_sensitivity(system):
    """First-order change of |G(0)| per unit relative perturbation of A, B and C (normwise):
    ``||C|| ||A^-1|| (||A|| ||A^-1 B|| + ||B||) + ||C|| ||A^-1 B||``."""
    A, B, C = (np.asarray(x, dtype=float) for x in (system.A, system.B, system.C))
    inverse = np.linalg.inv(A)
    static = np.linalg.norm(inverse @ B, 2)
    norm_C = np.linalg.norm(C, 2)
    return norm_C * np.linalg.norm(inverse, 2) * (np.linalg.norm(A, 2) * static + np.linalg.norm(B, 2)) + norm_C * static


@pytest.mark.parametrize("pair", PAIRS)
def test_balanced_residualisation_keeps_the_first_four_values_and_the_dc_gain(pair):
    """The singular perturbation of a balanced realisation is balanced with the first values
    (Liu & Anderson, Int. J. Control 50, 1989) and keeps G(0) exactly; what the computed balancing
    may change: a relative perturbation of n gamma(n) kappa(T) of the balanced realisation
    (:func:`tests.error_bounds.balancing_condition`)."""
    loop = _loop(pair)
    values = hankel_singular_values(loop)
    reduced = reduce_loop(loop, 4)
    n = loop.nstates
    Wc_loop = gramians(loop.A, loop.B, loop.C)[0]
    perturbation = n * gamma(n) * balancing_condition(Wc_loop, values)
    # the reduced model's values, by scipy's Gramians of it, against the loop's first four
    reduced_values, bounds = hankel_values_from_gramians(*gramians(reduced.A, reduced.B, reduced.C))
    tolerance = bounds + square_root_rounding(loop.A, loop.B, loop.C) + perturbation * values[0]
    assert np.all(np.abs(reduced_values - values[:4]) <= tolerance), (reduced_values - values[:4], tolerance)
    assert np.all(tolerance <= 1e-3 * values[:4])
    # its DC gain is the loop's
    gain, gain_bound = _dc_gain(reduced)
    loop_gain, loop_bound = _dc_gain(loop)
    allowed = gain_bound + loop_bound + perturbation * _dc_sensitivity(reduced)
    assert np.all(np.abs(gain - loop_gain) <= allowed), (gain - loop_gain, allowed)
    assert np.all(allowed <= 1e-6)


def step_deviation_bound(system, reduced, amplitude):
    """An upper bound on max_t |y(t) - y_r(t)| for a step ``amplitude`` of the inputs at t = 0.

    ``|y(t) - y_r(t)| <= (||D - D_r|| + integral ||e(t)|| dt) ||a||_2``, and the impulse response e of
    a stable system of Hankel singular values s_i has ``integral ||e(t)|| dt <= 2 sum s_i`` (Glover,
    Curtain & Partington, SIAM J. Control Optim. 26, 1988): here of the error system G - G_r, its
    values by the square-root method (each with its rounding)."""
    A = scipy.linalg.block_diag(system.A, reduced.A)
    B = np.vstack([system.B, reduced.B])
    C = np.hstack([system.C, -reduced.C])
    error_values = hankel_singular_values(control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1]))))
    feedthrough = np.linalg.norm(np.asarray(system.D) - np.asarray(reduced.D), 2)
    rounding = A.shape[0] * square_root_rounding(A, B, C)
    return (feedthrough + 2 * (np.sum(error_values) + rounding)) * np.linalg.norm(amplitude)


@pytest.mark.parametrize("pair", PAIRS)
def test_the_fourth_order_step_response_stays_within_the_l1_bound(pair):
    loop = _loop(pair)
    reduced = reduce_loop(loop, 4)
    step = math.radians(10.0)
    amplitude = np.array([step, step])
    times = np.linspace(0.0, 6.0, 601)
    deviation = np.abs(step_response(loop, times, amplitude) - step_response(reduced, times, amplitude))
    bound = step_deviation_bound(loop, reduced, amplitude)
    assert deviation.max() <= bound, (deviation.max(), bound)
    assert bound <= 10 * deviation.max()  # and it is no vacuous bound (0.17-0.25 of it is reached)
    # the Hankel norm of the error is at most the H-inf norm, at most 2 (hsv_5 + hsv_6) (Glover 1984)
    values = hankel_singular_values(loop)
    A = scipy.linalg.block_diag(loop.A, reduced.A)
    B = np.vstack([loop.B, reduced.B])
    C = np.hstack([loop.C, -reduced.C])
    error_norm = hankel_singular_values(control.ss(A, B, C, np.zeros((2, 2))))[0]
    assert error_norm <= 2 * (values[4] + values[5]) + square_root_rounding(A, B, C) + 4 * square_root_rounding(
        loop.A, loop.B, loop.C)


@pytest.mark.parametrize("pair", PAIRS)
def test_control_hsvd_agrees_within_the_roundoff_of_its_gramian_product(pair):
    """``control.hsvd`` takes sqrt(eig(Wc Wo)) of SLICOT's Gramians (``control.gram``). Its error: the
    Gramians' (a posteriori, residual over sep: :func:`tests.error_bounds.gramians`) seen through the
    other Gramian (Weyl), and eig's backward error ``n gamma(n) ||Wc Wo||`` times each eigenvalue's
    condition number; ``|s - t| <= min(sqrt(d), d / s)`` from ``|s^2 - t^2| <= d``. It squares the
    values: at -9000/-8000 that leaves hsv_6 a bound of its own size, where ours is good to 1e-5."""
    loop = _loop(pair)
    ours, theirs = hankel_singular_values(loop), np.sort(np.real(control.hsvd(loop)))[::-1]
    n = loop.nstates
    Wc, Wo = control.gram(loop, "c"), control.gram(loop, "o")
    A, B, C = loop.A, loop.B, loop.C
    separation = np.linalg.svd(np.kron(np.eye(n), A) + np.kron(A, np.eye(n)), compute_uv=False)[-1]
    errors = []
    for matrix, W, forcing in ((A, Wc, B @ B.T), (A.T, Wo, C.T @ C)):
        residual = matrix @ W + W @ matrix.T + forcing
        rounding = gamma(n + 1) * (2 * np.abs(matrix) @ np.abs(W) + np.abs(forcing))
        errors.append((np.linalg.norm(residual) + np.linalg.norm(rounding)) / separation)
    product = Wc @ Wo
    eigenvalues, left, right = scipy.linalg.eig(product, left=True, right=True)
    condition = 1.0 / np.abs(np.sum(left.conj() * right, axis=0))
    order = np.argsort(np.abs(eigenvalues))[::-1]
    d = (np.linalg.norm(Wo, 2) * errors[0] + np.linalg.norm(Wc, 2) * errors[1]
         + condition[order] * n * gamma(n) * np.linalg.norm(product, 2))
    bound = np.minimum(np.sqrt(d), d / ours) + square_root_rounding(A, B, C)
    assert np.all(np.abs(theirs - ours) <= bound), (theirs - ours, bound)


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
