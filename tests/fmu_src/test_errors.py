"""Bad inputs, steps and parameters: the call fails (fmpy raises) and the log names the variable.

pythonfmu 0.7.0 turns every Python exception of a slave into fmi2Fatal -- a Python slave cannot
return fmi2Error -- so that is the status asserted here; if a pythonfmu release changes it, these
tests fail loudly (the project pins what it works around).
"""
import math

import pytest
from fmpy.fmi2 import fmi2Error, fmi2Fatal

from .fmpy_harness import FMICallException

FAILED = (fmi2Fatal,)  # what pythonfmu 0.7.0 returns for a refused call


def _expect_failure(call, instance, *names):
    with pytest.raises(FMICallException) as info:
        call()
    assert info.value.status in FAILED
    # the slave's own messages (fmi2Error), not pythonfmu's fatal one, must name the variable
    errors = "\n".join(text for status, text in instance.messages if status == fmi2Error)
    for name in names:
        assert name in errors, f"{name!r} not in log:\n{errors}"
    return errors


@pytest.mark.parametrize("fmu, name", [("PlanarArm", "u1"), ("PlanarArmLinear", "u2"),
                                       ("PolePlacementController", "y2"), ("PolePlacementController", "v1"),
                                       ("DigitalPolePlacementController", "y1")])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input(new_instance, fmu, name, value):
    instance = new_instance(fmu).initialize()
    _expect_failure(lambda: instance.set(**{name: value}), instance, name)


@pytest.mark.parametrize("fmu", ["PlanarArm", "PlanarArmLinear", "PolePlacementController"])
@pytest.mark.parametrize("h", [0.0, -1e-3, math.nan])
def test_non_positive_step(new_instance, fmu, h):
    instance = new_instance(fmu).initialize()
    _expect_failure(lambda: instance.step(0.0, h), instance, "communicationStepSize")


def test_digital_controller_refuses_steps_off_its_sample_grid(new_instance):
    """sample_period 1 ms (the default): a step of 0.3 ms is not T/k; 0.5 ms then 1 ms crosses t = 1 ms."""
    controller = new_instance("DigitalPolePlacementController").initialize()
    _expect_failure(lambda: controller.step(0.0, 3e-4), controller, "communicationStepSize 0.0003 s does not fit",
                    "sample_period 0.001 s")
    controller = new_instance("DigitalPolePlacementController").initialize()
    controller.step(0.0, 5e-4)
    _expect_failure(lambda: controller.step(5e-4, 1e-3), controller, "crosses the sample instant 0.001 s")


def test_step_must_continue_from_the_last_communication_point(new_instance):
    arm = new_instance("PlanarArm").initialize()
    arm.step(0.0, 1e-3)
    _expect_failure(lambda: arm.step(0.5, 1e-3), arm, "currentCommunicationPoint")


def _initialize_with(instance, **values):
    instance.fmu.setupExperiment(startTime=0.0)
    instance.fmu.enterInitializationMode()
    instance.set(**values)
    instance.fmu.exitInitializationMode()


@pytest.mark.parametrize(
    "values, names",
    [
        ({"p3_re": 900.0}, ["p3_re"]),
        ({"p1_re": 0.0}, ["p1_re"]),
        ({"p2_im": 0.3}, ["p1_im", "p2_im"]),
        ({"p4_im": 0.0}, ["p5_im"]),
        ({"obs2": 1.0}, ["obs2"]),
        ({"m1": -3.0, "l1": 0.0}, ["m1", "l1"]),
        ({"kv": 0.0}, ["kv"]),
        ({"input_extrapolation_order": 3, "u_path_extrapolation_order": -1},
         ["input_extrapolation_order", "u_path_extrapolation_order"]),
        ({"design_order": 5}, ["design_order"]),
    ],
    ids=["rhp", "imaginary-axis", "non-conjugate", "non-conjugate-w2", "observer", "mass-length", "kv", "orders",
         "design-order"],
)
def test_controller_rejects_bad_parameters(new_instance, values, names):
    c = new_instance("PolePlacementController")
    _expect_failure(lambda: _initialize_with(c, **values), c, *names)


@pytest.mark.parametrize("fmu", ["PlanarArm", "PlanarArmLinear"])
@pytest.mark.parametrize(
    "values, names",
    [
        ({"m2": -1.0}, ["m2"]),
        ({"l2": 0.0}, ["l2"]),
        ({"l1": 0.0, "I1": -0.1, "kf": -0.2}, ["l1", "I1", "kf"]),
        ({"input_extrapolation_order": 5}, ["input_extrapolation_order"]),
        ({"payload": -1.0}, ["payload"]),
        ({"payload": 1e9}, ["payload must be at most 10 (m1 + m2)"]),
    ],
    ids=["negative-mass", "zero-length", "several", "order", "negative-payload", "huge-payload"],
)
def test_plant_rejects_bad_parameters(new_instance, fmu, values, names):
    arm = new_instance(fmu)
    _expect_failure(lambda: _initialize_with(arm, **values), arm, *names)


def test_planar_arm_rejects_bad_torque_model_and_substep(new_instance):
    arm = new_instance("PlanarArm")
    _expect_failure(lambda: _initialize_with(arm, torque_model=2, max_substep=-1.0), arm,
                    "torque_model", "max_substep")


def test_parameters_are_fixed_after_initialization(new_instance):
    arm = new_instance("PlanarArm").initialize()
    _expect_failure(lambda: arm.set(theta1_0=0.1), arm, "theta1_0")


def test_outputs_cannot_be_set(new_instance):
    c = new_instance("PolePlacementController").initialize()
    _expect_failure(lambda: c.set(u1=0.0), c, "u1")
    c2 = new_instance("PolePlacementController").initialize()
    _expect_failure(lambda: c2.set(g11=0.0), c2, "g11")


def test_do_step_before_initialization(new_instance):
    arm = new_instance("PlanarArm")
    arm.fmu.setupExperiment(startTime=0.0)
    _expect_failure(lambda: arm.step(0.0, 1e-3), arm, "fmi2DoStep")


def test_failed_instances_can_be_freed_and_reset_many_times(new_instance, extracted):
    """pythonfmu releases a slave's objects once too often after an exception; the slaves pin them.
    Many failures, frees and resets in one process must neither crash nor corrupt other instances."""
    healthy = new_instance("PlanarArmLinear").initialize()
    healthy.set(u1=0.1)
    for k in range(30):
        arm = extracted["PlanarArmLinear"].instance()
        arm.initialize()
        with pytest.raises(FMICallException):
            arm.set(u1=math.nan)
        if k % 3 == 0:
            arm.fmu.reset()  # a failed instance may be reset and used again
            arm.initialize(theta1_0=0.1)
            arm.step(0.0, 1e-3)
            assert arm.get("theta1") == pytest.approx(0.1, abs=1e-6)
        arm.free()
        healthy.step(k * 1e-3, 1e-3)
    assert healthy.get("theta1") > 0.0
