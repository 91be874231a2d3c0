"""The arm's digital pole-placement controller: Chapter IV's design for a sample period T.

:func:`digital_design` gives, for the arm linearised at theta2_eq, a :class:`DigitalDesign` that a
sampled-data controller runs (the difference equation of :mod:`controller_fmu.delta_design`):

* ``method="delta"``: the redesign, exact for the ZOH-sampled arm with one sample of computation
  delay. Steps 1-3 of :mod:`controller_fmu.delta_design` with Chapter IV's decoupled choice
  ``P_F = Gamma_c[P] R(0)^-1 W R(0)``, ``G = Gamma_c[P] R(0)^-1 W(0)``, ``W = diag(w1, w2)``,
  ``w_i(delta) = prod (delta - (e^(pT) - 1)/T)`` (Eqs. IV.1.2, IV.1.10,
  :func:`controller_fmu.design.decoupled_denominator`). Q has row degree nu + 1, with Q_o the
  thesis' own Eq. III.4.13 (as :func:`controller_fmu.manipulator_design`):

      Q(delta) = Z2 Z1 Q_o,   Z_i = delta I - Lambda_i        (2 m extra roots, default z = 0)
      H = Z2 H_3 + M P~,      K = Z2 K_3 - M R~

  (H_3, K_3) solve Theorem III.2.1 for Q_3 = Z1 Q_o; ``P~^-1 R~ = R P^-1`` is the sampled plant's
  left coprime factorisation (:func:`controller_fmu.delta_design.left_coprime_factors`);
  ``[M P~, -M R~]`` solves the homogeneous equation ``H R + K P = 0`` for any constant m x m M, so
  M moves neither the loop's poles nor its reference response: it multiplies ``P~ y - R~ u``, which
  is zero on the linear plant. M is chosen by linear least squares so that the sampled loop's
  response to joint acceleration disturbances matches the continuous thesis design's over
  :data:`DISTURBANCE_BAND` (:func:`disturbance_response`): the digital loop then rejects model
  errors, the nonlinear arm's Coriolis and centrifugal accelerations above all, as the thesis' does.

  Why not Q = Z1 Q_o of row degree nu, as :func:`controller_fmu.delta_design.digital_place`: that
  compensator is as exact on the linear plant, but it acts on a *predicted* y_(k+1), formed with the
  slow observer's velocity estimate, and rejects those accelerations much less well than the
  continuous design (``python benchmarks/bench_digital_design.py`` prints both on the nonlinear arm).
* ``method="zoh"``, ``"tustin"``: emulation. The continuous compensator of
  :func:`controller_fmu.manipulator_design`, discretised with python-control's ``sample_system``
  and run with the same one-sample delay. The compensator is unstable by itself (Figure I.2's loop
  is stable only because its K(s)u path sees the u that drives the plant), so the emulation is
  poor or unstable unless T is small: a finding, kept for comparison.

Nothing here knows about FMI.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from . import polynomial_matrix as pm
from .delta_design import (
    DigitalDesign,
    checked_sample_period,
    delay_factor,
    delta_from_s,
    delta_from_z,
    delta_sampling,
    design_from_delta_compensator,
    fold_held_output,
    is_finite_real,
    left_coprime_factors,
)
from .design import Compensator, compensator_from_denominator, decoupled_denominator, observer_denominator
from .discretization import polynomial_hold_discretization
from .eliminant_matrix import require_relatively_right_prime
from .errors import DesignError, InvalidPoleSetError, InvalidSamplingError, ProblemCollector
from .manipulator import THESIS_OBSERVER_POLES, THESIS_POLES, manipulator_design, validated_pole_triples
from .poles import exact_conjugates, validate_discrete_pole_set, validate_pole_set
from .structure_theorem import structure_theorem

__all__ = [
    "ARM_SAMPLE_PERIODS",
    "DISTURBANCE_BAND",
    "METHODS",
    "digital_design",
    "disturbance_response",
]

#: The discretisations :func:`digital_design` knows: the delta redesign and two emulations.
METHODS = ("delta", "zoh", "tustin")
#: The sample periods [s] digital_design takes for the arm, the range in which its delta design is
#: defined: much faster (1e-6 s), Q loses the row degree that makes the compensator strictly proper;
#: much slower (10 s), the sampled arm is no longer observable. Outside it, a typed error names T.
ARM_SAMPLE_PERIODS = (1e-5, 1.0)
#: The band [rad/s] over which the arm's digital loop is made to reject disturbances as the continuous
#: design does (the module docstring): the band of the thesis' slow closed-loop and observer poles.
DISTURBANCE_BAND = np.logspace(-1.0, 1.0, 31)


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
        two for Z1, the last two for Z2 (the module docstring), each pair self-conjugate;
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
    problems = ProblemCollector()
    if not is_finite_real(theta2_eq):
        problems.add(DesignError, f"theta2_eq must be a finite angle in rad; got {theta2_eq!r}")
    if kv is not None:
        if not (is_finite_real(kv) and kv > 0):
            problems.add(DesignError, f"kv must be a positive finite number in rad/(V.s); got {kv!r}")
        else:
            params = dataclasses.replace(params, kv=float(kv))
    T = checked_sample_period(sample_period, problems)
    if T is not None and not ARM_SAMPLE_PERIODS[0] <= T <= ARM_SAMPLE_PERIODS[1]:
        problems.add(InvalidSamplingError, f"sample_period must lie in [{ARM_SAMPLE_PERIODS[0]:g}, "
                                           f"{ARM_SAMPLE_PERIODS[1]:g}] s for the arm's design; got {T!r}")
    if method not in METHODS:
        allowed = ", ".join(repr(name) for name in METHODS)
        problems.add(InvalidSamplingError, f"method must be one of {allowed}; got {method!r}")
    pole_messages = []
    triples = validated_pole_triples(poles, pole_messages)
    for message in pole_messages:
        problems.add(InvalidPoleSetError, message)
    observer = problems.collect(validate_pole_set, observer_poles, 4, name="observer_poles")
    delay = problems.collect(validate_discrete_pole_set, delay_observer_poles, 4, name="delay_observer_poles")
    if delay is not None:
        for name, pair in (("delay_observer_poles[0:2]", delay[:2]), ("delay_observer_poles[2:4]", delay[2:])):
            if not np.allclose(np.sort_complex(pair), np.sort_complex(np.conj(pair)), rtol=1e-9, atol=1e-12):
                problems.add(InvalidPoleSetError,
                             f"{name} must be self-conjugate (real or a conjugate pair); got {pair.tolist()}")
    problems.raise_if_any()
    if method == "delta":
        return _delta_arm_design(float(theta2_eq), T, triples, observer, delay, params)
    return _emulated_arm_design(float(theta2_eq), T, method, np.concatenate(triples), observer, params)


def _delta_arm_design(theta2_eq, T, triples, observer, delay, params):
    """The delta design of the module docstring (steps 1-5 of :mod:`controller_fmu.delta_design`)."""
    A, B, C, D = linearize(0.0, theta2_eq, params)  # Eq. II.3.6; theta1 does not matter
    A_d, B_d = delta_sampling(A, B, T)
    R, P, _ = structure_theorem(A_d, B_d, C, D)  # tends to Eq. IV.1.1 as T -> 0
    nu = require_relatively_right_prime(R, P).nu
    m = B.shape[1]
    w = [pm.polynomial_from_roots(delta_from_s(triple, T)) for triple in triples]  # Eq. IV.1.3 in delta
    P_F, G = decoupled_denominator(R, P, w)  # Eqs. IV.1.2, IV.1.10
    poles = np.concatenate(triples)
    # Step 4: Q = Z2 Z1 Q_o with Q_o of Eq. III.4.13 (row degree nu - 1, the thesis' coupling).
    Q_o = observer_denominator(delta_from_s(exact_conjugates(observer), T), m, nu)[0]
    Z1 = delay_factor(delta_from_z(exact_conjugates(delay[:m]), T))
    Z2 = delay_factor(delta_from_z(exact_conjugates(delay[m:]), T))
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
            G=G, H=H, K=K, Q=Q, R=R, P=P, P_F=P_F, nu=nu, poles=delta_from_s(poles, T), observer_poles=observer_deltas
        )
        return design_from_delta_compensator(compensator, sample_period=T, plant=plant,
                                             discrete_poles=discrete_poles, theta2_eq=theta2_eq)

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
    A, B, C, Phi, Gamma, S0 = fold_held_output(
        A_xi, B_xi[:, :m], B_xi[:, m:], Cd, Dd[:, :m], Dd[:, m:], continuous.G, T
    )
    discrete_poles = np.concatenate([np.exp(np.concatenate([poles, observer]) * T), np.zeros(m)])
    return DigitalDesign(
        sample_period=T, method=method, theta2_eq=theta2_eq, A=A, B=B, C=C, Phi=Phi, Gamma=Gamma, G=continuous.G,
        discrete_poles=discrete_poles, initial_state_map=S0, continuous_design=continuous,
    )


