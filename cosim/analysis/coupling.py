"""Linear analysis of the Jacobi coupling of plant and compensator FMUs.

The compensator is unstable on its own (a pole at +9.26 1/s for Table V.1's design: the
eigenvalues of ``manipulator_design(0.0).compensator.state_space()[0]``), so the coupled loop is
stable only if what the compensator's K(s)u path assumes about u matches what the plant applies.
This module predicts, for the linearised arm, whether a communication step and extrapolation setting is stable,
by writing one Jacobi step of both FMUs as a linear map and taking its spectral radius. The map is
exact for the linear plant FMU and the controller FMU (both integrate exactly over a step); the
nonlinear plant behaves like it near the equilibrium.

One step from t_k to t_k + h (h fixed), with ``E_q`` the polynomial through the last q+1 points:

    plant:       x_(k+1) = Phi x_k + sum_j Gamma_j c_j(u history, order p)
    controller:  z_(k+1) = Phi_c z_k + sum_j Gamma_c,j [c_j(u history, order q_u); c_j(y history, q_y)]
                 u_(k+1) = G dv + C_c z_(k+1) + D_y y^(h)      (y^ = y polynomial at the step's end)
                 y_(k+1) = C x_(k+1)
"""
import math

import numpy as np

from controller_fmu.design import output_law
from controller_fmu.discretization import extrapolation_coefficients, polynomial_hold_discretization
from cosim.errors import InputError

__all__ = [
    "extrapolation_weights",
    "jacobi_step_matrix",
    "spectral_radius",
    "stability_limit",
    "CouplingSetting",
]

MAX_ORDER = 2


def extrapolation_weights(order, h):
    """Weights W with ``[c_0; c_1; c_2] = W @ [w_k; w_(k-1); w_(k-2)]`` for equally spaced points.

    ``c_j`` are the coefficients of ``p(tau) = sum_j c_j tau^j`` through (0, w_k), (-h, w_(k-1)),
    (-2h, w_(k-2)), using the last ``order + 1`` points: the FMUs' extrapolation
    (:func:`controller_fmu.discretization.extrapolation_coefficients`) applied to unit vectors.

    Returns
    -------
    numpy.ndarray, shape (order + 1, 3)

    Examples
    --------
    >>> extrapolation_weights(1, 0.5).tolist()
    [[1.0, 0.0, 0.0], [2.0, -2.0, 0.0]]
    """
    if order not in (0, 1, 2):
        raise InputError(f"extrapolation order must be 0, 1 or 2; got {order!r}")
    if not (math.isfinite(h) and h > 0):
        raise InputError(f"h must be a positive number of seconds; got {h!r}")
    times = [0.0, -h, -2.0 * h][: order + 1]
    W = np.zeros((order + 1, 3))
    for k in range(order + 1):
        unit = [(1.0 if i == k else 0.0, 0.0) for i in range(order + 1)]
        W[:, k] = extrapolation_coefficients(times, unit)[0::2]  # the first of the pair
    return W


class CouplingSetting:
    """Extrapolation orders of one coupling: plant's u, controller's y and its K(s)u path.

    The consistent settings have ``u_path == plant``: the compensator integrates the same u that
    the plant applies (``python benchmarks/bench_coupling.py`` shows what the others cost).
    """

    __slots__ = ("plant", "y", "u_path")

    def __init__(self, plant, y, u_path):
        for name, value in (("plant", plant), ("y", y), ("u_path", u_path)):
            if value not in (0, 1, 2):
                raise InputError(f"{name} extrapolation order must be 0, 1 or 2; got {value!r}")
        self.plant, self.y, self.u_path = plant, y, u_path

    def __repr__(self):
        return f"CouplingSetting(plant={self.plant}, y={self.y}, u_path={self.u_path})"


def jacobi_step_matrix(plant, compensator_state_space, h, setting):
    """The linear map of one Jacobi step (command deviation zero).

    Parameters
    ----------
    plant : tuple (A, B, C, D)
        The linearised plant, D = 0.
    compensator_state_space : tuple (A_c, B_c, C_c, D_c)
        Realisation of w = Q^-1[K u + H y], input [u; y] (``Compensator.state_space()``).
    h : float
        Communication step [s].
    setting : CouplingSetting

    Returns
    -------
    numpy.ndarray
        The map of ``[x_k, z_k, u_k, u_(k-1), u_(k-2), y_k, y_(k-1), y_(k-2)]``.
    """
    A, B, C, D = (np.asarray(x, dtype=float) for x in plant)
    Ac, Bc, Cc, Dc = (np.asarray(x, dtype=float) for x in compensator_state_space)
    n, m = B.shape
    p = C.shape[0]
    nc = Ac.shape[0]
    Bu, By = Bc[:, :m], Bc[:, m:]
    if np.any(np.abs(Dc[:, :m]) > 0):
        raise InputError("the analysis assumes Q^-1 K strictly proper (no direct u path), as for the arm")
    U_x, U_y, _ = output_law(Cc, Dc, np.eye(m))  # Fig. I.2 solved for u (the command deviation is zero)
    Phi, Gammas = polynomial_hold_discretization(A, B, h, setting.plant)
    Phi_c, Gammas_u = polynomial_hold_discretization(Ac, Bu, h, setting.u_path)
    _, Gammas_y = polynomial_hold_discretization(Ac, By, h, setting.y)
    W_p = extrapolation_weights(setting.plant, h)
    W_u = extrapolation_weights(setting.u_path, h)
    W_y = extrapolation_weights(setting.y, h)
    # index blocks
    ix = slice(0, n)
    iz = slice(n, n + nc)
    iu = [slice(n + nc + k * m, n + nc + (k + 1) * m) for k in range(3)]
    base = n + nc + 3 * m
    iy = [slice(base + k * p, base + (k + 1) * p) for k in range(3)]
    size = base + 3 * p
    M = np.zeros((size, size))
    # plant: x_(k+1)
    M[ix, ix] = Phi
    for j, Gamma in enumerate(Gammas):
        for k in range(3):
            M[ix, iu[k]] += W_p[j, k] * Gamma
    # controller: z_(k+1)
    M[iz, iz] = Phi_c
    for j, Gamma in enumerate(Gammas_u):
        for k in range(3):
            M[iz, iu[k]] += W_u[j, k] * Gamma
    for j, Gamma in enumerate(Gammas_y):
        for k in range(3):
            M[iz, iy[k]] += W_y[j, k] * Gamma
    # u_(k+1) = U_x z_(k+1) + U_y y^(h), y^(h) = sum_j c_j h^j
    M[iu[0], :] = U_x @ M[iz, :]
    for j in range(W_y.shape[0]):
        for k in range(3):
            M[iu[0], iy[k]] += W_y[j, k] * h**j * U_y
    # y_(k+1) = C x_(k+1)
    M[iy[0], :] = C @ M[ix, :]
    # shift the histories
    for blocks in (iu, iy):
        M[blocks[1], blocks[0]] = np.eye(blocks[0].stop - blocks[0].start)
        M[blocks[2], blocks[1]] = np.eye(blocks[0].stop - blocks[0].start)
    return M


def spectral_radius(plant, compensator_state_space, h, setting):
    """Largest |eigenvalue| of :func:`jacobi_step_matrix`; the coupling is stable iff < 1."""
    return float(np.max(np.abs(np.linalg.eigvals(jacobi_step_matrix(plant, compensator_state_space, h, setting)))))


def stability_limit(plant, compensator_state_space, setting, h_low=1e-6, h_high=1e-2, tolerance=1e-3):
    """Largest communication step below which the Jacobi coupling is stable (bisection).

    Returns
    -------
    float
        h_max [s]; ``h_high`` if stable up to it, ``0.0`` if unstable already at ``h_low``.
    """
    def stable(h):
        return spectral_radius(plant, compensator_state_space, h, setting) < 1.0

    if not stable(h_low):
        return 0.0
    if stable(h_high):
        return h_high
    low, high = h_low, h_high
    while (high - low) > tolerance * low:
        middle = math.sqrt(low * high)
        if stable(middle):
            low = middle
        else:
            high = middle
    return low
