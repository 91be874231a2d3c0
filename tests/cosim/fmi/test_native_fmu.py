"""The C layer of the native FMUs (fmu_src/c, cosim.fmi.native_fmu) through the sampled-data controller
(cosim.fmi.build.write_discrete_controller_fmu), built and run with fmpy."""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2DoStepStatus,
    fmi2LastSuccessfulTime,
    fmi2Terminated,
)
from fmpy.validation import validate_fmu

from cosim.fmi.native_fmu import CompilerNotFoundError, find_c_compiler
from cosim.fmi import build as native
from cosim.fmi.build import InvalidControllerDataError, ReadOnlyValue, write_discrete_controller_fmu

NS = 8
T = 1e-3
THETA_EQ = (0.5235987755982988, -0.3)
FMI2_OK, FMI2_DISCARD, FMI2_ERROR = 0, 2, 3
VR_IN = [0, 1, 2, 3]  # v1, v2, y1, y2
VR_U = [4, 5]


def random_design(seed=7, ns=NS):
    """A random stable delta-form system: I + T A has spectral radius 0.95."""
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((ns, ns))
    M *= 0.95 / np.max(np.abs(np.linalg.eigvals(M)))
    A = (M - np.eye(ns)) / T
    B = rng.standard_normal((ns, 4)) * 50.0
    C = rng.standard_normal((2, ns))
    S0 = rng.standard_normal((ns, 4))
    return A, B, C, S0


DESIGN = random_design()
INFORMATION = {
    "pole1_re": ReadOnlyValue(-3.2, "1/s", "closed-loop pole 1, real part"),
    "pole1_im": ReadOnlyValue(0.2, "1/s", "closed-loop pole 1, imaginary part"),
}


def build(path, design=DESIGN, **kwargs):
    A, B, C, S0 = design
    kwargs.setdefault("poles", [-3.2 - 0.2j, -3.2 + 0.2j, -900.0])
    kwargs.setdefault("information", INFORMATION)
    return write_discrete_controller_fmu(path, A, B, C, S0, T, THETA_EQ, **kwargs)


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return build(tmp_path_factory.mktemp("native") / "Controller.fmu")


@pytest.fixture(scope="module")
def unzipped(fmu, tmp_path_factory):
    directory = tmp_path_factory.mktemp("native_unzipped")
    extract(str(fmu), str(directory))
    return directory


@pytest.fixture(scope="module")
def md(unzipped):
    return read_model_description(str(unzipped))


def source_files(md):
    """The SourceFiles of the model description (fmpy 0.3.32 keeps them as a build configuration)."""
    return list(md.buildConfigurations[0].sourceFileSets[0].sourceFiles)


def e_of(x):
    """e from inputs [v1, v2, y1, y2] (absolute)."""
    v1, v2, y1, y2 = x
    return np.array([y1 - THETA_EQ[0], y2 - THETA_EQ[1], v1 - THETA_EQ[0], v2 - THETA_EQ[1]])


def reference(e0, samples, design=DESIGN):
    """u after each sample period k = 1..N by the pure-numpy difference equation."""
    A, B, C, S0 = design
    s = S0 @ e0
    out = []
    for e in samples:
        s = s + T * (A @ s + B @ e)
        out.append(C @ s)
    return np.array(out), C @ (S0 @ e0)


class Controller:
    """One FMU2Slave instance whose logger records (status, category, message)."""

    def __init__(self, unzipped, md, name="controller"):
        self.messages = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self.callbacks.freeMemory = defaultCallbacks.freeMemory
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self.callbacks)
        self.freed = False

    def start(self, x0, t0=0.0):
        self.fmu.setupExperiment(startTime=t0)
        self.fmu.enterInitializationMode()
        self.fmu.setReal(VR_IN, list(x0))
        self.fmu.exitInitializationMode()

    def step(self, t, h, x):
        self.fmu.setReal(VR_IN, list(x))
        self.fmu.doStep(t, h)
        return self.fmu.getReal(VR_U)

    def raw(self, name, *args):
        return getattr(self.fmu.dll, name)(self.fmu.component, *args)

    def errors(self):
        return [(c, m) for s, c, m in self.messages if s == FMI2_ERROR]

    def free(self):
        if not self.freed:
            self.fmu.freeInstance()
            self.freed = True


@pytest.fixture
def new_controller(unzipped, md):
    made = []

    def make(name="controller"):
        controller = Controller(unzipped, md, name)
        made.append(controller)
        return controller

    yield make
    for controller in made:
        controller.free()


def run(controller, k, inputs, t0=0.0):
    """Step with h = T/k; inputs[n] is set before step n; returns u after every step."""
    h = T / k
    out = []
    for n, x in enumerate(inputs):
        out.append(controller.step(t0 + n * h, h, x))
    return np.array(out)


def random_inputs(n, seed):
    rng = np.random.default_rng(seed)
    return np.array(THETA_EQ * 2)[[0, 1, 0, 1]] + 0.05 * rng.standard_normal((n, 4))


# ------------------------------------------------------------------------------ 1. validation

def test_fmpy_validate_and_fmutool_check_find_nothing(fmu):
    assert validate_fmu(str(fmu)) == []
    cli = subprocess.run([sys.executable, "-m", "fmpy", "validate", str(fmu)], capture_output=True, text=True,
                         check=False)
    assert cli.returncode == 0 and "No problems found." in cli.stdout, cli.stdout + cli.stderr
    fmutool = shutil.which("fmutool")
    if fmutool is None:
        pytest.skip("fmutool (fmu_manipulation_toolbox) is not installed")
    check = subprocess.run([fmutool, "-input", str(fmu), "-check"], capture_output=True, text=True, check=False)
    output = check.stdout + check.stderr
    assert check.returncode == 0, output
    assert "This FMU seems to be compliant with FMI-2.0." in output
    assert "No semantic error against the FMI-2 standard." in output
    assert not [line for line in output.splitlines() if line.startswith(("ERROR", "WARNING", "CRITICAL"))]


def test_model_description(md):
    cs = md.coSimulation
    assert md.fmiVersion == "2.0" and cs.modelIdentifier == native.DEFAULT_MODEL_IDENTIFIER
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    assert not cs.needsExecutionTool
    assert source_files(md) == ["fmi2_functions.c", "discrete_controller.c", "model_config_values.c"]
    assert float(md.defaultExperiment.stepSize) == T
    assert "T = 0.001 s" in md.description and "-3.2-0.2j, -3.2+0.2j, -900.0" in md.description
    units = {u.name: [d.name for d in u.displayUnits] for u in md.unitDefinitions}
    assert units["rad"] == ["deg"] and "V" in units and "s" in units
    variables = {v.name: v for v in md.modelVariables}
    for name in native.INPUT_NAMES:
        assert variables[name].causality == "input" and variables[name].unit == "rad"
        assert variables[name].displayUnit == "deg"
    for name in native.OUTPUT_NAMES:
        assert variables[name].causality == "output" and variables[name].unit == "V"
    assert len(md.modelVariables) == 6 + 3 + NS * NS + 4 * NS + 2 * NS + 4 * NS + len(INFORMATION)
    assert [v.valueReference for v in md.modelVariables] == list(range(len(md.modelVariables)))
    assert [v.name for v in md.modelVariables[6:-2]] == native.parameter_names(NS)
    assert all(v.description for v in md.modelVariables)
    for v in md.modelVariables[6:-2]:  # the frozen design: constants (issue 14.1), not parameters
        assert (v.causality, v.variability, v.initial) == ("local", "constant", "exact")
    assert variables["pole1_re"].causality == "calculatedParameter" and variables["pole1_re"].unit == "1/s"
    # after initialisation: no direct feedthrough; in initialisation: u = C S0 e(inputs)
    assert [(o.variable.name, o.dependencies) for o in md.outputs] == [("u1", []), ("u2", [])]
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    assert set(initial) == {"u1", "u2", "pole1_re", "pole1_im"}
    # the design's numbers are constants, so only the inputs are knowns the initial u depends on
    assert initial["u1"] == {"v1", "v2", "y1", "y2"} and initial["pole1_re"] == set()


def test_frozen_values_reproduce_to_the_last_bit(md, new_controller):
    A, B, C, S0 = DESIGN
    expected = np.concatenate([THETA_EQ, [T], A.ravel(), B.ravel(), C.ravel(), S0.ravel(), [-3.2, 0.2]])
    starts = np.array([float(v.start) for v in md.modelVariables[6:-2]] + [-3.2, 0.2])
    assert starts.tobytes() == expected.tobytes()  # the information values have no start (calculated)
    c = new_controller()
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    read = np.array(c.fmu.getReal(list(range(6, len(md.modelVariables)))))
    assert read.tobytes() == expected.tobytes()


@pytest.mark.parametrize("name, value", [("sample_period", 2e-3), ("theta1_eq", 0.0), ("theta2_eq", 0.3),
                                         ("A[1,1]", 0.0), ("B[2,3]", 1.0), ("C[1,1]", 0.0), ("S0[1,1]", 1.0)])
@pytest.mark.parametrize("when", ["instantiated", "initialization"])
def test_the_frozen_design_cannot_be_changed(md, new_controller, name, value, when):
    """Issue 14.1: the C equations run the design they were built with, so a value of the design is a
    constant the FMU refuses to change (fmi2Error naming the design's value), not a parameter that
    answers fmi2OK and leaves the equations running another design."""
    variable = {v.name: v for v in md.modelVariables}[name]
    assert (variable.causality, variable.variability) == ("local", "constant")
    c = new_controller()
    if when == "initialization":
        c.fmu.setupExperiment(startTime=0.0)
        c.fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as caught:
        c.fmu.setReal([variable.valueReference], [value])
    assert caught.value.status == FMI2_ERROR
    design_value = variable.start
    text = c.errors()[-1][1]
    assert f"{name} is a constant of this FMU: its value is {float(design_value)!r}" in text, text
    assert "cannot be changed" in text


def test_a_loop_that_asks_for_another_sample_period_is_refused(fmu, tmp_path):
    """Issue 14.1's case: sample_period = 2 ms before initialisation used to return fmi2OK while the C
    equations kept T = 1 ms; now our master stops at the first call, with the FMU's reason."""
    from cosim.errors import CoSimulationError
    from cosim.fmi.master import Master
    from cosim.fmi.system import Component, SystemDescription

    system = SystemDescription(components=(Component("controller", fmu, {"sample_period": 2e-3}),),
                               connections=(), inputs={"v1": "controller.v1"})
    master = Master(system)
    try:
        with pytest.raises(CoSimulationError, match=r"sample_period is a constant of this FMU: its value is 0\.001 s"):
            master.simulate(4e-3, 2e-3, 2e-3, lambda times: {"v1": np.full(len(times), THETA_EQ[0])},
                            ["controller.u1"])
    finally:
        master.free()


# ------------------------------------------------------------------------------ 2. numerics

@pytest.mark.parametrize("k", [1, 3, 4])
def test_outputs_match_numpy(new_controller, k):
    periods = 60
    inputs = random_inputs(periods * k, seed=k)
    x0 = random_inputs(1, seed=100)[0]
    c = new_controller()
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.fmu.setReal(VR_IN, list(x0 + 0.01))
    first = c.fmu.getReal(VR_U)
    c.fmu.setReal(VR_IN, list(x0))  # in initialisation u follows the inputs: u = C S0 e
    initial = c.fmu.getReal(VR_U)
    c.fmu.exitInitializationMode()
    u = run(c, k, inputs)
    expected, u0 = reference(e_of(x0), [e_of(x) for x in inputs[::k]])
    np.testing.assert_allclose(initial, u0, rtol=1e-12, atol=0)
    assert not np.allclose(first, initial)
    # after step n the outputs are those of the last update: u_0 until the k-th step, then C s_1, ...
    expected_every_step = np.vstack([u0, expected])[(np.arange(len(inputs)) + 1) // k]
    scale = np.abs(expected).max()
    np.testing.assert_allclose(u, expected_every_step, rtol=1e-12, atol=1e-12 * scale)
    assert scale > 1e-3  # the comparison is not trivial


def test_variable_step_sizes_within_a_period(new_controller):
    x0 = random_inputs(1, seed=5)[0]
    inputs = random_inputs(4, seed=6)
    c = new_controller()
    c.start(x0)
    t = 0.0
    for period in range(2):
        for h in (T / 2, T / 4, T / 4):  # T/2 + T/4 + T/4 = T
            c.step(t, h, inputs[2 * period])
            t += h
    expected, _ = reference(e_of(x0), [e_of(inputs[0]), e_of(inputs[2])])
    np.testing.assert_allclose(c.fmu.getReal(VR_U), expected[-1], rtol=1e-12)
    assert c.fmu.getRealStatus(fmi2LastSuccessfulTime) == pytest.approx(2 * T, abs=1e-15)


# ------------------------------------------------------------------------------ 3. errors

def _bad_nan_input(c):
    c.start(THETA_EQ * 2)
    c.step(0.0, T, THETA_EQ * 2)
    c.fmu.setReal([0], [float("nan")])


def _bad_inf_parameter(c):
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.fmu.setReal([9], [float("inf")])


def _bad_sample_period(c):
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.fmu.setReal([8], [0.0])


def _bad_parameter_after_init(c):
    c.start(THETA_EQ * 2)
    c.fmu.setReal([8], [2e-3])


def _bad_step_fraction(c):
    c.start(THETA_EQ * 2)
    c.fmu.doStep(0.0, 0.3 * T)


def _bad_negative_step(c):
    c.start(THETA_EQ * 2)
    c.fmu.doStep(0.0, -T)


def _bad_zero_step(c):
    c.start(THETA_EQ * 2)
    c.fmu.doStep(0.0, 0.0)


def _bad_crossing_step(c):
    c.start(THETA_EQ * 2)
    c.fmu.doStep(0.0, T / 2)
    c.fmu.doStep(T / 2, T)


def _bad_time(c):
    c.start(THETA_EQ * 2)
    c.fmu.doStep(0.0, T)
    c.fmu.doStep(0.0, T)


def _bad_state_step_in_initialization(c):
    c.fmu.setupExperiment(startTime=0.0)
    c.fmu.enterInitializationMode()
    c.fmu.doStep(0.0, T)


def _bad_integer(c):
    c.start(THETA_EQ * 2)
    c.fmu.getInteger([0])


def _bad_input_derivatives(c):
    c.start(THETA_EQ * 2)
    c.fmu.setRealInputDerivatives([0], [1], [0.0])


def _bad_cancel_step(c):
    c.start(THETA_EQ * 2)
    c.fmu.fmi2CancelStep(c.fmu.component)


def _bad_output_derivatives(c):
    c.start(THETA_EQ * 2)
    c.fmu.getRealOutputDerivatives([4], [1])


def _bad_overflow(c):
    c.start(THETA_EQ * 2)
    c.step(0.0, T, [1.7e308] * 4)


def _bad_log_category(c):
    c.fmu.setDebugLogging(True, ["logEverything"])


@pytest.mark.parametrize(
    "provoke, message",
    [
        (_bad_nan_input, "fmi2SetReal: v1 must be a finite number, got nan"),
        (_bad_inf_parameter, "fmi2SetReal: A[1,1] is a constant of this FMU: its value is "),
        (_bad_sample_period, "sample_period is a constant of this FMU: its value is 0.001 s"),
        (_bad_parameter_after_init, "sample_period is a constant of this FMU: its value is 0.001 s"),
        (_bad_step_fraction, ("communicationStepSize 0.0003 s does not fit sample_period 0.001 s: "
                              "use 0.001 s or 0.001/k s")),
        (_bad_negative_step, "communicationStepSize must be a finite number > 0 s, got -0.001 s"),
        (_bad_zero_step, "communicationStepSize must be a finite number > 0 s, got 0 s"),
        (_bad_crossing_step, "the step from 0.0005 s to 0.0015 s crosses the sample instant 0.001 s"),
        (_bad_time, "currentCommunicationPoint 0 s does not continue from the last communication point 0.001 s"),
        (_bad_state_step_in_initialization, ("fmi2DoStep is not allowed in state initializationMode "
                                             "(allowed in: stepComplete)")),
        (_bad_integer, "fmi2GetInteger: this FMU has no Integer variables"),
        (_bad_input_derivatives, "fmi2SetRealInputDerivatives is not supported"),
        (_bad_cancel_step, "fmi2CancelStep: no fmi2DoStep is pending"),
        (_bad_output_derivatives, "fmi2GetRealOutputDerivatives is not supported (maxOutputDerivativeOrder=0)"),
        (_bad_overflow, "the controller state overflowed at the sample instant 0.001 s"),
        (_bad_log_category, 'unknown log category "logEverything"'),
    ],
    ids=lambda p: p.__name__[5:] if callable(p) else None,
)
def test_bad_calls_return_fmi2error_with_a_logged_message(new_controller, provoke, message):
    c = new_controller()
    with pytest.raises(FMICallException) as caught:
        provoke(c)
    assert caught.value.status == FMI2_ERROR  # not fmi2Fatal
    errors = c.errors()
    assert errors and errors[-1][0] == "logStatusError"
    assert message in errors[-1][1], errors
    c.free()  # after fmi2Error: only free (or reset, below) -- and it works


def test_reset_after_an_error_returns_to_the_initial_behaviour(new_controller):
    x0, inputs = random_inputs(1, seed=11)[0], random_inputs(20, seed=12)
    fresh = new_controller("fresh")
    fresh.start(x0)
    expected = run(fresh, 2, inputs)
    c = new_controller()
    c.start(x0)
    run(c, 2, inputs[:7])
    with pytest.raises(FMICallException):
        c.fmu.doStep(7 * T / 2, T)  # crosses a sample instant
    c.fmu.reset()
    c.start(x0)
    assert run(c, 2, inputs).tobytes() == expected.tobytes()


def test_fmu_state_restored_after_an_error_continues_as_if_nothing_happened(new_controller):
    x0, inputs = random_inputs(1, seed=13)[0], random_inputs(12, seed=14)
    reference_run = new_controller("reference")
    reference_run.start(x0)
    expected = run(reference_run, 4, inputs)
    c = new_controller()
    c.start(x0)
    first = run(c, 4, inputs[:6])
    state = c.fmu.getFMUstate()
    with pytest.raises(FMICallException):
        c.fmu.setReal([2], [float("inf")])
    c.fmu.setFMUstate(state)  # FMI 2.0: restart from a state saved before the error
    c.fmu.freeFMUstate(state)
    rest = run(c, 4, inputs[6:], t0=6 * T / 4)
    assert np.vstack([first, rest]).tobytes() == expected.tobytes()
    assert np.all(np.isfinite(rest))


def test_status_queries(new_controller):
    from ctypes import byref, c_double, c_int

    c = new_controller()
    c.start(THETA_EQ * 2)
    c.step(0.0, T / 2, THETA_EQ * 2)
    assert c.fmu.getRealStatus(fmi2LastSuccessfulTime) == T / 2
    assert not c.fmu.getBooleanStatus(fmi2Terminated)
    status = c_int(-1)
    assert c.raw("fmi2GetStatus", fmi2DoStepStatus, byref(status)) == FMI2_DISCARD
    real = c_double()
    assert c.raw("fmi2GetRealStatus", fmi2DoStepStatus, byref(real)) == FMI2_DISCARD
    assert not c.errors()
    c.step(T / 2, T / 2, THETA_EQ * 2)  # a Discard from a status query does not end the instance
    c.fmu.terminate()


@pytest.mark.parametrize("function, value_type", [("fmi2GetStatus", "c_int"), ("fmi2GetRealStatus", "c_double"),
                                                 ("fmi2GetIntegerStatus", "c_int"), ("fmi2GetBooleanStatus", "c_int"),
                                                 ("fmi2GetStringStatus", "c_char_p")])
def test_a_status_query_with_no_value_or_before_a_step_is_an_error(new_controller, function, value_type):
    import ctypes

    c = new_controller()
    c.start(THETA_EQ * 2)
    assert c.raw(function, fmi2LastSuccessfulTime, None) == FMI2_ERROR
    assert c.errors() == [("logStatusError", f"{function}: value is NULL")]
    early = new_controller("early")  # FMI 2.0: status queries only after a step (or terminate)
    early.fmu.setupExperiment(startTime=0.0)
    value = getattr(ctypes, value_type)()
    assert early.raw(function, fmi2LastSuccessfulTime, ctypes.byref(value)) == FMI2_ERROR
    assert len(early.errors()) == 1 and early.errors()[0][1].startswith(f"{function} is not allowed in state")


def test_wrong_guid_or_type_is_refused_at_instantiation(unzipped, md):
    messages = []

    def logger(env, instance, status, category, message):
        messages.append((status, category.decode(), message.decode()))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    slave = FMU2Slave(guid="{not-this-one}", unzipDirectory=str(unzipped),
                      modelIdentifier=md.coSimulation.modelIdentifier)
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate(callbacks=callbacks)
    slave.freeLibrary()
    assert messages and messages[-1][:2] == (FMI2_ERROR, "logStatusError")
    assert "fmuGUID {not-this-one} does not match this binary's GUID " + md.guid in messages[-1][2]


def test_log_events_on_request(new_controller):
    c = new_controller()
    c.fmu.setDebugLogging(True, ["logEvents"])
    c.start(THETA_EQ * 2)
    c.step(0.0, T / 2, THETA_EQ * 2)
    c.step(T / 2, T / 2, THETA_EQ * 2)
    events = [m for s, category, m in c.messages if category == "logEvents"]
    assert len(events) == 2 and events[0].startswith("t = 0 s: sampled e = [0, 0, 0, 0]")
    assert events[1].startswith("t = 0.001 s: update, u = [")


# ------------------------------------------------------------------------------ 4. state, reset, instances

def test_fmu_state_and_serialization_round_trip_bit_for_bit(new_controller):
    x0, inputs = random_inputs(1, seed=21)[0], random_inputs(82, seed=22)
    c = new_controller()
    c.start(x0)
    run(c, 4, inputs[:42])  # 10.5 periods: the state holds a sample taken mid-period
    t = 42 * T / 4
    state = c.fmu.getFMUstate()
    blob = c.fmu.serializeFMUstate(state)
    assert c.fmu.serializeFMUstate(state) == blob
    continuation = run(c, 4, inputs[42:], t0=t)

    c.fmu.setFMUstate(state)
    assert run(c, 4, inputs[42:], t0=t).tobytes() == continuation.tobytes()
    c.fmu.freeFMUstate(state)

    other = new_controller("other")  # a fresh instance, never initialised
    restored = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(restored)
    other.fmu.freeFMUstate(restored)
    assert run(other, 4, inputs[42:], t0=t).tobytes() == continuation.tobytes()


def test_deserializing_garbage_is_refused(new_controller):
    c = new_controller()
    c.start(THETA_EQ * 2)
    blob = c.fmu.serializeFMUstate(c.fmu.getFMUstate())
    with pytest.raises(FMICallException) as caught:
        c.fmu.deSerializeFMUstate(b"\0" * len(blob))
    assert caught.value.status == FMI2_ERROR
    assert "not a state of this FMU" in c.errors()[-1][1]


def test_reset_returns_to_the_initial_behaviour(new_controller):
    x0, inputs = random_inputs(1, seed=31)[0], random_inputs(30, seed=32)
    c = new_controller()
    c.start(x0)
    first = run(c, 3, inputs)
    c.fmu.terminate()
    c.fmu.reset()
    c.fmu.enterInitializationMode()  # no setupExperiment: start time 0
    c.fmu.setReal(VR_IN, list(x0))
    c.fmu.exitInitializationMode()
    assert run(c, 3, inputs).tobytes() == first.tobytes()


def test_two_instances_run_independently(new_controller):
    xa, xb = random_inputs(2, seed=41)
    ia, ib = random_inputs(40, seed=42), random_inputs(40, seed=43)
    alone = []
    for x0, inputs in ((xa, ia), (xb, ib)):
        c = new_controller()
        c.start(x0)
        alone.append(run(c, 2, inputs))
        c.free()
    a, b = new_controller("a"), new_controller("b")
    a.start(xa)
    b.start(xb)
    ua, ub = [], []
    for n in range(40):
        ua.append(a.step(n * T / 2, T / 2, ia[n]))
        ub.append(b.step(n * T / 2, T / 2, ib[n]))
    assert np.array(ua).tobytes() == alone[0].tobytes()
    assert np.array(ub).tobytes() == alone[1].tobytes()


# ------------------------------------------------------------------------------ 5. the archive

def test_archive_contents(fmu, md):
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
        library = archive.read(f"binaries/linux64/{md.coSimulation.modelIdentifier}.so")
    assert names == sorted(names)
    assert {"sources/discrete_controller.c", "sources/fmi2_functions.c", "sources/model.h",
            "sources/model_config.h"} <= set(names)
    assert all(f"sources/{s}" in names for s in source_files(md))
    assert not [n for n in names if n.endswith((".py", ".pyc")) or "__pycache__" in n]
    assert b"libpython" not in library and b"Py_Initialize" not in library


def test_library_needs_no_python(unzipped, md):
    readelf = shutil.which("readelf")
    if readelf is None:
        pytest.skip("readelf (binutils) is not installed")
    library = unzipped / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    dynamic = subprocess.run([readelf, "-d", str(library)], capture_output=True, text=True, check=True).stdout
    needed = [line for line in dynamic.splitlines() if "(NEEDED)" in line]
    assert needed and not [line for line in needed if "python" in line.lower()], needed
    symbols = subprocess.run([readelf, "--dyn-syms", "-W", str(library)], capture_output=True, text=True,
                             check=True).stdout
    exported = {line.split()[-1] for line in symbols.splitlines() if " GLOBAL " in line and " UND " not in line}
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2SerializeFMUstate", "fmi2GetRealStatus"} <= exported
    assert all(name.startswith("fmi2") for name in exported), exported


def _entries(path):
    with zipfile.ZipFile(path) as archive:
        return {info.filename: (archive.read(info), info.date_time, info.external_attr)
                for info in archive.infolist()}


def test_build_is_deterministic_and_the_guid_follows_the_content(fmu, tmp_path):
    """Every entry is the same bytes in a second build, but the macOS library: Zig's Mach-O linker
    writes a random LC_UUID (and signs the arm64 slice over it), so those bytes differ; its size does not."""
    again = build(tmp_path / "again.fmu")
    first, second = _entries(fmu), _entries(again)
    assert list(first) == list(second)
    for name in first:
        if name.startswith("binaries/darwin64/"):
            assert len(first[name][0]) == len(second[name][0])
        else:
            assert first[name] == second[name], name
    A, B, C, S0 = DESIGN
    A = A.copy()
    A[3, 5] = np.nextafter(A[3, 5], np.inf)
    changed = build(tmp_path / "changed.fmu", design=(A, B, C, S0))
    assert read_model_description(str(changed)).guid != read_model_description(str(fmu)).guid


def test_sources_compile_for_another_importer(unzipped, md, tmp_path, new_controller):
    """Compile sources/ as an importer would (strict warnings), swap the library in, get the same run."""
    import fmpy

    compiler = find_c_compiler()
    copy = tmp_path / "copy"
    shutil.copytree(unzipped, copy)
    library = copy / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    library.unlink()
    include = Path(fmpy.__file__).parent / "c-code"
    sources = [str(copy / "sources" / s) for s in source_files(md)]
    subprocess.run(compiler + ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-fPIC", "-shared",
                               f"-I{copy / 'sources'}", f"-I{include}", "-o", str(library)] + sources,
                   check=True, capture_output=True, text=True)
    x0, inputs = random_inputs(1, seed=51)[0], random_inputs(16, seed=52)
    shipped = new_controller("shipped")
    shipped.start(x0)
    rebuilt = Controller(copy, md, "rebuilt")
    try:
        rebuilt.start(x0)
        assert run(rebuilt, 2, inputs).tobytes() == run(shipped, 2, inputs).tobytes()
    finally:
        rebuilt.free()


# ------------------------------------------------------------------------------ 6. other masters

def test_simulate_fmu_with_an_input_signal(fmu):
    periods, k = 40, 2
    times = np.arange(periods * k + 1) * (T / k)
    signal = np.zeros(len(times), dtype=[("time", float), ("v1", float), ("v2", float), ("y1", float),
                                         ("y2", float)])
    signal["time"] = times
    signal["v1"] = THETA_EQ[0] + 0.1 * np.sin(200.0 * times)
    signal["v2"] = THETA_EQ[1] + 0.05
    signal["y1"] = THETA_EQ[0] + 0.02 * np.cos(300.0 * times)
    signal["y2"] = THETA_EQ[1] - 20.0 * times
    result = simulate_fmu(str(fmu), start_time=0.0, stop_time=periods * T, output_interval=T / k,
                          input=signal, output=["u1", "u2"])

    def x(n):
        return [signal[name][n] for name in ("v1", "v2", "y1", "y2")]

    expected, u0 = reference(e_of(x(0)), [e_of(x(n)) for n in range(0, periods * k, k)])
    u = np.column_stack([result["u1"], result["u2"]])
    assert len(u) == periods * k + 1
    np.testing.assert_allclose(u[0], u0, rtol=1e-12)
    np.testing.assert_allclose(u[k::k], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_array_equal(u[k + 1::k], u[k:-1:k])  # held between sample instants


def test_ecos_runs_the_fmu(fmu):
    ecospy = pytest.importorskip("ecospy")
    try:
        structure = ecospy.EcosSimulationStructure()
    except Exception as error:  # noqa: BLE001 - ecospy raises bare Exceptions (e.g. libtbb12 missing)
        pytest.skip(f"ecospy cannot start: {error}")
    x0 = [THETA_EQ[0] + 0.1, THETA_EQ[1] - 0.05, THETA_EQ[0] + 0.02, THETA_EQ[1]]
    rows = []
    try:
        structure.add_model("controller", str(fmu))
        structure.add_parameter_set("start", {f"controller::{n}": float(v) for n, v in zip(native.INPUT_NAMES, x0)})
        simulation = ecospy.EcosSimulation(structure=structure, step_size=T / 4)
        try:

            class Recorder(ecospy.SimulationListener):
                def post(self, info):
                    rows.append((simulation.get_real("controller::u1"), simulation.get_real("controller::u2")))

            assert simulation.init(0.0, "start")
            simulation.add_listener("recorder", Recorder())
            simulation.step(40)
            simulation.terminate()
        finally:
            simulation.free()
    finally:
        structure.free()
    expected, _ = reference(e_of(x0), [e_of(x0)] * 10)
    np.testing.assert_allclose(np.array(rows)[3::4], expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


# ------------------------------------------------------------------------------ the builder's errors

def test_builder_reports_every_problem(tmp_path):
    A, B, C, S0 = DESIGN
    bad_b = B[:, :3]
    bad_s0 = S0.copy()
    bad_s0[2, 1] = np.nan
    with pytest.raises(InvalidControllerDataError) as caught:
        write_discrete_controller_fmu(tmp_path / "x.fmu", A, bad_b, C, bad_s0, -1e-3, (0.0, float("inf")),
                                      model_identifier="2bad")
    error = caught.value
    assert isinstance(error, ValueError)
    text = str(error)
    for fragment in ("B must have shape (8, 4) (ns = 8), got (8, 3)", "S0 must be finite, got nan at S0[3,2]",
                     "sample_period must be > 0 s, got -0.001", "theta_eq[1] must be finite, got inf",
                     "model_identifier must be a C identifier"):
        assert fragment in text, text
    assert len(error.problems) == 5
    with pytest.raises(InvalidControllerDataError, match="A must be square"):
        write_discrete_controller_fmu(tmp_path / "x.fmu", A[:, :3], B, C, S0, T, THETA_EQ)
    with pytest.raises(InvalidControllerDataError, match="information name 'A\\[1,1\\]' is taken"):
        write_discrete_controller_fmu(tmp_path / "x.fmu", A, B, C, S0, T, THETA_EQ, information={"A[1,1]": 1.0})
    assert not (tmp_path / "x.fmu").exists()


def test_missing_compiler_is_a_clear_error(tmp_path):
    A, B, C, S0 = DESIGN
    with pytest.raises(CompilerNotFoundError, match="no-such-cc.*was not found"):
        write_discrete_controller_fmu(tmp_path / "x.fmu", A, B, C, S0, T, THETA_EQ, compiler="no-such-cc")
