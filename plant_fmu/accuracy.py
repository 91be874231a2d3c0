"""Accuracy and cost of the plant's fast RK4 stepper against a tight scipy reference.

Run ``python -m plant_fmu.accuracy`` to print, for several substeps and both torque models, the
largest open-loop joint-angle error per simulated second against ``solve_ivp`` (DOP853, rtol 1e-12,
atol 1e-14) and the cost of one RK4 substep in microseconds. ``DEFAULT_MAX_SUBSTEP`` in
:mod:`plant_fmu.dynamics` was chosen from it.

Usage::

    python -m plant_fmu.accuracy [--t-end 1.0] [--h 2e-3] [--substeps 1e-3 5e-4 2.5e-4]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from plant_fmu.dynamics import DEFAULT_MAX_SUBSTEP, make_rk4_stepper, state_derivative
from plant_fmu.parameters import TABLE_II_1

#: Representative open-loop inputs, applied to both joints: name -> (u(t) [V], u'(t), u''(t)).
INPUTS = {
    "sine 0.05 sin(3t) V": (
        lambda t: 0.05 * math.sin(3.0 * t),
        lambda t: 0.15 * math.cos(3.0 * t),
        lambda t: -0.45 * math.sin(3.0 * t),
    ),
    "step 0.1 V": (lambda t: 0.1, lambda t: 0.0, lambda t: 0.0),
}

#: Initial joint angles [rad] (drives aligned with the joints, at rest).
START_ANGLES = {
    "theta=(0,0)": (0.0, 0.0),
    "theta=(0,90deg)": (0.0, math.pi / 2.0),
}


def reference_solution(initial_state, u_func, t_end, times, params=TABLE_II_1, torque_model="linear"):
    """Open-loop reference trajectory by DOP853 at rtol 1e-12, atol 1e-14.

    Parameters
    ----------
    initial_state : sequence of float
        Eq. II.3.2 state at t = 0.
    u_func : callable
        ``u_func(t) -> float`` [V], applied to both joints.
    t_end : float
        End time [s].
    times : array_like
        Output times in ``[0, t_end]`` [s].
    params : ArmParameters, optional
        Arm constants.
    torque_model : {"linear", "saturated"}, optional
        Torque-angle characteristic.

    Returns
    -------
    numpy.ndarray
        States, shape ``(6, len(times))``.

    Raises
    ------
    RuntimeError
        If the reference integration fails.

    Examples
    --------
    >>> x = reference_solution([0.0] * 6, lambda t: 0.0, 0.1, [0.1])
    >>> float(abs(x).max())
    0.0
    """

    def rhs(t, x):
        u = u_func(t)
        return state_derivative(x, (u, u), params, torque_model)

    sol = solve_ivp(
        rhs, (0.0, t_end), list(initial_state), method="DOP853", rtol=1e-12, atol=1e-14,
        t_eval=np.asarray(times, dtype=float),
    )
    if not sol.success:
        raise RuntimeError(f"reference integration failed: {sol.message}")
    return sol.y


def piecewise_taylor_input(input_derivatives, h, t_end):
    """The input the stepper applies: on ``[t_k, t_k + h)`` the quadratic Taylor polynomial at t_k.

    Feeding the reference this same input leaves only the integrator's error in the comparison.

    Parameters
    ----------
    input_derivatives : tuple of callable
        ``(u, u', u'')`` as functions of t.
    h : float
        Communication step [s].
    t_end : float
        End time [s] (the last interval is closed at ``t_end``).

    Returns
    -------
    callable
        ``u_pw(t) -> float`` [V].

    Examples
    --------
    >>> u_pw = piecewise_taylor_input(INPUTS["step 0.1 V"], 1e-3, 1.0)
    >>> u_pw(0.5)
    0.1
    """
    u, du, ddu = input_derivatives
    last = max(int(round(t_end / h)) - 1, 0)

    def u_pw(t):
        k = min(max(int(math.floor(t / h)), 0), last)
        tk = k * h
        s = t - tk
        return u(tk) + s * (du(tk) + s * 0.5 * ddu(tk))

    return u_pw


def stepper_solution(initial_state, input_derivatives, t_end, h, max_substep, params=TABLE_II_1,
                     torque_model="linear"):
    """Open-loop trajectory by the fast stepper, one ``advance`` per communication step ``h``.

    On each step the input is its quadratic Taylor polynomial at the step start
    (:func:`piecewise_taylor_input` gives the reference the same input).

    Parameters
    ----------
    initial_state : sequence of float
        Eq. II.3.2 state at t = 0.
    input_derivatives : tuple of callable
        ``(u, u', u'')`` as functions of t, applied to both joints.
    t_end : float
        End time [s]; a whole multiple of ``h``.
    h : float
        Communication step [s].
    max_substep : float
        Largest RK4 substep [s].
    params : ArmParameters, optional
        Arm constants.
    torque_model : {"linear", "saturated"}, optional
        Torque-angle characteristic.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Times, shape (K + 1,), and states, shape (6, K + 1).

    Examples
    --------
    >>> t, x = stepper_solution([0.0] * 6, INPUTS["step 0.1 V"], 0.01, 1e-3, 1e-4)
    >>> t.shape, x.shape
    ((11,), (6, 11))
    """
    advance = make_rk4_stepper(params, torque_model)
    u, du, ddu = input_derivatives
    steps = int(round(t_end / h))
    x = tuple(float(v) for v in initial_state)
    out = [x]
    for k in range(steps):
        t = k * h
        coeffs = (u(t), du(t), 0.5 * ddu(t))
        x = advance(x, coeffs, coeffs, h, max_substep)
        out.append(x)
    return np.arange(steps + 1) * h, np.array(out).T


def max_error_per_second(substep, t_end=1.0, h=2e-3, params=TABLE_II_1, torque_model="linear",
                         inputs=None, starts=None):
    """Largest joint-angle error per simulated second, for each representative case.

    Parameters
    ----------
    substep : float
        RK4 substep [s] (``h`` should be a whole multiple of it).
    t_end : float, optional
        Simulated time [s].
    h : float, optional
        Communication step [s]: one ``advance`` call each.
    params : ArmParameters, optional
        Arm constants.
    torque_model : {"linear", "saturated"}, optional
        Torque-angle characteristic.
    inputs, starts : dict, optional
        Cases to run (default :data:`INPUTS`, :data:`START_ANGLES`).

    Returns
    -------
    dict
        ``(input name, start name) -> max |theta error| / t_end`` [rad/s].

    Examples
    --------
    >>> errs = max_error_per_second(1e-4, t_end=0.05)
    >>> max(errs.values()) < 1e-6
    True
    """
    inputs = INPUTS if inputs is None else inputs
    starts = START_ANGLES if starts is None else starts
    result = {}
    for input_name, derivs in inputs.items():
        u_pw = piecewise_taylor_input(derivs, h, t_end)
        for start_name, (th1, th2) in starts.items():
            x0 = (th1, th2, 0.0, 0.0, th1, th2)
            t, x = stepper_solution(x0, derivs, t_end, h, substep, params, torque_model)
            ref = reference_solution(x0, u_pw, t_end, t, params, torque_model)
            result[(input_name, start_name)] = float(np.max(np.abs(x[:2] - ref[:2]))) / t_end
    return result


def microseconds_per_substep(substeps_per_call=1, calls=20000, torque_model="linear",
                             params=TABLE_II_1):
    """Wall time of one RK4 substep [us], the per-call overhead shared among the substeps.

    Parameters
    ----------
    substeps_per_call : int, optional
        Substeps per ``advance`` call (``h = substeps_per_call * DEFAULT_MAX_SUBSTEP``).
    calls : int, optional
        Number of ``advance`` calls timed.
    torque_model : {"linear", "saturated"}, optional
        Torque-angle characteristic.
    params : ArmParameters, optional
        Arm constants.

    Returns
    -------
    float
        Best of three runs, microseconds per substep.

    Examples
    --------
    >>> microseconds_per_substep(calls=100) > 0.0
    True
    """
    advance = make_rk4_stepper(params, torque_model)
    h = substeps_per_call * DEFAULT_MAX_SUBSTEP
    best = math.inf
    for _ in range(3):
        x = (0.0, 0.5, 0.0, 0.0, 0.0, 0.5)
        start = time.perf_counter()
        for _ in range(calls):
            x = advance(x, (0.01, 0.1, 0.0), (0.01, -0.1, 0.0), h, DEFAULT_MAX_SUBSTEP)
        best = min(best, time.perf_counter() - start)
    return best / (calls * substeps_per_call) * 1e6


def main(argv=None):
    """Print the accuracy table and the cost per substep.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status, 0.

    Examples
    --------
    >>> main(["--t-end", "0.01", "--substeps", "1e-4"])  # doctest: +SKIP
    """
    parser = argparse.ArgumentParser(description="Accuracy and cost of plant_fmu's RK4 stepper.")
    parser.add_argument("--t-end", type=float, default=1.0, help="simulated time [s]")
    parser.add_argument("--h", type=float, default=2e-3, help="communication step [s]")
    parser.add_argument(
        "--substeps", type=float, nargs="+", default=[2e-3, 1e-3, 5e-4, 2.5e-4, 1e-4],
        help="RK4 substeps to test [s]; h should be a whole multiple of each",
    )
    args = parser.parse_args(argv)
    print(f"open loop, {args.t_end} s, h = {args.h} s; max |theta error| per second [rad/s]")
    for model in ("linear", "saturated"):
        for substep in args.substeps:
            errs = max_error_per_second(substep, args.t_end, args.h, torque_model=model)
            cells = ", ".join(f"{i} / {s}: {e:.1e}" for (i, s), e in errs.items())
            print(f"{model}, substep {substep:.2e} s: worst {max(errs.values()):.2e}  ({cells})")
    print(f"DEFAULT_MAX_SUBSTEP = {DEFAULT_MAX_SUBSTEP} s")
    for n in (1, 2, 4):
        for model in ("linear", "saturated"):
            us = microseconds_per_substep(n, torque_model=model)
            print(f"cost: {us:.2f} us per substep ({n} substep(s) per advance call, {model})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
