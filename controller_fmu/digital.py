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
4. Q(delta) with row degree above nu - 1, so that ``Q^-1 [K H]`` is strictly proper: u_k depends
   on y only through y_(k-1), y_(k-2), ... For a general plant (:func:`digital_place`)

       Q(delta) = (delta I - Lambda) Q_o(delta)                 (row degree nu)

   with Q_o of row degree nu - 1 holding the observer poles (:func:`controller_fmu.design.monic_denominator`:
   diagonal when they split into real rows; Eq. III.4.13's coupling is ill-conditioned for high nu)
   and Lambda real with m "delay observer poles" (default z = 0: for deadbeat roots the factor is
   ``(delta + 1/T) I = (z/T) I``, exactly one sample of delay in front of the observer;
   :func:`delay_factor`). That compensator is exact on the linear plant, but it must act on a
   *predicted* y_(k+1), which it forms with the slow observer's velocity estimate: for the arm it
   rejects the Coriolis accelerations of the nonlinear arm ~6 times less well than the continuous
   design (0.44 deg off the continuous design's nonlinear 10 deg step at T = 1 ms, first order in
   T, and the 30 deg step diverges). So the arm's design (:func:`digital_design`) takes Q of row
   degree nu + 1, with Q_o the thesis' own Eq. III.4.13 (as :func:`controller_fmu.manipulator_design`):

       Q(delta) = Z2 Z1 Q_o,   Z_i = delta I - Lambda_i        (2 m extra roots, default z = 0)
       H = Z2 H_3 + M P~,      K = Z2 K_3 - M R~

   (H_3, K_3) solve Theorem III.2.1 for Q_3 = Z1 Q_o; ``P~^-1 R~ = R P^-1`` is the sampled plant's
   left coprime factorisation (:func:`left_coprime_factors`); ``[M P~, -M R~]`` solves the
   homogeneous equation ``H R + K P = 0`` for any constant m x m M, so M moves neither the loop's
   poles nor its reference response: it multiplies ``P~ y - R~ u``, which is zero on the linear
   plant. M is chosen by linear least squares so that the sampled loop's response to joint
   acceleration disturbances matches the continuous thesis design's over 0.1-10 rad/s
   (:func:`disturbance_response`): the digital loop then rejects model errors as the thesis' does
   (the nonlinear 10 deg step within 2e-3 deg of the continuous design at 1 ms, the 30 and 50 deg
   steps as robust as the continuous loop).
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

The compensator's states are scaled by powers of 2 (:func:`scipy.linalg.matrix_balance`): exact in
floating point, it keeps the stored coefficients moderate (with the normalisation Gamma_r[Q] = I,
the arm's H and K reach 1.4e8 and 4.9e9 at T = 1 ms; the balanced A and B 5e3 and 1.1e5).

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
from .discretization import polynomial_hold_discretization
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
from .eliminant_matrix import eliminant_block, require_relatively_right_prime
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
    "ARM_SAMPLE_PERIODS",
    "METHODS",
    "left_coprime_factors",
    "disturbance_response",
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
#: The sample periods [s] digital_design takes for the arm: below 1e-5 s the delta design's Q loses the
#: row degree it needs (1e-6 s: "must be strictly proper"), at 10 s the sampled arm is no longer
#: observable; every period in between that was tried (1e-5 .. 1 s) gives a stable design.
ARM_SAMPLE_PERIODS = (1e-5, 1.0)
#: The band [rad/s] over which the arm's digital loop is made to reject disturbances as the continuous
#: design does (module docstring, step 4).
DISTURBANCE_BAND = np.logspace(-1.0, 1.0, 31)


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

        - "delta": ``e^(pT)`` of the n closed-loop poles, ``e^(qT)`` of the m (nu - 1) observer
          poles, the delay observer poles (m for :func:`digital_place`, 2 m for the arm's
          :func:`digital_design`), and m zeros (the held u: ``u_(k+1) - C_w xi_(k+1) = G e_k[v]``
          forgets its past in one sample); n + m (nu + 1) values, 16 (n + m (nu + 2)) for the
          arm. The loop has exactly these poles.
        - "zoh", "tustin" (n + m (nu - 1) + m values, 12 for the arm): ``e^(sT)`` of the continuous
          design's closed-loop and observer poles, and m zeros. Emulation only approximates them
          (for small T).
    compensator : Compensator or None
        For "delta": the delta-domain compensator (H, K, Q of row degree nu for :func:`digital_place`,
        nu + 1 for the arm; R, P, P_F, ...),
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
        nu (``Q = (delta I - Lambda) Q_o``, module docstring step 4).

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
    _raise_collected(problems)
    A, B, C, D = system
    A_d, B_d = delta_sampling(A, B, T)
    R, P, _ = structure_theorem(A_d, B_d, C, D)  # App. C.5, in delta
    nu = require_relatively_right_prime(R, P).nu
    observer = validate_pole_set(observer_poles, m * (nu - 1), name="observer_poles")
    P_F = closed_loop_denominator(P, delta_from_s(s_poles, T))
    G = default_input_gain(R, P, P_F) if G is None else np.asarray(G, dtype=float)
    Q_o = monic_denominator(delta_from_s(_exact_conjugates(observer), T), [nu - 1] * m, name="observer_poles")
    Q = pm.multiply(delay_factor(delta_from_z(_exact_conjugates(delay), T)), Q_o)
    # Theorem III.2.1 with Q of row degree nu: Q^-1 [K H] strictly proper
    compensator = compensator_from_denominator(R, P, P_F, G, None, poles=delta_from_s(s_poles, T), Q=Q)
    discrete_poles = np.concatenate([np.exp(s_poles * T), np.exp(observer * T), delay, np.zeros(m)])
    return _delta_digital_design(T, None, (A_d, B_d, C, D), compensator, discrete_poles)


def digital_design(
    theta2_eq,
    sample_period,
    poles=THESIS_POLES,
    observer_poles=THESIS_OBSERVER_POLES,
    method="delta",
    params=None,
    kv=None,
    delay_observer_poles=(0.0, 0.0, 0.0, 0.0),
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
    delay_observer_poles : sequence of 4 complex
        The four further roots of |Q(delta)| of the delta design, z-plane (``|z| < 1``): the first
        two for Z1, the last two for Z2 (module docstring, step 4), each pair self-conjugate;
        default all 0 (deadbeat). Validated for every method, used by "delta" only.

    Returns
    -------
    DigitalDesign

    Raises
    ------
    InvalidSamplingError
        The sample period is not finite and > 0, or the method is unknown.
    InvalidPoleSetError
        A pole set of the wrong count, not self-conjugate (each triple or pair), not finite, with
        Re(s) >= 0, or a delay observer pole with ``|z| >= 1``.
    DesignError
        theta2_eq or kv not finite (kv not > 0); and the common base when problems of several
        kinds come together (all are listed, each naming its parameter).

    Examples
    --------
    >>> d = digital_design(0.0, 1e-3)
    >>> d.A.shape, d.B.shape, d.C.shape
    ((10, 10), (10, 4), (2, 10))
    >>> d.discrete_poles.size, bool(np.max(np.abs(d.discrete_poles)) < 1)
    (16, True)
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
    if T is not None and not ARM_SAMPLE_PERIODS[0] <= T <= ARM_SAMPLE_PERIODS[1]:
        problems.append((InvalidSamplingError, f"sample_period must lie in [{ARM_SAMPLE_PERIODS[0]:g}, "
                                               f"{ARM_SAMPLE_PERIODS[1]:g}] s for the arm's design; got {T!r}"))
    if method not in METHODS:
        allowed = ", ".join(repr(name) for name in METHODS)
        problems.append((InvalidSamplingError, f"method must be one of {allowed}; got {method!r}"))
    pole_messages = []
    triples = validated_pole_triples(poles, pole_messages)
    problems += [(InvalidPoleSetError, message) for message in pole_messages]
    observer = _collect(problems, validate_pole_set, observer_poles, 4, name="observer_poles")
    delay = _collect(problems, validate_discrete_pole_set, delay_observer_poles, 4, name="delay_observer_poles")
    if delay is not None:
        for name, pair in (("delay_observer_poles[0:2]", delay[:2]), ("delay_observer_poles[2:4]", delay[2:])):
            if not np.allclose(np.sort_complex(pair), np.sort_complex(np.conj(pair)), rtol=1e-9, atol=1e-12):
                problems.append(
                    (InvalidPoleSetError, f"{name} must be self-conjugate (real or a conjugate pair); got {pair.tolist()}")
                )
    _raise_collected(problems)
    if method == "delta":
        return _delta_arm_design(float(theta2_eq), T, triples, observer, delay, params)
    return _emulated_arm_design(float(theta2_eq), T, method, np.concatenate(triples), observer, params)


def _delta_arm_design(theta2_eq, T, triples, observer, delay, params):
    """Steps 1-5 of the module docstring for the arm."""
    A, B, C, D = linearize(0.0, theta2_eq, params)  # Eq. II.3.6; theta1 does not matter
    A_d, B_d = delta_sampling(A, B, T)
    R, P, _ = structure_theorem(A_d, B_d, C, D)  # tends to Eq. IV.1.1 as T -> 0
    nu = require_relatively_right_prime(R, P).nu
    m = B.shape[1]
    w = [pm.polynomial_from_roots(delta_from_s(triple, T)) for triple in triples]  # Eq. IV.1.3 in delta
    P_F, G = decoupled_denominator(R, P, w)  # Eqs. IV.1.2, IV.1.10
    poles = np.concatenate(triples)
    # Step 4: Q = Z2 Z1 Q_o with Q_o of Eq. III.4.13 (row degree nu - 1, the thesis' coupling).
    Q_o = observer_denominator(delta_from_s(_exact_conjugates(observer), T), m, nu)[0]
    Z1 = delay_factor(delta_from_z(_exact_conjugates(delay[:m]), T))
    Z2 = delay_factor(delta_from_z(_exact_conjugates(delay[m:]), T))
    Q3 = pm.multiply(Z1, Q_o)
    particular = compensator_from_denominator(R, P, P_F, G, None, poles=delta_from_s(poles, T), Q=Q3)
    Q = pm.multiply(Z2, Q3)
    H0, K0 = pm.multiply(Z2, particular.H), pm.multiply(Z2, particular.K)
    P_left, R_left = left_coprime_factors(R, P, nu)
    plant = (A_d, B_d, C, D)
    discrete_poles = np.concatenate(
        [np.exp(poles * T), np.exp(np.asarray(observer) * T), delay, np.zeros(m)]
    )
    observer_deltas = np.concatenate(
        [delta_from_s(observer, T), delta_from_z(delay, T)]
    )

    def design_for(M):
        # H = Z2 H_3 + M P~, K = Z2 K_3 - M R~: [M P~, -M R~] solves H R + K P = 0
        H = pm.add(H0, np.einsum("ij,kjl->kil", M, P_left))[: nu + 1]
        K = pm.subtract(K0, np.einsum("ij,kjl->kil", M, R_left))[: nu + 1]
        compensator = Compensator(
            G, H, K, Q, R, P, P_F, nu, None, None, delta_from_s(poles, T), observer_deltas
        )
        return _delta_digital_design(T, theta2_eq, plant, compensator, discrete_poles)

    # M by least squares: the loop's disturbance response is affine in M, its poles do not move.
    E = np.zeros((A.shape[0], m))
    E[2, 0] = E[3, 1] = 1.0  # joint accelerations (the state is [theta, dtheta, ...], Eq. II.3.6)
    continuous = manipulator_design(theta2_eq, poles, observer, params=params).compensator
    target = _continuous_disturbance_response(continuous, A, B, C, D, E, DISTURBANCE_BAND)
    unit = 1.0 / T**2  # [H, K] grow as 1/T^2 (Q normalised Gamma_r[Q] = I, row degree nu + 1)
    sampled_plant = _zoh_with_disturbance(A, B, E, T)  # the same for every M
    base = _sampled_disturbance_response(design_for(np.zeros((m, m))), sampled_plant, C, DISTURBANCE_BAND)
    columns = []
    for i in range(m * m):
        M = np.zeros(m * m)
        M[i] = unit
        response = _sampled_disturbance_response(design_for(M.reshape(m, m)), sampled_plant, C, DISTURBANCE_BAND)
        columns.append((response - base).ravel())
    columns = np.array(columns).T
    residual = (target - base).ravel()
    coefficients, *_ = np.linalg.lstsq(
        np.vstack([columns.real, columns.imag]), np.concatenate([residual.real, residual.imag]), rcond=None
    )
    return design_for((coefficients * unit).reshape(m, m))


def _delta_digital_design(T, theta2_eq, plant, compensator, discrete_poles):
    """The strictly proper delta compensator and its held output as a :class:`DigitalDesign`.

    The compensator's states are scaled by powers of 2 (:func:`scipy.linalg.matrix_balance`),
    exact in floating point: the stored coefficients stay moderate and the loop's eigenvalues
    accurate. The held u (the last m states) is not scaled, so C stays [0 I].
    """
    A_w, B_w, C_w, D_w = compensator.state_space()
    if np.any(D_w):
        raise DesignError("the delta compensator must be strictly proper (Q of row degree above nu - 1)")
    m = compensator.inputs
    A, B, C, Phi, Gamma, S0 = _fold_held_output(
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
        T, "delta", theta2_eq, A, B, C, Phi, Gamma, compensator.G, np.asarray(discrete_poles), S0,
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
    would swamp its small high-degree coefficients: through ``M [P~, -R~]`` they moved the arm's
    loop polynomial a million times more than rounding does.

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


def disturbance_response(design, A, B, C, E, omegas):
    """Frequency response of the sampled loop from a disturbance ``d`` to the plant's output.

    The continuous plant ``x' = A x + B u + E d``, ``y = C x`` is sampled with a zero-order hold
    (u and d held over each period; d taken at mid-sample, a factor ``e^(j w T/2)``, which makes
    the held d equivalent to the continuous one to O((wT)^2)) and closed with the digital
    controller (one sample of delay, as in :class:`DigitalDesign`). The response is y at t_k.

    Parameters
    ----------
    design : DigitalDesign
    A, B, C : array_like
        The continuous plant (n states, m inputs, p outputs; D = 0).
    E : array_like, shape (n, q)
        Where the disturbance enters (for the arm: joint accelerations, rows 2 and 3).
    omegas : sequence of float
        Frequencies [rad/s], below the Nyquist frequency pi/T.

    Returns
    -------
    numpy.ndarray of complex, shape (len(omegas), p, q)

    Examples
    --------
    At low frequency the loop holds the joints against a constant acceleration almost fully
    (the compensator's gain is large), as the continuous design does:

    >>> d = digital_design(0.0, 1e-3)
    >>> A, B, C, _ = linearize(0.0, 0.0)
    >>> E = np.zeros((6, 2)); E[2, 0] = E[3, 1] = 1.0
    >>> disturbance_response(d, A, B, C, E, [0.1]).shape
    (1, 2, 2)
    """
    return _sampled_disturbance_response(design, _zoh_with_disturbance(A, B, E, design.sample_period), C, omegas)


def _zoh_with_disturbance(A, B, E, T):
    """(Phi, Gamma_u, Gamma_d): ``x' = A x + B u + E d`` sampled with u and d held over T."""
    A, B, E = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, E))
    Phi, (Gamma,) = polynomial_hold_discretization(A, np.hstack([B, E]), T, 0)
    m = B.shape[1]
    return Phi, Gamma[:, :m], Gamma[:, m:]


def _sampled_disturbance_response(design, sampled_plant, C, omegas):
    """:func:`disturbance_response` for the plant already sampled (:func:`_zoh_with_disturbance`)."""
    Phi_x, Gamma_u, Gamma_d = sampled_plant
    C = np.atleast_2d(np.asarray(C, dtype=float))
    T = design.sample_period
    p, q = C.shape[0], Gamma_d.shape[1]
    loop = np.block(
        [[Phi_x, Gamma_u @ design.C], [design.Gamma[:, :p] @ C, design.Phi]]
    )
    into = np.vstack([Gamma_d, np.zeros((design.state_size, q))])
    out = np.hstack([C, np.zeros((p, design.state_size))])
    identity = np.eye(loop.shape[0])
    return np.array(
        [out @ np.linalg.solve(np.exp(1j * w * T) * identity - loop, into) * np.exp(0.5j * w * T) for w in omegas]
    )


def _continuous_disturbance_response(compensator, A, B, C, D, E, omegas):
    """The continuous loop's response from d (``x' = A x + B u + E d``) to y, per frequency."""
    A_loop, _, C_loop, _ = compensator.closed_loop_system(A, B, C, D)
    into = np.vstack([E, np.zeros((A_loop.shape[0] - A.shape[0], E.shape[1]))])
    identity = np.eye(A_loop.shape[0])
    return np.array([C_loop @ np.linalg.solve(1j * w * identity - A_loop, into) for w in omegas])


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
    designs' Q is such factors times the observer's Q_o (one factor for :func:`digital_place`, two
    for the arm's :func:`digital_design`): each factor gives every row of Q one fast root (for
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
