"""Linearised arm model about an equilibrium (Eqs. II.3.6-II.3.12, Appendix B).

At an equilibrium (Eq. B.23) the arm is at rest, the drives are aligned with the joints and the
inputs are zero: ``x3 = x4 = 0``, ``x5 = x1``, ``x6 = x2``, ``u = 0``. Every ``theta1_eq``,
``theta2_eq`` is an equilibrium (the arm moves in a horizontal plane, no gravity).

Differentiating Eq. B.4 (B.11-B.22) and evaluating at B.23, where ``H2 = H3 = 0`` and all rates vanish,
leaves only the stiffness and friction terms::

    a31 =  a     a32 =  b     a33 = kd a   a34 = kd b   a35 = -a   a36 = -b
    a41 =  b     a42 =  c     a43 = kd b   a44 = kd c   a45 = -b   a46 = -c

with a, b, c, kd of Eq. II.3.9 / B.25. (The OCR of B.14 prints ``k1 (k3 + k1 cos x2)`` where
``kf (k3 + k1 cos x2)`` is meant, and B.18 is garbled; the values above are what the derivatives give,
and tests/plant_fmu/test_linearization.py checks them against a complex-step Jacobian.)
"""

from __future__ import annotations

import math

import numpy as np

from plant_fmu.errors import InvalidParameterError
from plant_fmu.parameters import TABLE_II_1


def _check_angle(value, name, problems):
    try:
        value = float(value)
    except (TypeError, ValueError):
        problems.append(f"{name} must be a finite angle [rad], got {value!r}")
        return 0.0
    if not math.isfinite(value):
        problems.append(f"{name} must be a finite angle [rad], got {value!r}")
    return value


def linear_coefficients(theta2_eq, params=TABLE_II_1):
    """Coefficients a, b, c, kd of the linearised arm, Eq. II.3.9 / B.25.

    Parameters
    ----------
    theta2_eq : float
        Elbow angle of the equilibrium [rad].
    params : ArmParameters, optional
        Arm constants (default Table II.1).

    Returns
    -------
    (float, float, float, float)
        ``a = -k3 ktau H1``, ``b = (k1 cos theta2 + k3) ktau H1``,
        ``c = -(2 k1 cos theta2 + k2) ktau H1`` [1/s^2] and ``kd = kf / ktau`` [s], with
        ``H1 = [k2 k3 - k3^2 - k1^2 cos^2 theta2]^-1`` [1/(kg.m^2)^2], the inverse of the
        determinant of Eq. II.2.6.

    Raises
    ------
    InvalidParameterError
        If ``theta2_eq`` is not a finite number.

    Examples
    --------
    >>> a, b, c, kd = linear_coefficients(0.0)
    >>> a < 0 < b and c < 0 and a * c - b * b > 0
    True
    """
    problems = []
    theta2_eq = _check_angle(theta2_eq, "theta2_eq", problems)
    if problems:
        raise InvalidParameterError(problems)
    k1, k2, k3, ktau = params.k1, params.k2, params.k3, params.ktau
    cos2 = math.cos(theta2_eq)
    h1 = 1.0 / (k2 * k3 - k3 * k3 - k1 * k1 * cos2 * cos2)  # Eq. II.3.9: H1 = [a1 k3 - a2^2]^-1
    a = -k3 * ktau * h1  # Eq. II.3.9 / B.25
    b = (k1 * cos2 + k3) * ktau * h1
    c = -(2.0 * k1 * cos2 + k2) * ktau * h1
    kd = params.kf / ktau
    return a, b, c, kd


def linearize(theta1_eq, theta2_eq, params=TABLE_II_1):
    """State-space matrices of the arm linearised about ``(theta1_eq, theta2_eq)``, Eq. II.3.6.

    The result does not depend on ``theta1_eq`` (Appendix B: the arm is rotationally symmetric about
    joint 1); it is accepted (and checked) so that callers name the full equilibrium.

    Parameters
    ----------
    theta1_eq, theta2_eq : float
        Equilibrium joint angles [rad].
    params : ArmParameters, optional
        Arm constants (default Table II.1).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray, numpy.ndarray)
        ``A`` (6, 6) (Eq. II.3.8 / B.24), ``B`` (6, 2) ``= kv [0 0; 0 0; 0 0; 0 0; 1 0; 0 1]``
        (Eq. II.3.10; Eq. B.8 misprints the factor as 1/kv), ``C`` (2, 6) (Eq. II.3.11) and ``D``
        (2, 2) zeros (Eq. II.3.12). Deviations from the equilibrium: ``dx' = A dx + B du``.

    Raises
    ------
    InvalidParameterError
        If an angle is not a finite number (both checked, all problems listed).

    Examples
    --------
    >>> A, B, C, D = linearize(0.0, 0.0)
    >>> A.shape, B.shape, C.shape, D.shape
    ((6, 6), (6, 2), (2, 6), (2, 2))
    >>> float(B[4, 0])
    34.2
    """
    problems = []
    _check_angle(theta1_eq, "theta1_eq", problems)
    theta2_eq = _check_angle(theta2_eq, "theta2_eq", problems)
    if problems:
        raise InvalidParameterError(problems)
    a, b, c, kd = linear_coefficients(theta2_eq, params)
    A = np.array(  # Eq. II.3.8 (B.24), from B.11-B.22 at B.23
        [
            [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
            [a, b, kd * a, kd * b, -a, -b],
            [b, c, kd * b, kd * c, -b, -c],
            [0.0] * 6,
            [0.0] * 6,
        ]
    )
    B = params.kv * np.array(  # Eq. II.3.10
        [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    )
    C = np.array([[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]])  # Eq. II.3.11
    D = np.zeros((2, 2))  # Eq. II.3.12
    return A, B, C, D
