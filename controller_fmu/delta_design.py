"""Pole placement for a sampled plant in the delta operator, exact for a loop with one sample of delay.

A digital controller samples ``v`` and ``y`` at t_k and the plant holds the u it answers with. In a
Jacobi co-simulation (every FMU steps from t_k to t_(k+1), then outputs are read, then inputs are
set) the u read at t_(k+1) was computed in the controller's step [t_k, t_(k+1)] from the inputs set
at t_k: one sample of computation delay. The designs here place the poles of that loop exactly:

1. The plant sampled with a zero-order hold, in the delta operator ``delta = (z - 1)/T`` (Middleton
   & Goodwin): ``delta x_k = A_d x_k + B_d u_k``, ``y_k = C x_k`` with ``A_d = A Psi``,
   ``B_d = Psi B``, ``Psi = (1/T) int_0^T e^(A tau) d tau`` (:func:`delta_sampling`). A continuous
   pole p maps to ``z = e^(pT)``, ``delta = (e^(pT) - 1)/T`` (:func:`delta_from_s`). In delta, unlike
   the shift operator z, the poles do not crowd around z = 1 at fast rates: the polynomial algebra
   sees them as well separated as in s, and as T -> 0 the sampled model tends to the continuous one.
2. ``R_d(delta) P_d^-1(delta)``: the structure theorem of (A_d, B_d, C, D) (App. C.5).
3. ``P_F`` and ``G`` for the delta-mapped poles, as for the continuous design
   (:func:`controller_fmu.design.closed_loop_denominator`, or Ch. IV's decoupled choice,
   :func:`controller_fmu.design.decoupled_denominator`).
4. Q(delta) with row degree above nu - 1, so that ``Q^-1 [K H]`` is strictly proper: u_k depends on
   y only through y_(k-1), y_(k-2), ... :func:`digital_place` takes

       Q(delta) = (delta I - Lambda) Q_o(delta)                 (row degree nu)

   with Q_o of row degree nu - 1 holding the observer poles and Lambda real with m "delay observer
   poles" (default z = 0: for deadbeat roots the factor is ``(delta + 1/T) I = (z/T) I``, exactly one
   sample of delay in front of the observer; :func:`delay_factor`).
5. The difference equation that an FMU runs (:class:`DigitalDesign`, :func:`fold_held_output`): the
   compensator's state xi and the held output u in one state ``s = [xi; u]``, input
   ``e = [y - theta_eq; v - theta_eq]``,

       xi_(k+1) = xi_k + T (A_w xi_k + B_u u_k + B_y e_k[y])
       u_(k+1)  = G e_k[v] + C_w xi_(k+1)

   i.e. ``s_(k+1) = s_k + T (A s_k + B e_k)``, ``u_k = C s_k``. The command e_k[v] given at t_k is
   the one the loop should follow from t_(k+1) (commands known in advance). The controller starts
   from ``s_0 = S0 e_0`` (:attr:`DigitalDesign.initial_state_map`): xi_0 = 0 and the first output
   ``u_0 = G e_0[v]`` from the inputs it is given at the start, as a continuous design answers a
   step at t = 0 at once.

With Q normalised to Gamma_r[Q] = I, the coefficients of H and K grow like T^-k for the row degree
k of Q; the compensator's states are therefore scaled by powers of 2
(:func:`scipy.linalg.matrix_balance`, :func:`design_from_delta_compensator`), which is exact in
floating point and keeps the stored coefficients moderate.

The arm's digital design (Ch. IV's choices, a Q of row degree nu + 1, emulations) is
:mod:`controller_fmu.digital_manipulator`. Nothing here knows about FMI.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from . import polynomial_matrix as pm
from .companion_form import validate_state_space
from .design import (
    Compensator,
    closed_loop_denominator,
    compensator_from_denominator,
    default_input_gain,
    monic_denominator,
    output_law,
)
from .discretization import polynomial_hold_discretization
from .eliminant_matrix import eliminant_block, require_relatively_right_prime
from .errors import DesignError, InvalidSamplingError, ProblemCollector
from .poles import exact_conjugates, validate_discrete_pole_set, validate_pole_set
from .structure_theorem import structure_theorem

__all__ = [
    "DigitalDesign",
    "checked_sample_period",
    "delay_factor",
    "delta_from_s",
    "delta_from_z",
    "delta_sampling",
    "design_from_delta_compensator",
    "digital_place",
    "fold_held_output",
    "is_finite_real",
    "left_coprime_factors",
]


@dataclass(frozen=True, eq=False, kw_only=True)
class DigitalDesign:
    """A digital controller ``s_(k+1) = s_k + T (A s_k + B e_k)``, ``u_k = C s_k`` (delta form).

    The state is ``s = [xi; u]``: the compensator's state and the output u held over the current
    sample period. The input is ``e = [y - theta_eq; v - theta_eq]`` (p then m entries), sampled at
    t_k; the output u_(k+1) that this gives is read at t_(k+1) (one sample of computation delay,
    the Jacobi master's). Start from ``s_0 = S0 e_0`` for the inputs at the start
    (:meth:`initial_state`; ``e_0 = 0`` at rest at the equilibrium gives s = 0, u = 0).

    Built by :func:`digital_place`, :func:`design_from_delta_compensator` and the arm's
    :func:`controller_fmu.digital_manipulator.digital_design`; every field is a keyword.

    Attributes
    ----------
    sample_period : float
        T [s].
    method : str
        "delta" (the redesign) or "zoh", "tustin" (emulation of the continuous design).
    theta2_eq : float or None
        Elbow angle of the design equilibrium [rad]; None for :func:`digital_place`.
    A : numpy.ndarray, shape (N, N)
    B : numpy.ndarray, shape (N, p + m)
    C : numpy.ndarray, shape (m, N)
        ``[0 I]``: the output is the held u.
    Phi, Gamma : numpy.ndarray
        The same system in z form, ``s_(k+1) = Phi s_k + Gamma e_k`` (``Phi = I + T A``,
        ``Gamma = T B``, each computed directly).
    initial_state_map : numpy.ndarray, shape (N, p + m)
        S0: the state ``s_0 = S0 e_0`` for the inputs at the start (xi_0 = 0, u_0 = the law's
        output for e_0).
    G : numpy.ndarray, shape (m, m)
        The command gain (``u_(k+1) = G e_k[v] + ...``).
    discrete_poles : numpy.ndarray of complex
        The z-plane poles of the loop with the ZOH-sampled linear plant that the design intends:

        - "delta": ``e^(pT)`` of the n closed-loop poles, ``e^(qT)`` of the m (nu - 1) observer
          poles, the delay observer poles (m for :func:`digital_place`, 2 m for the arm's
          :func:`controller_fmu.digital_manipulator.digital_design`), and m zeros (the held u: ``u_(k+1) - C_w xi_(k+1) = G e_k[v]``
          forgets its past in one sample); n + m (nu + 1) values, 16 (n + m (nu + 2)) for the
          arm. The loop has exactly these poles.
        - "zoh", "tustin" (n + m (nu - 1) + m values, 12 for the arm): ``e^(sT)`` of the continuous
          design's closed-loop and observer poles, and m zeros. Emulation only approximates them
          (for small T).
    compensator : Compensator or None
        For "delta": the delta-domain compensator (H, K, Q of row degree nu for :func:`digital_place`,
        nu + 1 for the arm; R, P, P_F, ...),
        polynomials in delta. None for emulation.
    continuous_design : controller_fmu.ManipulatorDesign or None
        For "zoh", "tustin": the emulated continuous design. None for "delta".
    plant : tuple of numpy.ndarray or None
        For "delta": (A_d, B_d, C, D), the sampled plant in delta form the design was made for.
    """

    sample_period: float
    method: str
    theta2_eq: float | None
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Phi: np.ndarray
    Gamma: np.ndarray
    G: np.ndarray
    discrete_poles: np.ndarray
    initial_state_map: np.ndarray
    compensator: Compensator | None = None
    continuous_design: object | None = None
    plant: tuple | None = None

    @property
    def state_size(self):
        """N, the number of states (compensator states plus m held outputs)."""
        return self.A.shape[0]

    @property
    def inputs(self):
        """m, the number of plant inputs (controller outputs)."""
        return self.C.shape[0]

    @property
    def outputs(self):
        """p, the number of plant outputs (measured y)."""
        return self.B.shape[1] - self.inputs

    def initial_state(self, e=None):
        """``s_0 = S0 e_0`` for the inputs at the start (``e=None``: at rest, s = 0)."""
        if e is None:
            return np.zeros(self.state_size)
        return self.initial_state_map @ np.asarray(e, dtype=float)

    def update(self, state, e):
        """``s_(k+1) = s_k + T (A s_k + B e_k)`` for ``e_k = [y_k - theta_eq; v - theta_eq]``."""
        return state + self.sample_period * (self.A @ state + self.B @ e)

    def output(self, state):
        """``u_k = C s_k``, the input to hold over [t_k, t_(k+1)]."""
        return self.C @ state


def delta_sampling(A, B, sample_period):
    """Zero-order-hold sampling of ``x' = A x + B u`` in the delta operator.

    ``delta x_k = (x_(k+1) - x_k)/T = A_d x_k + B_d u_k`` with ``A_d = (e^(AT) - I)/T = A Psi`` and
    ``B_d = Psi B``, ``Psi = (1/T) int_0^T e^(A tau) d tau``. Psi comes from one matrix exponential,
    ``expm([[A, I], [0, 0]] T) = [[e^(AT), T Psi], [0, I]]`` (Van Loan), so A_d is not formed by the
    cancellation of (e^(AT) - I)/T and tends to A as T -> 0.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    sample_period : float
        T [s], finite and > 0.

    Returns
    -------
    A_d : numpy.ndarray, shape (n, n)
    B_d : numpy.ndarray, shape (n, m)

    Raises
    ------
    InvalidSamplingError
        If the sample period is not a finite number > 0.

    Examples
    --------
    ``x' = -x + u``: ``A_d = (e^-T - 1)/T``, ``B_d = (1 - e^-T)/T``.

    >>> A_d, B_d = delta_sampling([[-1.0]], [[1.0]], 0.5)
    >>> bool(np.isclose(A_d[0, 0], np.expm1(-0.5) / 0.5)), bool(np.isclose(B_d[0, 0], -A_d[0, 0]))
    (True, True)
    """
    problems = ProblemCollector()
    T = checked_sample_period(sample_period, problems)
    problems.raise_if_any()
    A, B = np.atleast_2d(np.asarray(A, dtype=float)), np.atleast_2d(np.asarray(B, dtype=float))
    _, (integral,) = polynomial_hold_discretization(A, np.eye(A.shape[0]), T, 0)  # T Psi
    Psi = integral / T
    return A @ Psi, Psi @ B


def delta_from_s(poles, sample_period):
    """``delta = (e^(pT) - 1)/T`` of s-plane poles p (``expm1``: no cancellation for small pT).

    Examples
    --------
    >>> np.round(delta_from_s([-900.0], 1e-3).real, 3).tolist()
    [-593.43]
    """
    return np.expm1(np.asarray(poles, dtype=complex) * sample_period) / sample_period


def delta_from_z(poles, sample_period):
    """``delta = (z - 1)/T`` of z-plane poles (z = 0, deadbeat, is delta = -1/T).

    Examples
    --------
    >>> delta_from_z([0.0], 1e-3).real.tolist()
    [-1000.0]
    """
    return (np.asarray(poles, dtype=complex) - 1.0) / sample_period


def digital_place(
    A, B, C, D, sample_period, poles, observer_poles, delay_observer_poles=None, G=None
):
    """The delta-operator redesign of :func:`controller_fmu.place` for a ZOH-sampled plant.

    The plant ``x' = A x + B u``, ``y = C x + D u`` is sampled with a zero-order hold at T
    (:func:`delta_sampling`); the loop is ``u_k = C_ctrl s_k`` held over [t_k, t_(k+1)], with the
    controller fed ``e_k = [y_k; v_k]``, ``y_k = C x(t_k) + D u_k`` (see :class:`DigitalDesign`).
    P_F is :func:`controller_fmu.design.closed_loop_denominator`'s choice for the delta-mapped poles;
    Q has row degree nu (strictly proper compensator).

    Parameters
    ----------
    A, B, C, D : array_like
        Continuous plant: n states, m inputs (B of full column rank), p outputs; the sampled plant
        must be controllable and observable.
    sample_period : float
        T [s], finite and > 0.
    poles : sequence of complex
        The n closed-loop poles, s-plane (Re < 0); the loop gets ``z = e^(pT)``.
    observer_poles : sequence of complex
        m (nu - 1) roots of |Q|, s-plane, mapped the same way (nu: the sampled plant's eliminant
        index).
    delay_observer_poles : sequence of complex, optional
        The m further roots of |Q|, z-plane (``|z| < 1``); default all 0 (deadbeat).
    G : array_like, optional
        m x m command gain; default unit DC gain (at z = 1) when p = m and R_d(0) is
        nonsingular, else Gamma_c[P_d] (as :func:`controller_fmu.place`).

    Returns
    -------
    DigitalDesign
        method "delta", theta2_eq None; ``plant`` is the sampled (A_d, B_d, C, D). Q has row degree
        nu (``Q = (delta I - Lambda) Q_o``, the module docstring's step 4).

    Raises
    ------
    InvalidSystemError, InvalidSamplingError, InvalidPoleSetError, NotControllableError,
    NotCoprimeError, DesignError
        Each a ValueError. Problems with the system, the sample period, ``poles`` and
        ``delay_observer_poles`` are listed together (their common base DesignError when of
        different kinds); ``observer_poles``, whose count depends on the sampled plant, is
        checked after sampling.

    Examples
    --------
    Section III.5's plant, T(s) = (s + 2)/(s^2 - 2s - 3), sampled at 0.1 s:

    >>> A = np.array([[2.0, 3.0], [1.0, 0.0]]); B = np.array([[1.0], [0.0]])
    >>> C = np.array([[1.0, 2.0]]); D = np.zeros((1, 1))
    >>> d = digital_place(A, B, C, D, 0.1, [-3, -4], [-5])
    >>> d.A.shape, d.discrete_poles.size
    ((3, 3), 5)
    >>> np.round(np.sort(d.discrete_poles.real), 4).tolist()   # held u, delay, e^-0.5, e^-0.4, e^-0.3
    [0.0, 0.0, 0.6065, 0.6703, 0.7408]
    """
    problems = ProblemCollector()
    system = problems.collect(validate_state_space, A, B, C, D)
    T = checked_sample_period(sample_period, problems)
    n = m = None
    if system is not None:
        n, m = system[1].shape
    s_poles = problems.collect(validate_pole_set, poles, n, name="poles") if n else None
    if m and delay_observer_poles is None:
        delay_observer_poles = np.zeros(m)
    delay = (
        problems.collect(validate_discrete_pole_set, delay_observer_poles, m, name="delay_observer_poles")
        if m
        else None
    )
    problems.raise_if_any()
    A, B, C, D = system
    A_d, B_d = delta_sampling(A, B, T)
    R, P, _ = structure_theorem(A_d, B_d, C, D)  # App. C.5, in delta
    nu = require_relatively_right_prime(R, P).nu
    observer = validate_pole_set(observer_poles, m * (nu - 1), name="observer_poles")
    P_F = closed_loop_denominator(P, delta_from_s(s_poles, T))
    G = default_input_gain(R, P, P_F) if G is None else np.asarray(G, dtype=float)
    Q_o = monic_denominator(delta_from_s(exact_conjugates(observer), T), [nu - 1] * m, name="observer_poles")
    Q = pm.multiply(delay_factor(delta_from_z(exact_conjugates(delay), T)), Q_o)
    # Theorem III.2.1 with Q of row degree nu: Q^-1 [K H] strictly proper
    compensator = compensator_from_denominator(R, P, P_F, G, None, poles=delta_from_s(s_poles, T), Q=Q)
    discrete_poles = np.concatenate([np.exp(s_poles * T), np.exp(observer * T), delay, np.zeros(m)])
    return design_from_delta_compensator(compensator, sample_period=T, plant=(A_d, B_d, C, D),
                                         discrete_poles=discrete_poles)


def design_from_delta_compensator(compensator, *, sample_period, plant, discrete_poles, theta2_eq=None):
    """A strictly proper delta compensator and its held output as a :class:`DigitalDesign` (step 5).

    The compensator's states are scaled by powers of 2 (:func:`scipy.linalg.matrix_balance`),
    exact in floating point: the stored coefficients stay moderate and the loop's eigenvalues
    accurate. The held u (the last m states) is not scaled, so C stays [0 I].

    Parameters
    ----------
    compensator : controller_fmu.Compensator
        Polynomials in delta, with ``Q^-1 [K H]`` strictly proper (Q of row degree above nu - 1).
    sample_period : float
        T [s].
    plant : tuple of numpy.ndarray
        (A_d, B_d, C, D), the sampled plant in delta form the compensator was designed for.
    discrete_poles : sequence of complex
        The z-plane poles the design intends (:attr:`DigitalDesign.discrete_poles`).
    theta2_eq : float, optional
        The arm's design equilibrium [rad], if the plant is the arm.

    Returns
    -------
    DigitalDesign
        Method "delta".

    Raises
    ------
    DesignError
        If the compensator is not strictly proper.
    """
    T = sample_period
    A_w, B_w, C_w, D_w = compensator.state_space()
    if np.any(D_w):
        raise DesignError("the delta compensator must be strictly proper (Q of row degree above nu - 1)")
    m = compensator.inputs
    A, B, C, Phi, Gamma, S0 = fold_held_output(
        A_w, B_w[:, :m], B_w[:, m:], C_w, np.zeros((m, m)), np.zeros((m, B_w.shape[1] - m)), compensator.G, T
    )
    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    scale = scale.copy()
    scale[-m:] = 1.0
    inverse = 1.0 / scale
    A, Phi = inverse[:, None] * A * scale, inverse[:, None] * Phi * scale
    B, Gamma, S0 = inverse[:, None] * B, inverse[:, None] * Gamma, inverse[:, None] * S0
    C = C * scale
    return DigitalDesign(
        sample_period=T, method="delta", theta2_eq=theta2_eq, A=A, B=B, C=C, Phi=Phi, Gamma=Gamma,
        G=compensator.G, discrete_poles=np.asarray(discrete_poles), initial_state_map=S0,
        compensator=compensator, plant=plant,
    )


def left_coprime_factors(R, P, nu):
    """``P~(delta)``, ``R~(delta)`` with ``P~ R = R~ P`` and ``Gamma_r[P~] = I``: ``R P^-1 = P~^-1 R~``.

    The left null space of the eliminant of index nu + 1 (rows R, sR, ..., s^nu R, P, ..., s^nu P;
    :func:`controller_fmu.eliminant_matrix.eliminant_block`) is m-dimensional for a relatively
    right prime pair whose eliminant has index nu; its vectors are the coefficients of
    ``[P~, -R~]`` of degree nu (found here by SVD, on columns scaled to unit size).

    The SVD runs in the scaled indeterminate ``sigma = delta / c`` (c: a power of 2 near the size of
    P's roots, so scaling and unscaling are exact). In delta itself the coefficients of degree k
    scale like (1/T)^(deg - k), and the null vector's absolute errors of eps times its largest entry
    would swamp its small high-degree coefficients, which ``M [P~, -R~]`` carries into the loop's
    characteristic polynomial.

    Parameters
    ----------
    R : array_like, shape (deg+1, p, m)
    P : array_like, shape (deg+1, m, m)
        Relatively right prime, P column proper (as for :func:`controller_fmu.place`).
    nu : int
        The eliminant's index (:func:`controller_fmu.eliminant_matrix.eliminant_matrix`).

    Returns
    -------
    P_left : numpy.ndarray, shape (nu + 1, p, p)
        Row degree nu, ``P_left[nu] = I``.
    R_left : numpy.ndarray, shape (nu + 1, p, m)

    Examples
    --------
    Section III.5's plant, r(s) = s + 2, p(s) = s^2 - 2s - 3 (nu = 2):

    >>> P_left, R_left = left_coprime_factors([2.0, 1.0], [-3.0, -2.0, 1.0], 2)
    >>> (np.round(P_left[:, 0, 0], 12) + 0.0).tolist(), (np.round(R_left[:, 0, 0], 12) + 0.0).tolist()  # p~ = p, r~ = r
    ([-3.0, -2.0, 1.0], [2.0, 1.0, 0.0])
    """
    R, P = pm.as_polynomial_matrix(R).real, pm.as_polynomial_matrix(P).real
    p, m = R.shape[1], P.shape[1]
    c = _root_scale(P)
    R, P = _scale_indeterminate(R, c), _scale_indeterminate(P, c)
    S, _ = eliminant_block(R, P, nu + 1)
    scale = np.maximum(np.max(np.abs(S), axis=0), np.finfo(float).tiny)
    _, _, vh = np.linalg.svd((S / scale).T)
    null = vh[-p:]  # the p left null vectors of S
    left_P = null[:, : (nu + 1) * p].reshape(p, nu + 1, p).transpose(1, 0, 2)
    left_R = null[:, (nu + 1) * p :].reshape(p, nu + 1, m).transpose(1, 0, 2)
    leading = np.linalg.inv(left_P[nu])
    P_left = np.einsum("ij,kjl->kil", leading, left_P)
    R_left = -np.einsum("ij,kjl->kil", leading, left_R)
    # back to delta: coefficient k divided by c^k, times c^nu so that P~ stays monic
    P_left, R_left = _scale_indeterminate(P_left, 1.0 / c) * c**nu, _scale_indeterminate(R_left, 1.0 / c) * c**nu
    P_left[nu] = np.eye(p)
    return P_left, R_left


def _root_scale(P):
    """A power of 2 near the largest root size of P: ``max_k (|P_k| / |P_d|)^(1/(d - k))`` (Fujiwara)."""
    d = P.shape[0] - 1
    leading = np.max(np.abs(P[d]))
    if d == 0 or leading == 0.0:
        return 1.0
    bound = max((np.max(np.abs(P[k])) / leading) ** (1.0 / (d - k)) for k in range(d))
    return 2.0 ** round(math.log2(bound)) if bound > 0.0 else 1.0


def _scale_indeterminate(matrix, c):
    """M(c sigma) as a polynomial in sigma: coefficient k times c^k (exact for c a power of 2)."""
    return matrix * (c ** np.arange(matrix.shape[0]))[:, None, None]


def delay_factor(roots):
    """``delta I - Lambda``: Lambda real m x m with the given self-conjugate roots as eigenvalues.

    Real roots go on the diagonal, a pair a +- bj into the block [[a, b], [-b, a]]. The delta
    designs' Q is such factors times the observer's Q_o (one factor for :func:`digital_place`, two
    for the arm's :func:`controller_fmu.digital_manipulator.digital_design`): each factor gives every row of Q one fast root (for
    deadbeat roots, delta = -1/T, the factor is (z/T) I, a pure delay). For a complex pair of
    delay roots the real block keeps Q real, which a diagonal factor could not.

    Parameters
    ----------
    roots : sequence of complex
        m roots (delta-plane), self-conjugate.

    Returns
    -------
    numpy.ndarray, shape (2, m, m)
        The polynomial matrix ``-Lambda + I delta``.

    Examples
    --------
    >>> factor = delay_factor([-2.0 + 1.0j, -2.0 - 1.0j])
    >>> factor[0].tolist(), factor[1].tolist()
    ([[2.0, -1.0], [1.0, 2.0]], [[1.0, 0.0], [0.0, 1.0]])
    >>> np.round(pm.determinant(factor), 12).tolist()   # (delta + 2)^2 + 1
    [5.0, 4.0, 1.0]
    """
    roots = list(exact_conjugates(roots))
    m = len(roots)
    Lambda = np.zeros((m, m))
    i = 0
    while roots:
        root = roots.pop(0)
        if root.imag == 0:
            Lambda[i, i] = root.real
            i += 1
            continue
        roots.remove(np.conj(root))  # exact_conjugates made the partner exact
        Lambda[i : i + 2, i : i + 2] = [[root.real, abs(root.imag)], [-abs(root.imag), root.real]]
        i += 2
    return np.stack([-Lambda, np.eye(m)])


def fold_held_output(A_xi, B_u, B_y, C_xi, D_u, D_y, G, T):
    """The compensator and its held output u as one strictly proper system of state [xi; u].

    The compensator in delta form, ``delta xi = A_xi xi + B_u u + B_y y``, ``w = C_xi xi + D_u u +
    D_y y``, and the law ``u = G v + w`` (Figure I.2), computed in [t_k, t_(k+1)] from the inputs
    of t_k:

        xi_(k+1) = xi_k + T (A_xi xi_k + B_u u_k + B_y y_k)
        u_(k+1)  = M (G v_k + C_xi xi_(k+1) + D_y y_k),   M = (I - D_u)^-1

    (A, B, C) in delta form and (Phi, Gamma) in z form are each written out (not one from the
    other) so that neither loses digits to ``I + T A`` or ``(Phi - I)/T``.

    Parameters
    ----------
    A_xi, B_u, B_y, C_xi, D_u, D_y : numpy.ndarray
        The compensator in delta form: order N_xi, m inputs u, p inputs y, m outputs.
    G : numpy.ndarray, shape (m, m)
        The command gain.
    T : float
        The sample period [s].

    Returns
    -------
    A, B, C : numpy.ndarray
        ``s_(k+1) = s_k + T (A s_k + B e_k)``, ``u_k = C s_k`` for ``s = [xi; u]``, ``e = [y; v]``;
        ``C = [0 I]``.
    Phi, Gamma : numpy.ndarray
        The same in z form, ``s_(k+1) = Phi s_k + Gamma e_k``.
    S0 : numpy.ndarray
        The start ``s_0 = S0 e_0``: ``xi_0 = 0``, ``u_0 = M (G v_0 + D_y y_0)``.
    """
    m, order = G.shape[0], A_xi.shape[0]
    # u_(k+1) = U_x xi_(k+1) + U_y y_k + U_v v_k: the law of Fig. I.2 (controller_fmu.design.output_law)
    U_x, U_y, U_v = output_law(C_xi, np.hstack([D_u, D_y]), G)
    step = np.eye(order) + T * A_xi  # xi_(k+1) = step xi_k + T B_u u_k + T B_y y_k
    Phi = np.block([[step, T * B_u], [U_x @ step, T * (U_x @ B_u)]])
    Gamma = np.block(
        [[T * B_y, np.zeros((order, m))], [T * (U_x @ B_y) + U_y, U_v]]
    )
    A = np.block(
        [[A_xi, B_u], [U_x @ (np.eye(order) / T + A_xi), U_x @ B_u - np.eye(m) / T]]
    )
    B = np.block([[B_y, np.zeros((order, m))], [U_x @ B_y + U_y / T, U_v / T]])
    C = np.hstack([np.zeros((m, order)), np.eye(m)])
    S0 = np.vstack([np.zeros((order, B.shape[1])), np.hstack([U_y, U_v])])
    return A, B, C, Phi, Gamma, S0


def is_finite_real(value):
    """Whether ``value`` is a finite real number (a bool is not)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def checked_sample_period(sample_period, problems):
    """The sample period as a float, or None with the problem recorded in ``problems``.

    Parameters
    ----------
    sample_period : object
        What was given; accepted if a finite real number > 0 [s].
    problems : controller_fmu.errors.ProblemCollector
        Receives an :class:`InvalidSamplingError` problem naming ``sample_period``.

    Returns
    -------
    float or None
    """
    if is_finite_real(sample_period) and sample_period > 0:
        return float(sample_period)
    problems.add(InvalidSamplingError, f"sample_period must be a finite number > 0 [s]; got {sample_period!r}")
    return None
