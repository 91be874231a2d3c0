"""What the two pythonfmu plant FMUs (PlanarArm, PlanarArmLinear) share: the slave's outputs and parameters.

Bundled as the top-level module ``armcosim_arm_common`` into both plant FMUs. Their variable tables
(interface, parameters, defaults) are ``armcosim_arm_variables``', which the native PlanarArmC shares.
"""

from __future__ import annotations

import armcosim_fmi_support as fmi
from armcosim_arm_variables import (  # noqa: F401 - the tables, for the slave scripts
    APPENDED_ARM_FIELDS,
    ARM_FIELDS,
    arm_description,
    arm_parameter_vars,
    plant_variables,
    planar_arm_variables,
)
from controller_fmu.input_history import InputHistory
from plant_fmu.dynamics import make_torque_function, slipping, torque_angle
from plant_fmu.kinematics import forward_kinematics
from plant_fmu.parameters import ArmParameters

__all__ = ["ArmSlave", "ARM_FIELDS", "APPENDED_ARM_FIELDS", "arm_description", "arm_parameter_vars",
           "plant_variables", "planar_arm_variables"]


class ArmSlave(fmi.CosimSlave):
    """Common part of the plant slaves. Subclasses implement ``build_model``, ``step`` and
    ``absolute_state`` (the state of Eq. II.3.2 in absolute coordinates); ``build_model`` may set
    ``self._torques`` to another torque model (plant_fmu.dynamics.make_torque_function)."""

    DEFAULT_EXPERIMENT = (0.0, 6.0, 2.5e-4)
    LAZY_OUTPUTS = ("x_tip", "y_tip")  # forward_kinematics costs more than the rest; computed only when read

    @classmethod
    def prepare_class(cls):
        vr = cls._vr
        cls._vr_u = (vr["u1"], vr["u2"])
        cls._vr_out = tuple(vr[n] for n in ("theta1", "theta2", "omega1", "omega2", "tau1", "tau2",
                                            "dtheta_e1", "dtheta_e2", "slip"))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._history = InputHistory(2, 0)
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
        self._history = InputHistory(2, order)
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
