"""The co-simulated loop (our FMUs, our master) against the monolithic reference loop."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from controller_fmu import manipulator_design
from cosim.analysis.coupling import CouplingSetting, stability_limit
from cosim.thesis.experiments import (
    DEFAULT_COMM_STEP,
    CouplingError,
    check_coupling,
    closed_loop_description,
    coupling_setting,
    simulate_closed_loop,
)
from cosim.fmi.master import CoSimulationError, Master, UnknownVariableError
from cosim.analysis.reference import simulate_reference
from cosim.thesis.signals import StepCommand
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

PLANTS = {"nonlinear": "PlanarArm", "linear": "PlanarArmLinear"}


def deviation_deg(first, second):
    return math.degrees(
        max(np.max(np.abs(first["theta1"] - second["theta1"])), np.max(np.abs(first["theta2"] - second["theta2"])))
    )


@pytest.mark.parametrize("plant", ["nonlinear", "linear"])
@pytest.mark.parametrize("step_deg, bound_deg", [(10.0, 1e-3), (50.0, 5e-3)])
def test_default_coupling_stays_near_the_monolithic_loop(fmu_paths, plant, step_deg, bound_deg):
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(step_deg),) * 2)
    system = closed_loop_description(fmu_paths[PLANTS[plant]], fmu_paths["PolePlacementController"], theta0)
    result = simulate_closed_loop(system, command, 15.0, output_interval=1e-2, initial_step=1e-5)
    reference = simulate_reference(theta0, command, 15.0, 1e-2, plant=plant)
    np.testing.assert_allclose(result["time"], reference["time"], atol=1e-9)
    assert deviation_deg(result, reference) < bound_deg


def test_ramp_command_follows_the_monolithic_loop(fmu_paths):
    """A command that changes every step (Fig. V.15's ramp): the compensator's output at t + h must
    use v(t + h), and reading outputs after setting inputs would corrupt its K(s)u path."""
    from cosim.thesis.signals import RampCommand

    theta0 = (0.0, 0.0)
    command = RampCommand(theta0, (math.radians(50.0),) * 2, 0.625)
    system = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["PolePlacementController"], theta0)
    result = simulate_closed_loop(system, command, 3.0, output_interval=1e-3, initial_step=1e-5)
    reference = simulate_reference(theta0, command, 3.0, 1e-3, plant="nonlinear")
    assert deviation_deg(result, reference) < 1e-3


def test_third_party_plant_that_holds_its_inputs(fmu_paths, third_party_plant):
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(10.0),) * 2)
    system = closed_loop_description(third_party_plant, fmu_paths["PolePlacementController"], theta0)
    controller = system.component("controller").start_values
    assert controller["u_path_extrapolation_order"] == 0 and controller["input_extrapolation_order"] == 1
    result = simulate_closed_loop(system, command, 15.0, comm_step=1e-4, output_interval=1e-2)
    reference = simulate_reference(theta0, command, 15.0, 1e-2, plant="nonlinear")
    assert deviation_deg(result, reference) < 2e-3


def test_predicted_stability_limit_separates_stable_from_diverging(fmu_paths):
    """cosim.analysis.coupling's linear analysis against the real FMUs (a second method)."""
    setting = CouplingSetting(2, 2, 2)
    design = manipulator_design(0.0)
    limit = stability_limit(linearize(0.0, 0.0, TABLE_II_1), design.compensator.state_space(), setting)
    assert 4e-4 < limit < 8e-4
    command = StepCommand((0.0, 0.0), (math.radians(1.0),) * 2)
    system = closed_loop_description(fmu_paths["PlanarArmLinear"], fmu_paths["PolePlacementController"], (0.0, 0.0), setting=setting)
    h = 0.9 * limit
    reference = simulate_reference((0.0, 0.0), command, 2.0, 20 * h, plant="linear")
    below = simulate_closed_loop(system, command, 20 * h * (len(reference) - 1), comm_step=h, output_interval=20 * h)
    assert deviation_deg(below, reference) < 1e-2
    # 25 % beyond the limit the spectral radius exceeds 1 and the loop blows up within 2 s
    try:
        above = simulate_closed_loop(system, command, 2.0, comm_step=1.25 * limit, output_interval=1.25 * limit * 20)
        blew_up = not np.all(np.abs(above["theta1"]) < 1.0)
    except CoSimulationError:
        blew_up = True
    assert blew_up


def test_known_diverging_setting_is_refused():
    with pytest.raises(CouplingError, match="--comm-step 0.001 s is beyond the stable range"):
        check_coupling((0.0, 0.0), 1e-3, coupling_setting(2, True))
    assert check_coupling((0.0, 0.0), DEFAULT_COMM_STEP, coupling_setting(2, True)) > DEFAULT_COMM_STEP


def test_master_names_unknown_variables(fmu_paths):
    system = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["PolePlacementController"], (0.0, 0.0))
    from dataclasses import replace
    from cosim.fmi.master import Connection

    broken = replace(system, connections=system.connections + (Connection("plant.theta3", "controller.y1"),))
    with pytest.raises(UnknownVariableError, match="plant has no variable 'theta3'"):
        Master(broken)


def test_master_refuses_a_negative_step(fmu_paths):
    system = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["PolePlacementController"], (0.0, 0.0))
    master = Master(system)
    try:
        with pytest.raises(ValueError, match="step_size must be a positive number of seconds; got -0.001"):
            master.simulate(1.0, -1e-3, 1e-2, lambda t: {"v1": 0.0, "v2": 0.0}, ["plant.theta1"])
    finally:
        master.free()


def test_simulate_command_writes_the_result_columns(tmp_path, fmu_paths):
    out = tmp_path / "run.csv"
    fmu_dir = Path(fmu_paths["PlanarArm"]).parent
    completed = subprocess.run(
        [sys.executable, "-m", "cosim", "simulate", "--theta1", "0", "--theta2=30", "--step", "10",
         "--stop-time", "1", "--out", str(out), "--fmu-dir", str(fmu_dir)],
        capture_output=True, text=True, check=False,
    )
    assert completed.returncode == 0, completed.stderr
    header = out.read_text().splitlines()[0].split(",")
    assert header == ["time", "theta1", "theta2", "u1", "u2", "tau1", "tau2"]
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data["time"][-1] == pytest.approx(1.0)
    assert data["theta2"][0] == pytest.approx(math.radians(30.0))  # absolute angles, rad


def test_simulate_command_refuses_a_diverging_step(tmp_path, fmu_paths):
    fmu_dir = Path(fmu_paths["PlanarArm"]).parent
    completed = subprocess.run(
        [sys.executable, "-m", "cosim", "simulate", "--step", "10", "--comm-step", "2e-3", "--fmu-dir", str(fmu_dir)],
        capture_output=True, text=True, check=False,
    )
    assert completed.returncode == 2
    assert "beyond the stable range" in completed.stderr and "Traceback" not in completed.stderr
