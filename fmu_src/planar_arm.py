"""PlanarArm: the nonlinear two-link arm with its stepper drives as an FMI 2.0 co-simulation slave.

Eqs. II.2.1-II.2.5 and II.3.3, integrated by classical RK4 (``plant_fmu.dynamics.make_rk4_stepper``)
in ``ceil(h / max_substep)`` equal substeps per communication step, with the drive angles integrated
exactly for the held or extrapolated input polynomial. With the default ``max_substep`` (chosen with
``plant_fmu.accuracy``) the angle error stays below 1e-6 rad per simulated second whatever the
communication step. Built by ``cosim.fmi.build`` with pythonfmu; module name unique across our FMUs.
"""
from math import isfinite

import armcosim_arm_common as arm
import armcosim_fmu_state as fmu_state
from plant_fmu.dynamics import TORQUE_MODELS, make_rk4_stepper, make_torque_function


class PlanarArm(arm.ArmSlave):
    MODEL_DESCRIPTION = (
        "Nonlinear two-link planar arm driven by two stepper motors (Doustmohammadi 1991, Ch. II); "
        "RK4 substeps inside each communication step. With PolePlacementController set "
        "input_extrapolation_order = 2 here and in the controller, and its u_path_extrapolation_order "
        "= 2 (see the controller's description); with a sampled controller that holds its output "
        "(DigitalPolePlacementController) keep the default 0."
    )
    VARIABLES = arm.planar_arm_variables()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._x = (0.0,) * 6
        self._advance = None

    def check_parameters(self, p):
        problems = []
        if p["torque_model"] not in (0, 1):
            problems.append(f"torque_model must be 0 (linear) or 1 (saturated), got {p['torque_model']!r}")
        if not p["max_substep"] > 0.0:
            problems.append(f"max_substep must be a finite number > 0 [s], got {p['max_substep']!r}")
        return problems

    def build_model(self, p, params):
        model = TORQUE_MODELS[p["torque_model"]]
        self._advance = make_rk4_stepper(params, torque_model=model)
        self._torques = make_torque_function(params, torque_model=model)
        self._max_substep = p["max_substep"]

    def reset_state(self):
        val, vr = self._val, self._vr
        th1, th2 = float(val[vr["theta1_0"]]), float(val[vr["theta2_0"]])
        self._x = (th1, th2, 0.0, 0.0, th1, th2)
        self._history.clear()

    def step(self, t, h):
        c = self.input_coefficients(t)
        n = len(c)
        try:
            x = self._advance(self._x, c[0:n:2], c[1:n:2], h, self._max_substep)
        except (ValueError, OverflowError) as error:  # math.cos of an angle grown to inf
            self._fail(f"fmi2DoStep: the arm's state diverged in the step from t = {t!r} s ({error}): "
                       "the loop is unstable")
        if not all(map(isfinite, x)):
            self._fail(f"fmi2DoStep: the arm's state is not finite after the step from t = {t!r} s: the loop "
                       "is unstable")
        self._x = x

    def absolute_state(self):
        return self._x

    def hidden_state(self):
        return {"x": list(self._x), "history": self._history.to_json()}

    def hidden_state_problems(self, data):
        return fmu_state.schema_problems(data, {"x": fmu_state.finite_numbers(6), "history": self._history.problems})

    def restore_hidden_state(self, data):
        self._x = tuple(float(v) for v in data["x"])
        self._history.restore(data["history"])
