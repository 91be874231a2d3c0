"""cosim.analysis.linear_loop: the python-control loop against the design, the thesis' T_c(s) and
our own metrics of a simulated response."""
import math

import numpy as np
import pytest

from controller_fmu import THESIS_OBSERVER_POLES, THESIS_POLES, manipulator_design
from cosim.analysis.linear_loop import linear_closed_loop, linear_step_info
from cosim.analysis.reference import simulate_reference
from cosim.thesis import metrics
from cosim.thesis.signals import StepCommand

from ...error_bounds import assert_eigenvalues, solve_error_bound


@pytest.mark.parametrize("theta2_deg", [0.0, 30.0, 90.0, 135.0, -45.0])
def test_loop_poles_are_the_design_poles_and_the_roots_of_Q(theta2_deg):
    theta2 = math.radians(theta2_deg)
    loop = linear_closed_loop((0.0, theta2), manipulator_design(theta2))
    expected = np.array(THESIS_POLES + THESIS_OBSERVER_POLES, dtype=complex)
    # loop.poles() is the eigenvalues of loop.A: compared within what each one's condition number
    # allows (the slow observer poles' reach 1e7-1e8)
    np.testing.assert_allclose(np.sort_complex(loop.poles()), np.sort_complex(np.linalg.eigvals(loop.A)), rtol=1e-12)
    assert_eigenvalues(loop.A, expected)


def test_the_loop_is_the_decoupled_T_c_of_eq_IV_1_4():
    loop = linear_closed_loop((0.0, 0.0), manipulator_design(0.0))
    w1 = np.poly(THESIS_POLES[:3]).real
    w2 = np.poly(THESIS_POLES[3:]).real
    A, B, C, D = loop.A, loop.B, loop.C[:2], loop.D[:2]
    for s in (0.0, 1.0j, 2.0 + 3.0j):
        # C (sI - A)^-1 B + D of the loop's matrices by LU, to the rounding LU allows. Not loop(s):
        # python-control evaluates it by slycot's tb05ad (Hessenberg form of the unbalanced A),
        # whose normwise error bound (n eps ||C|| ||(sI - A)^-1|| ||A|| ||X||) is 2e-3 to 0.6 here,
        # and which gave 2e-7 against the 1e-7 once asserted: the observer's modes, hidden from
        # dv -> dtheta (they cancel in T_c), make sI - A ill-conditioned (cond 1e12 at s = 0).
        T, bound = solve_error_bound(s * np.eye(A.shape[0]) - A, B, C)
        expected = np.diag([w1[-1] / np.polyval(w1, s), w2[-1] / np.polyval(w2, s)])  # c_i / w_i(s)
        assert np.all(np.abs(T + D - expected) <= bound), (T + D - expected, bound)


@pytest.mark.parametrize("theta2_deg, step_deg", [(0.0, 10.0), (90.0, 30.0)])
def test_step_info_agrees_with_our_metrics_on_a_simulated_response(theta2_deg, step_deg):
    """python-control's step_info on the exact loop and cosim.thesis.metrics on the monolithic
    loop's samples (LSODA) measure the same settling time and overshoot."""
    theta0 = (0.0, math.radians(theta2_deg))
    step = (math.radians(step_deg),) * 2
    design = manipulator_design(theta0[1])
    info = linear_step_info(linear_closed_loop(theta0, design), step, metrics.SETTLING_BAND.relative)
    command = StepCommand(theta0, step)
    response = simulate_reference(theta0, command, 30.0, 1e-3, plant="linear", design=design)
    ours_settling = metrics.response_settling_time(response, command.initial, command.target)
    ours_overshoot = metrics.max_peak_overshoot(response, command.initial, command.target)
    assert info["settling_time_s"] == pytest.approx(ours_settling, abs=2e-3)  # python-control's grid: 1 ms
    assert info["overshoot_deg"] == pytest.approx(ours_overshoot, abs=1e-5)
