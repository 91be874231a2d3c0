"""PlanarArm against an independent integration of the arm; PlanarArmLinear against expm."""
import math

import numpy as np
import pytest
import scipy.linalg
from numpy.polynomial import polynomial as P
from scipy.integrate import solve_ivp

from plant_fmu.dynamics import state_derivative
from plant_fmu.kinematics import forward_kinematics
from plant_fmu.linearization import linearize
from plant_fmu.parameters import ArmParameters

THETA0 = (0.3, -0.6)
PAYLOAD = 1.5  # kg at the tip of link 2 (the plant FMUs' parameter payload)


def u_signal(t, scale=1.0):
    return (scale * (0.05 * math.sin(3.0 * t) + 0.02), scale * (-0.04 * math.cos(5.0 * t)))


def input_polynomials(times, samples, k, order):
    """Coefficients (lowest first, in tau = t - t_k) through the last order+1 samples; own code path."""
    first = max(0, k - order)
    taus = np.array(times[first : k + 1]) - times[k]
    values = np.array(samples[first : k + 1])
    degree = len(taus) - 1
    return [P.polyfit(taus, values[:, i], degree) if degree else values[-1:, i] for i in range(2)]


def reference_run(x0, times, samples, h, order, params, torque_model="linear"):
    """solve_ivp (DOP853, rtol 1e-12) of state_derivative, one communication interval at a time."""
    x = np.array(x0, dtype=float)
    states = [x.copy()]
    for k in range(len(times)):
        coeffs = input_polynomials(times, samples, k, order)

        def rhs(tau, state):
            u = [P.polyval(tau, c) for c in coeffs]
            return state_derivative(state, u, params, torque_model)

        sol = solve_ivp(rhs, (0.0, h), x, method="DOP853", rtol=1e-12, atol=1e-13)
        assert sol.success
        x = sol.y[:, -1]
        states.append(x.copy())
    return np.array(states)


def fmu_run(instance, times, samples, h):
    outputs = []
    names = ["theta1", "theta2", "omega1", "omega2", "tau1", "tau2", "x_tip", "y_tip", "dtheta_e1", "dtheta_e2"]
    outputs.append(instance.get_reals(names) + [instance.get("slip")])
    for t, (u1, u2) in zip(times, samples):
        instance.set(u1=u1, u2=u2)
        instance.step(t, h)
        outputs.append(instance.get_reals(names) + [instance.get("slip")])
    return np.array(outputs, dtype=float)


@pytest.mark.parametrize(
    "order, h, torque_model, scale",
    [(0, 5e-3, 0, 1.0), (2, 2.5e-3, 0, 1.0), (1, 1e-3, 1, 40.0)],
    ids=["held-5ms", "quadratic-2.5ms", "saturated-linear-1ms"],
)
def test_planar_arm_agrees_with_solve_ivp(new_instance, order, h, torque_model, scale):
    params = ArmParameters()
    n = int(round(0.5 / h))
    times = [k * h for k in range(n)]
    samples = [u_signal(t, scale) for t in times]
    arm = new_instance("PlanarArm").initialize(
        theta1_0=THETA0[0], theta2_0=THETA0[1], input_extrapolation_order=order, torque_model=torque_model
    )
    out = fmu_run(arm, times, samples, h)
    model = ("linear", "saturated")[torque_model]
    ref = reference_run([THETA0[0], THETA0[1], 0, 0, THETA0[0], THETA0[1]], times, samples, h, order, params, model)
    assert np.max(np.abs(out[:, :2] - ref[:, :2])) < 1e-6  # rad, over 0.5 s
    assert np.max(np.abs(out[:, 2:4] - ref[:, 2:4])) < 1e-4  # rad/s
    spring = params.ktau * np.stack([ref[:, 4] - ref[:, 0], ref[:, 5] - ref[:, 1]], axis=1)
    tau = np.clip(spring, -params.tau_max, params.tau_max) if torque_model else spring
    assert np.max(np.abs(out[:, 4:6] - tau)) < 1e-6 * params.ktau
    tip = np.array([forward_kinematics(a, b, params) for a, b in ref[:, :2]])
    assert np.max(np.abs(out[:, 6:8] - tip)) < 2e-6
    # Fig. II.2: 45 electrical degrees where the linear spring reaches tau_max, whatever the model
    angle = (np.pi / 4) * spring / params.tau_max
    assert np.max(np.abs(out[:, 8:10] - angle)) < 1e-6 * params.ktau * (np.pi / 4) / params.tau_max
    slip = np.any(np.abs(spring) > params.tau_max, axis=1)
    clear = np.all(np.abs(np.abs(spring) - params.tau_max) > 0.01 * params.tau_max, axis=1)
    assert np.array_equal(out[clear, 10].astype(bool), slip[clear])
    if torque_model:
        assert slip.any()  # the saturated case does reach the plateau
    assert arm.get("theta1") != THETA0[0]


def test_planar_arm_starts_at_rest_aligned(new_instance):
    params = ArmParameters()
    arm = new_instance("PlanarArm").initialize(theta1_0=0.4, theta2_0=1.1)
    th1, th2, w1, w2, tau1, tau2, x, y = arm.get_reals(
        ["theta1", "theta2", "omega1", "omega2", "tau1", "tau2", "x_tip", "y_tip"])
    assert (th1, th2, w1, w2, tau1, tau2) == (0.4, 1.1, 0.0, 0.0, 0.0, 0.0)
    assert (x, y) == pytest.approx(forward_kinematics(0.4, 1.1, params), abs=1e-15)
    assert arm.get("slip") is False


def _augmented_step(A, B, h, order):
    """e^(M h) of [[A, B, 0], [0, 0, I], [0, 0, 0]] (order 1) or [[A, B], [0, 0]] (order 0)."""
    n, m = B.shape
    size = n + m * (order + 1)
    M = np.zeros((size, size))
    M[:n, :n] = A
    M[:n, n : n + m] = B
    if order == 1:
        M[n : n + m, n + m :] = np.eye(m)
    E = scipy.linalg.expm(M * h)
    return E[:n, :n], [E[:n, n + k * m : n + (k + 1) * m] for k in range(order + 1)]


def linear_reference(theta0, times, samples, h, order, params):
    """The linearised arm (Eq. II.3.6) stepped exactly by expm, absolute states at every point."""
    A, B, C, D = linearize(theta0[0], theta0[1], params)
    Phi, Gammas = _augmented_step(np.asarray(A), np.asarray(B), h, order)
    x = np.zeros(6)
    eq = np.array([theta0[0], theta0[1], 0, 0, theta0[0], theta0[1]])
    ref = [eq.copy()]
    for k in range(len(times)):
        u = np.array(samples[k])
        x_next = Phi @ x + Gammas[0] @ u
        if order == 1 and k > 0:
            x_next += Gammas[1] @ ((u - np.array(samples[k - 1])) / h)
        x = x_next
        ref.append(eq + x)
    return np.array(ref)


@pytest.mark.parametrize("order, theta0", [(0, (0.0, 0.0)), (0, (0.2, 0.7)), (1, (-0.4, 1.3))])
def test_planar_arm_linear_agrees_with_expm(new_instance, order, theta0):
    params = ArmParameters()
    h = 1e-3
    times = [k * h for k in range(500)]
    samples = [u_signal(t) for t in times]
    arm = new_instance("PlanarArmLinear").initialize(
        theta1_0=theta0[0], theta2_0=theta0[1], input_extrapolation_order=order
    )
    out = fmu_run(arm, times, samples, h)
    ref = linear_reference(theta0, times, samples, h, order, params)
    eq = ref[0]
    assert np.max(np.abs(out[:, :2] - ref[:, :2])) < 1e-8
    assert np.max(np.abs(out[:, 2:4] - ref[:, 2:4])) < 1e-7
    tau = params.ktau * np.stack([ref[:, 4] - ref[:, 0], ref[:, 5] - ref[:, 1]], axis=1)
    assert np.max(np.abs(out[:, 4:6] - tau)) < 1e-8 * params.ktau
    assert np.max(np.abs(ref[:, :2] - eq[:2])) > 1e-3  # the test input does move the arm


@pytest.mark.parametrize("order, h", [(0, 5e-3), (2, 2.5e-3)], ids=["held-5ms", "quadratic-2.5ms"])
def test_planar_arm_with_payload_agrees_with_solve_ivp(new_instance, order, h):
    params = ArmParameters(payload=PAYLOAD)
    n = int(round(0.5 / h))
    times = [k * h for k in range(n)]
    samples = [u_signal(t) for t in times]
    arm = new_instance("PlanarArm").initialize(
        theta1_0=THETA0[0], theta2_0=THETA0[1], input_extrapolation_order=order, payload=PAYLOAD
    )
    assert arm.get("payload") == PAYLOAD
    out = fmu_run(arm, times, samples, h)
    x0 = [THETA0[0], THETA0[1], 0, 0, THETA0[0], THETA0[1]]
    ref = reference_run(x0, times, samples, h, order, params)
    assert np.max(np.abs(out[:, :2] - ref[:, :2])) < 1e-6  # rad, over 0.5 s
    assert np.max(np.abs(out[:, 2:4] - ref[:, 2:4])) < 1e-4  # rad/s
    tau = params.ktau * np.stack([ref[:, 4] - ref[:, 0], ref[:, 5] - ref[:, 1]], axis=1)
    assert np.max(np.abs(out[:, 4:6] - tau)) < 1e-6 * params.ktau
    # the payload is felt: the arm without it moves otherwise, by far more than the tolerances
    without = reference_run(x0, times, samples, h, order, ArmParameters())
    assert np.max(np.abs(without[:, :2] - ref[:, :2])) > 1e-2  # 0.034 rad
    lag_change = (without[:, 4:6] - without[:, :2]) - (ref[:, 4:6] - ref[:, :2])
    assert np.max(np.abs(lag_change)) * params.ktau > 10.0  # N.m of stepper torque: 32


@pytest.mark.parametrize("order, theta0", [(0, (0.2, 0.7)), (1, (-0.4, 1.3))])
def test_planar_arm_linear_with_payload_agrees_with_expm(new_instance, order, theta0):
    params = ArmParameters(payload=PAYLOAD)
    h = 1e-3
    times = [k * h for k in range(500)]
    samples = [u_signal(t) for t in times]
    arm = new_instance("PlanarArmLinear").initialize(
        theta1_0=theta0[0], theta2_0=theta0[1], input_extrapolation_order=order, payload=PAYLOAD
    )
    out = fmu_run(arm, times, samples, h)
    ref = linear_reference(theta0, times, samples, h, order, params)
    assert np.max(np.abs(out[:, :2] - ref[:, :2])) < 1e-8
    assert np.max(np.abs(out[:, 2:4] - ref[:, 2:4])) < 1e-7
    tau = params.ktau * np.stack([ref[:, 4] - ref[:, 0], ref[:, 5] - ref[:, 1]], axis=1)
    assert np.max(np.abs(out[:, 4:6] - tau)) < 1e-8 * params.ktau
    without = linear_reference(theta0, times, samples, h, order, ArmParameters())
    assert np.max(np.abs(without[:, :2] - ref[:, :2])) > 1e-2  # the payload is felt: 0.04 rad


def test_variable_step_sizes(new_instance):
    """canHandleVariableCommunicationStepSize: steps of different sizes give the same as equal ones."""
    a = new_instance("PlanarArmLinear").initialize(input_extrapolation_order=0)
    b = new_instance("PlanarArmLinear").initialize(input_extrapolation_order=0)
    a.set(u1=0.1, u2=-0.05)
    b.set(u1=0.1, u2=-0.05)
    t = 0.0
    for h in (1e-3, 2e-3, 1e-3):
        a.step(t, h)
        t += h
    b.step(0.0, 4e-3)
    assert a.get("theta1") == pytest.approx(b.get("theta1"), rel=1e-10, abs=1e-15)
