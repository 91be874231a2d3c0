"""The closed loop from command to angle, its Hankel singular values and its fourth-order approximation.

Ch. VI of the thesis: "as the two real poles of the closed loop system are moved away from the
origin of the s plane, better responses are obtained. This suggests that the sixth order system
can be approximated by a fourth order system." The loop of :func:`cosim.analysis.linear_closed_loop`
has ten states: the arm's six and the compensator's four. From the command v to the angles theta,
the four compensator modes (the roots of |Q(s)|) are not excited -- the decoupled design gives
``theta = diag(c1/w1(s), c2/w2(s)) v`` (Eq. IV.1.4), of order six -- so :func:`minimal_loop`
removes them first (python-control's ``minreal``).

Why the Hankel singular values are taken of the minimal loop: in exact arithmetic a non-minimal
realisation has the minimal one's values plus zeros, but its Gramians are singular, and computed
in floating point the four zero values come out as roundoff of either sign, mixed into the
spectrum of ``Wc Wo``: ``control.hsvd`` of the ten-state loop at theta20 = 0 returns complex
"singular values" (for the thesis' -900/-800 poles, 5.4e-4 +- 4.2e-4j where the minimal loop has
7.6e-6 and 6.2e-6). So ``hsv_5``, ``hsv_6`` are those of the minimal sixth-order realisation.

The fourth-order approximation is balanced residualisation (python-control's ``balred`` with
``method="matchdc"``, singular perturbation of the balanced realisation), not balanced truncation:
a position servo is judged by where it stops, and residualisation keeps the DC gain exactly (here
the identity: no steady-state error), where truncation leaves one bounded only by 2 (hsv_5 + hsv_6)
(0.1 % of the step with the real poles at -90/-80). Both keep every transient within that bound.

python-control (and its Gramians, balancing and ``minreal``: SLICOT through ``slycot``) is imported
where it is used, as in :mod:`cosim.analysis.linear_loop`.
"""
import numpy as np
import scipy.linalg

from cosim.errors import InputError

from .linear_loop import linear_closed_loop

__all__ = [
    "REDUCTION_METHODS",
    "command_to_angle_loop",
    "minimal_loop",
    "hankel_singular_values",
    "reduce_loop",
    "step_response",
]

#: python-control's names: balanced residualisation (matched DC gain) and balanced truncation.
REDUCTION_METHODS = ("matchdc", "truncate")


def command_to_angle_loop(theta_eq, design, params=None):
    """The ten-state linear loop from the command deviation (dv1, dv2) to the angle deviations.

    Parameters
    ----------
    theta_eq : pair of float
        Equilibrium [rad].
    design : controller_fmu.ManipulatorDesign
    params : plant_fmu.ArmParameters, optional

    Returns
    -------
    control.StateSpace
        Inputs ``dv1, dv2`` [rad], outputs ``dtheta1, dtheta2`` [rad], ten states.
    """
    import control

    loop = linear_closed_loop(theta_eq, design) if params is None else linear_closed_loop(theta_eq, design, params)
    return control.ss(loop.A, loop.B, loop.C[:2], loop.D[:2], inputs=["dv1", "dv2"], outputs=["dtheta1", "dtheta2"])


def minimal_loop(system, order=None):
    """A minimal realisation (python-control's ``minreal``, SLICOT's staircase reduction).

    Parameters
    ----------
    system : control.StateSpace
    order : int, optional
        The order the minimal realisation must have (6 for the arm's loop).

    Returns
    -------
    control.StateSpace

    Raises
    ------
    InputError
        If ``order`` is given and the minimal realisation has another.

    Examples
    --------
    >>> from controller_fmu import manipulator_design
    >>> minimal_loop(command_to_angle_loop((0.0, 0.0), manipulator_design(0.0)), order=6).nstates
    6
    """
    import control

    minimal = control.minreal(system, verbose=False)
    if order is not None and minimal.nstates != order:
        raise InputError(f"the minimal realisation has {minimal.nstates} states where {order} were expected")
    return minimal


def hankel_singular_values(system):
    """The Hankel singular values of a stable, minimal system, largest first (``control.hsvd``).

    Parameters
    ----------
    system : control.StateSpace
        Minimal (:func:`minimal_loop`; module docstring: a non-minimal one gives roundoff).

    Returns
    -------
    numpy.ndarray of float

    Raises
    ------
    InputError
        If the computed values are not real and positive (a non-minimal or unstable system).

    Examples
    --------
    >>> import control
    >>> hankel_singular_values(control.ss([[-2.0]], [[1.0]], [[1.0]], [[0.0]])).tolist()   # 1/(2 * 2)
    [0.25]
    """
    import control

    values = np.asarray(control.hsvd(system))
    if np.any(np.abs(values.imag) > 1e-9 * np.max(np.abs(values))) or np.any(values.real <= 0):
        raise InputError(f"the Hankel singular values are not real and positive ({values.tolist()}): "
                         "give a stable, minimal realisation")
    return np.sort(values.real)[::-1]


def reduce_loop(system, order, method="matchdc"):
    """The balanced reduction of a stable, minimal system to ``order`` states (``control.balred``).

    Parameters
    ----------
    system : control.StateSpace
    order : int
        States kept, 0 < order < system.nstates.
    method : {"matchdc", "truncate"}
        Balanced residualisation (default; keeps the DC gain) or balanced truncation.

    Returns
    -------
    control.StateSpace

    Raises
    ------
    InputError
        For an unknown method or an order out of range.
    """
    import control

    problems = []
    if method not in REDUCTION_METHODS:
        problems.append(f"method must be one of {', '.join(REDUCTION_METHODS)}; got {method!r}")
    if not (isinstance(order, (int, np.integer)) and 0 < order < system.nstates):
        problems.append(f"order must be a whole number in 1..{system.nstates - 1}; got {order!r}")
    if problems:
        raise InputError(problems)
    return control.balred(system, int(order), method=method)


def step_response(system, times, amplitude):
    """The exact response of a stable LTI system to a step of its inputs at t = 0, at given times.

    ``y(t) = C A^-1 (e^(At) - I) B a + D a`` (zero initial state), the matrix exponential taken
    at every time: the times need not be evenly spaced (a co-simulation's record is not).

    Parameters
    ----------
    system : control.StateSpace
        Stable (A invertible).
    times : array_like, shape (N,)
        [s], >= 0.
    amplitude : array_like, shape (inputs,)
        The step of each input.

    Returns
    -------
    numpy.ndarray, shape (N, outputs)

    Examples
    --------
    >>> import control
    >>> lag = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    >>> np.round(step_response(lag, [0.0, 1.0], [2.0])[:, 0], 6).tolist()   # 2 (1 - e^-t)
    [0.0, 1.264241]
    """
    A, B, C, D = (np.asarray(x, dtype=float) for x in (system.A, system.B, system.C, system.D))
    times = np.asarray(times, dtype=float)
    amplitude = np.asarray(amplitude, dtype=float).reshape(-1)
    if times.ndim != 1 or np.any(~np.isfinite(times)) or np.any(times < 0):
        raise InputError("times must be a list of finite times >= 0 [s]")
    if amplitude.size != B.shape[1]:
        raise InputError(f"amplitude must have one value per input ({B.shape[1]}); got {amplitude.size}")
    static = np.linalg.solve(A, B @ amplitude)  # A^-1 B a
    states = np.array([scipy.linalg.expm(A * t) @ static - static for t in times])
    return states @ C.T + D @ amplitude
