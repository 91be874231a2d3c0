"""The monolithic reference loop against things that do not come from it.

* The linear closed loop must be the decoupled transfer matrix diag(c1/w1(s), c2/w2(s)) of Eq. IV.1.4,
  built here from the thesis' poles with scipy.signal (not from the design code).
* The nonlinear loop must reproduce numbers the thesis prints: Table V.8's slip column and maximum
  error (a reduced set of rows, read from cosim/thesis/data/table_V8.csv), Fig. V.19's -3.3 deg (joint 2
  only), Fig. V.18's 0.003 deg (joint 1 only) and Fig. V.15's 43.2 deg stepper angle (ramp).
"""

import csv
import math

import numpy as np
import pytest
import scipy.signal

from controller_fmu import manipulator_design
from cosim.thesis import metrics
from cosim.thesis.printed import THESIS_DATA
from cosim.analysis.reference import (
    RESULT_FIELDS,
    RESULT_UNITS,
    IntegrationError,
    ReferenceInputError,
    simulate_reference,
)
from cosim.thesis.signals import RampCommand, StepCommand, StraightLineCommand, step_command_deg
from plant_fmu.parameters import TABLE_II_1


# Chapter V's closed-loop poles, typed from the text (seed lines 1265-1267), not from the code.
W1_ROOTS = (-3.2 + 0.2j, -3.2 - 0.2j, -900.0)
W2_ROOTS = (-3.0 + 1.0j, -3.0 - 1.0j, -800.0)


@pytest.fixture(scope="module")
def designs():
    cache = {}

    def get(theta2_deg):
        if theta2_deg not in cache:
            cache[theta2_deg] = manipulator_design(math.radians(theta2_deg))
        return cache[theta2_deg]

    return get


def _decoupled_step(roots, times):
    w = np.real(np.poly(roots))  # w_i(s), Eq. IV.1.3
    c = np.real(-np.prod(roots))  # c_i = -p1 p2 p3: unit DC gain (Eq. D.2.7)
    _, y = scipy.signal.step((c, w), T=times)
    return y


@pytest.mark.parametrize("theta2_deg, delta_deg, step_time", [(0.0, (10.0, -20.0), 0.0), (90.0, (5.0, 15.0), 0.5)])
def test_linear_loop_is_decoupled_transfer_function(designs, theta2_deg, delta_deg, step_time):
    """Eq. IV.1.4: theta_i - theta_i0 = (c_i / w_i(s)) dv_i, each joint on its own (to 1e-8 rad)."""
    theta0 = (0.3, math.radians(theta2_deg))
    delta = np.radians(delta_deg)
    command = StepCommand(theta0, delta, step_time=step_time)
    result = simulate_reference(theta0, command, 6.0, 0.005, plant="linear", design=designs(theta2_deg))
    time = result["time"]
    after = time >= step_time
    expected = np.zeros((2, time.size))
    for j, roots in enumerate((W1_ROOTS, W2_ROOTS)):
        expected[j, after] = delta[j] * _decoupled_step(roots, time[after] - step_time)
    assert np.max(np.abs(result["theta1"] - theta0[0] - expected[0])) < 1e-8
    assert np.max(np.abs(result["theta2"] - theta0[1] - expected[1])) < 1e-8


def _table_v8_rows():
    with open(THESIS_DATA / "table_V8.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return [r for r in rows if float(r["theta20"]) in (0.0, 135.0) and float(r["dv"]) in (10.0, 30.0)]


@pytest.mark.parametrize("row", _table_v8_rows(), ids=lambda r: f"th20={r['theta20']},dv={r['dv']}")
def test_table_v8_slip_and_max_error(designs, row):
    """Table V.8, rows theta20 = 0 and 135 deg, dv = 10 and 30 deg: the slip flag exactly, and
    |max error| within 10 % (the thesis prints two digits; this loop gives 0.111/3.17/0.295/2.38 deg
    for the printed 0.11/3.3/0.3/2.5).

    The torque peak comes about 5.7 ms after the step (the -900/-800 poles), so the output is sampled
    at 0.5 ms: the peak of the 10 deg / theta20 = 0 row is 4.255 N.m, 1 % under the 4.3 N.m limit.
    """
    theta20 = float(row["theta20"])
    theta0 = (math.radians(float(row["theta10"])), math.radians(theta20))
    command = step_command_deg((float(row["theta10"]), theta20), float(row["dv"]))
    kwargs = dict(design=designs(theta20))
    nonlinear = simulate_reference(theta0, command, 6.0, 5e-4, plant="nonlinear", **kwargs)
    linear = simulate_reference(theta0, command, 6.0, 5e-4, plant="linear", **kwargs)
    assert metrics.slip_flag(nonlinear) == row["slip"]
    error = metrics.max_error(linear, nonlinear)
    assert abs(error.value_deg) == pytest.approx(float(row["max_err"]), rel=0.10)


@pytest.fixture(scope="module")
def single_joint_errors(designs):
    errors = {}
    for joint, delta in ((1, (50.0, 0.0)), (2, (0.0, 50.0))):
        command = step_command_deg((0.0, 0.0), delta)
        runs = [
            simulate_reference((0.0, 0.0), command, 6.0, 1e-3, plant=p, design=designs(0.0))
            for p in ("linear", "nonlinear")
        ]
        errors[joint] = metrics.max_error(*runs)
    return errors


def test_joint2_only_step_max_error(single_joint_errors):
    """Fig. V.19 (50 deg on joint 2 only): "the maximum error is -3.3 degree" (nonlinear - linear).

    Tolerance 0.1 deg: the printed -3.3 has two digits; this loop gives -3.32 deg.
    """
    error = single_joint_errors[2]
    assert error.value_deg == pytest.approx(-3.3, abs=0.1)
    assert error.joint == 2


def test_joint1_only_step_max_error(single_joint_errors):
    """Fig. V.18 (50 deg on joint 1 only): "the maximum error is 0.003 degree".

    The decoupled loop keeps theta2 at 0, where the arm's equations are linear, so the exact error
    is zero; the thesis' 0.003 deg is its integrator's error. Bound: the printed value.
    """
    assert abs(single_joint_errors[1].value_deg) <= 0.003


def test_ramp_max_electrical_angle(designs):
    """Fig. V.15 (50 deg ramp in 0.625 s on both joints): largest stepper angle 43.2 deg (thesis).

    delta_theta_e = 45 deg(el) |tau| / 4.3 N.m; this loop gives 43.7 deg(el) (peak at 0.32 s).
    Tolerance 2 deg(el).
    """
    command = RampCommand((0.0, 0.0), np.radians([50.0, 50.0]), ramp_time=0.625)
    result = simulate_reference((0.0, 0.0), command, 1.5, 1e-3, design=designs(0.0))
    assert metrics.max_electrical_angle(result) == pytest.approx(43.2, abs=2.0)
    assert metrics.slip_flag(result) == "N"


def test_result_layout_and_rest(designs):
    """Fields, units, the output grid, and an arm left at rest when the command does not change."""
    theta0 = (0.4, math.radians(30.0))
    result = simulate_reference(
        theta0, StepCommand(theta0, (0.0, 0.0)), 0.95, 0.1, plant="nonlinear", design=designs(30.0)
    )
    assert result.dtype.names == RESULT_FIELDS
    assert set(RESULT_UNITS) == set(RESULT_FIELDS)
    assert np.allclose(result["time"], np.append(np.arange(10) * 0.1, 0.95), rtol=0.0, atol=1e-12)
    assert np.all(result["theta1"] == theta0[0]) and np.all(result["theta2"] == theta0[1])
    assert np.all(result["u1"] == 0.0) and np.all(result["tau2"] == 0.0)
    l1, l2 = TABLE_II_1.l1, TABLE_II_1.l2
    assert result["x_tip"][0] == pytest.approx(l1 * math.cos(0.4) + l2 * math.cos(0.4 + theta0[1]))


def test_delayed_step_and_right_continuous_input(designs):
    """A step at t = 1 s: nothing moves before it; u jumps to G dv at the step (u = G v + ...)."""
    design = designs(0.0)
    delta = np.radians([10.0, 10.0])
    command = StepCommand((0.0, 0.0), delta, step_time=1.0)
    result = simulate_reference((0.0, 0.0), command, 1.5, 0.25, plant="nonlinear", design=design)
    before = result["time"] < 1.0
    assert np.all(result["theta1"][before] == 0.0) and np.all(result["u1"][before] == 0.0)
    at = np.flatnonzero(result["time"] == 1.0)[0]
    assert np.allclose([result["u1"][at], result["u2"][at]], design.G @ delta, rtol=1e-12, atol=0.0)


def test_saturated_torque_model_bounds_torque(designs):
    """The plateau model caps |tau| at tau_max; below the limit it equals the linear model."""
    design = designs(0.0)
    big = step_command_deg((0.0, 0.0), 30.0)
    capped = simulate_reference((0.0, 0.0), big, 0.3, 1e-3, design=design, torque_model="saturated")
    assert metrics.max_abs_torque(capped).max() <= TABLE_II_1.tau_max * (1 + 1e-12)
    small = step_command_deg((0.0, 0.0), 5.0)
    a = simulate_reference((0.0, 0.0), small, 0.3, 1e-2, design=design, torque_model="saturated")
    b = simulate_reference((0.0, 0.0), small, 0.3, 1e-2, design=design, torque_model="linear")
    assert np.max(np.abs(a["theta2"] - b["theta2"])) < 1e-9


def test_radau_agrees_with_lsoda(designs):
    command = step_command_deg((0.0, 0.0), 10.0)
    a = simulate_reference((0.0, 0.0), command, 1.0, 0.05, plant="linear", design=designs(0.0))
    b = simulate_reference((0.0, 0.0), command, 1.0, 0.05, plant="linear", design=designs(0.0), method="Radau")
    assert np.max(np.abs(a["theta2"] - b["theta2"])) < 1e-8


def test_straight_line_of_fig_v16(designs):
    """Fig. V.16: the tip drawn along y = 0.40 m, x from -0.70 to 0.70 m in 20 s; "the torques are
    small and therefore no stepper motor slippage is present"; the line ends where it should."""
    command = StraightLineCommand.thesis(20.0)
    theta0 = tuple(command.initial)
    result = simulate_reference(theta0, command, 24.0, 0.02, design=designs(math.degrees(theta0[1])))
    assert metrics.slip_flag(result) == "N"
    assert np.max(np.abs(result["y_tip"] - 0.40)) < 0.03
    assert result["x_tip"][-1] == pytest.approx(0.70, abs=1e-3)


def test_invalid_arguments_are_named():
    command = step_command_deg((0.0, 0.0), 10.0)
    with pytest.raises(ReferenceInputError) as info:
        simulate_reference((0.0, float("nan")), command, -1.0, 0.0, plant="quadratic", torque_model="cubic")
    message = str(info.value)
    for name in ("theta_eq", "stop_time", "output_interval", "plant", "torque_model"):
        assert name in message
    with pytest.raises(ReferenceInputError, match="command"):
        simulate_reference((0.0, 0.0), lambda t: (0.0, 0.0), 1.0, 0.1)
    assert issubclass(ReferenceInputError, ValueError)


def test_solver_failure_is_an_error_naming_the_piece(designs):
    """Tolerances LSODA cannot meet once the arm moves (the piece at rest before the step is exact): an
    IntegrationError with the method, the piece and LSODA's reason, never the uninitialised output
    rows of a failed run."""
    command = StepCommand((0.0, 0.0), (0.1, 0.1), step_time=0.5)
    with pytest.raises(IntegrationError, match=r"LSODA failed on \[0.5, 1.0\] s .*tolerances too small"):
        simulate_reference((0.0, 0.0), command, 1.0, 0.1, design=designs(0.0), rtol=1e-16, atol=1e-30)


@pytest.mark.parametrize("plant", ["linear", "nonlinear"])
def test_jacobian_matches_finite_differences(designs, plant):
    from cosim.analysis.reference import ClosedLoop

    loop = ClosedLoop((0.2, 0.7), designs(40.0), params=TABLE_II_1, plant=plant, torque_model="linear")
    rng = np.random.default_rng(1)
    z = np.concatenate([loop.x_eq, np.zeros(4)]) + 0.05 * rng.standard_normal(10)
    v = np.array([0.3, 0.9])
    h = 1e-6
    numeric = np.column_stack(
        [(loop.rhs(z + h * e, v) - loop.rhs(z - h * e, v)) / (2 * h) for e in np.eye(10)]
    )
    assert np.allclose(loop.jacobian(z), numeric, rtol=1e-6, atol=1e-5)


@pytest.mark.parametrize("plant, torque_model", [("linear", "linear"), ("nonlinear", "linear"), ("nonlinear", "saturated")])
def test_rhs_is_the_loop_of_figure_i2(designs, plant, torque_model):
    """ClosedLoop.rhs against the loop assembled here, block by block: u from Fig. I.2 (the
    compensator's output law), the arm from state_derivative (numpy) or A (x - x_eq) + B u, and the
    compensator's x_c' = A_c x_c + B_u u + B_y (y - theta_eq) of its state-space realisation.

    The rhs evaluates the same sums in another order (one precomputed affine map), so each entry is
    within a few eps of the sum of the magnitudes of its terms; 64 eps of that is the bound. Also:
    exactly zero at rest (drives aligned, v = theta_eq, compensator at zero)."""
    from cosim.analysis.reference import ClosedLoop
    from plant_fmu.dynamics import state_derivative
    from plant_fmu.linearization import linearize

    theta_eq = np.array([0.2, 0.7])
    design = designs(40.0)
    loop = ClosedLoop(theta_eq, design, params=TABLE_II_1, plant=plant, torque_model=torque_model)
    Ac, Bc, _, _ = (np.asarray(m, dtype=float) for m in design.compensator.state_space())
    Bu, By = Bc[:, :2], Bc[:, 2:]
    MC, MDy, MG = (np.asarray(m, dtype=float) for m in design.compensator.output_law())
    A, B, _, _ = linearize(theta_eq[0], theta_eq[1], TABLE_II_1)
    x_eq = np.concatenate([theta_eq, [0.0, 0.0], theta_eq])
    rest = np.concatenate([x_eq, np.zeros(4)])
    assert np.all(loop.rhs(rest, theta_eq) == 0.0)

    rng = np.random.default_rng(17)
    eps = np.finfo(float).eps
    for _ in range(20):
        z = rest + rng.standard_normal(10) * np.array([0.3, 0.3, 2.0, 2.0, 0.3, 0.3, 50.0, 50.0, 50.0, 50.0])
        v = theta_eq + rng.uniform(-0.5, 0.5, 2)
        x, xc, y_dev, v_dev = z[:6], z[6:], z[:2] - theta_eq, v - theta_eq
        u = MG @ v_dev + MC @ xc + MDy @ y_dev  # Fig. I.2 solved for u
        u_terms = abs(MG) @ abs(v_dev) + abs(MC) @ abs(xc) + abs(MDy) @ abs(y_dev)
        dxc = Ac @ xc + Bu @ u + By @ y_dev
        dxc_terms = abs(Ac) @ abs(xc) + abs(Bu) @ u_terms + abs(By) @ abs(y_dev)
        if plant == "linear":
            dx = A @ (x - x_eq) + B @ u
            dx_terms = abs(A) @ abs(x - x_eq) + abs(B) @ u_terms
        else:
            dx = state_derivative(x, u, TABLE_II_1, torque_model)
            # x5', x6' = kv u; the accelerations do not depend on u: that the arm sees this state is
            # checked below, how close its plain-float form comes to state_derivative is test_dynamics'
            dx_terms = np.concatenate([[0.0, 0.0, np.inf, np.inf], TABLE_II_1.kv * u_terms])
        expected = np.concatenate([dx, dxc])
        bound = 64 * eps * np.concatenate([dx_terms, dxc_terms])
        got = loop.rhs(z, v)
        assert np.all(np.abs(got - expected) <= bound)
        if plant == "nonlinear":
            np.testing.assert_allclose(got[2:4], expected[2:4], rtol=1e-10, atol=0.0)
