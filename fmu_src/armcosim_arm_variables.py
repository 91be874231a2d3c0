"""The variable tables of the arm's FMUs: PlanarArm, PlanarArmLinear (pythonfmu) and PlanarArmC (native C).

Bundled as the top-level module ``armcosim_arm_variables`` into the pythonfmu plant FMUs, and imported
as ``fmu_src.armcosim_arm_variables`` by ``cosim.fmi.build`` for PlanarArmC: one table, so that the
native arm has PlanarArm's variables, value references, units, parameters and defaults exactly, and its
modelDescription.xml and C header are generated from it.

Interface (a contract with the master and the controller FMU): inputs ``u1``, ``u2`` [V]; outputs
``theta1``, ``theta2`` [rad, absolute: link 1 from the x axis, link 2 relative to link 1, Fig. II.3],
``omega1``, ``omega2`` [rad/s], ``tau1``, ``tau2`` [N.m], ``dtheta_e1``, ``dtheta_e2`` (the steppers'
electrical torque angles [rad]), ``x_tip``, ``y_tip`` [m] and ``slip``; parameters ``theta1_0``,
``theta2_0`` (the arm starts at rest there with the drives aligned, zero torque), the constants of
Table II.1, ``input_extrapolation_order``, a model's own parameters and last ``payload`` [kg] (a point
mass at the tip of link 2, not in the thesis). No output depends directly on ``u`` (the drives
integrate it, Fig. II.1).

Examples
--------
>>> [v.name for v in planar_arm_variables()][:4]
['u1', 'u2', 'theta1', 'theta2']
>>> [v.name for v in planar_arm_c_variables()][-3:]
['der(omega2)', 'der(x5)', 'der(x6)']
"""
from __future__ import annotations

try:  # bundled into the pythonfmu FMUs as a top-level module
    import armcosim_model_description as md
except ImportError:  # imported from the package (cosim.fmi.build)
    from fmu_src import armcosim_model_description as md

from plant_fmu.dynamics import DEFAULT_MAX_SUBSTEP
from plant_fmu.parameters import MAX_PAYLOAD_RATIO, PARAMETER_INFO, ZERO_ALLOWED, ArmParameters

__all__ = [
    "ARM_FIELDS",
    "APPENDED_ARM_FIELDS",
    "arm_parameter_vars",
    "arm_description",
    "plant_variables",
    "planar_arm_variables",
    "planar_arm_c_variables",
    "ARM_STATES",
    "PLANAR_ARM_C_DESCRIPTION",
    "PLANAR_ARM_C_LOG_CATEGORIES",
    "PLANAR_ARM_C_CONSTANTS",
    "DEFAULT_EXPERIMENT",
]

#: ArmParameters fields that are FMU parameters: Table II.1's, then those added since (appended).
ARM_FIELDS = ("m1", "m2", "I1", "I2", "lc1", "lc2", "l1", "l2", "kf", "kv", "ktau", "tau_max", "payload")

#: The fields added after the first interface. Their parameters come after every other variable, so
#: the value references of the older variables (input_extrapolation_order and a model's extra
#: parameters included) stay what they were.
APPENDED_ARM_FIELDS = ("payload",)

_TABLE_FIELDS = tuple(name for name in ARM_FIELDS if name not in APPENDED_ARM_FIELDS)

#: The continuous states of Eq. II.3.2, in the order of PlanarArmC's state vector (Model Exchange).
ARM_STATES = ("theta1", "theta2", "omega1", "omega2", "x5", "x6")

_DEFAULTS = ArmParameters()


def _bounds(name):
    """What ArmParameters accepts for a field: > 0, or >= 0 where zero is allowed."""
    return md.Bounds(lower=0.0, lower_strict=name not in ZERO_ALLOWED)


def arm_parameter_vars(fields=ARM_FIELDS):
    """Parameters for the given ArmParameters fields, defaults from Table II.1 (payload: 0)."""
    return [
        md.real_parameter(name, getattr(_DEFAULTS, name), PARAMETER_INFO[name][0], PARAMETER_INFO[name][1],
                          bounds=_bounds(name))
        for name in fields
    ]


def arm_description(name):
    """(unit, description) of an ArmParameters field."""
    return PARAMETER_INFO[name]


_TIP = ("theta1_0", "theta2_0", "l1", "l2")


def plant_variables(extra_parameters=(), state_dependencies=False):
    """The plant FMUs' variables: inputs, outputs, then parameters (value references in this order).

    The parameters: theta1_0, theta2_0, Table II.1's constants, input_extrapolation_order,
    ``extra_parameters``, then :data:`APPENDED_ARM_FIELDS` (payload). ``state_dependencies``: the
    outputs name the continuous states they are computed from (Model Exchange, where the states are
    knowns); a co-simulation FMU's outputs depend on no input.
    """
    def on(*states):
        return states if state_dependencies else ()

    return [
        md.real_input("u1", "V", "drive 1 input voltage; the drive angle follows x5' = kv u1 (Fig. II.1)"),
        md.real_input("u2", "V", "drive 2 input voltage; the drive angle follows x6' = kv u2 (Fig. II.1)"),
        md.real_output("theta1", "rad", "angle of link 1 from the x axis (absolute, Fig. II.3)",
                       initial_depends_on=("theta1_0",)),
        md.real_output("theta2", "rad", "angle of link 2 relative to link 1 (absolute, Fig. II.3)",
                       initial_depends_on=("theta2_0",)),
        md.real_output("omega1", "rad/s", "angular rate of joint 1, theta1'"),
        md.real_output("omega2", "rad/s", "angular rate of joint 2, theta2'"),
        md.real_output("tau1", "N.m", "stepper torque at joint 1 for the drive lag x5 - theta1 (Figs. II.1, II.2)",
                       depends_on=on("theta1", "x5")),
        md.real_output("tau2", "N.m", "stepper torque at joint 2 for the drive lag x6 - theta2 (Figs. II.1, II.2)",
                       depends_on=on("theta2", "x6")),
        md.real_output("dtheta_e1", "rad", "electrical torque angle of stepper 1, (pi/4) ktau (x5 - theta1) / "
                       "tau_max: 45 deg(el) at the end of the linear range (Fig. II.2)", depends_on=on("theta1", "x5")),
        md.real_output("dtheta_e2", "rad", "electrical torque angle of stepper 2, (pi/4) ktau (x6 - theta2) / "
                       "tau_max (Fig. II.2)", depends_on=on("theta2", "x6")),
        md.real_output("x_tip", "m", "x coordinate of the tip of link 2 (Fig. II.3)", initial_depends_on=_TIP,
                       depends_on=on("theta1", "theta2")),
        md.real_output("y_tip", "m", "y coordinate of the tip of link 2 (Fig. II.3)", initial_depends_on=_TIP,
                       depends_on=on("theta1", "theta2")),
        md.boolean_output(
            "slip",
            "true while a stepper is outside its linear range, |dtheta_e1| or |dtheta_e2| > 45 deg(el) "
            "(Fig. II.2: the thesis' slip criterion)",
            depends_on=on("theta1", "theta2", "x5", "x6"),
        ),
        md.real_parameter("theta1_0", 0.0, "rad",
                          "initial angle of link 1; the arm starts at rest with drive 1 aligned (zero torque)"),
        md.real_parameter("theta2_0", 0.0, "rad",
                          "initial angle of link 2 relative to link 1; at rest, drive 2 aligned (zero torque)"),
        *arm_parameter_vars(_TABLE_FIELDS),
        md.integer_parameter(
            "input_extrapolation_order", 0,
            "how u1, u2 are applied over a communication step: 0 held (FMI's default), 1 linear, "
            "2 quadratic extrapolation through the values at the last 2 or 3 communication points "
            "(lower order while fewer points exist)",
            min=0, max=2,
        ),
        *extra_parameters,
        *arm_parameter_vars(APPENDED_ARM_FIELDS),
    ]


def _nonlinear_parameters():
    return (
        md.real_parameter(
            "max_substep", DEFAULT_MAX_SUBSTEP, "s",
            "largest RK4 substep inside a communication step; the default keeps the angle error "
            "below 1e-6 rad per simulated second",
            min=0.0, bounds=md.Bounds(lower=0.0, lower_strict=True),
        ),
        md.integer_parameter(
            "torque_model", 0,
            "stepper torque-angle characteristic (Fig. II.2): 0 linear spring ktau (x5 - theta1), "
            "the thesis' model; 1 saturated at +-tau_max",
            min=0, max=1,
        ),
    )


def planar_arm_variables(state_dependencies=False):
    """PlanarArm's variables: :func:`plant_variables` with max_substep and torque_model."""
    return plant_variables(_nonlinear_parameters(), state_dependencies=state_dependencies)


def planar_arm_c_variables():
    """PlanarArmC's variables: PlanarArm's (same value references), then what Model Exchange adds.

    The drive angles x5, x6 (states that are not outputs) and the six state derivatives, appended so
    that every variable PlanarArm has keeps its value reference.
    """
    states = ARM_STATES
    arm = ("theta1", "theta2", "omega1", "omega2", "x5", "x6")
    return planar_arm_variables(state_dependencies=True) + [
        md.real_local("x5", "rad", "drive angle 1 seen at joint 1 (state x5 of Eq. II.3.2); starts at theta1_0",
                      initial_depends_on=("theta1_0",)),
        md.real_local("x6", "rad", "drive angle 2 seen at joint 2 (state x6 of Eq. II.3.2); starts at theta2_0",
                      initial_depends_on=("theta2_0",)),
        md.real_local("der(theta1)", "rad/s", "theta1' = omega1 (Eq. II.3.3)", derivative=states[0],
                      depends_on=("omega1",)),
        md.real_local("der(theta2)", "rad/s", "theta2' = omega2 (Eq. II.3.3)", derivative=states[1],
                      depends_on=("omega2",)),
        md.real_local("der(omega1)", "rad/s2", "theta1'' (Eqs. II.2.5, II.3.3)", derivative=states[2], depends_on=arm),
        md.real_local("der(omega2)", "rad/s2", "theta2'' (Eqs. II.2.5, II.3.3)", derivative=states[3], depends_on=arm),
        md.real_local("der(x5)", "rad/s", "x5' = kv u1 (Fig. II.1)", derivative=states[4], depends_on=("u1",)),
        md.real_local("der(x6)", "rad/s", "x6' = kv u2 (Fig. II.1)", derivative=states[5], depends_on=("u2",)),
    ]


#: PlanarArmC's model description text.
PLANAR_ARM_C_DESCRIPTION = (
    "Nonlinear two-link planar arm driven by two stepper motors (Doustmohammadi 1991, Ch. II), native C: "
    "PlanarArm's variables, parameters and equations. Co-Simulation: RK4 substeps inside each communication "
    "step, the drive angles exact for the held or extrapolated input (input_extrapolation_order). Model "
    "Exchange: the six states theta1, theta2, omega1, omega2, x5, x6 and four event indicators where a "
    "stepper's torque reaches +-tau_max (the kink of the saturated law and the slip criterion). Bad values "
    "return fmi2Error with a logged message."
)
#: The log categories of PlanarArmC (those of the native C layer).
PLANAR_ARM_C_LOG_CATEGORIES = (
    ("logStatusError", "fmi2Error: a refused call (bad value, bad step, call in the wrong state); always on"),
    ("logStatusDiscard", "fmi2Discard: status information that is not available"),
    ("logEvents", "Model Exchange: a stepper leaving or re-entering its linear range (slip)"),
)
#: Numbers planar_arm.c shares with plant_fmu (written into its model_config.h as MODEL_<name>): the
#: largest payload in multiples of m1 + m2 (ArmParameters.validate applies the same bound).
PLANAR_ARM_C_CONSTANTS = {"MAX_PAYLOAD_RATIO": MAX_PAYLOAD_RATIO}
#: PlanarArm's DefaultExperiment (start, stop, step).
DEFAULT_EXPERIMENT = (0.0, 6.0, 2.5e-4)
