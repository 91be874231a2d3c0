"""PlanarArmLinear: the arm linearised at its initial angles (Eqs. II.3.6-II.3.12) as an FMI 2.0 slave.

Same interface as PlanarArm. The state deviation from the equilibrium (theta1_0, theta2_0, at rest,
drives aligned) is advanced exactly over each communication step, x(h) = Phi x + sum_k Gamma_k c_k,
for the held or extrapolated input polynomial (``controller_fmu.discretization``); the step maps are
cached per step size (``controller_fmu.step_map_cache``). Outputs are absolute; the tip position
applies the exact kinematics to the linear model's angles.
"""
from operator import mul

import armcosim_arm_common as arm
import armcosim_fmu_state as fmu_state
from controller_fmu.discretization import polynomial_hold_discretization
from controller_fmu.step_map_cache import StepMapCache
from plant_fmu.linearization import linearize


class PlanarArmLinear(arm.ArmSlave):
    MODEL_DESCRIPTION = (
        "Two-link planar arm with stepper drives linearised at its initial angles "
        "(Doustmohammadi 1991, Eqs. II.3.6-II.3.12), integrated exactly per communication step. "
        "Coupling settings as PlanarArm's: input_extrapolation_order = 2 with PolePlacementController "
        "(and its u_path_extrapolation_order = 2), the default 0 with DigitalPolePlacementController."
    )
    VARIABLES = arm.plant_variables()

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._dx = [0.0] * 6
        self._eq = (0.0,) * 6
        self._rows = StepMapCache(self._step_rows)

    def build_model(self, p, params):
        th1, th2 = p["theta1_0"], p["theta2_0"]
        A, B, C, D = linearize(th1, th2, params)
        self._A, self._B = A, B
        self._eq = (th1, th2, 0.0, 0.0, th1, th2)
        self._rows.clear()

    def _step_rows(self, h, n):
        """Rows of [Phi | Gamma_0 | Gamma_1 | ...] for z = [dx; c], c of length n."""
        Phi, Gammas = polynomial_hold_discretization(self._A, self._B, h, self._history.order)
        return tuple(
            tuple(float(v) for v in Phi[i]) + tuple(float(Gammas[k // 2][i, k % 2]) for k in range(n))
            for i in range(6)
        )

    def reset_state(self):
        self._dx = [0.0] * 6
        self._history.clear()

    def step(self, t, h):
        c = self.input_coefficients(t)  # u is its own deviation: the equilibrium input is u = 0
        key = (h, len(c))
        rows = self._rows.maps.get(key) or self._rows.get(key)
        z = self._dx + c
        self._dx = [sum(map(mul, row, z)) for row in rows]

    def absolute_state(self):
        return tuple(e + d for e, d in zip(self._eq, self._dx))

    def hidden_state(self):
        return {"dx": list(self._dx), "history": self._history.to_json()}

    def hidden_state_problems(self, data):
        return fmu_state.schema_problems(data, {"dx": fmu_state.finite_numbers(6), "history": self._history.problems})

    def restore_hidden_state(self, data):
        self._dx = [float(v) for v in data["dx"]]
        self._history.restore(data["history"])
