"""The master's compiled hot loop makes the same FMI calls as the Python loop: the same results to the
last bit, the same failure with the FMU's reason, and the Python loop where no compiler is."""
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from cosim.errors import CoSimulationError
from cosim.fmi.compiled_loop import jacobi_steps_function
from cosim.fmi.master import Master
from cosim.thesis.experiments import closed_loop_description, coupling_policy
from cosim.thesis.native import build_study_units, continuous_controller_fmu

from .tiny_loop import RECORD, STOP, H, V, build_tiny_fmus, tiny_system

THETA0 = (0.0, math.radians(30.0))
STEP = math.radians(10.0)
RECORDED = ("plant.theta1", "plant.theta2", "plant.omega1", "plant.omega2", "plant.tau1", "plant.tau2",
            "controller.u1", "controller.u2")

pytestmark = pytest.mark.skipif(jacobi_steps_function() is None, reason="no C compiler to build the loop with")


@pytest.fixture(scope="module")
def native_loop(tmp_path_factory):
    """PlanarArmC under the native continuous controller at THETA0, as the study couples them."""
    out = tmp_path_factory.mktemp("compiled_loop")
    assert build_study_units(out) is None
    plant = out / "PlanarArmC.fmu"
    controller = continuous_controller_fmu(out / "designs", THETA0)
    policy = coupling_policy(plant, controller, THETA0)
    return closed_loop_description(plant, controller, THETA0, **policy.options), policy


def _run(system, compiled, stop, step, output_interval, commands, record, written=None, progressed=None,
         **options):
    """The run's result; what it wrote and the times it reported, appended to ``written``, ``progressed``."""
    master = Master(system, compiled_loop=compiled)
    try:
        return master.simulate(stop, step, output_interval, commands, record,
                               writer=None if written is None else written.append,
                               progress=None if progressed is None else progressed.append, **options)
    finally:
        master.free()


def _assert_same_rows(first, second):
    assert len(first) == len(second) > 0
    np.testing.assert_array_equal(np.array(first), np.array(second))


def _ramp_then_step(times):
    """A ramp over the first 0.5 s (the inputs change at every step), held, then a step at 1 s."""
    times = np.asarray(times, dtype=float)
    change = STEP * np.minimum(times / 0.5, 1.0) + STEP * (times >= 1.0)
    return {"v1": THETA0[0] + change, "v2": THETA0[1] - change}


def test_the_native_loop_gives_the_same_bits_compiled_and_in_python(native_loop):
    """Also the rows written as they come and the progress reported: the compiled loop records in
    blocks (every step for 20 ms after the start and the step at 1 s: blocks full of recorded steps)."""
    system, policy = native_loop
    options = dict(initial_step=1e-5, breakpoints=(1.0,), commands_at="end",  # a refined start: uneven steps
                   fine_output=(policy.comm_step, 0.02))
    written, progressed = {}, {}
    python, compiled = (_run(system, flag, 2.0, policy.comm_step, 8 * policy.comm_step, _ramp_then_step, RECORDED,
                             written.setdefault(flag, []), progressed.setdefault(flag, []), **options)
                        for flag in (False, True))
    assert python.dtype == compiled.dtype and len(python) == len(compiled) > 400
    for name in python.dtype.names:
        np.testing.assert_array_equal(compiled[name], python[name], err_msg=name)
    assert math.degrees(compiled["theta1"][-1] - THETA0[0]) > 10.0  # it moved: a real response (20 deg asked)
    _assert_same_rows(written[True], written[False])
    assert written[True] == [tuple(row) for row in compiled.tolist()]
    assert progressed[True] == progressed[False] and len(progressed[True]) == len(compiled) // 50


def test_pythonfmu_units_give_the_same_bits_compiled_and_in_python(tmp_path):
    system = tiny_system(build_tiny_fmus(tmp_path))
    python, compiled = (_run(system, flag, STOP, H, 5 * H, lambda t: {"v": V}, RECORD) for flag in (False, True))
    for name in python.dtype.names:
        np.testing.assert_array_equal(compiled[name], python[name], err_msg=name)


def test_a_failing_call_stops_the_compiled_loop_with_the_fmus_reason(native_loop):
    """Commands that jump to 1e300 rad after 50 ms: PlanarArmC's state overflows in the step after
    the jump (t = 51 ms, a step between two recorded samples: inside the compiled block), the FMU
    returns fmi2Error, and both loops stop there with the same message and the FMU's reason."""
    system, policy = native_loop

    def runaway(times):  # finite commands that end in an overflow of the arm's state
        times = np.asarray(times, dtype=float)
        big = np.where(times > 0.05, 1e300, 0.0)
        return {"v1": THETA0[0] + big, "v2": THETA0[1] + big}

    errors, written = [], {}
    for flag in (False, True):
        with pytest.raises(CoSimulationError) as caught:
            _run(system, flag, 0.2, policy.comm_step, 8 * policy.comm_step, runaway, RECORDED,
                 written.setdefault(flag, []))
        errors.append(str(caught.value))
    assert errors[0] == errors[1]
    assert "plant: fmi2DoStep(t = 0.051 s" in errors[1] and "not finite" in errors[1]
    _assert_same_rows(written[True], written[False])  # the rows before the failure were written
    assert 0.051 - 8 * policy.comm_step < written[True][-1][0] < 0.051  # the last sample before it


def test_a_recorded_value_that_is_not_finite_stops_both_loops_alike(tiny_fmus):
    """The tiny loop with a command of 1e308: u and then y overflow to inf with every call returning
    fmi2OK; both loops stop at the first recorded sample that is not finite, with the same message, after
    writing the same rows."""
    system = tiny_system(tiny_fmus)
    errors, written = [], {}
    for flag in (False, True):
        with pytest.raises(CoSimulationError, match="not finite") as caught:
            _run(system, flag, STOP, H, H, lambda t: {"v": np.where(np.asarray(t) > 0.1, 1e308, V)}, RECORD,
                 written.setdefault(flag, []))
        errors.append(str(caught.value))
    assert errors[0] == errors[1] and "the loop diverged" in errors[0]
    _assert_same_rows(written[True], written[False])
    assert 0.1 <= written[True][-1][0] < 0.2


def test_without_a_compiler_the_python_loop_runs(tmp_path):
    """No cc, gcc, clang on PATH, no ziglang, an empty cache: the function says None, no error."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text("import sys\nsys.modules['ziglang'] = None\n")
    environment = {key: value for key, value in os.environ.items() if key != "CC"}
    environment.update(PATH=str(bin_dir), ARMCOSIM_CACHE_DIR=str(tmp_path / "cache"),
                       PYTHONPATH=os.pathsep.join([str(site)] + sys.path))
    code = "from cosim.fmi.compiled_loop import jacobi_steps_function; print(jacobi_steps_function())"
    result = subprocess.run([sys.executable, "-c", code], env=environment, capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "None"
    assert not any((tmp_path / "cache").glob("*")) if (tmp_path / "cache").exists() else True
