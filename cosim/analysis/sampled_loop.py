"""The exact sampled-data loop of the linearised arm and a digital controller's difference equation.

The second method against which a co-simulation of DigitalPolePlacementController with a plant
that holds its inputs is checked: the linear arm sampled exactly with a zero-order hold
(``x_(k+1) = Phi x_k + Gamma u_k``, :func:`controller_fmu.discretization.polynomial_hold_discretization`)
and the controller ``s_(k+1) = s_k + T (A s_k + B e_k)``, ``u_k = C s_k``, ``s_0 = S0 e_0``
(:class:`controller_fmu.DigitalDesign`), with the commands known in advance: the command the
controller samples at t_k is v(t_k + lead), as our master gives it with ``commands_at="end"``
(lead = its communication step: T, or T/k).
"""
import numpy as np

from controller_fmu.discretization import polynomial_hold_discretization
from cosim.errors import InputError
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

__all__ = ["simulate_sampled_loop", "sampled_loop_radius"]


def simulate_sampled_loop(design, theta_eq, command, stop_time, params=TABLE_II_1, lead=None):
    """The sampled loop of the linear arm at ``theta_eq`` and a digital design, at the sample instants.

    Parameters
    ----------
    design : controller_fmu.DigitalDesign
    theta_eq : pair of float
        Equilibrium and initial angles [rad] (the arm starts at rest there).
    command : callable
        ``command(t)`` -> absolute joint commands [rad], shape (2,) or (2, N).
    stop_time : float
        [s]; the loop runs round(stop_time / T) samples.
    params : plant_fmu.parameters.ArmParameters, optional
    lead : float, optional
        The controller samples v(t_k + lead) at t_k [s]; default T (v(t_(k+1))).

    Returns
    -------
    numpy.ndarray
        Structured array at t_k = k T: ``time``, ``theta1``, ``theta2`` [rad], ``u1``, ``u2`` [V].

    Raises
    ------
    InputError
        For a stop time that is not a positive multiple of T.

    Examples
    --------
    >>> import math
    >>> from controller_fmu import digital_design
    >>> step = lambda t: np.full((2,) + np.shape(t), math.radians(10.0))
    >>> loop = simulate_sampled_loop(digital_design(0.0, 1e-3), (0.0, 0.0), step, 6.0)
    >>> round(math.degrees(loop["theta1"][-1]), 3)
    10.0
    """
    T = design.sample_period
    steps = int(round(stop_time / T))
    if not (steps >= 1 and abs(steps * T - stop_time) <= 1e-9 * stop_time):
        raise InputError(f"stop_time must be a positive whole multiple of the sample period {T} s; got {stop_time!r}")
    theta_eq = np.asarray(theta_eq, dtype=float)
    A, B, C, _ = linearize(theta_eq[0], theta_eq[1], params)
    Phi, (Gamma,) = polynomial_hold_discretization(A, B, T, 0)
    times = T * np.arange(steps + 1)
    lead = T if lead is None else float(lead)
    # v(t_k + lead) is what the controller samples at t_k; v(t_0) what it starts from
    sampled = np.asarray(command(times[:-1] + lead), dtype=float) - theta_eq[:, None]
    start = np.asarray(command(0.0), dtype=float) - theta_eq
    x = np.zeros(A.shape[0])  # deviation from the equilibrium, at rest
    s = design.initial_state(np.concatenate([np.zeros(2), start]))
    out = np.zeros(steps + 1, dtype=[(name, float) for name in ("time", "theta1", "theta2", "u1", "u2")])
    out["time"] = times
    for k in range(steps + 1):
        y = C @ x
        u = design.output(s)
        out["theta1"][k], out["theta2"][k] = theta_eq + y
        out["u1"][k], out["u2"][k] = u
        if k == steps:
            break
        e = np.concatenate([y, sampled[:, k]])
        x = Phi @ x + Gamma @ u
        s = design.update(s, e)
    return out


def sampled_loop_radius(design, theta_eq, params=TABLE_II_1):
    """Spectral radius of the sampled loop of the linear arm at ``theta_eq`` and ``design``: the loop
    is stable iff it is < 1.

    The loop state ``[x_k; s_k]`` maps to ``[Phi x + Gamma C_c s; s + T (A_c s + B_y C x)]``.

    Examples
    --------
    >>> from controller_fmu import digital_design
    >>> sampled_loop_radius(digital_design(0.0, 1e-3), (0.0, 0.0)) < 1, sampled_loop_radius(
    ...     digital_design(0.0, 1e-3, method="zoh"), (0.0, 0.0)) < 1
    (True, False)
    """
    T = design.sample_period
    A, B, C, _ = linearize(theta_eq[0], theta_eq[1], params)
    Phi, (Gamma,) = polynomial_hold_discretization(A, B, T, 0)
    p = C.shape[0]
    loop = np.block([
        [Phi, Gamma @ design.C],
        [T * design.B[:, :p] @ C, np.eye(design.state_size) + T * design.A],
    ])
    return float(np.max(np.abs(np.linalg.eigvals(loop))))
