"""The compensator designed on a fourth-order model of the arm (Ch. VI's open question, second reading).

The thesis closes (Ch. VI) with "the sixth order system can be approximated by a fourth order
system ... left for further research". One reading is about the closed loop (its two real poles
ignored: ``cosim.analysis.model_reduction``); the other is to design the compensator on a
fourth-order model of the arm and run it on the real, sixth-order one. That is this module.

Which four states. The arm linearised at any elbow angle (Eq. II.3.8) has three pairs of modes: the
two drive angles x5, x6, pure integrators of the input (x5' = kv u1), and two elastic modes, the
links swinging on the steppers' springs (ktau) with the drives at rest. At theta20 = 0 the slow one
(21.4 rad/s, damping ratio 0.002) moves the whole arm about joint 1 (theta1 : theta2 = 1 : 0.34),
the fast one (111 rad/s, damping ratio 0.012) mainly link 2 about the elbow (theta1 : theta2 =
-0.34 : 1); at theta20 = 135 deg they are 35 and 59 rad/s. The integrators carry the whole steady
state and cannot go; of the elastic modes the fast one is the candidate, so :func:`fourth_order_model`
keeps the integrators and the slow elastic pair and drops the fast pair.

How it is dropped: modal truncation, not residualisation. The arm's DC gain is infinite (the
integrators), so there is no steady state to match; residualising the fast pair would add a direct
path from drive voltage to joint angle (D = -C_f A_f^-1 B_f, about -6.5e-3 rad/V at theta20 = 0)
that no stepper-driven arm has (voltage -> drive rate -> spring -> angle is of relative degree 3),
and with it a direct u path in the compensator that Figure IV.1's structure does not have.
Truncation keeps the model strictly proper and the low-frequency behaviour (kv/s) exact.

The design is :func:`controller_fmu.design.place` on that model with the four complex poles of
the thesis (the two real ones "placed at infinity", Section V.6's words) and the thesis' four
roots of |Q(s)|: the reduced model's controllability indices are (3, 1) and its eliminant index
nu = 3, so Q(s) has row degree nu - 1 = 2 and |Q(s)| exactly four roots, and the compensator has
the structure of Figure IV.1 (four states, inputs [u, y], the sigmas of Eq. IV.2.10).
"""
import numpy as np
import scipy.linalg

from plant_fmu.linearization import linear_coefficients, linearize
from plant_fmu.parameters import TABLE_II_1

from .design import place
from .errors import DesignError, InvalidSystemError
from .manipulator import THESIS_OBSERVER_POLES, THESIS_POLES, ManipulatorDesign, operating_point_problems
from .poles import validate_pole_set

__all__ = [
    "REDUCED_POLES",
    "modal_truncation",
    "fourth_order_model",
    "fourth_order_design",
]

#: The thesis' closed-loop poles without the two real ones (p_d3 = -900, p_d6 = -800).
REDUCED_POLES = tuple(p for p in THESIS_POLES if complex(p).imag != 0.0)


def modal_truncation(A, B, C, D, order):
    """Keep the ``order`` slowest modes of (A, B, C, D) (smallest |eigenvalue|), drop the others.

    A is brought to ordered real Schur form, slow block first, and block-diagonalised by a
    Sylvester equation (``T11 X - X T22 = -T12``); the slow block and its input and output maps are
    the reduced model. Its transfer matrix is the full one minus the partial fractions of the
    dropped modes, and D is kept (truncation: the dropped modes' static gain is not added).

    Parameters
    ----------
    A, B, C, D : array_like
        Shapes (n, n), (n, m), (p, n), (p, m).
    order : int
        0 < order < n; the order-th and (order+1)-th smallest |eigenvalue| must differ (the split
        must not cut a complex pair or a cluster).

    Returns
    -------
    A_r, B_r, C_r, D_r : numpy.ndarray
        Shapes (order, order), (order, m), (p, order), (p, m).

    Raises
    ------
    InvalidSystemError
        For inconsistent shapes, non-finite entries, or an order that does not split the spectrum.

    Examples
    --------
    >>> A = np.diag([-1.0, -100.0]); B = np.ones((2, 1)); C = np.ones((1, 2)); D = np.zeros((1, 1))
    >>> Ar, Br, Cr, Dr = modal_truncation(A, B, C, D, 1)
    >>> Ar.tolist(), float((Cr @ Br)[0, 0])
    ([[-1.0]], 1.0)
    """
    A, B, C, D = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (A, B, C, D))
    n = A.shape[0]
    problems = []
    if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n or D.shape != (C.shape[0], B.shape[1]):
        problems.append(f"shapes must be A (n, n), B (n, m), C (p, n), D (p, m); got A {A.shape}, B {B.shape}, "
                        f"C {C.shape}, D {D.shape}")
    elif not all(np.all(np.isfinite(x)) for x in (A, B, C, D)):
        problems.append("A, B, C, D must be finite")
    if not (isinstance(order, (int, np.integer)) and 0 < order < n):
        problems.append(f"order must be a whole number with 0 < order < {n}; got {order!r}")
    if problems:
        raise InvalidSystemError(problems)
    magnitudes = np.sort(np.abs(np.linalg.eigvals(A)))
    low, high = magnitudes[order - 1], magnitudes[order]
    if not high > low * (1.0 + 1e-6) + 1e-12:
        raise InvalidSystemError(f"order {order} does not split the spectrum: the {order}th and {order + 1}th "
                                 f"smallest |eigenvalue| are {low:.6g} and {high:.6g}")
    cut = 0.5 * (low + high)
    T, U, kept = scipy.linalg.schur(A, output="real", sort=lambda re, im: abs(complex(re, im)) < cut)
    if kept != order:  # a complex pair straddles the cut (it cannot: both have one modulus)
        raise InvalidSystemError(f"the ordered Schur form kept {kept} modes, not {order}")
    T11, T12, T22 = T[:order, :order], T[:order, order:], T[order:, order:]
    X = scipy.linalg.solve_sylvester(T11, -T22, -T12)  # [[I, X], [0, I]] block-diagonalises T
    V = U.copy()
    V[:, order:] += U[:, :order] @ X  # x = V z: the first `order` columns span the slow subspace
    W = np.linalg.inv(V)
    return T11.copy(), (W @ B)[:order], C @ V[:, :order], D.copy()


def fourth_order_model(theta1_eq, theta2_eq, params=TABLE_II_1):
    """The arm linearised at (theta1_eq, theta2_eq) without its fast elastic mode (4 states).

    :func:`plant_fmu.linearization.linearize` (Eq. II.3.8) reduced by :func:`modal_truncation` to
    its four slowest modes: the two drive integrators and the slow elastic pair (module docstring).

    Parameters
    ----------
    theta1_eq, theta2_eq : float
        Equilibrium angles [rad].
    params : plant_fmu.ArmParameters, optional

    Returns
    -------
    A, B, C, D : numpy.ndarray
        Shapes (4, 4), (4, 2), (2, 4), (2, 2); inputs u [V], outputs the angle deviations [rad].

    Examples
    --------
    >>> A, B, C, D = fourth_order_model(0.0, 0.0)
    >>> sorted(np.round(np.abs(np.linalg.eigvals(A)), 1).tolist())
    [0.0, 0.0, 21.4, 21.4]
    """
    return modal_truncation(*linearize(theta1_eq, theta2_eq, params), 4)


def fourth_order_design(theta2_eq, poles=REDUCED_POLES, observer_poles=THESIS_OBSERVER_POLES, params=None,
                        kv=None):
    """The pole-placement compensator designed on :func:`fourth_order_model` (Ch. VI's question).

    Parameters
    ----------
    theta2_eq : float
        Elbow angle of the equilibrium [rad].
    poles : sequence of 4 complex
        The closed-loop poles of the model's loop; default the thesis' four complex poles
        (:data:`REDUCED_POLES`: -3.2 +- 0.2j, -3 +- 1j).
    observer_poles : sequence of 4 complex
        The roots of |Q(s)| (default the thesis', -0.5, -1, -1.1, -1.5).
    params : plant_fmu.ArmParameters, optional
        Default Table II.1.
    kv : float, optional
        Overrides ``params.kv`` in the model (as :func:`controller_fmu.manipulator_design`).

    Returns
    -------
    controller_fmu.ManipulatorDesign
        G (unit DC gain), the compensator (four states, inputs [u1, u2, y1, y2]: the structure of
        Figure IV.1, with sigma0..sigma35 and q0..q3), ``poles`` the four poles.

    Raises
    ------
    InvalidPoleSetError, DesignError
        A pole set of the wrong size or unstable; four roots of |Q(s)| are needed.

    Examples
    --------
    >>> d = fourth_order_design(0.0)
    >>> d.compensator.state_space()[0].shape, np.round(d.q, 3).tolist()
    ((4, 4), [0.825, 3.775, 6.05, 4.1])
    """
    params = TABLE_II_1 if params is None else params
    kv = params.kv if kv is None else float(kv)
    problems = operating_point_problems(theta2_eq, kv)
    if problems:
        raise DesignError(problems)
    poles = validate_pole_set(poles, 4, name="poles")
    model = fourth_order_model(0.0, theta2_eq, params.replace(kv=kv))
    compensator = place(*model, poles, observer_poles)  # nu = 3: four roots of |Q(s)|, four states
    return ManipulatorDesign(theta2_eq=float(theta2_eq), kv=kv, coefficients=linear_coefficients(theta2_eq, params),
                             compensator=compensator, poles=poles)
