"""The monolithic closed loop: arm and compensator as ONE ODE, integrated tightly (the reference).

Plant (6 states, Eq. II.3.2) and compensator (4 states, the realisation of
``w = Q^-1(s)[K(s) u + H(s) y]`` by :meth:`controller_fmu.design.Compensator.state_space`) are stacked
into one state ``z = [x (6), xc (4)]`` and integrated by scipy's ODEPACK LSODA (by default; through
:func:`scipy.integrate.odeint`, rtol 1e-10, atol 1e-12, an analytic Jacobian) or by Radau or BDF
(:func:`scipy.integrate.solve_ivp`). The compensator's direct feedthrough from y is no difficulty
here: at every instant

    u = G (v - theta_eq) + Cc xc + Dc_y (y - theta_eq)          (Fig. I.2, Eq. IV.2.5)

is evaluated from the state itself (the u-to-w path has no feedthrough for the arm, ``Dc_u = 0``;
a nonzero ``Dc_u`` is handled by solving ``(I - Dc_u) u = ...``). This is the thesis' simulation
(Chapter V; it used Runge-Kutta-Fehlberg) and the yardstick for every co-simulation of the project.

The command's breakpoints (steps, ends of ramps, ...) are integration boundaries: the integrator
stops and restarts there, so no step straddles a discontinuity.

Plants:

* ``"nonlinear"``: :func:`plant_fmu.dynamics.state_derivative` with ``torque_model`` ``"linear"`` (the
  thesis' model, Table V.8) or ``"saturated"``, evaluated in its plain-float form
  (:func:`plant_fmu.dynamics.make_state_derivative`).
* ``"linear"``: the linearisation at the initial angles (:func:`plant_fmu.linearization.linearize`),
  ``x' = A (x - x_eq) + B u``, reported in absolute angles like the nonlinear plant (torques
  ``ktau (x5 - theta1)``, linear in the state; tip position by the nonlinear forward kinematics of the
  linear model's angles).

The result is a numpy structured array sampled every ``output_interval`` (fields in
:data:`RESULT_FIELDS`, SI units in :data:`RESULT_UNITS`).
"""

from __future__ import annotations

import math
import numbers
import warnings

import numpy as np
from scipy.integrate import ODEintWarning, odeint, solve_ivp

from controller_fmu.manipulator import manipulator_design
from cosim.errors import InputError
from plant_fmu.dynamics import joint_torques, make_state_derivative, state_derivative, torque_angle
from plant_fmu.kinematics import forward_kinematics
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

__all__ = [
    "ReferenceInputError",
    "IntegrationError",
    "RESULT_FIELDS",
    "RESULT_UNITS",
    "DEFAULT_MAX_STEP",
    "DEFAULT_RTOL",
    "DEFAULT_ATOL",
    "PLANTS",
    "ClosedLoop",
    "simulate_reference",
]

PLANTS = ("nonlinear", "linear")
METHODS = ("LSODA", "Radau", "BDF")

#: Relative and absolute tolerances of the reference (rtol 1e-10 reproduces Table V.8:
#: ``python benchmarks/bench_reference.py``).
DEFAULT_RTOL = 1.0e-10
DEFAULT_ATOL = 1.0e-12
#: Largest integrator step [s]. The loop's slowest modes are ~0.5 1/s and its fastest -900 1/s; the
#: integrator's own error control sets the step, this cap only keeps it from stepping over the
#: features of smooth commands (the straight line) and keeps dense output fine. Breakpoints of the
#: command are integration boundaries anyway.
DEFAULT_MAX_STEP = 0.01
#: LSODA's limit of steps between two output times (``odeint``'s ``mxstep``): none, as in ``solve_ivp``.
_UNLIMITED_STEPS = 2**31 - 1

RESULT_FIELDS = (
    "time",
    "theta1", "theta2", "omega1", "omega2", "x5", "x6",
    "u1", "u2", "tau1", "tau2", "dtheta_e1", "dtheta_e2", "x_tip", "y_tip", "v1", "v2",
    "xc1", "xc2", "xc3", "xc4",
)
RESULT_UNITS = {
    "time": "s", "theta1": "rad", "theta2": "rad", "omega1": "rad/s", "omega2": "rad/s",
    "x5": "rad", "x6": "rad", "u1": "V", "u2": "V", "tau1": "N.m", "tau2": "N.m",
    "dtheta_e1": "rad", "dtheta_e2": "rad",
    "x_tip": "m", "y_tip": "m", "v1": "rad", "v2": "rad",
    "xc1": "1", "xc2": "1", "xc3": "1", "xc4": "1",
}


class ReferenceInputError(InputError):
    """An argument of the reference simulation is invalid (every problem listed, by parameter)."""


class IntegrationError(RuntimeError):
    """The ODE solver failed (its message, the time reached and the segment are given)."""


def _finite_positive(value, name, unit, problems):
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not math.isfinite(value) or value <= 0:
        problems.append(f"{name} must be a finite number > 0 [{unit}], got {value!r}")
        return float("nan")
    return float(value)


class ClosedLoop:
    """Right-hand side and Jacobian of the 10-state loop of arm and compensator.

    Parameters
    ----------
    theta_eq : pair of float
        Equilibrium (design and initial) angles [rad].
    design : controller_fmu.manipulator.ManipulatorDesign
        Supplies ``G`` and ``compensator.state_space()``.
    params : plant_fmu.parameters.ArmParameters
        Plant constants.
    plant : {"nonlinear", "linear"}
    torque_model : {"linear", "saturated"}
        Nonlinear plant only.

    Attributes
    ----------
    x_eq : numpy.ndarray, shape (6,)
        Plant equilibrium ``[theta1, theta2, 0, 0, theta1, theta2]`` (drives aligned: zero torque).
    """

    def __init__(self, theta_eq, design, *, params, plant, torque_model):
        self.theta_eq = np.asarray(theta_eq, dtype=float)
        self.params = params
        self.plant = plant
        self.torque_model = torque_model
        self.G = np.asarray(design.G, dtype=float)
        Ac, Bc, Cc, _ = (np.asarray(x, dtype=float) for x in design.compensator.state_space())
        self.Ac, self.Cc = Ac, Cc
        self.Bu, self.By = Bc[:, :2], Bc[:, 2:]
        # u = MC xc + MDy (y - theta_eq) + MG (v - theta_eq): Fig. I.2 solved for u
        self.MC, self.MDy, self.MG = design.compensator.output_law()
        self.nc = Ac.shape[0]
        if self.nc != 4 or self.G.shape != (2, 2) or Bc.shape != (4, 4):  # the arm's structure
            raise ReferenceInputError(
                f"design must give the arm's 2x2 G and a 4-state compensator with inputs [u1, u2, y1, y2]; "
                f"got G {self.G.shape}, Ac {Ac.shape}, Bc {Bc.shape}"
            )
        self.x_eq = np.concatenate([self.theta_eq, [0.0, 0.0], self.theta_eq])
        self.Bp = np.zeros((6, 2))
        self.Bp[4, 0] = self.Bp[5, 1] = params.kv  # Eq. II.3.3: x5' = kv u1, x6' = kv u2
        if plant == "linear":
            A, B, _, _ = linearize(self.theta_eq[0], self.theta_eq[1], params)
            self.A, self.B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
        # Constant parts of the Jacobian d z' / d z.
        n = 6 + self.nc
        du_dz = np.zeros((2, n))
        du_dz[:, 0:2] = self.MDy
        du_dz[:, 6:] = self.MC
        self.du_dz = du_dz
        jac = np.zeros((n, n))
        jac[6:, :] = self.Bu @ du_dz
        jac[6:, 0:2] += self.By
        jac[6:, 6:] += Ac
        if plant == "linear":
            jac[:6, :6] = self.A
            jac[:6, :] += self.B @ du_dz
        else:
            jac[:6, :] += self.Bp @ du_dz
        self._jac_constant = jac
        # rhs: every linear part of the loop as one affine map of the deviations from rest,
        # z - z_eq and v - theta_eq (both exactly zero at rest, where z' is then exactly zero). With
        # u = MG (v - theta_eq) + du_dz (z - z_eq) (Fig. I.2 solved for u) substituted into
        # xc' = Ac xc + Bu u + By (y - theta_eq), the map gives z' itself for the linear plant (its
        # Jacobian and B MG), and [u, xc'] for the nonlinear one, whose arm then takes u.
        self.z_eq = np.concatenate([self.x_eq, np.zeros(self.nc)])
        du_dv = self.MG
        dxc_dv = self.Bu @ du_dv
        if plant == "linear":
            self._map_z, self._map_v = jac, np.vstack([self.B @ du_dv, dxc_dv])
        else:
            self._map_z, self._map_v = np.vstack([du_dz, jac[6:]]), np.vstack([du_dv, dxc_dv])
            self._arm = make_state_derivative(params, torque_model)

    def control(self, z, v):
        """Plant input ``u`` [V] for loop state(s) ``z`` and command(s) ``v`` [rad].

        Parameters
        ----------
        z : numpy.ndarray, shape (10,) or (10, N)
        v : numpy.ndarray, shape (2,) or (2, N)

        Returns
        -------
        numpy.ndarray, shape (2,) or (2, N)
        """
        theta_eq = self.theta_eq if z.ndim == 1 else self.theta_eq[:, None]
        return self.MG @ (v - theta_eq) + self.MC @ z[6:] + self.MDy @ (z[0:2] - theta_eq)

    def rhs(self, z, v):
        """Time derivative of the loop state.

        Parameters
        ----------
        z : numpy.ndarray, shape (10,)
            ``[theta1, theta2, omega1, omega2, x5, x6, xc1..xc4]`` (plant part absolute).
        v : numpy.ndarray, shape (2,)
            Command [rad].

        Returns
        -------
        numpy.ndarray, shape (10,)

        Notes
        -----
        The arm's part is :func:`plant_fmu.dynamics.make_state_derivative` (plain floats: numpy on
        6-vectors would cost more than the arithmetic), the rest one precomputed affine map.
        """
        z = np.asarray(z, dtype=float)
        linear = self._map_z @ (z - self.z_eq) + self._map_v @ (np.asarray(v, dtype=float) - self.theta_eq)
        if self.plant == "linear":
            return linear
        u1, u2, *dxc = linear.tolist()
        return np.array(self._arm(z[:6].tolist(), (u1, u2)) + tuple(dxc))  # Eq. II.3.3

    def jacobian(self, z):
        """Jacobian ``d z' / d z`` of :meth:`rhs` (the command does not depend on z).

        The arm's part comes from complex-step differentiation of
        :func:`plant_fmu.dynamics.state_derivative`; everything else is constant. Only for the linear
        plant or the ``"linear"`` torque model (the saturated model's kink has no complex extension;
        :func:`simulate_reference` then lets the solver estimate the Jacobian).

        Parameters
        ----------
        z : numpy.ndarray, shape (10,)

        Returns
        -------
        numpy.ndarray, shape (10, 10)
        """
        if self.plant == "linear":
            return self._jac_constant
        step = 1e-30
        x = z[:6]
        perturbed = x[:, None] + 1j * step * np.eye(6)
        # u enters only x5', x6' (linearly); its dependence on z is in the constant part.
        dfdx = state_derivative(perturbed, np.zeros((2, 6)), self.params, "linear").imag / step
        jac = self._jac_constant.copy()
        jac[:6, :6] += dfdx
        return jac


def _check_command(command, problems):
    """A command must give v(t) of shape (2,) for a scalar t and (2, N) for N times, finite."""
    if not callable(command):
        problems.append(f"command must be a callable v(t) [rad], got {type(command).__name__}")
        return
    try:
        single = np.asarray(command(0.0), dtype=float)
        several = np.asarray(command(np.array([0.0, 1.0])), dtype=float)
    except (TypeError, ValueError) as error:
        problems.append(f"command(t) must give joint angles [rad]; calling it failed: {error}")
        return
    if single.shape != (2,) or several.shape != (2, 2):
        problems.append(
            f"command(t) must have shape (2,) for a scalar t and (2, N) for N times; got {single.shape} and "
            f"{several.shape} (for N = 2)"
        )
    elif not (np.all(np.isfinite(single)) and np.all(np.isfinite(several))):
        problems.append("command(t) must be finite")


class _LastCommand:
    """``command(t)``, evaluated once for a time asked again in a row (a solver calls the right-hand
    side at one time for each corrector iteration and for a difference Jacobian's columns);
    ``time`` is the last time asked."""

    def __init__(self, command):
        self.command, self.time, self.value = command, None, None

    def __call__(self, t):
        if t != self.time:
            self.value, self.time = self.command(t), t
        return self.value


def _output_times(stop_time, output_interval):
    n = int(math.floor(stop_time / output_interval + 1e-9))
    times = output_interval * np.arange(n + 1)
    if stop_time - times[-1] > 1e-9 * max(1.0, stop_time):
        times = np.append(times, stop_time)
    else:
        times[-1] = min(times[-1], stop_time)
    return times


def simulate_reference(
    theta_eq,
    command,
    stop_time,
    output_interval,
    plant="nonlinear",
    design=None,
    params=None,
    torque_model="linear",
    *,
    max_step=DEFAULT_MAX_STEP,
    rtol=DEFAULT_RTOL,
    atol=DEFAULT_ATOL,
    method="LSODA",
):
    """Simulate the monolithic closed loop of arm and compensator from rest at ``theta_eq``.

    Parameters
    ----------
    theta_eq : pair of float
        Equilibrium angles (theta10, theta20) [rad]: the design point and the initial position (at rest,
        drives aligned with the joints, compensator state zero).
    command : callable
        Absolute joint commands v(t) [rad]: ``command(t)`` gives shape (2,) for a scalar t and (2, N)
        for N times; an optional attribute ``breakpoints`` lists the times where v or its slope jumps
        (the signals of :mod:`cosim.thesis.signals` are such callables).
    stop_time : float
        End of the simulation [s], > 0.
    output_interval : float
        Spacing of the output samples [s], > 0; samples at ``k * output_interval`` and at
        ``stop_time``.
    plant : {"nonlinear", "linear"}, optional
        The nonlinear arm (default) or its linearisation at ``theta_eq``.
    design : controller_fmu.manipulator.ManipulatorDesign, optional
        Default ``manipulator_design(theta_eq[1], params=params)`` (the thesis' poles, kv of
        ``params``: the loop is invariant to a kv common to design and plant).
    params : plant_fmu.parameters.ArmParameters, optional
        Plant constants; default Table II.1.
    torque_model : {"linear", "saturated"}, optional
        Stepper torque characteristic of the nonlinear plant (ignored for ``plant="linear"``).
    max_step : float, optional
        Largest integrator step [s] (:data:`DEFAULT_MAX_STEP`).
    rtol, atol : float, optional
        Tolerances of the solver (:data:`DEFAULT_RTOL`, :data:`DEFAULT_ATOL`).
    method : {"LSODA", "Radau", "BDF"}, optional
        scipy solver (LSODA through :func:`scipy.integrate.odeint`, the others through
        :func:`scipy.integrate.solve_ivp`); all use the analytic Jacobian where it exists.

    Returns
    -------
    numpy.ndarray
        Structured array, one record per output time, fields :data:`RESULT_FIELDS` (units
        :data:`RESULT_UNITS`): time; plant state theta1, theta2, omega1, omega2, x5, x6 (absolute);
        u1, u2 [V]; joint torques tau1, tau2 [N.m]; the steppers' torque angles dtheta_e1, dtheta_e2
        [rad(el)]; tip position x_tip, y_tip [m]; the command v1, v2
        [rad]; the compensator states xc1..xc4. ``u`` and ``v`` are right-continuous at a step.

    Raises
    ------
    ReferenceInputError
        For invalid arguments (all listed, by parameter name).
    IntegrationError
        If the solver fails.

    Examples
    --------
    A 10 deg step of both joints at t = 0 (a command is any callable of time):

    >>> import math
    >>> step = lambda t: np.full((2,) + np.shape(t), math.radians(10.0))
    >>> r = simulate_reference((0.0, 0.0), step, 6.0, 0.01, plant="linear")
    >>> round(math.degrees(r["theta1"][-1]), 3), r.dtype.names[:3]
    (10.0, ('time', 'theta1', 'theta2'))
    """
    problems = []
    try:
        theta = np.asarray(theta_eq, dtype=float)
    except (TypeError, ValueError):
        theta = np.full(1, np.nan)
    if theta.shape != (2,) or not np.all(np.isfinite(theta)):
        problems.append(f"theta_eq must be a pair of finite angles [rad], got {theta_eq!r}")
    _check_command(command, problems)
    stop_time = _finite_positive(stop_time, "stop_time", "s", problems)
    output_interval = _finite_positive(output_interval, "output_interval", "s", problems)
    max_step = _finite_positive(max_step, "max_step", "s", problems)
    rtol = _finite_positive(rtol, "rtol", "1", problems)
    atol = _finite_positive(atol, "atol", "state units", problems)
    if plant not in PLANTS:
        problems.append(f"plant must be one of {', '.join(map(repr, PLANTS))}, got {plant!r}")
    if torque_model not in ("linear", "saturated"):
        problems.append(f"torque_model must be 'linear' or 'saturated', got {torque_model!r}")
    if method not in METHODS:
        problems.append(f"method must be one of {', '.join(map(repr, METHODS))}, got {method!r}")
    if problems:
        raise ReferenceInputError(problems)
    params = TABLE_II_1 if params is None else params
    if design is None:
        design = manipulator_design(float(theta[1]), params=params)
    loop = ClosedLoop(theta, design, params=params, plant=plant, torque_model=torque_model)
    use_jacobian = plant == "linear" or torque_model == "linear"

    times = _output_times(stop_time, output_interval)
    cuts = sorted({float(b) for b in getattr(command, "breakpoints", ()) if 0.0 < b < stop_time})
    edges = [0.0] + cuts + [stop_time]
    z = loop.z_eq.copy()
    states = np.empty((z.size, times.size))
    command_at = _LastCommand(command)
    for a, b in zip(edges[:-1], edges[1:]):
        if b - a <= 0.0:
            continue
        before_end = np.nextafter(b, -math.inf)

        def fun(t, zz, _end=before_end):
            return loop.rhs(zz, command_at(min(t, _end)))

        last = b == stop_time
        in_piece = (times >= a) & ((times <= b) if last else (times < b))
        t_eval = np.unique(np.concatenate([times[in_piece], [a, b]]))
        jac = (lambda t, zz: loop.jacobian(zz)) if use_jacobian else None
        y, failure = _integrate_piece(fun, jac, a, b, z, t_eval, method, rtol, atol, max_step)
        if failure is None and not np.all(np.isfinite(y)):
            failure = f"the loop state is not finite from t = {t_eval[np.argmin(np.all(np.isfinite(y), axis=0))]} s"
        if failure is not None:
            raise IntegrationError(
                f"{method} failed on [{a}, {b}] s (the right-hand side last evaluated at t = {command_at.time} s): "
                f"{failure}"
            )
        indices = np.searchsorted(t_eval, times[in_piece])
        states[:, in_piece] = y[:, indices]
        z = y[:, -1]
    return _result(loop, command, times, states)


def _integrate_piece(fun, jac, a, b, z, t_eval, method, rtol, atol, max_step):
    """The solution on one piece [a, b] (no breakpoint inside) at the times ``t_eval`` (from a to b).

    LSODA runs through :func:`scipy.integrate.odeint`: the ODEPACK LSODA that ``solve_ivp`` steps from
    Python, with the same tolerances, ``hmax = max_step`` and ``tcrit = b`` (never past b), its step
    loop and output interpolation (from its Nordsieck history) in compiled code. For this 10-state
    loop ``solve_ivp``'s Python step loop and dense output cost more than the right-hand side
    (``python benchmarks/bench_reference.py --chapter-v``). The other methods run through
    ``solve_ivp``.

    Returns
    -------
    (numpy.ndarray, str or None)
        The states, shape (n, len(t_eval)), and the solver's message if it failed (the states are then
        not to be used).
    """
    if method == "LSODA":
        with warnings.catch_warnings():
            warnings.simplefilter("error", ODEintWarning)  # odeint reports a failure only by this warning
            try:
                y = odeint(fun, z, t_eval, Dfun=jac, tfirst=True, rtol=rtol, atol=atol, hmax=max_step,
                           tcrit=[b], mxstep=_UNLIMITED_STEPS)
            except ODEintWarning as error:
                return None, str(error).split(" Run with full_output")[0]  # odeint's advice: not ours
        return y.T, None
    solution = solve_ivp(fun, (a, b), z, method=method, t_eval=t_eval, rtol=rtol, atol=atol, max_step=max_step,
                         jac=jac)
    return solution.y, (None if solution.success else solution.message)


def _result(loop, command, times, states):
    v = command(times)
    u = loop.control(states, v)
    torque_model = loop.torque_model if loop.plant == "nonlinear" else "linear"
    tau = joint_torques(states[:6], loop.params, torque_model)
    x_tip, y_tip = forward_kinematics(states[0], states[1], loop.params)
    out = np.zeros(times.size, dtype=[(name, float) for name in RESULT_FIELDS])
    out["time"] = times
    for k, name in enumerate(("theta1", "theta2", "omega1", "omega2", "x5", "x6")):
        out[name] = states[k]
    out["u1"], out["u2"] = u
    out["tau1"], out["tau2"] = tau
    out["dtheta_e1"] = torque_angle(states[4] - states[0], loop.params)
    out["dtheta_e2"] = torque_angle(states[5] - states[1], loop.params)
    out["x_tip"], out["y_tip"] = x_tip, y_tip
    out["v1"], out["v2"] = v
    for k in range(loop.nc):
        out[f"xc{k + 1}"] = states[6 + k]
    return out
