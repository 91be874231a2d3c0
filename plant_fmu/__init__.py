"""Nonlinear model of the two-link planar arm with its stepper drives (Doustmohammadi 1991, Ch. II).

Pure Python/numpy math for the plant FMU, nothing about FMI:

* :mod:`plant_fmu.parameters` - :class:`ArmParameters`, Table II.1 (:data:`TABLE_II_1`), k1..k3;
* :mod:`plant_fmu.dynamics` - Eq. II.3.3 (:func:`state_derivative`), stepper torques, and the fast
  plain-float RK4 stepper of the FMU (:func:`make_rk4_stepper`, :data:`DEFAULT_MAX_SUBSTEP`);
* :mod:`plant_fmu.linearization` - A, B, C, D of Eqs. II.3.8-II.3.12 / B.24-B.25;
* :mod:`plant_fmu.kinematics` - tip kinematics and the straight-line task of Figs. V.16/V.17;
* :mod:`plant_fmu.accuracy` - ``python -m plant_fmu.accuracy`` measures the stepper.

SI units throughout; state ``[theta1, theta2, omega1, omega2, x5, x6]`` (Eq. II.3.2).

Examples
--------
>>> from plant_fmu import TABLE_II_1, linearize
>>> A, B, C, D = linearize(0.0, 0.0, TABLE_II_1)
>>> A.shape
(6, 6)
"""

from plant_fmu.dynamics import (
    DEFAULT_MAX_SUBSTEP,
    KINK_REFINEMENT,
    NUMBER_OF_STATES,
    STATE_NAMES,
    STATE_UNITS,
    TORQUE_MODELS,
    electrical_torque_angle,
    joint_accelerations,
    joint_torques,
    make_rk4_stepper,
    make_torque_function,
    mass_matrix,
    state_derivative,
)
from plant_fmu.errors import InvalidParameterError
from plant_fmu.kinematics import (
    THESIS_LINE,
    THESIS_LINE_DURATIONS,
    THESIS_LINE_EQUILIBRIUM,
    forward_kinematics,
    inverse_kinematics,
    straight_line_trajectory,
)
from plant_fmu.linearization import linear_coefficients, linearize
from plant_fmu.parameters import TABLE_II_1, ArmParameters

__all__ = [
    "ArmParameters",
    "DEFAULT_MAX_SUBSTEP",
    "InvalidParameterError",
    "KINK_REFINEMENT",
    "NUMBER_OF_STATES",
    "STATE_NAMES",
    "STATE_UNITS",
    "TABLE_II_1",
    "THESIS_LINE",
    "THESIS_LINE_DURATIONS",
    "THESIS_LINE_EQUILIBRIUM",
    "TORQUE_MODELS",
    "electrical_torque_angle",
    "forward_kinematics",
    "inverse_kinematics",
    "joint_accelerations",
    "joint_torques",
    "linear_coefficients",
    "linearize",
    "make_rk4_stepper",
    "make_torque_function",
    "mass_matrix",
    "state_derivative",
    "straight_line_trajectory",
]
