"""Exact discretisation of ``x' = A x + B w(tau)`` for polynomial inputs over one step.

Over a communication step ``[t, t + h]`` an FMU holds its inputs (FMI's default) or extrapolates them
polynomially from its last communication points. With ``w(tau) = sum_k c_k tau^k`` (``tau`` the
local time, ``k <= order``) the state at the end of the step is, exactly,

    x(h) = Phi x(0) + sum_k Gamma_k c_k,
    Phi = e^(A h),   Gamma_k = int_0^h e^(A (h - s)) B s^k ds.

All of ``Phi`` and the ``Gamma_k`` come from one matrix exponential of an augmented matrix (Van Loan,
"Computing integrals involving the matrix exponential", IEEE TAC 23(3), 1978): with the chain of
integrators ``zeta_0' = zeta_1, ..., zeta_(order-1)' = zeta_order, zeta_order' = 0`` feeding
``x' = A x + B zeta_0``,

    M = [[A, B, 0, ..., 0],
         [0, 0, I, ..., 0],
         ...
         [0, 0, 0, ..., I],
         [0, 0, 0, ..., 0]],      e^(M h) = [[Phi, E_0, E_1, ..., E_order], ...],

``zeta_0(tau) = sum_k zeta_k(0) tau^k / k!``, hence ``c_k = zeta_k(0) / k!`` and
``Gamma_k = k! E_k``.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
import scipy.linalg

from .errors import DesignError

__all__ = ["InvalidDiscretizationError", "polynomial_hold_discretization", "extrapolation_coefficients"]


class InvalidDiscretizationError(DesignError):
    """The system matrices, the step or the polynomial order given for a discretisation are invalid."""


def _validate(A, B, h, order):
    problems = []
    A_arr = B_arr = None
    try:
        A_arr = np.asarray(A, dtype=float)
    except (TypeError, ValueError):
        problems.append(f"A must be a real square matrix, got {A!r}")
    try:
        B_arr = np.asarray(B, dtype=float)
    except (TypeError, ValueError):
        problems.append(f"B must be a real matrix, got {B!r}")
    if A_arr is not None:
        if A_arr.ndim != 2 or A_arr.shape[0] != A_arr.shape[1]:
            problems.append(f"A must be a square matrix, got shape {A_arr.shape}")
            A_arr = None
        elif not np.all(np.isfinite(A_arr)):
            problems.append("A must be finite")
    if B_arr is not None:
        if B_arr.ndim == 1:
            B_arr = B_arr.reshape(-1, 1)
        if B_arr.ndim != 2:
            problems.append(f"B must be a matrix, got shape {B_arr.shape}")
            B_arr = None
        elif not np.all(np.isfinite(B_arr)):
            problems.append("B must be finite")
    if A_arr is not None and B_arr is not None and B_arr.shape[0] != A_arr.shape[0]:
        problems.append(f"B must have {A_arr.shape[0]} rows (as A), got shape {B_arr.shape}")
    if isinstance(h, bool) or not isinstance(h, numbers.Real) or not math.isfinite(h) or h <= 0:
        problems.append(f"h must be a finite number > 0 [s], got {h!r}")
    if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 0:
        problems.append(f"order must be an integer >= 0 (0 hold, 1 linear, 2 quadratic), got {order!r}")
    if problems:
        raise InvalidDiscretizationError(problems)
    return A_arr, B_arr, float(h), int(order)


def polynomial_hold_discretization(A, B, h, order):
    """Exact step map of ``x' = A x + B w`` for an input polynomial in the local time.

    Parameters
    ----------
    A : array_like, shape (n, n)
        System matrix.
    B : array_like, shape (n, m)
        Input matrix (a 1-d array is read as one column).
    h : float
        Step [s], finite and > 0.
    order : int
        Degree of the input polynomial ``w(tau) = c_0 + c_1 tau + ... + c_order tau^order``:
        0 hold, 1 linear, 2 quadratic extrapolation (any degree >= 0 works).

    Returns
    -------
    Phi : numpy.ndarray, shape (n, n)
        ``e^(A h)``.
    Gammas : tuple of numpy.ndarray, each shape (n, m)
        ``Gammas[k] = int_0^h e^(A (h - s)) B s^k ds``, ``k = 0..order``, so that
        ``x(h) = Phi x(0) + sum_k Gammas[k] c_k``.

    Raises
    ------
    InvalidDiscretizationError
        (a ValueError) listing every problem: non-square or non-finite A, B of the wrong shape or
        not finite, h not finite and positive, order not a non-negative integer.

    Examples
    --------
    Scalar ``x' = -x + w``, held input: ``Gamma_0 = 1 - e^-h``.

    >>> Phi, (G0, G1) = polynomial_hold_discretization([[-1.0]], [[1.0]], 0.5, 1)
    >>> bool(np.isclose(Phi[0, 0], np.exp(-0.5))), bool(np.isclose(G0[0, 0], 1 - np.exp(-0.5)))
    (True, True)
    >>> bool(np.isclose(G1[0, 0], np.exp(-0.5) - 1 + 0.5))  # (e^(ah) - 1 - ah) / a^2, a = -1
    True
    """
    A, B, h, order = _validate(A, B, h, order)
    n, m = B.shape
    size = n + m * (order + 1)
    M = np.zeros((size, size))
    M[:n, :n] = A
    M[:n, n : n + m] = B
    for k in range(order):
        row = n + k * m
        M[row : row + m, row + m : row + 2 * m] = np.eye(m)
    E = scipy.linalg.expm(M * h)
    Phi = E[:n, :n].copy()
    Gammas = tuple(
        math.factorial(k) * E[:n, n + k * m : n + (k + 1) * m] for k in range(order + 1)
    )
    return Phi, Gammas


def extrapolation_coefficients(times, values):
    """The polynomial through the last communication points, for a pair of inputs (both joints).

    The input extrapolation of our FMUs (and the coupling analysis, which takes its weights from
    here): through the points ``(times[i], values[i])``, newest first (1, 2 or 3 of them: hold,
    linear, quadratic extrapolation), the polynomial ``p(tau) = c0 + c1 tau + c2 tau^2`` in the
    local time ``tau = t - times[0]`` of the step that starts at the newest point, by Newton's
    divided differences (the steps need not be equal). Unrolled for two channels: it runs in every
    communication step of the FMUs, in plain floats.

    Parameters
    ----------
    times : sequence of float
        Communication points [s], newest first, distinct; 1 to 3 of them.
    values : sequence of pairs of float
        The two inputs at those points.

    Returns
    -------
    list of float
        ``[c0 of input 1, c0 of input 2, c1 of input 1, c1 of input 2, ...]`` up to the degree the
        points allow (a new list).

    Examples
    --------
    Through (tau, value) = (0, 1), (-0.5, 0), (-1, 1) for the first input, p(tau) = 1 + 4 tau + 4 tau^2;
    the second input is constant:

    >>> extrapolation_coefficients([1.0, 0.5, 0.0], [(1.0, 2.0), (0.0, 2.0), (1.0, 2.0)])
    [1.0, 2.0, 4.0, 0.0, 4.0, 0.0]
    """
    a0, b0 = values[0]
    n = len(times)
    if n == 1:
        return [a0, b0]
    t0, t1 = times[0], times[1]
    a1, b1 = values[1]
    r01 = 1.0 / (t0 - t1)
    da, db = (a0 - a1) * r01, (b0 - b1) * r01
    if n == 2:
        return [a0, b0, da, db]
    t2 = times[2]
    a2, b2 = values[2]
    r12 = 1.0 / (t1 - t2)
    r02 = 1.0 / (t0 - t2)
    dda = (da - (a1 - a2) * r12) * r02
    ddb = (db - (b1 - b2) * r12) * r02
    s = t1 - t0
    # Newton form p(tau) = v0 + d01 tau + d012 tau (tau - s), expanded in powers of tau
    return [a0, b0, da - dda * s, db - ddb * s, dda, ddb]
