"""The second method of the digital design's tests: the sampled loop assembled by hand.

The linear plant (the arm, or a random one) sampled with a zero-order hold straight from
scipy.linalg.expm, closed with the controller's difference equation ``s_(k+1) = s_k + T (A s_k +
B e_k)``, ``u_k = C s_k``. Nothing of the design's code path (delta_sampling, structure theorem,
eliminant, realisation) enters it.

Tolerances on the loop's poles come from their conditioning (``tests/error_bounds.py``): the
sampled loop ``L`` has a defective eigenvalue at z = 0 and slow poles whose condition numbers reach
1e8, so its eigenvalues are compared within the error floating point allows each (``kappa ||E||``,
the eps^(1/k) of the cluster), and the exact result is guarded by the well-conditioned forms: the
characteristic polynomial, and each wanted pole's backward error.
"""
import math

import numpy as np
import scipy.linalg

from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from ..error_bounds import (
    backward_errors,
    determinant_error_bound,
    eigenvalue_check,
    eigensolver_perturbation,
    identity_residual_effect,
)


def zoh(A, B, T):
    """Phi = e^(AT), Gamma = int_0^T e^(A tau) d tau B, from one expm (independent of the design)."""
    n, m = B.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A * T, B * T
    exponential = scipy.linalg.expm(block)
    return exponential[:n, :n], exponential[:n, n:]


def sampled_loop(design, A, B, C, D):
    """The z-form loop of the ZOH-sampled plant and the controller's difference equation.

    Plant ``x_(k+1) = Phi_p x_k + Gamma_p u_k``, ``y_k = C x_k + D u_k``; controller
    ``s_(k+1) = s_k + T (A_c s_k + B_c [y_k; v_k])``, ``u_k = C_c s_k``. Returns the matrices of
    ``[x; s]_(k+1) = L [x; s]_k + L_v v_k`` and ``y_k = L_y [x; s]_k``.
    """
    T = design.sample_period
    Phi_p, Gamma_p = zoh(A, B, T)
    p = C.shape[0]
    B_y, B_v = design.B[:, :p], design.B[:, p:]
    identity = np.eye(design.state_size)
    L = np.block(
        [
            [Phi_p, Gamma_p @ design.C],
            [T * B_y @ C, identity + T * (design.A + B_y @ D @ design.C)],
        ]
    )
    L_v = np.vstack([np.zeros((A.shape[0], B_v.shape[1])), T * B_v])
    L_y = np.hstack([C, D @ design.C])
    return L, L_v, L_y


def delta_loop(design, A, B, C, D):
    """(L - I)/T: eigenvalues (z - 1)/T. The slow poles, a cluster within 4e-4 of z = 1 at
    T = 1e-4, keep their relative size there."""
    L, _, _ = sampled_loop(design, A, B, C, D)
    return (L - np.eye(L.shape[0])) / design.sample_period


def pole_check(design, A, B, C, D):
    """The delta loop's eigenvalues against the wanted (e^(pT) - 1)/T, grouped as
    :func:`tests.error_bounds.eigenvalue_check` does; and each wanted pole's backward error.

    The perturbation allowed: twice the eigensolver's and the rounding of the loop's entries
    (:func:`~tests.error_bounds.eigensolver_perturbation`): once for them, once for the design's own
    error, which each wanted pole's backward error must show to be no larger.

    Returns
    -------
    groups : list of dict
        From eigenvalue_check.
    backward_ratio : float
        max_i sigma_min(M_b - w_i I) over the rounding allowance: <= 1 when the loop is, up to the
        rounding of its entries, one with exactly the wanted poles.
    """
    M = delta_loop(design, A, B, C, D)
    wanted = (design.discrete_poles - 1.0) / design.sample_period
    rounding = eigensolver_perturbation(M)
    backward = backward_errors(M, wanted)
    return eigenvalue_check(M, wanted, 2.0 * rounding), float(np.max(backward) / rounding)


def worst(groups):
    """The largest error-over-bound ratio of a pole check (<= 1: within the bounds)."""
    return max(max(g["coefficient_ratio"], g["radius_ratio"]) for g in groups)


def assert_exact_poles(design, A, B, C, D):
    groups, backward_ratio = pole_check(design, A, B, C, D)
    assert backward_ratio <= 1.0, backward_ratio
    assert worst(groups) <= 1.0, [g for g in groups if max(g["coefficient_ratio"], g["radius_ratio"]) > 1.0]
    return groups


def identity_effect(design, points):
    """:func:`tests.error_bounds.identity_residual_effect` in the loop's variable sigma = T delta
    = z - 1 at the points z."""
    return identity_residual_effect(design.compensator, np.asarray(points) - 1.0, design.sample_period)


def circle(size):
    """size + 1 points on |z| = 1.5: they fix a monic polynomial of degree size."""
    return 1.5 * np.exp(2j * np.pi * (np.arange(size + 1) + 0.5) / (size + 1))


def characteristic_ratio(design, A, B, C, D):
    """max |det(zI - L) / prod(z - wanted) - 1| on the circle |z| = 1.5 (size + 1 points), over
    its bound there.

    The characteristic polynomial, free of the eigenvalues' sensitivity to repeated poles; a
    z-plane check (it sees a pole's error in z, not relative to its distance from z = 1). The bound
    at each z: the rounding of det by LU (:func:`tests.error_bounds.determinant_error_bound`), plus
    the design's (:func:`tests.error_bounds.identity_residual_effect`).

    Returns
    -------
    ratio, over_bound : float
        The largest |ratio - 1|, and the largest |ratio - 1| / bound (<= 1: within the bound).
    """
    L, _, _ = sampled_loop(design, A, B, C, D)
    wanted = design.discrete_poles
    points = circle(wanted.size)
    _, design_bound = identity_effect(design, points)
    errors, over = [], []
    for z, allowed in zip(points, design_bound):
        shifted = z * np.eye(wanted.size) - L
        error = abs(np.linalg.det(shifted) / np.prod(z - wanted) - 1.0)
        errors.append(error)
        over.append(error / (determinant_error_bound(shifted) + allowed))
    return max(errors), max(over)


def simulate(L, L_v, L_y, v, steps, chunk=64, start=None):
    """y_0..y_steps of ``x_(k+1) = L x_k + L_v v``, ``y_k = L_y x_k``, x_0 = start (default 0), for
    constant v.

    The same recursion, ``chunk`` samples per numpy call: y_(k+j) = L_y (L^j x_k + sum_(i<j) L^i
    L_v v) for j < chunk (a plain loop over 50 000 samples takes a second).
    """
    size = L.shape[0]
    drive = L_v @ v
    powers, sums = np.empty((chunk, size, size)), np.empty((chunk, size))
    powers[0], sums[0] = np.eye(size), 0.0
    for j in range(1, chunk):
        powers[j], sums[j] = L @ powers[j - 1], L @ sums[j - 1] + drive
    output_map, output_drive = L_y @ powers, sums @ L_y.T
    advance, advance_drive = L @ powers[-1], L @ sums[-1] + drive
    state = np.zeros(size) if start is None else np.asarray(start, dtype=float)
    blocks = []
    for _ in range(steps // chunk + 1):
        blocks.append(output_map @ state + output_drive)
        state = advance @ state + advance_drive
    return np.concatenate(blocks)[: steps + 1]


def arm(theta2_deg):
    return linearize(0.0, math.radians(theta2_deg), TABLE_II_1)
