"""The decoupled design of Chapter IV and Appendices D-E for the planar arm.

The arm linearised at theta2_eq has (Eq. IV.1.1)

    R(s) = -kv [[a, b], [b, c]],
    P(s) = [[s^3 - kd a s^2 - a s, -(kd b s^2 + b s)], [-(kd b s^2 + b s), s^3 - kd c s^2 - c s]]

and the closed-loop denominator of Appendix D, ``G^-1 P_F(s) = -kv diag(w1/c1, w2/c2) [[a, b], [b, c]]``
(Eq. IV.1.2), gives the decoupled ``T_c(s) = diag(c1/w1(s), c2/w2(s))`` (Eq. IV.1.4). This is
``P_F(s) = Gamma_c[P] R(0)^-1 W(s) R(0)``, ``G = Gamma_c[P] R(0)^-1 W(0)`` with ``W = diag(w1, w2)``,
the general form that :func:`controller_fmu.design.decoupled_denominator` computes for the digital
design (the two agree to rounding, tests/controller_fmu/test_design.py). Here the thesis'
closed form (Eqs. E.4, IV.1.10) is kept: the loop's decoupling is at the rounding floor (~1e-9,
test_manipulator.py) and any other arithmetic, though equal to 1e-15, moves it. H(s), K(s) and
Q(s) then follow from the general machinery of :mod:`controller_fmu.design`, and the sigma's of Eq.
IV.2.10 are the numerators of Q^-1(s) K(s) and Q^-1(s) H(s) over |Q(s)|.
"""
import numpy as np

from plant_fmu.linearization import linear_coefficients
from plant_fmu.parameters import TABLE_II_1

from . import polynomial_matrix as pm
from .design import compensator_from_denominator
from .errors import DesignError, InvalidPoleSetError
from .poles import validate_pole_set

__all__ = [
    "THESIS_POLES",
    "THESIS_OBSERVER_POLES",
    "ManipulatorDesign",
    "operating_point_problems",
    "manipulator_factorisation",
    "manipulator_design",
    "sigma_from_numerators",
    "validated_pole_triples",
]

#: p_d1..p_d6 of Chapter V: w1(s) has the first three, w2(s) the last three (Eq. IV.1.3).
THESIS_POLES = (-3.2 - 0.2j, -3.2 + 0.2j, -900.0, -3.0 - 1.0j, -3.0 + 1.0j, -800.0)
#: Roots of |Q(s)| of Chapter V (q0..q3 = .825, 3.775, 6.05, 4.1).
THESIS_OBSERVER_POLES = (-0.5, -1.0, -1.1, -1.5)

# Eq. IV.2.10: (C_j, numerator matrix, row, column) in the order of sigma0..sigma35.
_SIGMA_LAYOUT = (
    ("C1", "K", 0, 0),
    ("C2", "K", 0, 1),
    ("C3", "H", 0, 0),
    ("C4", "H", 0, 1),
    ("C5", "K", 1, 1),
    ("C6", "K", 1, 0),
    ("C7", "H", 1, 1),
    ("C8", "H", 1, 0),
)
_SIGMA_DEGREES = {"K": 3, "H": 4}


class ManipulatorDesign:
    """The compensator parameters of Tables V.1-V.7.

    Attributes
    ----------
    theta2_eq : float
        Elbow angle of the equilibrium [rad].
    kv : float
        The drive constant used by the design [rad/(V.s)].
    a, b, c, kd : float
        The linearisation's coefficients (Eq. II.3.9).
    poles, observer_poles : numpy.ndarray of complex
    G : numpy.ndarray, shape (2, 2)
        Eq. IV.1.10.
    q : numpy.ndarray, shape (4,)
        q0..q3 with |Q(s)| = s^4 + q3 s^3 + q2 s^2 + q1 s + q0.
    mu : numpy.ndarray, shape (2, 12)
        [H, K] of Eq. E.21; ``mu[i-1, j-1]`` is the thesis' mu_ij.
    sigma : numpy.ndarray, shape (36,)
        sigma0..sigma35 of Eq. IV.2.10.
    compensator : controller_fmu.design.Compensator
        H, K, Q, R, P, P_F and the state-space realisation.
    """

    def __init__(self, *, theta2_eq, kv, coefficients, compensator, poles):
        self.theta2_eq = theta2_eq
        self.kv = kv
        self.a, self.b, self.c, self.kd = coefficients
        self.compensator = compensator
        self.poles = np.asarray(poles, dtype=complex)
        self.observer_poles = compensator.observer_poles
        self.G = compensator.G
        self.q = pm.determinant(compensator.Q)[:4].real
        self.mu = compensator.HK
        self.sigma = sigma_from_numerators(compensator)

    @property
    def H(self):
        return self.compensator.H

    @property
    def K(self):
        return self.compensator.K

    @property
    def Q(self):
        return self.compensator.Q

    def as_dict(self):
        """Plain-Python summary (G, sigma, q, poles, mu, ...) for JSON output."""
        return {
            "theta2_eq": self.theta2_eq,
            "kv": self.kv,
            "a": self.a,
            "b": self.b,
            "c": self.c,
            "kd": self.kd,
            "G": self.G.tolist(),
            "q": self.q.tolist(),
            "sigma": self.sigma.tolist(),
            "mu": self.mu.tolist(),
            "poles": [[p.real, p.imag] for p in self.poles],
            "observer_poles": [[p.real, p.imag] for p in self.observer_poles],
        }


def manipulator_factorisation(a, b, c, kd, kv):
    """R(s) and P(s) of Eq. IV.1.1 (= C.6.4, C.6.5).

    Returns
    -------
    R : numpy.ndarray, shape (1, 2, 2)
    P : numpy.ndarray, shape (4, 2, 2)
    """
    R = -kv * np.array([[[a, b], [b, c]]])
    P = np.zeros((4, 2, 2))
    P[3] = np.eye(2)
    P[2] = -kd * np.array([[a, b], [b, c]])
    P[1] = -np.array([[a, b], [b, c]])
    return R, P


def _decoupled_denominator(a, b, c, w1, w2):
    """P_F(s) of Eq. E.4 and G of Eq. IV.1.10 for the monic cubics w1, w2."""
    gamma1 = a * c - b * b  # Eq. IV.1.10; > 0 by Eq. II.2.6
    P_F = np.zeros((4, 2, 2))
    P_F[:, 0, 0] = (a * c * w1 - b * b * w2) / gamma1
    P_F[:, 0, 1] = b * c * (w1 - w2) / gamma1
    P_F[:, 1, 0] = a * b * (w2 - w1) / gamma1
    P_F[:, 1, 1] = (a * c * w2 - b * b * w1) / gamma1
    return P_F, gamma1


def validated_pole_triples(poles, problems):
    """p_d1..p_d6 as two self-conjugate triples (the roots of w1 and w2, Eq. IV.1.3), or None.

    Appends every problem found to ``problems`` (messages name ``poles``) instead of raising, so
    that callers can report them together with their other arguments' problems.
    """
    try:
        poles = validate_pole_set(poles, 6, name="poles")
    except InvalidPoleSetError as error:
        problems.extend(error.problems)
        return None
    triples = []
    for name, triple in (("p_d1..p_d3 (w1)", poles[:3]), ("p_d4..p_d6 (w2)", poles[3:])):
        try:
            triples.append(validate_pole_set(triple, 3, name=f"poles {name}"))
        except InvalidPoleSetError as error:
            problems.extend(error.problems)
    return triples if len(triples) == 2 else None


def operating_point_problems(theta2_eq, kv):
    """The problems of a design's operating point: the elbow angle and the stepper gain.

    Parameters
    ----------
    theta2_eq : float
        Elbow angle of the equilibrium [rad].
    kv : float
        Stepper gain [rad/(V.s)].

    Returns
    -------
    list of str
        One message per bad argument, naming it and what is allowed; empty if both are good.

    Examples
    --------
    >>> operating_point_problems(0.0, -1.0)
    ['kv must be a positive finite number in rad/(V.s); got -1.0']
    """
    problems = []
    if not np.isfinite(theta2_eq):
        problems.append(f"theta2_eq must be a finite angle in rad; got {theta2_eq!r}")
    if not (np.isfinite(kv) and kv > 0):
        problems.append(f"kv must be a positive finite number in rad/(V.s); got {kv!r}")
    return problems


def manipulator_design(
    theta2_eq,
    poles=THESIS_POLES,
    observer_poles=THESIS_OBSERVER_POLES,
    params=None,
    kv=None,
):
    """The decoupled pole-placement compensator of the arm at an equilibrium (Ch. IV, App. D-E).

    Parameters
    ----------
    theta2_eq : float
        Elbow angle of the equilibrium [rad]; the design does not depend on theta1 (App. B).
    poles : sequence of 6 complex
        p_d1..p_d6: the first three are the roots of w1(s) (joint 1's closed loop c1/w1), the
        last three of w2(s); each triple must be self-conjugate, all in Re(s) < 0.
    observer_poles : sequence of 4 complex
        The roots of |Q(s)|.
    params : plant_fmu.ArmParameters, optional
        Plant constants; default Table II.1.
    kv : float, optional
        Overrides ``params.kv`` in the design (Tables V.2-V.5 were computed with 0.684).

    Returns
    -------
    ManipulatorDesign

    Raises
    ------
    InvalidPoleSetError
        Wrong count, a triple that is not self-conjugate, a pole with Re(s) >= 0, NaN.
    DesignError

    Examples
    --------
    Table V.1 (theta20 = 0):

    >>> d = manipulator_design(0.0)
    >>> np.round(d.G, 3).tolist()          # printed: .5335, .1486, .1718, .0689
    [[0.533, 0.149], [0.172, 0.069]]
    >>> round(float(d.sigma[3])), round(float(d.sigma[19]))   # printed: -1134.644, 709.052
    (-1135, 710)
    """
    params = TABLE_II_1 if params is None else params
    kv = params.kv if kv is None else float(kv)
    problems = operating_point_problems(theta2_eq, kv)
    if problems:
        raise DesignError(problems)
    pole_problems = []
    triples = validated_pole_triples(poles, pole_problems)
    if pole_problems:
        raise InvalidPoleSetError(pole_problems)
    poles = np.concatenate(triples)
    w1, w2 = (pm.polynomial_from_roots(t) for t in triples)  # Eq. IV.1.3 / E.2
    a, b, c, kd = linear_coefficients(theta2_eq, params)
    R, P = manipulator_factorisation(a, b, c, kd, kv)
    P_F, gamma1 = _decoupled_denominator(a, b, c, w1, w2)
    c1 = -np.prod(triples[0]).real  # Eq. D.2.7
    c2 = -np.prod(triples[1]).real  # Eq. D.2.8
    G = np.array([[-c * c1, b * c2], [b * c1, -a * c2]]) / (kv * gamma1)  # Eq. IV.1.10
    compensator = compensator_from_denominator(R, P, P_F, G, observer_poles, poles=poles)
    return ManipulatorDesign(theta2_eq=float(theta2_eq), kv=kv, coefficients=(a, b, c, kd), compensator=compensator,
                             poles=poles)


def sigma_from_numerators(compensator):
    """sigma0..sigma35 of Eq. IV.2.10: numerators of C1..C8 over |Q(s)|.

    Computed by polynomial arithmetic (adj Q(s) K(s), adj Q(s) H(s)) rather than from the
    formula list of Eq. IV.2.11, whose OCR is garbled.
    """
    numerator_K, numerator_H, _ = compensator.numerators()
    numerators = {"K": numerator_K, "H": numerator_H}
    sigma = []
    for _, which, row, column in _SIGMA_LAYOUT:
        coefficients = numerators[which][:, row, column]
        length = _SIGMA_DEGREES[which] + 1
        if np.any(np.abs(coefficients[length:]) > 1e-9 * max(1.0, np.max(np.abs(coefficients)))):
            raise DesignError(f"numerator of degree above {length - 1}: the structure is not the thesis'")
        padded = np.zeros(length)
        padded[: min(length, coefficients.size)] = coefficients[:length]
        sigma.extend(padded)
    return np.array(sigma)
