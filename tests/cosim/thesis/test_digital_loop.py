"""DigitalPolePlacementController.fmu coupled with plain held inputs: in our master with the linear arm
(against the exact sampled loop), with the nonlinear arm (against the continuous thesis design), with
a third-party plant, in Ecos and libcosim through an SSP, and in another tool's container."""
import math
import subprocess
import sys

import numpy as np
import pytest
from fmpy import simulate_fmu

from controller_fmu import digital_design
from controller_fmu.discretization import polynomial_hold_discretization
from cosim.analysis.reference import simulate_reference
from cosim.analysis.sampled_loop import simulate_sampled_loop
from cosim.fmi.engines import run_ssp
from cosim.fmi.ssp import write_ssp
from cosim.thesis.experiments import CouplingError, closed_loop_description, simulate_closed_loop
from cosim.thesis.signals import RampCommand, StepCommand

from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from ...error_bounds import gamma
from .test_other_tools import deviation_deg, fmucontainer

T = 1e-3
STEP = math.radians(10.0)


def digital_run(fmu_paths, plant, theta0, command, stop, comm_step=T, **options):
    system = closed_loop_description(plant, fmu_paths["DigitalPolePlacementController"], theta0, sample_period=T,
                                     **options)
    return simulate_closed_loop(system, command, stop, comm_step=comm_step, output_interval=T)


@pytest.mark.parametrize("comm_step", [T, T / 4])
@pytest.mark.parametrize("theta2_deg, command_kind", [(30.0, "step"), (90.0, "ramp")])
def test_with_the_linear_arm_the_loop_is_the_exact_sampled_loop(fmu_paths, comm_step, theta2_deg, command_kind):
    """PlanarArmLinear integrates exactly with held u: the co-simulation is the sampled-data loop
    (the ZOH-sampled arm and the design's difference equation) to rounding."""
    theta0 = (0.0, math.radians(theta2_deg))
    command = StepCommand(theta0, (STEP, STEP)) if command_kind == "step" else RampCommand(theta0, (STEP, -STEP), 0.5)
    result = digital_run(fmu_paths, fmu_paths["PlanarArmLinear"], theta0, command, 3.0, comm_step)
    exact = simulate_sampled_loop(digital_design(theta0[1], T), theta0, command, 3.0, lead=comm_step)
    np.testing.assert_allclose(result["time"], exact["time"], atol=1e-12)
    # rounding only (e^(A T/4) applied four times against e^(A T) once, the two controllers' sums in
    # their own order), carried through the loop: see _rounding_bound (9e-8-4e-7 rad; the runs
    # differ by 6e-11-3.5e-10 rad, depending on the BLAS kernel)
    bound = _rounding_bound(theta0, command, 3.0, round(T / comm_step))
    for name in ("theta1", "theta2"):
        np.testing.assert_allclose(result[name], exact[name], rtol=0, atol=bound)  # rad
    for name in ("u1", "u2"):
        np.testing.assert_allclose(result[name], exact[name], rtol=0, atol=1e-7)  # V


def _rounding_bound(theta0, command, stop, substeps):
    """What rounding alone may put between two runs of the exact sampled loop [rad].

    Each sample rounds the plant's state (the reference's one step and the FMU's ``substeps``, each
    ``Phi x + Gamma u``: gamma(n + m + 1) of ``|Phi||x| + |Gamma||u|``) and each controller's update
    (gamma of ``|s| + T (|A||s| + |B||e|)``, twice: the FMU's and the reference's). Such an error
    reaches theta through the loop's impulse response: the bound is its l1 norm over the run
    (``sum_j ||C L^j||``, 1e6-4e6 from the plant states: the slow poles crowd near z = 1, condition
    numbers near 2e7) times the largest rounding of a sample.
    """
    theta_eq = np.asarray(theta0)
    design = digital_design(theta_eq[1], T)
    A, B, C, _ = linearize(theta_eq[0], theta_eq[1], TABLE_II_1)
    Phi, (Gamma,) = polynomial_hold_discretization(A, B, T, 0)
    n, m, size = A.shape[0], B.shape[1], design.state_size
    loop = np.block([[Phi, Gamma @ design.C], [T * design.B[:, :2] @ C, np.eye(size) + T * design.A]])
    steps = round(stop / T)
    sampled = np.asarray(command(T * np.arange(steps) + T), dtype=float) - theta_eq[:, None]
    x, s = np.zeros(n), design.initial_state(np.concatenate([np.zeros(2), np.asarray(command(0.0)) - theta_eq]))
    plant_rounding = controller_rounding = 0.0
    for k in range(steps):
        u, y = design.output(s), C @ x
        e = np.concatenate([y, sampled[:, k]])
        plant_rounding = max(plant_rounding, (1 + substeps) * gamma(n + m + 1) * np.max(np.abs(Phi) @ np.abs(x) + np.abs(Gamma) @ np.abs(u)))
        terms = np.abs(s) + T * (np.abs(design.A) @ np.abs(s) + np.abs(design.B) @ np.abs(e))
        controller_rounding = max(controller_rounding, 2 * gamma(size + 5) * np.max(terms))
        x, s = Phi @ x + Gamma @ u, design.update(s, e)
    power, from_plant, from_controller = np.eye(n + size), 0.0, 0.0
    for _ in range(steps):
        from_plant += np.max(np.abs(power[:2, :n]).sum(axis=1))
        from_controller += np.max(np.abs(power[:2, n:]).sum(axis=1))
        power = loop @ power
    return from_plant * plant_rounding + from_controller * controller_rounding


@pytest.mark.parametrize("plant, bound_deg", [("linear", 2e-3), ("nonlinear", 5e-3)])
def test_the_delta_redesign_at_1_kHz_follows_the_continuous_design(fmu_paths, plant, bound_deg):
    """10 deg step at theta20 = 0: the digital loop against the continuous thesis design (the
    monolithic loop, same plant). Measured: linear 8.8e-4 deg; nonlinear 1.9e-3 deg (the design's M
    matches the continuous loop's rejection of joint accelerations, so the arm's Coriolis terms are
    rejected as the thesis' compensator rejects them)."""
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (STEP, STEP))
    name = {"linear": "PlanarArmLinear", "nonlinear": "PlanarArm"}[plant]
    result = digital_run(fmu_paths, fmu_paths[name], theta0, command, 6.0)
    continuous = simulate_reference(theta0, command, 6.0, 1e-3, plant=plant)
    assert deviation_deg(result, continuous) < bound_deg


def test_a_third_party_plant_that_holds_its_inputs_gives_the_same_loop(fmu_paths, third_party_plant):
    """Nothing is extrapolated on either side: any plant that holds its inputs couples as ours does."""
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (STEP, STEP))
    ours = digital_run(fmu_paths, fmu_paths["PlanarArm"], theta0, command, 2.0)
    theirs = digital_run(fmu_paths, third_party_plant, theta0, command, 2.0)
    assert deviation_deg(theirs, ours) < 1e-6  # the two plants' own integration errors


def test_a_step_that_does_not_fit_the_sample_period_is_refused(fmu_paths):
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (STEP, STEP))
    with pytest.raises(CouplingError, match=r"not the sample period 0\.001 s or a whole fraction"):
        digital_run(fmu_paths, fmu_paths["PlanarArm"], theta0, command, 1.0, comm_step=3e-4)
    with pytest.raises(CouplingError, match="sample period"):  # a refined start off the grid
        system = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["DigitalPolePlacementController"], theta0)
        simulate_closed_loop(system, command, 1.0, comm_step=T, initial_step=1e-5 * 3)


@pytest.mark.parametrize("engine", ["ecos", "libcosim"])
def test_the_engines_run_the_digital_loop_as_our_master_does(fmu_paths, tmp_path, engine):
    pytest.importorskip({"ecos": "ecospy", "libcosim": "libcosimpy"}[engine])
    theta0 = (0.0, 0.0)
    system = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["DigitalPolePlacementController"], theta0)
    command = StepCommand(theta0, (STEP, STEP))
    ours = simulate_closed_loop(system, command, 2.0, comm_step=T, output_interval=1e-2, commands_at="start")
    path = write_ssp(system, tmp_path / "digital.ssp")
    result = run_ssp(path, engine, T, 2.0, ["plant.theta1", "plant.theta2"], start_values={"v1": STEP, "v2": STEP},
                     output_interval=1e-2)
    assert deviation_deg(result, ours) < 1e-9


def test_in_another_tools_container_with_default_parameters(fmu_paths, tmp_path):
    """fmucontainer's Jacobi with held inputs, both FMUs with their defaults (theta_eq = 0, T = 1 ms),
    at the sample period: the loop of our own master (the continuous pair there: 2.7 deg off)."""
    loop = fmucontainer((fmu_paths["PlanarArm"], fmu_paths["DigitalPolePlacementController"]), tmp_path, T)
    result = simulate_fmu(str(loop), start_values={"v1": STEP, "v2": STEP}, stop_time=6.0, output_interval=T)
    system = closed_loop_description(fmu_paths["PlanarArm"], fmu_paths["DigitalPolePlacementController"], (0.0, 0.0))
    ours = simulate_closed_loop(system, StepCommand((0.0, 0.0), (STEP, STEP)), 6.0, comm_step=T, output_interval=T,
                                commands_at="start")
    assert deviation_deg(result, ours) < 1e-9


@pytest.mark.parametrize("by_path", [False, True])
def test_the_cli_takes_a_sample_period_for_the_digital_controller_by_name_or_path(fmu_paths, tmp_path, by_path):
    controller = str(fmu_paths["DigitalPolePlacementController"]) if by_path else "digital"
    completed = subprocess.run(
        [sys.executable, "-m", "cosim", "simulate", "--controller", controller, "--sample-period", "0.002",
         "--step", "10", "--stop-time", "0.1", "--out", str(tmp_path / "run.csv"),
         "--fmu-dir", str(fmu_paths["PlanarArm"].parent)],
        capture_output=True, text=True, check=False)
    assert completed.returncode == 0, completed.stderr
    assert "sampled every 0.002 s" in completed.stdout
    assert np.genfromtxt(tmp_path / "run.csv", delimiter=",", names=True)["time"][-1] == pytest.approx(0.1)


def test_the_cli_refuses_a_sample_period_for_the_continuous_controller(fmu_paths):
    completed = subprocess.run(
        [sys.executable, "-m", "cosim", "simulate", "--sample-period", "0.002", "--step", "10",
         "--fmu-dir", str(fmu_paths["PlanarArm"].parent)],
        capture_output=True, text=True, check=False)
    assert completed.returncode == 2
    assert "--sample-period and --design-method go with --controller digital" in completed.stderr
    assert len(completed.stderr.strip().splitlines()) == 1
