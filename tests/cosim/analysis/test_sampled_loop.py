"""The exact sampled-data loop (cosim.analysis.sampled_loop) against independent checks: the design's
intended discrete poles, and the continuous loop (a different plant model: LSODA on the linear arm)."""
import math

import numpy as np
import pytest
import scipy.linalg

from controller_fmu import digital_design
from cosim.analysis.reference import simulate_reference
from cosim.analysis.sampled_loop import sampled_loop_radius, simulate_sampled_loop
from cosim.errors import InputError
from cosim.thesis.signals import StepCommand
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from ...error_bounds import assert_eigenvalues, backward_errors, eigensolver_perturbation


@pytest.mark.parametrize("theta2_deg, T", [(0.0, 1e-3), (90.0, 5e-3)])
def test_the_radius_is_the_slowest_designed_pole(theta2_deg, T):
    design = digital_design(math.radians(theta2_deg), T)
    radius = sampled_loop_radius(design, (0.0, math.radians(theta2_deg)))
    # the slowest pole is e^(-0.5 T) (the observer's -0.5 1/s), an eigenvalue of condition number
    # 1.4e5-1.7e6 (the slow poles crowd near z = 1): within kappa ||E|| of it (4e-9-5e-8), E the
    # eigensolver's and the loop's rounding (the loop built here from expm, apart from the product's)
    loop = _loop(design, theta2_deg)
    wanted = design.discrete_poles
    rounding = eigensolver_perturbation(loop)
    assert np.max(backward_errors(loop, wanted)) <= rounding  # the design exact to that rounding
    groups = assert_eigenvalues(loop, wanted, 2.0 * rounding)
    slowest = next(g for g in groups if np.max(np.abs(g["wanted"])) == np.max(np.abs(wanted)))
    assert len(slowest["members"]) == 1
    np.testing.assert_allclose(radius, np.max(np.abs(wanted)), rtol=0, atol=slowest["coefficient_bounds"][0])


def _loop(design, theta2_deg):
    """The sampled loop ``[x; s]_(k+1)`` of the linear arm (ZOH by one expm) and the design."""
    A, B, C, _ = linearize(0.0, math.radians(theta2_deg), TABLE_II_1)
    n, m = B.shape
    T = design.sample_period
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = A * T, B * T
    exponential = scipy.linalg.expm(block)
    Phi, Gamma = exponential[:n, :n], exponential[:n, n:]
    p = C.shape[0]
    return np.block([[Phi, Gamma @ design.C], [T * design.B[:, :p] @ C, np.eye(design.state_size) + T * design.A]])


def test_an_emulation_that_diverges_has_radius_above_one():
    assert sampled_loop_radius(digital_design(0.0, 1e-3, method="zoh"), (0.0, 0.0)) > 1.0


def test_the_step_response_tends_to_the_continuous_loop():
    """10 deg step at 0.2 ms: within 1e-4 deg of the continuous design on the linear arm (measured
    3.6e-5 deg; the design's deviation is first order in T)."""
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(10.0),) * 2)
    T = 2e-4
    loop = simulate_sampled_loop(digital_design(0.0, T), theta0, command, 5.0)
    continuous = simulate_reference(theta0, command, 5.0, 1e-3, plant="linear")
    for joint in ("theta1", "theta2"):
        deviation = np.max(np.abs(loop[joint] - np.interp(loop["time"], continuous["time"], continuous[joint])))
        assert math.degrees(deviation) < 1e-4
    np.testing.assert_allclose(loop["theta1"][-1], math.radians(10.0), rtol=1e-3)


def test_a_stop_time_off_the_sample_grid_is_refused():
    with pytest.raises(InputError, match="stop_time must be a positive whole multiple of the sample period"):
        simulate_sampled_loop(digital_design(0.0, 1e-3), (0.0, 0.0), lambda t: np.zeros((2,) + np.shape(t)), 0.0105)
