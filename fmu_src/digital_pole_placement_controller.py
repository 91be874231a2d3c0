"""DigitalPolePlacementController: the digital pole-placement controller as an FMI 2.0 slave.

The design is ``controller_fmu.digital.digital_design`` (the delta redesign of the thesis' Ch. IV choices, or
an emulation of the continuous compensator), made at initialisation for the sample period T. It runs
the difference equation

    e_k     = [y1 - theta1_eq, y2 - theta2_eq, v1 - theta1_eq, v2 - theta2_eq]
    s_(k+1) = s_k + T (A s_k + B e_k),     u = C s   (held between sample instants)
    s_0     = S0 e_0                        (from the inputs in initialisation mode)

It samples its inputs at the sample instants t0 + j T (the first doStep of a period reads the
inputs set at its start) and updates its output at the end of the period; nothing is extrapolated,
so a plain FMI master that holds its inputs couples it exactly: with a plant that holds u, the loop
is the sampled-data loop the design was made for. The communication step must be T or T/k, and a
step must not cross a sample instant; anything else is refused with a logged message (pythonfmu can
only end the instance with fmi2Fatal then). The same semantics as the native
DigitalPolePlacementControllerC.fmu (``armcosim export-c``), whose outputs agree with these to 1e-12
relative (the two sum in different orders; the native FMU can return fmi2Error).
"""
import math
from operator import mul

import armcosim_controller_common as common
import armcosim_fmi_support as fmi
import armcosim_fmu_state as fmu_state
import armcosim_model_description as md
from controller_fmu.digital import METHODS, digital_design

#: design_method parameter -> digital_design's method.
_METHODS = dict(enumerate(METHODS))  # 0 delta, 1 zoh, 2 tustin
#: Relative tolerance of the sampling grid (as the native FMU's).
_TIME_RTOL = 1e-9
_MAX_SUBSTEPS = 1_000_000
DEFAULT_SAMPLE_PERIOD = 1e-3


def _variables():
    law = "the sampled law u = G (v - theta_eq) + Q^-1(delta)[K(delta) u + H(delta) y], held"
    # no direct feedthrough: u changes only at sample instants, from inputs sampled a period before
    variables = common.interface_variables(
        law, depends_on=(),
        initial_depends_on=common.INPUTS + ("theta1_eq", "sample_period", "design_method", "z_obs5", "z_obs6", "z_obs7", "z_obs8")
        + common.DESIGN_INPUTS)
    variables += common.design_variables()
    variables.append(md.real_parameter(
        "sample_period", DEFAULT_SAMPLE_PERIOD, "s",
        "T: the controller samples its inputs every T and holds its output in between; the "
        "communication step must be T or T/k", min=0.0))
    variables.append(md.integer_parameter(
        "design_method", 0,
        "0 the delta-operator redesign (exact for the sampled loop), 1 ZOH emulation, 2 Tustin emulation "
        "of the continuous compensator", min=0, max=2))
    variables.append(md.real_parameter(
        "z_obs5", 0.0, None, "delay observer pole 5, z-plane (|z| < 1; 0 deadbeat): one of the four roots "
        "of |Q| the delta redesign adds for the sample of computation delay (z_obs5, z_obs6: first factor)"))
    for index in (6, 7, 8):
        variables.append(md.real_parameter(
            f"z_obs{index}", 0.0, None, f"delay observer pole {index}, z-plane (|z| < 1; 0 deadbeat)"))
    variables += common.gain_variables()
    return variables


def _time_tolerance(T, t):
    return _TIME_RTOL * max(abs(t), T)


class DigitalPolePlacementController(fmi.CosimSlave):
    MODEL_DESCRIPTION = (
        "Digital pole-placement controller for the planar arm (Doustmohammadi 1991, Ch. III-IV, "
        "redesigned in the delta operator for a sample period T with one sample of computation "
        "delay): samples v and y every sample_period, holds u in between, extrapolates nothing. "
        "Couple it with any plant FMU that holds its inputs (PlanarArm's default) at a communication "
        "step of sample_period (or sample_period/k): the loop is then exactly the sampled-data loop "
        "the design was made for, whose poles are e^(pT) of the continuous design's and which tends "
        "to the continuous thesis loop as T -> 0. Other communication steps are refused."
    )
    VARIABLES = _variables()
    DEFAULT_EXPERIMENT = (0.0, 6.0, DEFAULT_SAMPLE_PERIOD)

    @classmethod
    def prepare_class(cls):
        vr = cls._vr
        cls._vr_in = (vr["y1"], vr["y2"], vr["v1"], vr["v2"])  # the order of e
        cls._vr_u = (vr["u1"], vr["u2"])

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._s = []
        self._e = None  # the inputs sampled at the start of the current period
        self._period = 0
        self.design = None

    # -------------------------------------------------------------- design
    def build(self, p):
        problems = []
        method = _METHODS.get(p["design_method"])
        if method is None:
            problems.append(f"design_method must be 0 (delta), 1 (zoh) or 2 (tustin), got {p['design_method']!r}")
        T = p["sample_period"]
        if not (math.isfinite(T) and T > 0.0):
            problems.append(f"sample_period must be a finite number > 0 [s], got {T!r}")
        poles, observer, params = common.design_arguments(p, problems)
        if problems:
            raise fmi.FmuError(problems)
        design = digital_design(p["theta2_eq"], T, poles=poles, observer_poles=observer, method=method,
                                params=params, delay_observer_poles=tuple(p[f"z_obs{index}"] for index in (5, 6, 7, 8)))
        self.design = design
        self._T = float(T)
        self._A = tuple(tuple(float(x) for x in row) for row in design.A)
        self._B = tuple(tuple(float(x) for x in row) for row in design.B)
        self._C = tuple(tuple(float(x) for x in row) for row in design.C)
        self._S0 = tuple(tuple(float(x) for x in row) for row in design.initial_state_map)
        self._eq = (float(p["theta1_eq"]), float(p["theta2_eq"]))
        common.write_gains(self._val, self._vr, design.G)

    def _deviations(self):
        val = self._val
        eq1, eq2 = self._eq
        vy1, vy2, vv1, vv2 = self._vr_in
        return (val[vy1] - eq1, val[vy2] - eq2, val[vv1] - eq1, val[vv2] - eq2)

    # -------------------------------------------------------------- state and outputs
    def reset_state(self):
        # s_0 = S0 e_0 from the inputs as they are now (at fmi2ExitInitializationMode: the last set)
        e = self._deviations()
        self._s = [sum(map(mul, row, e)) for row in self._S0]
        self._e = None
        self._period = 0

    def compute_outputs(self):
        # in initialisation mode the framework resets the state first: s_0 = S0 e_0 follows the inputs
        s, val = self._s, self._val
        for vr, row in zip(self._vr_u, self._C):
            val[vr] = sum(map(mul, row, s))

    def step(self, t, h):
        T = self._T
        tolerance = _time_tolerance(T, t)
        k = math.floor(T / h + 0.5)
        if not (1 <= k <= _MAX_SUBSTEPS and abs(k * h - T) <= _TIME_RTOL * T):
            self._fail(
                f"fmi2DoStep: communicationStepSize {h!r} s does not fit sample_period {T!r} s: use {T!r} s or "
                f"{T!r}/k s (k = 1, 2, ..., {_MAX_SUBSTEPS})")
        t0 = self._start_time
        t_next = t0 + (self._period + 1) * T
        end = t + h
        end_tolerance = _time_tolerance(T, end)
        if end > t_next + end_tolerance:
            self._fail(
                f"fmi2DoStep: the step from {t!r} s to {end!r} s crosses the sample instant {t_next!r} s: a step must end "
                f"on or before the next sample instant (sample_period {T!r} s, steps sample_period/k)")
        if self._e is None:
            if abs(t - (t0 + self._period * T)) > tolerance:  # cannot happen with a consistent state
                self._fail(f"fmi2DoStep: internal error: no sample taken in the period starting at {t0 + self._period * T!r} s")
            self._e = self._deviations()  # sample e at the period's start
        if abs(end - t_next) <= end_tolerance:
            s, e = self._s, self._e
            # s_(k+1) = s_k + T (A s_k + B e_k)
            new = [x + T * (sum(map(mul, row_a, s)) + sum(map(mul, row_b, e)))
                   for x, row_a, row_b in zip(s, self._A, self._B)]
            if not all(math.isfinite(x) for x in new):
                self._fail(f"fmi2DoStep: the controller state overflowed at the sample instant {t_next!r} s "
                                   "(the closed loop diverged)")
            self._s = new
            self._e = None
            self._period += 1

    def hidden_state(self):
        return {"s": list(self._s), "e": None if self._e is None else list(self._e), "period": self._period}

    def hidden_state_problems(self, data):
        problems = fmu_state.schema_problems(data, {"s": fmu_state.finite_numbers(len(self._S0)),
                                              "e": fmu_state.optional(fmu_state.finite_numbers(4)), "period": fmu_state.whole_number(0)})
        if problems or self._mode not in ("step", "terminated"):
            return problems
        # the sampling grid: the state's time lies in its period, on the period's start when nothing is sampled
        T, t0, period = self._T, self._start_time, data["period"]
        start = t0 + period * T
        if data["e"] is None and abs(self._time - start) > _time_tolerance(T, start):
            problems.append(f"period {period} starts at {start!r} s, but the state's time is {self._time!r} s and "
                            "no sample was taken (e is null)")
        elif not (start - _time_tolerance(T, start) <= self._time <= start + T + _time_tolerance(T, start + T)):
            problems.append(f"period {period} spans {start!r} s to {start + T!r} s (sample_period {T!r} s), but the "
                            f"state's time is {self._time!r} s")
        return problems

    def restore_hidden_state(self, data):
        self._s = [float(x) for x in data["s"]]
        self._e = None if data["e"] is None else tuple(float(x) for x in data["e"])
        self._period = int(data["period"])
