"""A digital pole-placement controller for the arm, exact for a loop with one sample of delay.

Why a digital design
--------------------
The thesis' compensator ``u = G v + Q^-1(s)[K(s) u + H(s) y]`` (Figure I.2) is unstable by itself
(a pole at +9.26 1/s at theta20 = 0), so sampled and held it diverges above T = 0.47 ms. In a Jacobi
co-simulation (every FMU steps from t_k to t_(k+1), then outputs are read, then inputs are set; the
plant holds u over the step) the u read at t_(k+1) was computed in the controller's step
[t_k, t_(k+1)] from the inputs (v, y) set at t_k: one sample of computation delay. The design below
is exact for that loop.

The delta design (``method="delta"``)
-------------------------------------
1. The linear arm sampled with a zero-order hold, in the delta operator ``delta = (z - 1)/T``
   (Middleton & Goodwin): ``delta x_k = A_d x_k + B_d u_k``, ``y_k = C x_k`` with
   ``A_d = A Psi``, ``B_d = Psi B``, ``Psi = (1/T) int_0^T e^(A tau) d tau`` (:func:`delta_sampling`).
   A continuous pole p maps to ``z = e^(pT)``, ``delta = (e^(pT) - 1)/T`` (:func:`delta_from_s`).
2. ``R_d(delta) P_d^-1(delta)``: the structure theorem of (A_d, B_d, C, D) (App. C.5). As T -> 0 it
   tends to the R(s), P(s) of Eq. IV.1.1.
3. Chapter IV's decoupled choice ``P_F = Gamma_c[P] R(0)^-1 W R(0)``, ``G = Gamma_c[P] R(0)^-1 W(0)``
   with ``W = diag(w1, w2)``, ``w_i(delta) = prod (delta - (e^(pT) - 1)/T)`` (Eqs. IV.1.2, IV.1.10,
   :func:`controller_fmu.design.decoupled_denominator`).
4. Q(delta) of row degree nu (not nu - 1), so that ``Q^-1 [K H]`` is strictly proper: u_k depends
   on y only through y_(k-1), y_(k-2), ... The roots of |Q| are the thesis' observer poles mapped
   to delta plus m "delay observer poles" (default z = 0, deadbeat). By default
   (``q_structure="factored"``)

       Q(delta) = (delta I - Lambda) Q_o(delta),

   Q_o of row degree nu - 1 with the observer poles, Lambda real with the delay poles as
   eigenvalues (:func:`delay_factor`). For deadbeat delay poles ``delta I - Lambda =
   (delta + 1/T) I = (z/T) I``: the extra factor is exactly one sample of delay in front of an
   observer of the thesis' order. Q_o is diagonal when the observer poles split into m real
   polynomials of degree nu - 1 (for the arm: (delta - o1)(delta - o2), (delta - o3)(delta - o4))
   and Eq. III.4.13's otherwise (:func:`controller_fmu.design.monic_denominator`, the rule that
   :func:`controller_fmu.place` applies to P_F): Eq. III.4.13's coupling through the last column
   is ill-conditioned for high nu (with it, random plants with nu = 6 got loop poles 13 % off).
   Eq. III.4.13's structure of degree nu with all m nu roots (``q_structure="thesis"``) gives the
   same loop in exact arithmetic, but puts all of |Q|'s coefficients (up to (1/T)^2 for the
   deadbeat roots) into one column: for the arm [H, K] grows to 6e10 at T = 1 ms (1.4e7
   factored) and the loop's poles come out wrong by O(1) in floating point (the sampled loop
   diverges for T <= 0.5 ms at every equilibrium tried). It is kept to show that.
5. The difference equation that an FMU runs (:class:`DigitalDesign`): the compensator's state xi
   and the held output u in one state ``s = [xi; u]``, input
   ``e = [y - theta_eq; v - theta_eq]``,

       xi_(k+1) = xi_k + T (A_w xi_k + B_u u_k + B_y e_k[y])
       u_(k+1)  = G e_k[v] + C_w xi_(k+1)

   i.e. ``s_(k+1) = s_k + T (A s_k + B e_k)``, ``u_k = C s_k``. The command e_k[v] given at t_k is
   the one the loop should follow from t_(k+1) (commands known in advance). The controller starts
   from ``s_0 = S0 e_0`` (:attr:`DigitalDesign.initial_state_map`): xi_0 = 0 and the first output
   ``u_0 = G e_0[v]`` from the inputs it is given at the start (in an FMU's initialisation mode),
   as the continuous design answers a step at t = 0 at once.

Emulation (``method="zoh"``, ``"tustin"``)
-----------------------------------------
The continuous compensator of :func:`controller_fmu.manipulator_design`, discretised with
python-control's ``sample_system`` and run with the same one-sample delay. It is expected to be poor
or unstable at slow rates: that is a finding, kept for comparison.

Nothing here knows about FMI.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from . import polynomial_matrix as pm
from .companion_form import validate_state_space
from .design import (
    Compensator,
    _exact_conjugates,
    closed_loop_denominator,
    compensator_from_denominator,
    decoupled_denominator,
    default_input_gain,
    monic_denominator,
    observer_denominator,
    output_law,
)
from .eliminant_matrix import require_relatively_right_prime
from .errors import DesignError, InvalidPoleSetError, InvalidSamplingError
from .manipulator import (
    THESIS_OBSERVER_POLES,
    THESIS_POLES,
    ManipulatorDesign,
    manipulator_design,
    validated_pole_triples,
)
from .poles import validate_discrete_pole_set, validate_pole_set
from .structure_theorem import structure_theorem

__all__ = [
    "METHODS",
    "Q_STRUCTURES",
    "DigitalDesign",
    "delta_sampling",
    "delta_from_s",
    "delta_from_z",
    "delay_factor",
    "digital_place",
    "digital_design",
]

#: The discretisations :func:`digital_design` knows: the delta redesign and two emulations.
METHODS = ("delta", "zoh", "tustin")
#: The structures of Q(delta) of the delta design (see the module docstring, step 4).
Q_STRUCTURES = ("factored", "thesis")


@dataclass(frozen=True, eq=False)
class DigitalDesign:
    """A digital controller ``s_(k+1) = s_k + T (A s_k + B e_k)``, ``u_k = C s_k`` (delta form).

    The state is ``s = [xi; u]``: the compensator's state and the output u held over the current
    sample period. The input is ``e = [y - theta_eq; v - theta_eq]`` (p then m entries), sampled at
    t_k; the output u_(k+1) that this gives is read at t_(k+1) (one sample of computation delay,
    the Jacobi master's). Start from ``s_0 = S0 e_0`` for the inputs at the start
    (:meth:`initial_state`; ``e_0 = 0`` at rest at the equilibrium gives s = 0, u = 0).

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

        - "delta" (n + m (nu + 1) values, 14 for the arm): ``e^(pT)`` of the n closed-loop poles,
          ``e^(qT)`` of the m (nu - 1) observer poles, the m delay observer poles, and m zeros
          (the held u: ``u_(k+1) - C_w xi_(k+1) = G e_k[v]`` forgets its past in one sample). The
          loop has exactly these poles.
        - "zoh", "tustin" (n + m (nu - 1) + m values, 12 for the arm): ``e^(sT)`` of the continuous
          design's closed-loop and observer poles, and m zeros. Emulation only approximates them
          (for small T).
    compensator : Compensator or None
        For "delta": the delta-domain compensator (H, K, Q of row degree nu, R, P, P_F, ...),
        polynomials in delta. None for emulation.
    continuous_design : ManipulatorDesign or None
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
    continuous_design: ManipulatorDesign | None = None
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
    problems = []
    T = _checked_sample_period(sample_period, problems)
    _raise_collected(problems)
    A, B = np.atleast_2d(np.asarray(A, dtype=float)), np.atleast_2d(np.asarray(B, dtype=float))
    n = A.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = A * T
    block[:n, n:] = np.eye(n) * T
    Psi = scipy.linalg.expm(block)[:n, n:] / T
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
    A, B, C, D, sample_period, poles, observer_poles, delay_observer_poles=None, G=None, q_structure="factored"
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
    q_structure : {"factored", "thesis"}
        ``Q = (delta I - Lambda) Q_o`` (default) or Eq. III.4.13's structure of row degree nu
        (ill-conditioned); see the module docstring, step 4.

    Returns
    -------
    DigitalDesign
        method "delta", theta2_eq None; ``plant`` is the sampled (A_d, B_d, C, D).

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
    problems = []
    system = _collect(problems, validate_state_space, A, B, C, D)
    T = _checked_sample_period(sample_period, problems)
    n = m = None
    if system is not None:
        n, m = system[1].shape
    s_poles = _collect(problems, validate_pole_set, poles, n, name="poles") if n else None
    if m and delay_observer_poles is None:
        delay_observer_poles = np.zeros(m)
    delay = (
        _collect(problems, validate_discrete_pole_set, delay_observer_poles, m, name="delay_observer_poles")
        if m
        else None
    )
    _check_q_structure(q_structure, problems)
    _raise_collected(problems)
    A, B, C, D = system
    A_d, B_d = delta_sampling(A, B, T)
    R, P, _ = structure_theorem(A_d, B_d, C, D)  # App. C.5, in delta
    nu = require_relatively_right_prime(R, P).nu
    observer = validate_pole_set(observer_poles, m * (nu - 1), name="observer_poles")
    P_F = closed_loop_denominator(P, delta_from_s(s_poles, T))
    G = default_input_gain(R, P, P_F) if G is None else np.asarray(G, dtype=float)
    return _delta_design(T, None, (A_d, B_d, C, D), R, P, P_F, G, s_poles, observer, delay, q_structure)


def digital_design(
    theta2_eq,
    sample_period,
    poles=THESIS_POLES,
    observer_poles=THESIS_OBSERVER_POLES,
    method="delta",
    params=None,
    kv=None,
    delay_observer_poles=(0.0, 0.0),
    q_structure="factored",
):
    """The arm's digital pole-placement controller at an equilibrium (see the module docstring).

    Parameters
    ----------
    theta2_eq : float
        Elbow angle of the equilibrium [rad]; the design does not depend on theta1 (App. B).
    sample_period : float
        T [s], finite and > 0.
    poles : sequence of 6 complex
        p_d1..p_d6 in the s-plane (Re < 0), as :func:`controller_fmu.manipulator_design`: the first
        three for w1 (joint 1), the last three for w2, each triple self-conjugate. The loop gets
        ``z = e^(pT)``.
    observer_poles : sequence of 4 complex
        The thesis' roots of |Q(s)| (s-plane); the delta design maps them to ``z = e^(qT)``.
    method : {"delta", "zoh", "tustin"}
        "delta": the redesign, exact for the sampled loop with one sample of delay. "zoh",
        "tustin": emulation of the continuous design (python-control's ``sample_system``).
    params : plant_fmu.ArmParameters, optional
        Plant constants; default Table II.1.
    kv : float, optional
        Overrides ``params.kv`` (as in manipulator_design).
    delay_observer_poles : sequence of 2 complex
        The two further roots of |Q(delta)| of the delta design, z-plane (``|z| < 1``); default
        0, 0 (deadbeat). Validated for every method, used by "delta" only.
    q_structure : {"factored", "thesis"}
        Q(delta) of the delta design: ``(delta I - Lambda) Q_o(delta)`` (default) or Eq.
        III.4.13's structure of degree 3, which is ill-conditioned (module docstring, step 4).
        Used by "delta" only.

    Returns
    -------
    DigitalDesign

    Raises
    ------
    InvalidSamplingError
        The sample period is not finite and > 0, or the method is unknown.
    InvalidPoleSetError
        A pole set of the wrong count, not self-conjugate (each triple), not finite, with
        Re(s) >= 0, or a delay observer pole with ``|z| >= 1``.
    DesignError
        theta2_eq or kv not finite (kv not > 0); and the common base when problems of several
        kinds come together (all are listed, each naming its parameter).

    Examples
    --------
    >>> d = digital_design(0.0, 1e-3)
    >>> d.A.shape, d.B.shape, d.C.shape
    ((8, 8), (8, 4), (2, 8))
    >>> d.discrete_poles.size, bool(np.max(np.abs(d.discrete_poles)) < 1)
    (14, True)
    >>> digital_design(0.0, -1e-3, method="euler")
    Traceback (most recent call last):
    ...
    controller_fmu.errors.InvalidSamplingError: sample_period must be a finite number > 0 [s]; got -0.001; method must be one of 'delta', 'zoh', 'tustin'; got 'euler'
    """
    params = TABLE_II_1 if params is None else params
    problems = []
    if not _is_finite_real(theta2_eq):
        problems.append((DesignError, f"theta2_eq must be a finite angle in rad; got {theta2_eq!r}"))
    if kv is not None:
        if not (_is_finite_real(kv) and kv > 0):
            problems.append((DesignError, f"kv must be a positive finite number in rad/(V.s); got {kv!r}"))
        else:
            params = dataclasses.replace(params, kv=float(kv))
    T = _checked_sample_period(sample_period, problems)
    if method not in METHODS:
        allowed = ", ".join(repr(name) for name in METHODS)
        problems.append((InvalidSamplingError, f"method must be one of {allowed}; got {method!r}"))
    pole_messages = []
    triples = validated_pole_triples(poles, pole_messages)
    problems += [(InvalidPoleSetError, message) for message in pole_messages]
    observer = _collect(problems, validate_pole_set, observer_poles, 4, name="observer_poles")
    delay = _collect(problems, validate_discrete_pole_set, delay_observer_poles, 2, name="delay_observer_poles")
    _check_q_structure(q_structure, problems)
    _raise_collected(problems)
    if method == "delta":
        return _delta_arm_design(float(theta2_eq), T, triples, observer, delay, params, q_structure)
    return _emulated_arm_design(float(theta2_eq), T, method, np.concatenate(triples), observer, params)


def _delta_arm_design(theta2_eq, T, triples, observer, delay, params, q_structure):
    """Steps 1-5 of the module docstring for the arm."""
    A, B, C, D = linearize(0.0, theta2_eq, params)  # Eq. II.3.6; theta1 does not matter
    A_d, B_d = delta_sampling(A, B, T)
    R, P, _ = structure_theorem(A_d, B_d, C, D)  # tends to Eq. IV.1.1 as T -> 0
    w = [pm.polynomial_from_roots(delta_from_s(triple, T)) for triple in triples]  # Eq. IV.1.3 in delta
    P_F, G = decoupled_denominator(R, P, w)  # Eqs. IV.1.2, IV.1.10
    poles = np.concatenate(triples)
    return _delta_design(T, theta2_eq, (A_d, B_d, C, D), R, P, P_F, G, poles, observer, delay, q_structure)


def _delta_design(T, theta2_eq, plant, R, P, P_F, G, poles, observer, delay, q_structure):
    """The strictly proper compensator for P_F and G, and its difference equation with held u."""
    nu = require_relatively_right_prime(R, P).nu
    m = G.shape[0]
    observer_deltas = delta_from_s(_exact_conjugates(observer), T)
    delay_deltas = delta_from_z(_exact_conjugates(delay), T)
    if q_structure == "thesis":
        Q, _ = observer_denominator(np.concatenate([observer_deltas, delay_deltas]), m, nu, q_degree=nu)
    else:
        Q_o = monic_denominator(observer_deltas, [nu - 1] * m, name="observer_poles")  # degree nu - 1
        Q = pm.multiply(delay_factor(delay_deltas), Q_o)
    # Theorem III.2.1 with Q of row degree nu: Q^-1 [K H] strictly proper.
    compensator = compensator_from_denominator(
        R, P, P_F, G, np.concatenate([observer_deltas, delay_deltas]), poles=delta_from_s(poles, T), Q=Q
    )
    A_w, B_w, C_w, D_w = compensator.state_space()
    if np.any(D_w):
        raise DesignError("the delta compensator must be strictly proper (Q of row degree nu)")
    A, B, C, Phi, Gamma, S0 = _fold_held_output(
        A_w, B_w[:, :m], B_w[:, m:], C_w, np.zeros((m, m)), np.zeros((m, B_w.shape[1] - m)), G, T
    )
    discrete_poles = np.concatenate(
        [np.exp(np.asarray(poles) * T), np.exp(np.asarray(observer) * T), delay, np.zeros(m)]
    )
    return DigitalDesign(
        T, "delta", theta2_eq, A, B, C, Phi, Gamma, G, discrete_poles, S0, compensator=compensator, plant=plant
    )


def _emulated_arm_design(theta2_eq, T, method, poles, observer, params):
    """Emulation: the continuous compensator sampled by python-control, run with held u."""
    # Imported here: python-control takes about a second to import (matplotlib), and the delta
    # design, which the controller FMU uses, does not need it.
    import control

    continuous = manipulator_design(theta2_eq, poles, observer, params=params)
    Ac, Bc, Cc, Dc = continuous.compensator.state_space()
    sampled = control.sample_system(control.ss(Ac, Bc, Cc, Dc), T, method=method)
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (sampled.A, sampled.B, sampled.C, sampled.D))
    m = continuous.G.shape[0]
    A_xi, B_xi = (Ad - np.eye(Ad.shape[0])) / T, Bd / T  # the sampled compensator in delta form
    A, B, C, Phi, Gamma, S0 = _fold_held_output(
        A_xi, B_xi[:, :m], B_xi[:, m:], Cd, Dd[:, :m], Dd[:, m:], continuous.G, T
    )
    discrete_poles = np.concatenate([np.exp(np.concatenate([poles, observer]) * T), np.zeros(m)])
    return DigitalDesign(
        T, method, theta2_eq, A, B, C, Phi, Gamma, continuous.G, discrete_poles, S0, continuous_design=continuous
    )


def delay_factor(roots):
    """``delta I - Lambda``: Lambda real m x m with the given self-conjugate roots as eigenvalues.

    Real roots go on the diagonal, a pair a +- bj into the block [[a, b], [-b, a]]. The delta
    design's Q is this factor times Eq. III.4.13's Q_o: each row of Q gets a fast root (for
    deadbeat roots, delta = -1/T, the factor is (z/T) I, a pure delay), which keeps [H, K] the
    size of Q_o's and of 1/T rather than of the product of all roots.
    (For a complex pair of delay roots this is what a diagonal Q could not do.)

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
    roots = list(_exact_conjugates(roots))
    m = len(roots)
    Lambda = np.zeros((m, m))
    i = 0
    while roots:
        root = roots.pop(0)
        if root.imag == 0:
            Lambda[i, i] = root.real
            i += 1
            continue
        roots.remove(np.conj(root))  # _exact_conjugates made the partner exact
        Lambda[i : i + 2, i : i + 2] = [[root.real, abs(root.imag)], [-abs(root.imag), root.real]]
        i += 2
    return np.stack([-Lambda, np.eye(m)])


def _fold_held_output(A_xi, B_u, B_y, C_xi, D_u, D_y, G, T):
    """The compensator and its held output u as one strictly proper system of state [xi; u].

    The compensator in delta form, ``delta xi = A_xi xi + B_u u + B_y y``, ``w = C_xi xi + D_u u +
    D_y y``, and the law ``u = G v + w`` (Figure I.2), computed in [t_k, t_(k+1)] from the inputs
    of t_k:

        xi_(k+1) = xi_k + T (A_xi xi_k + B_u u_k + B_y y_k)
        u_(k+1)  = M (G v_k + C_xi xi_(k+1) + D_y y_k),   M = (I - D_u)^-1

    Returns (A, B, C) in delta form and (Phi, Gamma) in z form, each written out (not one from the
    other) so that neither loses digits to ``I + T A`` or ``(Phi - I)/T``, and S0, the start
    ``xi_0 = 0``, ``u_0 = M (G v_0 + D_y y_0)``.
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


def _is_finite_real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _check_q_structure(q_structure, problems):
    if q_structure not in Q_STRUCTURES:
        allowed = ", ".join(repr(name) for name in Q_STRUCTURES)
        problems.append((DesignError, f"q_structure must be one of {allowed}; got {q_structure!r}"))


def _checked_sample_period(sample_period, problems):
    """The sample period as a float; a problem appended (and None returned) unless finite > 0."""
    if _is_finite_real(sample_period) and sample_period > 0:
        return float(sample_period)
    problems.append(
        (InvalidSamplingError, f"sample_period must be a finite number > 0 [s]; got {sample_period!r}")
    )
    return None


def _collect(problems, validator, *args, **kwargs):
    """``validator(*args, **kwargs)``, or None with its problems appended (as (type, message))."""
    try:
        return validator(*args, **kwargs)
    except DesignError as error:
        problems.extend((type(error), message) for message in error.problems)
        return None


def _raise_collected(problems):
    """Raise once for every problem collected: their type if they share one, else DesignError."""
    if not problems:
        return
    kinds = {kind for kind, _ in problems}
    kind = kinds.pop() if len(kinds) == 1 else DesignError
    raise kind([message for _, message in problems])
