"""PlanarArmC.fmu (fmu_src/c/planar_arm.c on the C layer): PlanarArm's interface, PlanarArm's numbers,
an independent solution of the equations, Model Exchange under fmpy's CVODE, and fmi2Error for bad input.

How close PlanarArmC must be to PlanarArm: planar_arm.c does PlanarArm's arithmetic operation for
operation in IEEE double (the same RK4 stages, extrapolation polynomial, torque law and constants, no
contraction into FMAs), and calls the same libm for cos, sin and pow. Only a libm that rounds cos/sin
differently could move a result, by an ulp per call: over N = 1000 steps of a stable arm that is a
relative drift of at most ~N * 8 * 2^-53 ~ 1e-12 of the largest value. The bound below, 1e-10
relative, keeps a factor 100 for the growth of such a perturbation in the loop.
"""
import contextlib
import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from scipy.integrate import solve_ivp

from cosim.thesis.experiments import DEFAULT_COMM_STEP, closed_loop_description, coupling_setting, simulate_closed_loop
from cosim.thesis.signals import StepCommand
from plant_fmu.dynamics import state_derivative
from plant_fmu.parameters import ArmParameters

from .fmpy_harness import Extracted

OUTPUTS = ["theta1", "theta2", "omega1", "omega2", "tau1", "tau2", "dtheta_e1", "dtheta_e2", "x_tip", "y_tip"]
STATES = ["theta1", "theta2", "omega1", "omega2", "x5", "x6"]
RELATIVE = 1e-10  # see the module docstring


@pytest.fixture(scope="module")
def arm_c(native_fmu_paths):
    return native_fmu_paths["PlanarArmC"]


def drive(path, start_values, inputs, steps):
    """Outputs (OUTPUTS and slip) after every step of an arm FMU driven with u = inputs[k] over step k."""
    instance = Extracted(path).instance()
    try:
        fmu = instance.initialize(**start_values).fmu
        vr_u, vr_out, vr_slip = instance.vr(["u1", "u2"]), instance.vr(OUTPUTS), instance.vr(["slip"])
        rows, time = [], 0.0
        for u, h in zip(inputs, steps):
            fmu.setReal(vr_u, [float(v) for v in u])
            fmu.doStep(time, float(h))
            time += float(h)
            rows.append(list(fmu.getReal(vr_out)) + [float(fmu.getBoolean(vr_slip)[0])])
        fmu.terminate()
    finally:
        instance.free()
    return np.array(rows)


# ------------------------------------------------------------------------------ the interface


def test_its_variables_are_planar_arms(fmu_paths, arm_c):
    """Same names, value references, types, causality, variability, initial, units, starts, bounds and
    descriptions; PlanarArmC only appends what Model Exchange needs."""
    python, native = (read_model_description(str(p)) for p in (fmu_paths["PlanarArm"], arm_c))

    def key(v):
        return (v.name, v.valueReference, v.type, v.causality, v.variability, v.initial, v.unit, v.displayUnit,
                v.start, v.min, v.max, v.description)

    shared = len(python.modelVariables)
    assert [key(v) for v in native.modelVariables[:shared]] == [key(v) for v in python.modelVariables]
    assert [v.name for v in native.modelVariables[shared:]] == ["x5", "x6"] + [f"der({s})" for s in STATES]
    def unit_key(u):
        base = u.baseUnit
        exponents = tuple(getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")) if base else None
        return exponents, [(d.name, d.factor) for d in u.displayUnits]

    units = {u.name: unit_key(u) for u in python.unitDefinitions}
    native_units = {u.name: unit_key(u) for u in native.unitDefinitions}
    assert all(native_units[name] == value for name, value in units.items())
    assert (native.defaultExperiment.startTime, native.defaultExperiment.stopTime, native.defaultExperiment.stepSize) \
        == (python.defaultExperiment.startTime, python.defaultExperiment.stopTime, python.defaultExperiment.stepSize)
    assert native.coSimulation is not None and not native.coSimulation.needsExecutionTool
    assert native.modelExchange is not None and native.numberOfEventIndicators == 4
    assert [d.variable.derivative.name for d in native.derivatives] == STATES


# ------------------------------------------------------------------------------ PlanarArm's numbers


@pytest.mark.parametrize("start_values", [
    {},
    {"theta1_0": 1.0, "theta2_0": 2.3, "input_extrapolation_order": 2},
    {"torque_model": 1, "input_extrapolation_order": 1, "payload": 1.5},
    {"torque_model": 1, "max_substep": 1e-4, "kf": 0.0},
], ids=["defaults", "quadratic", "saturated-linear-payload", "saturated-fine-no-friction"])
def test_open_loop_equals_planar_arm(fmu_paths, arm_c, start_values):
    rng = np.random.default_rng(len(start_values))
    count = 800
    times = np.arange(count) * 1.25e-3
    inputs = np.column_stack([0.3 * np.sin(9.0 * times), -0.2 + 0.25 * np.cos(4.0 * times)])
    inputs += 0.02 * rng.standard_normal(inputs.shape)
    steps = rng.choice([5e-4, 1e-3, 2.5e-3], size=count)  # variable steps, 1 to 5 substeps
    python = drive(fmu_paths["PlanarArm"], start_values, inputs, steps)
    native = drive(arm_c, start_values, inputs, steps)
    scale = np.max(np.abs(python[:, :-1]), axis=0)
    assert np.all(scale > 1e-3)  # every output moves
    np.testing.assert_allclose(native[:, :-1], python[:, :-1], rtol=0, atol=RELATIVE * np.max(scale))
    np.testing.assert_array_equal(native[:, -1], python[:, -1])  # slip
    if start_values.get("torque_model") == 1:
        assert python[:, -1].any() and not python[:, -1].all()  # the saturation is exercised


@pytest.mark.parametrize("theta0_deg, dv_deg", [((0, 30), 30), ((0, 135), 10)])
def test_in_the_loop_of_a_table_v8_row_it_is_planar_arms(fmu_paths, arm_c, theta0_deg, dv_deg):
    """Table V.8's loop (PolePlacementController, the default quadratic coupling at 0.5 ms, the
    transient's start refined), 3 s: the trajectories agree to the bound of the module docstring."""
    theta0 = tuple(math.radians(a) for a in theta0_deg)
    command = StepCommand(theta0, (math.radians(dv_deg),) * 2)
    runs = []
    for plant in (fmu_paths["PlanarArm"], arm_c):
        system = closed_loop_description(plant, fmu_paths["PolePlacementController"], theta0,
                                         setting=coupling_setting(2, True))
        runs.append(simulate_closed_loop(system, command, 3.0, comm_step=DEFAULT_COMM_STEP, output_interval=1e-2,
                                         initial_step=1e-5))
    python, native = runs
    for name in ("theta1", "theta2", "u1", "u2", "tau1", "tau2"):
        scale = np.max(np.abs(python[name]))
        np.testing.assert_allclose(native[name], python[name], rtol=0, atol=RELATIVE * scale, err_msg=name)


# ------------------------------------------------------------------------------ an independent solution


def hybrid_reference(x0, u, t_end, torque_model, params=ArmParameters(), rtol=1e-12):
    """The arm's equations integrated by scipy's DOP853 with constant u, the saturated torque's kinks
    located as events (each smooth piece integrated on its own): plant_fmu.dynamics.state_derivative."""
    ktau, tau_max = params.ktau, params.tau_max

    def kink(j, sign):
        def event(t, x):
            return tau_max - sign * ktau * (x[4 + j] - x[j])
        event.terminal = torque_model == "saturated"
        return event

    events = [kink(j, s) for j in (0, 1) for s in (1.0, -1.0)]
    t, x, pieces = 0.0, np.asarray(x0, dtype=float), []
    while t < t_end:
        solution = solve_ivp(lambda _, y: state_derivative(y, u, params, torque_model), (t, t_end), x,
                             method="DOP853", rtol=rtol, atol=rtol, dense_output=True, events=events)
        pieces.append((t, solution.t[-1], solution.sol))
        t, x = solution.t[-1], solution.y[:, -1]
        if solution.status == 1:  # a kink: restart just past it
            t_next = t + 1e-12
            x = solution.sol(t) + 1e-12 * state_derivative(solution.sol(t), u, params, torque_model)
            t = t_next

    def evaluate(times):
        out = np.empty((6, len(times)))
        for k, s in enumerate(times):
            for start, end, sol in pieces:
                if start <= s <= end or (start, end, sol) == pieces[-1]:
                    out[:, k] = sol(min(max(s, start), end))
                    break
        return out

    return evaluate


@pytest.mark.parametrize("torque_model", [0, 1])
def test_co_simulation_against_an_independent_solution(arm_c, torque_model):
    """Held inputs, 1 ms steps, 1 s: the RK4 of max_substep = 0.5 ms (default) against DOP853 at
    rtol 1e-12. PlanarArm's contract: the angle error below 1e-6 rad per simulated second."""
    u = (0.06, -0.04)
    count = 1000
    native = drive(arm_c, {"theta2_0": 0.5, "torque_model": torque_model}, [u] * count, [1e-3] * count)
    model = ("linear", "saturated")[torque_model]
    reference = hybrid_reference([0.0, 0.5, 0.0, 0.0, 0.0, 0.5], u, 1.0, model)(np.arange(1, count + 1) * 1e-3)
    assert np.max(np.abs(native[:, 0:2] - reference[0:2].T)) < 1e-6
    assert np.max(np.abs(native[:, 0])) > 0.5  # it moved
    if torque_model == 1:
        assert 0 < np.count_nonzero(native[:, -1]) < count  # the kinks were crossed


@pytest.mark.parametrize("torque_model", [0, 1])
def test_model_exchange_under_cvode(arm_c, torque_model):
    """fmpy's CVODE (BDF, rtol 1e-10) on PlanarArmC's Model Exchange interface against the same
    DOP853 solution. CVODE controls the local error only: 1e-7 rad and 1e-5 rad/s leave a factor
    ~20 above what it reaches here; events at the four indicators switch the torque's plateau."""
    u = (0.05, -0.03)
    start = {"u1": u[0], "u2": u[1], "theta2_0": 0.5, "torque_model": torque_model}
    result = simulate_fmu(str(arm_c), fmi_type="ModelExchange", stop_time=2.0, output_interval=1e-2,
                          relative_tolerance=1e-10, start_values=start, output=STATES + ["slip", "tau1"],
                          record_events=False)
    reference = hybrid_reference([0.0, 0.5, 0.0, 0.0, 0.0, 0.5], u, 2.0, ("linear", "saturated")[torque_model])(
        result["time"])
    for k, name in enumerate(STATES):
        bound = 1e-7 if name in ("theta1", "theta2", "x5", "x6") else 1e-5
        assert np.max(np.abs(result[name] - reference[k])) < bound, name
    assert result["slip"].any() and not result["slip"].all()
    if torque_model == 1:
        assert np.max(np.abs(result["tau1"])) == pytest.approx(4.3, rel=1e-15)


# ------------------------------------------------------------------------------ bad input


@pytest.mark.parametrize("name, value, message", [
    ("m1", -1.0, "m1 must be a finite number > 0 [kg], got -1"),
    ("kf", -0.2, "kf must be a finite number >= 0 [N.m.s/rad], got -0.2"),
    ("payload", float("nan"), "payload must be a finite number, got nan"),
    ("max_substep", 0.0, "max_substep must be a finite number > 0 [s], got 0"),
    ("torque_model", 2, "torque_model must be a whole number in [0, 1], got 2"),
    ("input_extrapolation_order", -1, "input_extrapolation_order must be a whole number in [0, 2], got -1"),
    ("u1", float("inf"), "u1 must be a finite number, got inf"),
    ("theta1", 0.5, "theta1 is an output and cannot be set"),
    ("der(x5)", 0.5, "der(x5) is a local variable and cannot be set"),
])
def test_bad_values_return_fmi2error_naming_the_variable(arm_c, name, value, message):
    extracted = Extracted(arm_c)
    instance = extracted.instance()
    try:
        instance.fmu.setupExperiment(startTime=0.0)
        instance.fmu.enterInitializationMode()
        with pytest.raises(FMICallException) as caught:
            instance.set(**{name: value})
        assert caught.value.status == 3  # fmi2Error, not fmi2Fatal
        assert any(message in text for _, text in instance.messages), instance.messages
    finally:
        instance.free()


@pytest.mark.parametrize("values, refused", [
    ({"payload": 1.001 * ArmParameters().max_payload}, True),
    ({"payload": 0.999 * ArmParameters().max_payload}, False),
    ({"m1": 10.0, "payload": 1.001 * ArmParameters().max_payload}, False),  # the bound follows m1 + m2
    ({"m1": 10.0, "payload": 1.001 * ArmParameters(m1=10.0).max_payload}, True),
])
@pytest.mark.parametrize("name", ["PlanarArmC", "PlanarArmLinearC"])
def test_the_payload_is_bounded_as_in_arm_parameters(native_fmu_paths, name, values, refused):
    """The bound that depends on other parameters (payload <= MAX_PAYLOAD_RATIO (m1 + m2)), which the
    variable table cannot state: both native arms apply ArmParameters.validate's rule (plant_fmu.parameters)
    and say the bound and the value (each the shortest decimal that reads back to the double)."""
    instance = Extracted(native_fmu_paths[name]).instance()
    try:
        instance.fmu.setupExperiment(startTime=0.0)
        instance.fmu.enterInitializationMode()
        if refused:
            with pytest.raises(FMICallException) as caught:
                instance.set(**values)
            assert caught.value.status == 3
            bound = ArmParameters(**{k: v for k, v in values.items() if k != "payload"}).max_payload
            message = f"payload must be at most 10 (m1 + m2) = {bound!r} kg, got {values['payload']!r} kg"
            assert any(text == message for _, text in instance.messages), (message, instance.messages)
        else:
            instance.set(**values)
            instance.fmu.exitInitializationMode()
    finally:
        instance.free()
    with pytest.raises(ValueError, match="payload must be at most") if refused else contextlib.nullcontext():
        ArmParameters(**values)


@pytest.mark.parametrize("step, message", [
    (-1e-3, "communicationStepSize must be a finite number > 0 s, got -0.001 s"),
    (0.0, "communicationStepSize must be a finite number > 0 s, got 0 s"),
    (float("nan"), "communicationStepSize must be a finite number > 0 s, got nan s"),
])
def test_a_non_positive_step_returns_fmi2error(arm_c, step, message):
    instance = Extracted(arm_c).instance()
    try:
        instance.fmu.setupExperiment(startTime=0.0)
        instance.fmu.enterInitializationMode()
        instance.fmu.exitInitializationMode()
        with pytest.raises(FMICallException) as caught:
            instance.fmu.doStep(0.0, step)
        assert caught.value.status == 3
        assert any(message in text for _, text in instance.messages), instance.messages
    finally:
        instance.free()


def test_a_parameter_is_fixed_after_initialization(arm_c):
    instance = Extracted(arm_c).instance()
    try:
        instance.fmu.setupExperiment(startTime=0.0)
        instance.fmu.enterInitializationMode()
        instance.fmu.exitInitializationMode()
        with pytest.raises(FMICallException):
            instance.set(m2=5.0)
        assert any("m2 is a fixed parameter: it can be set only before fmi2ExitInitializationMode" in text
                   for _, text in instance.messages)
    finally:
        instance.free()


# ------------------------------------------------------------------------------ states


def test_fmu_state_round_trip_and_tampered_states_refused(arm_c):
    instance = Extracted(arm_c).instance()
    other = Extracted(arm_c).instance()
    try:
        fmu = instance.fmu
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        instance.set(input_extrapolation_order=2)
        fmu.exitInitializationMode()
        vr_u, vr_out = instance.vr(["u1", "u2"]), instance.vr(OUTPUTS)
        time = 0.0
        for k in range(40):
            fmu.setReal(vr_u, [0.1 * math.sin(k), 0.05])
            fmu.doStep(time, 1e-3)
            time += 1e-3
        blob = fmu.serializeFMUstate(fmu.getFMUstate())

        def continue_from(unit, t):
            out = []
            for k in range(40, 80):
                unit.setReal(vr_u, [0.1 * math.sin(k), 0.05])
                unit.doStep(t, 1e-3)
                t += 1e-3
                out.append(unit.getReal(vr_out))
            return np.array(out)

        expected = continue_from(fmu, time)
        state = other.fmu.deSerializeFMUstate(blob)  # a fresh instance, never initialised
        other.fmu.setFMUstate(state)
        other.fmu.freeFMUstate(state)
        assert continue_from(other.fmu, time).tobytes() == expected.tobytes()
        # tampered: truncated; theta1_0 NaN; m1 changed behind the constants derived from it
        reals = [v.name for v in read_model_description(str(arm_c)).modelVariables if v.type == "Real"]
        offset = 96  # FmuState's header before r[] (model.h): 8 + 40 + 4 * 6 + 3 * 8 bytes

        def with_real(name, value):
            at = offset + 8 * reals.index(name)
            return blob[:at] + np.float64(value).tobytes() + blob[at + 8:]

        assert np.frombuffer(blob[offset + 8 * reals.index("m1"):][:8], dtype=np.float64)[0] == 3.343
        for bad, reason in ((blob[:-8], "a serialized state of this FMU has"),
                            (with_real("theta1_0", float("nan")), "corrupt"),
                            (with_real("m1", 4.0), "corrupt")):
            with pytest.raises(FMICallException):
                other.fmu.deSerializeFMUstate(bad)
            assert reason in other.messages[-1][1], other.messages[-1]
    finally:
        instance.free()
        other.free()
