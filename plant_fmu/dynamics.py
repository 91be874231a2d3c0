"""Nonlinear dynamics of the arm with its stepper drives (Eqs. II.2.1-II.2.5, II.3.2-II.3.3).

State (Eq. II.3.2), SI units::

    x = [theta1, theta2, omega1, omega2, x5, x6]

``theta1`` is link 1's angle from the x axis, ``theta2`` the elbow angle of link 2 *relative* to link 1
(Fig. II.3), ``omega_i = theta_i'``, and ``x5``, ``x6`` the drive (stepper) angles seen at the joints,
``x5' = kv u1``, ``x6' = kv u2`` (Fig. II.1). The stepper couples drive and joint through the
torque-angle characteristic of Fig. II.2; the thesis linearises it, ``tau_i = ktau (x_{i+4} - theta_i)``.
A point mass ``params.payload`` at the tip of link 2 (not in the thesis) enters only through k1, k2,
k3 (:attr:`plant_fmu.parameters.ArmParameters.k1`): the equations below keep the thesis' form.

Two implementations of the same equations live here:

* :func:`state_derivative` (numpy; validated, vectorised; for Jacobians, tests, and as the reference);
* the plain-float form in Python floats and :mod:`math` (one definition, :func:`_make_accelerations`),
  for inner loops where numpy's per-call overhead on tiny arrays would cost more than the arithmetic:
  :func:`make_state_derivative` (``f(x, u)`` for scipy integrators: the monolithic reference loop of
  :mod:`cosim.analysis.reference`) and :func:`make_rk4_stepper` (the FMU's step).
  ``tests/plant_fmu/test_dynamics.py`` checks that it agrees with :func:`state_derivative`.
"""

from __future__ import annotations

import math

import numpy as np

from plant_fmu.errors import InvalidParameterError
from plant_fmu.parameters import TABLE_II_1

NUMBER_OF_STATES = 6
STATE_NAMES = ("theta1", "theta2", "omega1", "omega2", "x5", "x6")
STATE_UNITS = ("rad", "rad", "rad/s", "rad/s", "rad", "rad")
TORQUE_MODELS = ("linear", "saturated")

#: Default largest RK4 substep [s] of :func:`make_rk4_stepper`'s ``advance``: one substep per step of
#: the default co-simulation (0.5 ms), with the joint-angle error of the open-loop arm well inside
#: 1e-6 rad per simulated second for either torque model (RK4 is fourth order, and stable far beyond
#: it: the stiffest mode of the arm on its stepper springs is 111 rad/s). ``python -m
#: plant_fmu.accuracy`` prints the error against DOP853 per substep and the cost of a substep;
#: tests/plant_fmu/test_dynamics.py holds the default to the target.
DEFAULT_MAX_SUBSTEP = 5e-4

#: The end of the stepper's linear range (Fig. II.2): 45 electrical degrees of torque angle [rad(el)].
SLIP_ANGLE = math.pi / 4.0

#: With ``torque_model="saturated"``, a substep in which the torque crosses a kink of the plateau
#: characteristic is redone as this many substeps.
KINK_REFINEMENT = 16


def _check_torque_model(torque_model):
    if torque_model not in TORQUE_MODELS:
        raise ValueError(
            f"torque_model must be one of {', '.join(repr(m) for m in TORQUE_MODELS)}, "
            f"got {torque_model!r}"
        )


def _as_array(value, name, length, problems):
    """Array of shape (length,) or (length, N), float or complex; problems appended, not raised."""
    arr = np.asarray(value)
    if not (np.issubdtype(arr.dtype, np.number) and not np.issubdtype(arr.dtype, np.bool_)):
        problems.append(f"{name} must be numeric, got dtype {arr.dtype}")
        return None
    if not np.iscomplexobj(arr):
        arr = arr.astype(float)
    if arr.ndim not in (1, 2) or arr.shape[0] != length:
        problems.append(f"{name} must have shape ({length},) or ({length}, N), got {arr.shape}")
        return None
    if not np.all(np.isfinite(arr)):
        problems.append(f"{name} must be finite, got {value!r}")
        return None
    return arr


def mass_matrix(theta2, params=TABLE_II_1):
    """Inertia matrix of the arm, Eq. II.2.3 / II.2.4.

    With a payload the k1, k2, k3 of ``params`` include it (Eq. II.2.2 extended), and so does M.

    Parameters
    ----------
    theta2 : float or array_like
        Relative elbow angle [rad].
    params : ArmParameters, optional
        Arm constants (default Table II.1).

    Returns
    -------
    numpy.ndarray
        Shape ``(2, 2) + shape(theta2)``: ``[[a1, a2], [a2, k3]]`` [kg.m^2].

    Examples
    --------
    >>> M = mass_matrix(0.0)
    >>> bool(np.isclose(M[0, 0], TABLE_II_1.k2 + 2 * TABLE_II_1.k1))
    True
    """
    c = np.cos(theta2)
    k1, k2, k3 = params.k1, params.k2, params.k3
    a1 = k2 + 2.0 * k1 * c  # Eq. II.2.4
    a2 = k3 + k1 * c
    return np.array([[a1, a2], [a2, k3 + 0.0 * c]])


def joint_accelerations(theta2, omega1, omega2, tau1, tau2, params=TABLE_II_1):
    """Joint accelerations from joint torques, Eqs. II.2.3-II.2.5.

    Solves ``M(theta2) theta'' = [a4, a5]`` (Eq. II.2.3) by the explicit 2x2 inverse of Eq. II.2.5;
    its determinant ``a1 k3 - a2^2`` (Eq. II.2.6) is positive for every theta2.

    Parameters
    ----------
    theta2, omega1, omega2 : float or array_like
        Elbow angle [rad] and joint rates [rad/s].
    tau1, tau2 : float or array_like
        Joint torques [N.m].
    params : ArmParameters, optional
        Arm constants (default Table II.1).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``theta1''``, ``theta2''`` [rad/s^2]. Float or complex inputs both work (complex-step
        differentiation).

    Examples
    --------
    >>> th1dd, th2dd = joint_accelerations(0.0, 0.0, 0.0, 0.0, 0.0)
    >>> float(th1dd), float(th2dd)
    (0.0, 0.0)
    """
    k1, k2, k3, kf = params.k1, params.k2, params.k3, params.kf
    c = np.cos(theta2)
    a1 = k2 + 2.0 * k1 * c  # Eq. II.2.4
    a2 = k3 + k1 * c
    a3 = -k1 * np.sin(theta2)
    a4 = tau1 - a3 * omega2**2 - 2.0 * a3 * omega1 * omega2 - kf * omega1
    a5 = tau2 + a3 * omega1**2 - kf * omega2
    det = a1 * k3 - a2**2  # Eq. II.2.6, > 0
    return (k3 * a4 - a2 * a5) / det, (a1 * a5 - a2 * a4) / det  # Eq. II.2.5


def joint_torques(state, params=TABLE_II_1, torque_model="linear"):
    """Stepper torques at the joints (Fig. II.2).

    ``"linear"`` is the thesis' model, ``tau_i = ktau (x_{i+4} - theta_i)`` (Fig. II.1), valid for
    ``|tau_i| <= tau_max`` (45 electrical degrees, Fig. II.2) and unbounded beyond.
    ``"saturated"`` reads Fig. II.2 as a plateau: linear up to ``|tau| = tau_max``, constant
    ``+-tau_max`` beyond. It bounds the torque so a user sees what slip does to the motion (the
    arm lags the drive); it is not a model of lost steps or of the sinusoidal fall of a real stepper's
    torque past 90 electrical degrees: the drive angle keeps its commanded value, and the torque comes
    back as soon as the lag is within the linear range again.

    Parameters
    ----------
    state : array_like
        Shape (6,) or (6, N), Eq. II.3.2.
    params : ArmParameters, optional
        Arm constants (default Table II.1).
    torque_model : {"linear", "saturated"}, optional
        Torque-angle characteristic.

    Returns
    -------
    numpy.ndarray
        Shape (2,) or (2, N) [N.m].

    Raises
    ------
    ValueError
        For an unknown ``torque_model`` (allowed values named).
    InvalidParameterError
        For a state of wrong shape or with non-finite entries.

    Examples
    --------
    >>> joint_torques([0.0, 0.0, 0.0, 0.0, 0.001, 0.0]).round(4).tolist()
    [0.9492, 0.0]
    >>> joint_torques([0.0, 0.0, 0.0, 0.0, 1.0, 0.0], torque_model="saturated").tolist()
    [4.3, 0.0]
    """
    _check_torque_model(torque_model)
    problems = []
    x = _as_array(state, "state", NUMBER_OF_STATES, problems)
    if problems:
        raise InvalidParameterError(problems)
    return _torques(x, params, torque_model)


def _torques(x, params, torque_model):
    return stepper_torque(np.array([x[4] - x[0], x[5] - x[1]]), params, torque_model)


def stepper_torque(lag, params=TABLE_II_1, torque_model="linear"):
    """The stepper torque law: joint torque for a drive that leads its joint by ``lag`` (Figs. II.1-II.2).

    The one definition of the law; :func:`make_torque_function` is its plain-float form for the
    FMUs' inner loops (``tests/plant_fmu/test_dynamics.py`` checks that the two agree).

    Parameters
    ----------
    lag : float or array_like
        ``x5 - theta1`` (or ``x6 - theta2``) [rad, at the joint].
    params : ArmParameters, optional
        ``ktau`` and ``tau_max`` (default Table II.1).
    torque_model : {"linear", "saturated"}, optional
        ``"linear"``: ``ktau lag``, the thesis' model (Fig. II.1); ``"saturated"``: the same, clipped
        at ``+-tau_max`` (the plateau reading of Fig. II.2).

    Returns
    -------
    float or numpy.ndarray
        [N.m].

    Examples
    --------
    >>> round(float(stepper_torque(0.001)), 4), float(stepper_torque(1.0, torque_model="saturated"))
    (0.9492, 4.3)
    """
    tau = params.ktau * lag  # Fig. II.1
    if torque_model == "saturated":
        tau = np.clip(tau, -params.tau_max, params.tau_max)  # plateau of Fig. II.2
    return tau


def torque_angle(lag, params=TABLE_II_1):
    """The stepper's electrical torque angle for a drive lag [rad(el)] (Fig. II.2).

    The linear branch of Fig. II.2 reaches ``tau_max`` at 45 electrical degrees, so the torque angle
    is ``(pi/4) ktau lag / tau_max`` whatever the torque model: it measures how far the rotor lags
    its field, the quantity the thesis' slip criterion bounds (:func:`slipping`).

    Parameters
    ----------
    lag : float or array_like
        ``x5 - theta1`` (or ``x6 - theta2``) [rad].
    params : ArmParameters, optional

    Returns
    -------
    float or numpy.ndarray
        [rad(el)].

    Examples
    --------
    >>> round(math.degrees(torque_angle(4.3 / 949.2)), 9)
    45.0
    """
    return SLIP_ANGLE * params.ktau * lag / params.tau_max


def slipping(angle):
    """The thesis' slip criterion (Fig. II.2, Section II.1): ``|torque angle| > 45 deg(el)``.

    Parameters
    ----------
    angle : float or array_like
        Electrical torque angle(s) [rad(el)] (:func:`torque_angle`).

    Returns
    -------
    bool or numpy.ndarray of bool

    Examples
    --------
    >>> slipping(math.radians(44.9)), slipping(math.radians(-45.1))
    (False, True)
    """
    return abs(angle) > SLIP_ANGLE


def electrical_torque_angle(tau, params=TABLE_II_1):
    """Stepper torque angle [rad, electrical] that produces a joint torque on the linear branch.

    ``delta_theta_e = (pi/4) tau / tau_max``: 45 electrical degrees at ``tau_max`` (Fig. II.2,
    Section V). Past ``|tau| = tau_max`` the stepper is outside its linear range (it slips).

    Parameters
    ----------
    tau : float or array_like
        Joint torque [N.m].
    params : ArmParameters, optional
        Arm constants (default Table II.1).

    Returns
    -------
    float or numpy.ndarray
        Electrical torque angle [rad(el)].

    Examples
    --------
    >>> round(math.degrees(electrical_torque_angle(4.3)), 12)
    45.0
    """
    return SLIP_ANGLE * np.asarray(tau, dtype=float) / params.tau_max


def state_derivative(state, u, params=TABLE_II_1, torque_model="linear"):
    """Right-hand side ``x' = f(x, u)`` of the nonlinear arm, Eq. II.3.3 with Eq. II.2.5.

    Parameters
    ----------
    state : array_like
        Shape (6,) or (6, N): ``[theta1, theta2, omega1, omega2, x5, x6]`` (rad, rad/s), Eq. II.3.2.
        Complex values are accepted with ``torque_model="linear"`` (complex-step Jacobians).
    u : array_like
        Shape (2,) or (2, N): drive input voltages [V].
    params : ArmParameters, optional
        Arm constants (default Table II.1).
    torque_model : {"linear", "saturated"}, optional
        See :func:`joint_torques`.

    Returns
    -------
    numpy.ndarray
        Shape of ``state``: ``[omega1, omega2, theta1'', theta2'', kv u1, kv u2]``.

    Raises
    ------
    ValueError
        For an unknown ``torque_model``.
    InvalidParameterError
        For inputs of wrong shape or with non-finite entries (all problems listed).

    Examples
    --------
    >>> state_derivative([0, 0, 0, 0, 0, 0], [0.1, 0.0]).round(3).tolist()
    [0.0, 0.0, 0.0, 0.0, 3.42, 0.0]
    """
    _check_torque_model(torque_model)
    problems = []
    x = _as_array(state, "state", NUMBER_OF_STATES, problems)
    v = _as_array(u, "u", 2, problems)
    if problems:
        raise InvalidParameterError(problems)
    tau1, tau2 = _torques(x, params, torque_model)
    th1dd, th2dd = joint_accelerations(x[1], x[2], x[3], tau1, tau2, params)  # Eq. II.2.5
    kv = params.kv
    shape = np.broadcast_shapes(x[0].shape, v[0].shape)
    return np.array(  # Eq. II.3.3
        [
            np.broadcast_to(x[2], shape),
            np.broadcast_to(x[3], shape),
            np.broadcast_to(th1dd, shape),
            np.broadcast_to(th2dd, shape),
            np.broadcast_to(kv * v[0], shape),
            np.broadcast_to(kv * v[1], shape),
        ]
    )


def make_stepper_torque_law(params=TABLE_II_1, torque_model="linear"):
    """:func:`stepper_torque` in plain Python floats, for both joints at once.

    The form of the law that the FMUs' inner loops call (numpy's per-call overhead on scalars would
    cost more than the arithmetic); ``tests/plant_fmu/test_dynamics.py`` checks that it agrees with
    :func:`stepper_torque`.

    Parameters
    ----------
    params : ArmParameters, optional
        Arm constants (default Table II.1).
    torque_model : {"linear", "saturated"}, optional
        See :func:`stepper_torque`.

    Returns
    -------
    callable
        ``law(lag1, lag2) -> (tau1, tau2)`` [rad] -> [N.m]; no validation.

    Raises
    ------
    ValueError
        For an unknown ``torque_model``.

    Examples
    --------
    >>> law = make_stepper_torque_law(torque_model="saturated")
    >>> [round(t, 4) for t in law(0.001, -1.0)]
    [0.9492, -4.3]
    """
    _check_torque_model(torque_model)
    ktau, tmax = params.ktau, params.tau_max
    if torque_model == "linear":

        def law(lag1, lag2):
            return ktau * lag1, ktau * lag2  # Fig. II.1

    else:

        def law(lag1, lag2):
            t1 = ktau * lag1
            t2 = ktau * lag2
            t1 = tmax if t1 > tmax else (-tmax if t1 < -tmax else t1)  # plateau of Fig. II.2
            t2 = tmax if t2 > tmax else (-tmax if t2 < -tmax else t2)
            return t1, t2

    return law


def make_torque_function(params=TABLE_II_1, torque_model="linear"):
    """Fast joint torques of a state in plain Python floats, for FMU outputs.

    Parameters
    ----------
    params : ArmParameters, optional
        Arm constants (default Table II.1).
    torque_model : {"linear", "saturated"}, optional
        See :func:`stepper_torque`.

    Returns
    -------
    callable
        ``torques(state) -> (tau1, tau2)`` [N.m] for a 6-sequence of floats; no validation.

    Raises
    ------
    ValueError
        For an unknown ``torque_model``.

    Examples
    --------
    >>> torques = make_torque_function()
    >>> [round(t, 4) for t in torques((0.0, 0.0, 0.0, 0.0, 0.0, -0.001))]
    [0.0, -0.9492]
    """
    law = make_stepper_torque_law(params, torque_model)

    def torques(state):
        return law(state[4] - state[0], state[5] - state[1])

    return torques


def _make_accelerations(params, torque_model):
    """``accel(theta1, theta2, omega1, omega2, x5, x6) -> (theta1'', theta2'')``, Eqs. II.2.3-II.2.5 in
    plain floats with the torques of the drive angles x5, x6: the one plain-float form of the arm. The
    operations of fmu_src/c/planar_arm.c, in its order (the two agree to roundoff). No validation."""
    k1, k2, k3, kf = params.k1, params.k2, params.k3, params.kf
    k23 = k2 * k3 - k3 * k3  # Eq. II.2.6: det = k2 k3 - k3^2 - k1^2 cos^2(theta2)
    k1sq = k1 * k1
    two_k1 = 2.0 * k1
    cos, sin = math.cos, math.sin
    law = make_stepper_torque_law(params, torque_model)

    def accel(th1, th2, w1, w2, p1, p2):
        # Eqs. II.2.3-II.2.5 with the stepper torques of the drive angles p1, p2 (Fig. II.1)
        t1, t2 = law(p1 - th1, p2 - th2)
        c = cos(th2)
        ks = k1 * sin(th2)
        a2 = k3 + k1 * c  # Eq. II.2.4
        a4 = t1 + ks * w2 * (w2 + 2.0 * w1) - kf * w1
        a5 = t2 - ks * w1 * w1 - kf * w2
        inv = 1.0 / (k23 - k1sq * c * c)
        return (k3 * a4 - a2 * a5) * inv, ((k2 + two_k1 * c) * a5 - a2 * a4) * inv  # II.2.5

    return accel


def make_state_derivative(params=TABLE_II_1, torque_model="linear"):
    """:func:`state_derivative` in plain Python floats: ``x' = f(x, u)`` of Eq. II.3.3 for one state.

    For integrators that call the right-hand side one state at a time (the monolithic reference loop
    of :mod:`cosim.analysis.reference`), where numpy on 6-vectors and the validation of
    :func:`state_derivative` would cost more than the arithmetic. The equations are the ones
    :func:`make_rk4_stepper` integrates (one definition, shared); ``tests/plant_fmu/test_dynamics.py``
    checks them against :func:`state_derivative` to a few units of roundoff of their terms.

    Parameters
    ----------
    params : ArmParameters, optional
        Arm constants (default Table II.1).
    torque_model : {"linear", "saturated"}, optional
        See :func:`joint_torques`.

    Returns
    -------
    callable
        ``f(state, u) -> tuple`` of 6 floats ``(omega1, omega2, theta1'', theta2'', kv u1, kv u2)``
        for ``state`` a 6-sequence (Eq. II.3.2) and ``u`` a pair of voltages [V]. Python floats are
        fastest (``array.tolist()``); no validation, no complex values (use :func:`state_derivative`).

    Raises
    ------
    ValueError
        For an unknown ``torque_model`` (allowed values named).

    Examples
    --------
    >>> f = make_state_derivative()
    >>> [round(d, 3) for d in f((0.0, 0.0, 0.0, 0.0, 0.0, 0.0), (0.1, 0.0))]
    [0.0, 0.0, 0.0, 0.0, 3.42, 0.0]
    >>> x, u = [0.3, 1.2, 0.5, -0.4, 0.301, 1.19], [0.05, -0.02]
    >>> bool(np.allclose(f(x, u), state_derivative(x, u), rtol=1e-12, atol=0.0))
    True
    """
    _check_torque_model(torque_model)
    accel = _make_accelerations(params, torque_model)
    kv = params.kv

    def derivative(state, u):
        th1, th2, w1, w2, x5, x6 = state
        u1, u2 = u
        f1, f2 = accel(th1, th2, w1, w2, x5, x6)  # Eq. II.2.5
        return w1, w2, f1, f2, kv * u1, kv * u2  # Eq. II.3.3

    return derivative


def make_rk4_stepper(params=TABLE_II_1, torque_model="linear"):
    """Build a fast fixed-step RK4 integrator of Eq. II.3.3 for one communication step.

    The returned ``advance`` works in plain Python floats and :mod:`math` only. Over a step of
    length ``h`` each input is a polynomial in the local time ``tau`` in ``[0, h]``:
    ``u_i(tau) = c0 + c1 tau + c2 tau^2`` (coefficients tuples of length 1 to 3: held, linearly or
    quadratically extrapolated inputs). The drive angles then follow exactly,
    ``x5(tau) = x5(0) + kv (c0 tau + c1 tau^2/2 + c2 tau^3/3)`` (Eq. II.3.3), and the four arm states
    are integrated by ``n = ceil(h / max_substep)`` equal classical RK4 substeps, each stage using the
    exact drive angles at its time. (For polynomial inputs of degree <= 2 the drive angles at the
    substep ends equal what RK4 on all six states would give: Simpson's rule is exact there; the stage
    values are exact instead of predicted.) With ``torque_model="saturated"`` the right-hand side has
    kinks where a torque reaches ``+-tau_max``; a substep whose four stages do not all see the same
    plateau is redone as :data:`KINK_REFINEMENT` substeps, which keeps RK4's accuracy at the cost of a
    few extra substeps per kink.

    Parameters
    ----------
    params : ArmParameters, optional
        Arm constants (default Table II.1).
    torque_model : {"linear", "saturated"}, optional
        See :func:`joint_torques`.

    Returns
    -------
    callable
        ``advance(state, u1_coeffs, u2_coeffs, h, max_substep) -> tuple`` of 6 floats. ``state`` is a
        6-sequence of floats (Eq. II.3.2); ``h >= 0`` and ``max_substep > 0`` in seconds
        (:data:`DEFAULT_MAX_SUBSTEP` is the default's). ``h = 0`` returns the state unchanged.
        Bad ``h``, ``max_substep`` or coefficient tuples raise :class:`InvalidParameterError`
        listing every problem; the state is not checked (speed).

    Raises
    ------
    ValueError
        For an unknown ``torque_model``.

    Examples
    --------
    >>> advance = make_rk4_stepper()
    >>> x = advance((0.0,) * 6, (0.1,), (0.0,), 1e-3, DEFAULT_MAX_SUBSTEP)
    >>> round(x[4], 12)  # kv * 0.1 V * 1 ms
    0.00342
    """
    _check_torque_model(torque_model)
    kv, ktau, tmax = params.kv, params.ktau, params.tau_max
    saturate = torque_model == "saturated"
    refine = KINK_REFINEMENT
    ceil, isfinite = math.ceil, math.isfinite

    accel = _make_accelerations(params, torque_model)

    def accel_saturated(th1, th2, w1, w2, p1, p2):
        # accel, and which plateau each torque is on (-1, 0, +1), coded t1 + 3 t2 (the law clips
        # ktau lag at +-tau_max, so the clipped torque is on a plateau iff ktau lag is beyond it)
        t1, t2 = ktau * (p1 - th1), ktau * (p2 - th2)
        code = (t1 >= tmax) - (t1 <= -tmax) + 3 * ((t2 >= tmax) - (t2 <= -tmax))
        return accel(th1, th2, w1, w2, p1, p2) + (code,)

    def span_saturated(th1, th2, w1, w2, x50, x60, pp, qq, t0, dt, n, refine):
        # n RK4 substeps of dt from local time t0; a substep whose stages see the torque cross a
        # kink of the plateau characteristic is redone as `refine` substeps (RK4 loses its order
        # at a kink of the right-hand side; this recovers most of the accuracy at small cost).
        p1, p2, p3 = pp
        q1, q2, q3 = qq
        hdt = 0.5 * dt
        dt6 = dt / 6.0
        for j in range(n):
            ts = t0 + j * dt
            tm = ts + hdt
            te = ts + dt
            d1 = x50 + ts * (p1 + ts * (p2 + ts * p3))
            d2 = x60 + ts * (q1 + ts * (q2 + ts * q3))
            m1 = x50 + tm * (p1 + tm * (p2 + tm * p3))
            m2 = x60 + tm * (q1 + tm * (q2 + tm * q3))
            e1 = x50 + te * (p1 + te * (p2 + te * p3))
            e2 = x60 + te * (q1 + te * (q2 + te * q3))
            f1, g1, s1 = accel_saturated(th1, th2, w1, w2, d1, d2)
            w1b = w1 + hdt * f1
            w2b = w2 + hdt * g1
            f2, g2, s2 = accel_saturated(th1 + hdt * w1, th2 + hdt * w2, w1b, w2b, m1, m2)
            w1c = w1 + hdt * f2
            w2c = w2 + hdt * g2
            f3, g3, s3 = accel_saturated(th1 + hdt * w1b, th2 + hdt * w2b, w1c, w2c, m1, m2)
            w1d = w1 + dt * f3
            w2d = w2 + dt * g3
            f4, g4, s4 = accel_saturated(th1 + dt * w1c, th2 + dt * w2c, w1d, w2d, e1, e2)
            if refine > 1 and not s1 == s2 == s3 == s4:
                th1, th2, w1, w2 = span_saturated(
                    th1, th2, w1, w2, x50, x60, pp, qq, ts, dt / refine, refine, 1
                )
                continue
            th1 += dt6 * (w1 + 2.0 * (w1b + w1c) + w1d)
            th2 += dt6 * (w2 + 2.0 * (w2b + w2c) + w2d)
            w1 += dt6 * (f1 + 2.0 * (f2 + f3) + f4)
            w2 += dt6 * (g1 + 2.0 * (g2 + g3) + g4)
        return th1, th2, w1, w2

    def _coeffs(coeffs, name, problems):
        try:
            n = len(coeffs)
            if n == 3:
                c0, c1, c2 = coeffs
            elif n == 2:
                c0, c1 = coeffs
                c2 = 0.0
            elif n == 1:
                (c0,) = coeffs
                c1 = c2 = 0.0
            else:
                problems.append(f"{name} must have 1 to 3 coefficients [V, V/s, V/s^2], got {n}")
                return 0.0, 0.0, 0.0
            c0, c1, c2 = float(c0), float(c1), float(c2)
        except (TypeError, ValueError):
            problems.append(f"{name} must be a sequence of 1 to 3 finite numbers, got {coeffs!r}")
            return 0.0, 0.0, 0.0
        if not (isfinite(c0) and isfinite(c1) and isfinite(c2)):
            problems.append(f"{name} must hold finite numbers, got {coeffs!r}")
        return c0, c1, c2

    def advance(state, u1_coeffs, u2_coeffs, h, max_substep):
        problems = []
        a0, a1, a2 = _coeffs(u1_coeffs, "u1_coeffs", problems)
        b0, b1, b2 = _coeffs(u2_coeffs, "u2_coeffs", problems)
        if not (isinstance(h, (int, float)) and isfinite(h) and h >= 0.0):
            problems.append(f"h must be a finite number >= 0 [s], got {h!r}")
        if not (isinstance(max_substep, (int, float)) and isfinite(max_substep) and max_substep > 0.0):
            problems.append(f"max_substep must be a finite number > 0 [s], got {max_substep!r}")
        if problems:
            raise InvalidParameterError(problems)
        th1, th2, w1, w2, x50, x60 = state
        th1 = float(th1)
        th2 = float(th2)
        w1 = float(w1)
        w2 = float(w2)
        x50 = float(x50)
        x60 = float(x60)
        if h == 0.0:
            return th1, th2, w1, w2, x50, x60
        # Eq. II.3.3: x5' = kv u1, integrated exactly: x5(t) = x50 + t (p1 + t (p2 + t p3)).
        p1, p2, p3 = kv * a0, 0.5 * kv * a1, kv * a2 / 3.0
        q1, q2, q3 = kv * b0, 0.5 * kv * b1, kv * b2 / 3.0
        # the 1e-9 keeps h = n * max_substep (up to rounding) at n substeps
        n = max(1, int(ceil(h / max_substep - 1e-9)))
        dt = h / n
        if saturate:
            th1, th2, w1, w2 = span_saturated(
                th1, th2, w1, w2, x50, x60, (p1, p2, p3), (q1, q2, q3), 0.0, dt, n, refine
            )
            d1 = x50 + h * (p1 + h * (p2 + h * p3))
            d2 = x60 + h * (q1 + h * (q2 + h * q3))
            return th1, th2, w1, w2, d1, d2
        hdt = 0.5 * dt
        dt6 = dt / 6.0
        d1, d2 = x50, x60  # drive angles at the substep start
        for j in range(n):
            tm = (j + 0.5) * dt
            te = (j + 1) * dt
            m1 = x50 + tm * (p1 + tm * (p2 + tm * p3))
            m2 = x60 + tm * (q1 + tm * (q2 + tm * q3))
            e1 = x50 + te * (p1 + te * (p2 + te * p3))
            e2 = x60 + te * (q1 + te * (q2 + te * q3))
            # classical RK4 on (theta1, theta2, omega1, omega2), drives exact at the stage times
            f1, g1 = accel(th1, th2, w1, w2, d1, d2)
            w1b = w1 + hdt * f1
            w2b = w2 + hdt * g1
            f2, g2 = accel(th1 + hdt * w1, th2 + hdt * w2, w1b, w2b, m1, m2)
            w1c = w1 + hdt * f2
            w2c = w2 + hdt * g2
            f3, g3 = accel(th1 + hdt * w1b, th2 + hdt * w2b, w1c, w2c, m1, m2)
            w1d = w1 + dt * f3
            w2d = w2 + dt * g3
            f4, g4 = accel(th1 + dt * w1c, th2 + dt * w2c, w1d, w2d, e1, e2)
            th1 += dt6 * (w1 + 2.0 * (w1b + w1c) + w1d)
            th2 += dt6 * (w2 + 2.0 * (w2b + w2c) + w2d)
            w1 += dt6 * (f1 + 2.0 * (f2 + f3) + f4)
            w2 += dt6 * (g1 + 2.0 * (g2 + g3) + g4)
            d1, d2 = e1, e2
        return th1, th2, w1, w2, d1, d2

    return advance
