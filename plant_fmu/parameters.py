"""Physical constants of the planar arm, its stepper motors and drives (Table II.1).

All values are SI. The thesis prints the friction coefficient's unit as N.m.s^2/rad^2 (Table II.1);
it enters Eq. A.2.12 as ``k_f * theta'``, so its unit is N.m.s/rad.

One constant is not in the thesis: ``payload``, a point mass at the tip of link 2 (the robustness
study Ch. VI recommends). It enters the model only through k1, k2, k3 (Eq. II.2.2 extended, see
:attr:`ArmParameters.k1`); its default 0 is the thesis' arm, with every number unchanged.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

from plant_fmu.errors import InvalidParameterError

# name -> (unit, may it be zero?)
_UNITS = {
    "m1": ("kg", False),
    "m2": ("kg", False),
    "I1": ("kg.m^2", False),
    "I2": ("kg.m^2", False),
    "lc1": ("m", False),
    "lc2": ("m", False),
    "l1": ("m", False),
    "l2": ("m", False),
    "kf": ("N.m.s/rad", True),
    "kv": ("rad/(V.s)", False),
    "ktau": ("N.m/rad", False),
    "tau_max": ("N.m", False),
    "payload": ("kg", True),
}

#: The largest payload, in multiples of the links' mass m1 + m2 (81.56 kg for Table II.1). Real
#: manipulators carry less than their own mass; at ten times it, the arm stretched, the payload's
#: inertia about joint 1 is 31 times the bare arm's (57.5 against 1.87 kg.m^2) and the steppers'
#: 4.3 N.m accelerate it by 0.07 rad/s^2: more is a typing error, not a payload of this arm.
MAX_PAYLOAD_RATIO = 10.0
#: The fields that may be zero (the others must be > 0); every field must be finite and not negative.
#: The FMUs' bounds come from here (:meth:`ArmParameters.validate` applies the same rule).
ZERO_ALLOWED = tuple(name for name, (_, zero_ok) in _UNITS.items() if zero_ok)

#: Unit (as FMI model descriptions write it) and description of every field, for the FMUs.
PARAMETER_INFO = {
    "m1": ("kg", "mass of link 1 (Table II.1)"),
    "m2": ("kg", "mass of link 2 (Table II.1)"),
    "I1": ("kg.m2", "moment of inertia of link 1 about its centre of mass (Table II.1)"),
    "I2": ("kg.m2", "moment of inertia of link 2 about its centre of mass (Table II.1)"),
    "lc1": ("m", "distance from joint 1 to the centre of mass of link 1 (Table II.1)"),
    "lc2": ("m", "distance from joint 2 to the centre of mass of link 2 (Table II.1)"),
    "l1": ("m", "length of link 1, joint 1 to joint 2 (Table II.1)"),
    "l2": ("m", "length of link 2, joint 2 to the tip (Table II.1)"),
    "kf": ("N.m.s/rad", "viscous friction coefficient of each joint (Table II.1, Eq. II.2.1)"),
    "kv": ("rad/(V.s)", "drive constant: drive angle rate per input volt, x5' = kv u1 (Fig. II.1)"),
    "ktau": ("N.m/rad", "stepper stiffness at the joint: tau1 = ktau (x5 - theta1) (Fig. II.1)"),
    "tau_max": ("N.m", "joint torque at the end of the stepper's linear range, 45 electrical deg (Fig. II.2)"),
    "payload": ("kg", "point mass at the tip of link 2 (end effector), not in the thesis: Ch. VI's recommended "
                "robustness study"),
}


@dataclass(frozen=True)
class ArmParameters:
    """Constants of the two-link arm with its stepper drives (Table II.1, Figs. II.1-II.3).

    Parameters
    ----------
    m1, m2 : float
        Link masses [kg].
    I1, I2 : float
        Moments of inertia of each link about its own centre of mass [kg.m^2].
    lc1, lc2 : float
        Distance from a link's joint to its centre of mass [m] (the barred L of Fig. II.3).
    l1, l2 : float
        Link lengths, joint to joint / joint to tip [m].
    kf : float
        Viscous friction coefficient of each joint [N.m.s/rad] (Eq. A.2.13). Zero is allowed
        (a friction-free arm, useful for energy checks); negative is not.
    kv : float
        Drive constant: drive angle rate per input volt [rad/(V.s)] (Fig. II.1, x5' = kv u1).
    ktau : float
        Stepper stiffness seen at the joint [N.m/rad]: tau_i = ktau (x_{i+4} - theta_i).
    tau_max : float
        Joint torque at the end of the stepper's linear range, 45 electrical degrees [N.m]
        (Section V: 0.63 N.m at the motor times the gear ratio 6.9 gives 4.3 N.m).
    payload : float
        Point mass at the tip of link 2, at distance ``l2`` from joint 2 [kg]; not in the thesis
        (Ch. VI recommends a study of the controller's robustness to it). Zero (the default: the
        thesis' arm) is allowed; negative is not. It changes k1, k2, k3 only.

    Raises
    ------
    InvalidParameterError
        If any constant is not a finite real number, or is non-positive (``kf``, ``payload``:
        negative). Every offending constant is listed, by name, with the value that came.

    Examples
    --------
    >>> p = ArmParameters()
    >>> round(p.k1, 7)
    0.3234336
    >>> ArmParameters(m1=-1.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    plant_fmu.errors.InvalidParameterError: m1 must be a finite number > 0 [kg], got -1.0
    >>> round(ArmParameters(payload=1.0).k3 - p.k3, 12)  # + payload l2^2
    0.1764
    """

    m1: float = 3.343
    m2: float = 4.813
    I1: float = 0.073
    I2: float = 0.156
    lc1: float = 0.084
    lc2: float = 0.16
    l1: float = 0.42
    l2: float = 0.42
    kf: float = 0.2
    kv: float = 34.2
    ktau: float = 949.2
    tau_max: float = 4.3
    payload: float = 0.0

    def __post_init__(self):
        # Coerce ints and numpy scalars to float; leave anything else for validate() to report.
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, numbers.Real) and not isinstance(value, bool):
                object.__setattr__(self, f.name, float(value))
        self.validate()

    def validate(self):
        """Check every constant and raise once, listing all problems.

        Returns
        -------
        None

        Raises
        ------
        InvalidParameterError
            Naming each constant that is not a finite real number or not positive (``kf``,
            ``payload``: not non-negative), with its unit and the value that came.

        Examples
        --------
        >>> ArmParameters().validate()
        """
        problems = []
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            unit, zero_ok = _UNITS[f.name]
            bound = ">= 0" if zero_ok else "> 0"
            if not isinstance(value, float) or not math.isfinite(value) or (
                value < 0.0 if zero_ok else value <= 0.0
            ):
                problems.append(f"{f.name} must be a finite number {bound} [{unit}], got {value!r}")
        masses_valid = not any(p.startswith(("m1 ", "m2 ", "payload ")) for p in problems)
        if masses_valid and self.payload > self.max_payload:
            problems.append(f"payload must be at most {MAX_PAYLOAD_RATIO:g} (m1 + m2) = {self.max_payload:g} kg, "
                            f"got {self.payload!r}")
        if problems:
            raise InvalidParameterError(problems)

    @property
    def max_payload(self):
        """The largest payload [kg] the model takes: ``MAX_PAYLOAD_RATIO * (m1 + m2)``."""
        return MAX_PAYLOAD_RATIO * (self.m1 + self.m2)

    def replace(self, **changes):
        """Return a copy with some constants changed (validated again).

        Parameters
        ----------
        **changes : float
            New values, by field name.

        Returns
        -------
        ArmParameters
            The modified copy.

        Raises
        ------
        InvalidParameterError
            If a name is not a field (all unknown names listed), or a new value is invalid.

        Examples
        --------
        >>> ArmParameters().replace(kf=0.0).kf
        0.0
        """
        unknown = sorted(set(changes) - set(_UNITS))
        if unknown:
            raise InvalidParameterError(
                [f"unknown parameter {name!r} (allowed: {', '.join(_UNITS)})" for name in unknown]
            )
        return dataclasses.replace(self, **changes)

    def as_tuple(self):
        """All constants as a plain tuple, in field order (cheap, for inner loops).

        Returns
        -------
        tuple of float
            ``(m1, m2, I1, I2, lc1, lc2, l1, l2, kf, kv, ktau, tau_max, payload)``.

        Examples
        --------
        >>> ArmParameters().as_tuple()[-2:]
        (4.3, 0.0)
        """
        return dataclasses.astuple(self)

    # Eq. II.2.2 (= A.2.9), link 2 carrying the point mass ``payload`` at its tip. The tip is at
    # l1 (cos q1, sin q1) + l2 (cos(q1 + q2), sin(q1 + q2)) (Eq. A.2.2 with lc2 -> l2); its kinetic
    # energy is (payload / 2) [l1^2 q1'^2 + l2^2 (q1' + q2')^2 + 2 l1 l2 cos q2 q1' (q1' + q2')],
    # link 2's (Eq. A.2.3) with m2 -> payload, lc2 -> l2, I2 -> 0. It adds payload (l1^2 + l2^2 +
    # 2 l1 l2 cos q2), payload (l2^2 + l1 l2 cos q2), payload l2^2 to a1, a2, k3 of Eq. II.2.4, hence
    # the terms below. The payload terms are added last, so that payload = 0 leaves every constant
    # bit for bit as the thesis' (x + 0.0 == x).
    @property
    def k1(self):
        """k1 = l1 (m2 lc2 + payload l2) [kg.m^2] (Eq. II.2.2; the payload term is ours)."""
        return self.m2 * self.l1 * self.lc2 + self.payload * self.l1 * self.l2

    @property
    def k2(self):
        """k2 = I1 + I2 + m1 lc1^2 + m2 (l1^2 + lc2^2) + payload (l1^2 + l2^2) [kg.m^2] (Eq. II.2.2).

        The payload term is ours (see the comment above k1).
        """
        return (
            self.I1
            + self.I2
            + self.m1 * self.lc1**2
            + self.m2 * (self.l1**2 + self.lc2**2)
        ) + self.payload * (self.l1**2 + self.l2**2)

    @property
    def k3(self):
        """k3 = I2 + m2 lc2^2 + payload l2^2 [kg.m^2] (Eq. II.2.2; the payload term is ours)."""
        return self.I2 + self.m2 * self.lc2**2 + self.payload * self.l2**2


#: The laboratory arm of Table II.1 (kv = 34.2 rad/(V.s): Tables V.1, V.6, V.7 were made with it;
#: Tables V.2-V.5 evidently with kv = 0.684: cosim/thesis/data/README.md, kv).
TABLE_II_1 = ArmParameters()
