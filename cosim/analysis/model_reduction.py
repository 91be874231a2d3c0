"""The closed loop from command to angle, its Hankel singular values and its fourth-order approximation.

Ch. VI of the thesis: "as the two real poles of the closed loop system are moved away from the
origin of the s plane, better responses are obtained. This suggests that the sixth order system
can be approximated by a fourth order system." The loop of :func:`cosim.analysis.linear_closed_loop`
has ten states: the arm's six and the compensator's four. From the command v to the angles theta,
the four compensator modes (the roots of |Q(s)|) are not excited -- the decoupled design gives
``theta = diag(c1/w1(s), c2/w2(s)) v`` (Eq. IV.1.4), of order six -- so :func:`minimal_loop`
removes them first (python-control's ``minreal``).

Why the Hankel singular values are taken of the minimal loop, and how. In exact arithmetic a
non-minimal realisation has the minimal one's values plus zeros; in floating point its singular
Gramians spoil the small ones: at theta20 = 0 with the real poles at -9000/-8000 SLICOT's
square-root method gives hsv_5 = 9.8e-6 for the ten-state loop where the minimal loop has 7.8e-8,
and ``control.hsvd`` (which takes the eigenvalues of the product of the two Gramians) returns
complex values for it. On the minimal loop ``control.hsvd`` is still only as good as that product:
its smallest values carry an error of about eps * hsv_1^2 / hsv_i, 2e-3 relative for hsv_6 at
-9000/-8000 (tests/cosim/analysis/test_model_reduction.py measures it). So
:func:`hankel_singular_values` uses the square-root method (SLICOT's AB09AD, through slycot: the
routine behind ``control.balred``), which agrees with an independent modal computation to 1e-9.

The fourth-order approximation is balanced residualisation (python-control's ``balred`` with
``method="matchdc"``, singular perturbation of the balanced realisation), not balanced truncation:
a position servo is judged by where it stops, and residualisation keeps the DC gain exactly (here
the identity: no steady-state error), where truncation leaves one bounded only by 2 (hsv_5 + hsv_6)
(0.1 % of the step with the real poles at -90/-80). Both keep every transient within that bound.

python-control and slycot (SLICOT: ``minreal``, ``balred`` and the singular values) are imported
where they are used, as in :mod:`cosim.analysis.linear_loop`.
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
    """The Hankel singular values of a stable, minimal system, largest first.

    SLICOT's square-root method (AB09AD, balancing from the Cholesky factors of the Gramians), not
    ``control.hsvd``'s product of Gramians, whose small values lose accuracy (module docstring), on
    the realisation scaled by powers of 2 towards balance first (exact; less rounding).

    Parameters
    ----------
    system : control.StateSpace
        Continuous, stable and minimal (:func:`minimal_loop`).

    Returns
    -------
    numpy.ndarray of float

    Raises
    ------
    InputError
        If the system is not stable.

    Examples
    --------
    >>> import control
    >>> hankel_singular_values(control.ss([[-2.0]], [[1.0]], [[1.0]], [[0.0]])).tolist()   # 1/(2 * 2)
    [0.25]
    """
    from slycot import ab09ad

    A, B, C = (np.asarray(x, dtype=float) for x in (system.A, system.B, system.C))
    if np.any(np.linalg.eigvals(A).real >= 0):
        raise InputError("the Hankel singular values need a stable system; a pole has Re(s) >= 0")
    A, B, C = _diagonally_balanced(A, B, C)
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    values = ab09ad("C", "B", "N", n, m, p, A, B, C, nr=n, tol=0.0)[-1]
    return np.sort(np.asarray(values, dtype=float))[::-1]


def _diagonally_balanced(A, B, C):
    """``(D^-1 A D, D^-1 B, C D)`` with D a diagonal of powers of 2 (exact: the same system) that makes
    the Gramians' diagonals of one size. The square-root method's rounding grows with ``||S_o|| ||S_c||``
    (S the Gramians' Cholesky factors), least for a balanced realisation; ``minreal``'s is far from one
    (at -9000/-8000: ||Wc|| = 8e5, ||Wo|| = 8e-3), and under some BLAS kernels its smallest values came
    out 4e-11 off a 50-digit computation where the balanced one's are within 5e-12."""
    Wc = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T)
    Wo = scipy.linalg.solve_continuous_lyapunov(A.T, -C.T @ C)
    ratio = np.abs(np.diag(Wc)) / np.maximum(np.abs(np.diag(Wo)), np.finfo(float).tiny)
    D = 2.0 ** np.round(0.25 * np.log2(np.maximum(ratio, np.finfo(float).tiny)))
    return A * D[None, :] / D[:, None], B / D[:, None], C * D[None, :]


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

    ``y(t) = C x(t) + D a`` with ``x(t_(k+1)) = Phi x(t_k) + A^-1 (Phi - I) B a``, ``Phi = e^(A (t_(k+1) -
    t_k))`` (zero initial state), one matrix exponential per distinct interval: the times need not be
    evenly spaced (a co-simulation's record is not), only increasing.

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
    if times.ndim != 1 or np.any(~np.isfinite(times)) or np.any(times < 0) or np.any(np.diff(times) < 0):
        raise InputError("times must be increasing finite times >= 0 [s]")
    if amplitude.size != B.shape[1]:
        raise InputError(f"amplitude must have one value per input ({B.shape[1]}); got {amplitude.size}")
    static = np.linalg.solve(A, B @ amplitude)  # A^-1 B a: x(t) = (e^(At) - I) A^-1 B a
    maps = {}
    state = scipy.linalg.expm(A * times[0]) @ static - static if times.size else static
    states = []
    for k, t in enumerate(times):
        if k:
            interval = float(f"{t - times[k - 1]:.12g}")
            if interval not in maps:
                maps[interval] = scipy.linalg.expm(A * interval)
            state = maps[interval] @ (state + static) - static
        states.append(state)
    return np.array(states).reshape(times.size, -1) @ C.T + D @ amplitude
