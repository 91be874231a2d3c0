"""What the two plant FMUs (PlanarArm, PlanarArmLinear) share: interface, parameters, outputs.

Bundled as the top-level module ``armcosim_arm_common`` into both plant FMUs.

Interface (a contract with the master and the controller FMU): inputs ``u1``, ``u2`` [V]; outputs
``theta1``, ``theta2`` [rad, absolute: link 1 from the x axis, link 2 relative to link 1, Fig. II.3],
``omega1``, ``omega2`` [rad/s], ``tau1``, ``tau2`` [N.m], ``dtheta_e1``, ``dtheta_e2`` (the steppers'
electrical torque angles [rad]), ``x_tip``, ``y_tip`` [m] and ``slip``;
parameters ``theta1_0``, ``theta2_0`` (the arm starts at rest there with the drives aligned, zero
torque), the constants of Table II.1, ``input_extrapolation_order``, a subclass's own parameters and
last ``payload`` [kg] (a point mass at the tip of link 2, not in the thesis; the controller FMUs do
not have it: the controller is designed for the arm without it). No output depends directly on ``u``
(the drives integrate it, Fig. II.1).
"""

from __future__ import annotations

import armcosim_fmi_support as fmi
from plant_fmu.dynamics import make_torque_function, slipping, torque_angle
from plant_fmu.kinematics import forward_kinematics
from plant_fmu.parameters import PARAMETER_INFO, ArmParameters

#: ArmParameters fields that are FMU parameters: Table II.1's, then those added since (appended).
ARM_FIELDS = ("m1", "m2", "I1", "I2", "lc1", "lc2", "l1", "l2", "kf", "kv", "ktau", "tau_max", "payload")

#: The fields added after the first interface. Their parameters come after every other variable, so
#: the value references of the older variables (input_extrapolation_order and a subclass's extra
#: parameters included) stay what they were.
APPENDED_ARM_FIELDS = ("payload",)

_TABLE_FIELDS = tuple(name for name in ARM_FIELDS if name not in APPENDED_ARM_FIELDS)


_DEFAULTS = ArmParameters()


def arm_parameter_vars(fields=ARM_FIELDS):
    """Parameters for the given ArmParameters fields, defaults from Table II.1 (payload: 0)."""
    return [
        fmi.real_parameter(name, getattr(_DEFAULTS, name), PARAMETER_INFO[name][0], PARAMETER_INFO[name][1])
        for name in fields
    ]


def arm_description(name):
    """(unit, description) of an ArmParameters field."""
    return PARAMETER_INFO[name]


_ANGLES = ("theta1_0", "theta2_0")
_TIP = ("theta1_0", "theta2_0", "l1", "l2")


def plant_variables(extra_parameters=()):
    """The plant FMUs' variables: inputs, outputs, then parameters (value references in this order).

    The parameters: theta1_0, theta2_0, Table II.1's constants, input_extrapolation_order,
    ``extra_parameters``, then :data:`APPENDED_ARM_FIELDS` (payload).
    """
    return [
        fmi.real_input("u1", "V", "drive 1 input voltage; the drive angle follows x5' = kv u1 (Fig. II.1)"),
        fmi.real_input("u2", "V", "drive 2 input voltage; the drive angle follows x6' = kv u2 (Fig. II.1)"),
        fmi.real_output("theta1", "rad", "angle of link 1 from the x axis (absolute, Fig. II.3)",
                        initial_depends_on=("theta1_0",)),
        fmi.real_output("theta2", "rad", "angle of link 2 relative to link 1 (absolute, Fig. II.3)",
                        initial_depends_on=("theta2_0",)),
        fmi.real_output("omega1", "rad/s", "angular rate of joint 1, theta1'"),
        fmi.real_output("omega2", "rad/s", "angular rate of joint 2, theta2'"),
        fmi.real_output("tau1", "N.m", "stepper torque at joint 1 for the drive lag x5 - theta1 (Figs. II.1, II.2)"),
        fmi.real_output("tau2", "N.m", "stepper torque at joint 2 for the drive lag x6 - theta2 (Figs. II.1, II.2)"),
        fmi.real_output("dtheta_e1", "rad", "electrical torque angle of stepper 1, (pi/4) ktau (x5 - theta1) / "
                        "tau_max: 45 deg(el) at the end of the linear range (Fig. II.2)"),
        fmi.real_output("dtheta_e2", "rad", "electrical torque angle of stepper 2, (pi/4) ktau (x6 - theta2) / "
                        "tau_max (Fig. II.2)"),
        fmi.real_output("x_tip", "m", "x coordinate of the tip of link 2 (Fig. II.3)", initial_depends_on=_TIP),
        fmi.real_output("y_tip", "m", "y coordinate of the tip of link 2 (Fig. II.3)", initial_depends_on=_TIP),
        fmi.boolean_output(
            "slip",
            "true while a stepper is outside its linear range, |dtheta_e1| or |dtheta_e2| > 45 deg(el) "
            "(Fig. II.2: the thesis' slip criterion)",
        ),
        fmi.real_parameter("theta1_0", 0.0, "rad",
                           "initial angle of link 1; the arm starts at rest with drive 1 aligned (zero torque)"),
        fmi.real_parameter("theta2_0", 0.0, "rad",
                           "initial angle of link 2 relative to link 1; at rest, drive 2 aligned (zero torque)"),
        *arm_parameter_vars(_TABLE_FIELDS),
        fmi.integer_parameter(
            "input_extrapolation_order", 0,
            "how u1, u2 are applied over a communication step: 0 held (FMI's default), 1 linear, "
            "2 quadratic extrapolation through the values at the last 2 or 3 communication points "
            "(lower order while fewer points exist)",
            min=0, max=2,
        ),
        *extra_parameters,
        *arm_parameter_vars(APPENDED_ARM_FIELDS),
    ]


class ArmSlave(fmi.CosimSlave):
    """Common part of the plant slaves. Subclasses implement ``build_model``, ``step`` and
    ``absolute_state`` (the state of Eq. II.3.2 in absolute coordinates); ``build_model`` may set
    ``self._torques`` to another torque model (plant_fmu.dynamics.make_torque_function)."""

    DEFAULT_EXPERIMENT = (0.0, 6.0, 2.5e-4)
    LAZY_OUTPUTS = ("x_tip", "y_tip")  # forward_kinematics costs ~2 us; computed only when read

    @classmethod
    def prepare_class(cls):
        vr = cls._vr
        cls._vr_u = (vr["u1"], vr["u2"])
        cls._vr_out = tuple(vr[n] for n in ("theta1", "theta2", "omega1", "omega2", "tau1", "tau2",
                                            "dtheta_e1", "dtheta_e2", "slip"))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._history = fmi.InputHistory(2, 0)
        self._params = None

    def build(self, p):
        problems = []
        order = p["input_extrapolation_order"]
        if order not in (0, 1, 2):
            problems.append(f"input_extrapolation_order must be 0, 1 or 2, got {order!r}")
        try:
            params = ArmParameters(**{name: p[name] for name in ARM_FIELDS})
        except ValueError as error:
            problems.extend(getattr(error, "problems", [str(error)]))
            params = None
        problems.extend(self.check_parameters(p))
        if problems:
            raise fmi.FmuError(problems)
        self._params = params
        self._history = fmi.InputHistory(2, order)
        self._torques = make_torque_function(params, "linear")  # a subclass may choose another model
        self.build_model(p, params)

    def check_parameters(self, p):
        """Extra parameter problems of a subclass (list of str)."""
        return []

    def input_coefficients(self, t):
        """Record u at t and return its coefficient list over the step (see InputHistory)."""
        val = self._val
        vu1, vu2 = self._vr_u
        return self._history.push_coefficients(t, (val[vu1], val[vu2]))

    def compute_outputs(self):
        x = self.absolute_state()
        th1, th2, w1, w2, x5, x6 = x
        tau1, tau2 = self._torques(x)
        params = self._params
        angle1, angle2 = torque_angle(x5 - th1, params), torque_angle(x6 - th2, params)
        slip = slipping(angle1) or slipping(angle2)
        val = self._val
        for vr, value in zip(self._vr_out, (th1, th2, w1, w2, tau1, tau2, angle1, angle2, slip)):
            val[vr] = value

    def compute_lazy_outputs(self):
        val, vr = self._val, self._vr
        x_tip, y_tip = forward_kinematics(val[vr["theta1"]], val[vr["theta2"]], self._params)
        val[vr["x_tip"]] = float(x_tip)
        val[vr["y_tip"]] = float(y_tip)
