"""Nonlinear dynamics: checked against an independent Lagrangian, energy, solve_ivp."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from plant_fmu import accuracy
from plant_fmu.dynamics import (
    DEFAULT_MAX_SUBSTEP,
    NUMBER_OF_STATES,
    STATE_NAMES,
    electrical_torque_angle,
    joint_accelerations,
    slipping,
    torque_angle,
    joint_torques,
    make_rk4_stepper,
    make_state_derivative,
    make_torque_function,
    mass_matrix,
    state_derivative,
)
from plant_fmu.errors import InvalidParameterError
from plant_fmu.parameters import TABLE_II_1

FRICTIONLESS = TABLE_II_1.replace(kf=0.0)
RNG_SEED = 1991


# ---------------------------------------------------------------- independent Lagrangian (App. A)
def _com_velocities(q, qd, p):
    """Centre-of-mass velocities by complex-step differentiation of Eqs. A.2.1/A.2.2 along qd."""
    h = 1e-30

    def positions(q1, q2):
        x1, y1 = p.lc1 * np.cos(q1), p.lc1 * np.sin(q1)  # Eq. A.2.1
        x2 = p.l1 * np.cos(q1) + p.lc2 * np.cos(q1 + q2)  # Eq. A.2.2
        y2 = p.l1 * np.sin(q1) + p.lc2 * np.sin(q1 + q2)
        return np.array([x1, y1, x2, y2])

    return positions(q[0] + 1j * h * qd[0], q[1] + 1j * h * qd[1]).imag / h


def kinetic_energy(q, qd, p=TABLE_II_1):
    """Eq. A.2.3 from the centre-of-mass velocities, independent of mass_matrix()."""
    v = _com_velocities(q, qd, p)
    w1, w2 = qd[0], qd[0] + qd[1]  # Eq. A.2.4
    return 0.5 * (p.m1 * (v[0] ** 2 + v[1] ** 2) + p.I1 * w1**2
                  + p.m2 * (v[2] ** 2 + v[3] ** 2) + p.I2 * w2**2)


def lagrange_accelerations(q, qd, tau, p=TABLE_II_1):
    """Solve Eq. A.1.6 numerically: M qdd + Mdot qd - dT/dq = tau - kf qd."""
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    e = np.eye(2)

    def M(qq):  # T is quadratic in qd: polarisation gives M exactly
        t = [kinetic_energy(qq, e[i]) for i in range(2)]
        m12 = kinetic_energy(qq, e[0] + e[1]) - t[0] - t[1]
        return np.array([[2 * t[0], m12], [m12, 2 * t[1]]])

    eps = 1e-6
    m_dot = (M(q + eps * qd) - M(q - eps * qd)) / (2 * eps)
    dT_dq = np.array(
        [(kinetic_energy(q + eps * e[k], qd) - kinetic_energy(q - eps * e[k], qd)) / (2 * eps)
         for k in range(2)]
    )
    rhs = np.asarray(tau, float) - p.kf * qd - m_dot @ qd + dT_dq
    return np.linalg.solve(M(q), rhs)


def _random_states(n, seed=RNG_SEED):
    rng = np.random.default_rng(seed)
    states = np.empty((n, 6))
    states[:, 0:2] = rng.uniform(-math.pi, math.pi, (n, 2))
    states[:, 2:4] = rng.uniform(-3.0, 3.0, (n, 2))
    states[:, 4:6] = states[:, 0:2] + rng.uniform(-0.01, 0.01, (n, 2))
    return states


# ------------------------------------------------------------------------------- basic behaviour
def test_state_names():
    assert NUMBER_OF_STATES == 6 == len(STATE_NAMES)
    assert STATE_NAMES == ("theta1", "theta2", "omega1", "omega2", "x5", "x6")


def test_rest_with_aligned_drives_is_an_equilibrium():
    f = state_derivative([0.3, -1.2, 0.0, 0.0, 0.3, -1.2], [0.0, 0.0])
    np.testing.assert_array_equal(f, np.zeros(6))


def test_drive_rates_are_kv_u():
    f = state_derivative(np.zeros(6), [0.1, -0.2])
    np.testing.assert_allclose(f[4:], [34.2 * 0.1, -34.2 * 0.2], rtol=1e-15)


@pytest.mark.parametrize("k", range(8))
def test_accelerations_match_independent_lagrangian(k):
    x = _random_states(8)[k]
    tau = joint_torques(x)
    expected = lagrange_accelerations(x[:2], x[2:4], tau)
    f = state_derivative(x, [0.05, -0.02])
    np.testing.assert_allclose(f[2:4], expected, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(f[:2], x[2:4], rtol=0, atol=0)


@pytest.mark.parametrize("theta2", [0.0, 0.57, math.pi / 2, 2.356, -0.785, math.pi])
def test_mass_matrix_matches_kinetic_energy(theta2):
    rng = np.random.default_rng(7)
    M = mass_matrix(theta2)
    for qd in rng.normal(size=(4, 2)):
        t_expected = kinetic_energy(np.array([0.4, theta2]), qd)
        assert 0.5 * qd @ M @ qd == pytest.approx(t_expected, rel=1e-12)


def test_power_balance_pointwise():
    # dT/dt = tau . omega - kf |omega|^2 (Coriolis forces do no work)
    for x in _random_states(20, seed=3):
        f = state_derivative(x, [0.0, 0.0])
        eps = 1e-6
        q, qd, qdd = x[:2], x[2:4], f[2:4]
        t_dot = (kinetic_energy(q + eps * qd, qd + eps * qdd)
                 - kinetic_energy(q - eps * qd, qd - eps * qdd)) / (2 * eps)
        power = joint_torques(x) @ qd - TABLE_II_1.kf * qd @ qd
        assert t_dot == pytest.approx(power, rel=1e-6, abs=1e-6)


def test_torque_free_frictionless_arm_conserves_kinetic_energy():
    def rhs(t, y):
        a1, a2 = joint_accelerations(y[1], y[2], y[3], 0.0, 0.0, FRICTIONLESS)
        return [y[2], y[3], a1, a2]

    y0 = [0.2, 0.7, 2.0, -3.0]
    sol = solve_ivp(rhs, (0, 3.0), y0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    energies = [kinetic_energy(sol.y[:2, k], sol.y[2:, k], FRICTIONLESS) for k in range(sol.y.shape[1])]
    np.testing.assert_allclose(energies, energies[0], rtol=1e-9)
    assert np.ptp(sol.y[3]) > 1.0  # the motion really exercised the coupling


def _total_energy(x, p):
    # kinetic energy plus the stepper springs' energy, 0.5 ktau (x_{i+4} - theta_i)^2
    return kinetic_energy(x[:2], x[2:4], p) + 0.5 * p.ktau * ((x[4] - x[0]) ** 2 + (x[5] - x[1]) ** 2)


def test_frictionless_arm_on_its_drives_conserves_energy():
    x0 = [0.0, math.pi / 2, 0.8, -0.5, 0.0, math.pi / 2]  # drives aligned, u = 0
    sol = solve_ivp(lambda t, x: state_derivative(x, [0.0, 0.0], FRICTIONLESS), (0, 1.0), x0,
                    method="DOP853", rtol=1e-12, atol=1e-14)
    e = [_total_energy(sol.y[:, k], FRICTIONLESS) for k in range(sol.y.shape[1])]
    np.testing.assert_allclose(e, e[0], rtol=1e-9)
    # the fast stepper conserves it too, to its truncation error
    advance = make_rk4_stepper(FRICTIONLESS)
    x = tuple(x0)
    for _ in range(1000):
        x = advance(x, (0.0,), (0.0,), 1e-3, DEFAULT_MAX_SUBSTEP)
    assert _total_energy(np.array(x), FRICTIONLESS) == pytest.approx(e[0], rel=1e-7)


def test_friction_dissipates_energy():
    x0 = [0.0, 0.3, 1.5, -1.0, 0.0, 0.3]
    t = np.linspace(0, 2.0, 41)
    sol = solve_ivp(lambda tt, x: state_derivative(x, [0.0, 0.0]), (0, 2.0), x0, t_eval=t,
                    method="DOP853", rtol=1e-10, atol=1e-12)
    e = np.array([_total_energy(sol.y[:, k], TABLE_II_1) for k in range(t.size)])
    assert np.all(np.diff(e) < 0)


def test_vectorised_state_derivative_equals_columns():
    xs = _random_states(5, seed=11).T
    us = np.array([[0.1, -0.1, 0.0, 0.2, 0.3], [0.0, 0.1, -0.2, 0.0, 0.05]])
    f = state_derivative(xs, us)
    assert f.shape == (6, 5)
    for k in range(5):
        np.testing.assert_allclose(f[:, k], state_derivative(xs[:, k], us[:, k]), rtol=1e-15)


# --------------------------------------------------------------------------------- torque models
def test_linear_torque():
    x = [0.1, 0.2, 0.0, 0.0, 0.1 + 1e-3, 0.2 - 2e-3]
    np.testing.assert_allclose(joint_torques(x), [0.9492, -1.8984], rtol=1e-12)


def test_saturated_torque_is_linear_then_flat():
    ktau, tmax = TABLE_II_1.ktau, TABLE_II_1.tau_max
    lags = np.linspace(-3 * tmax / ktau, 3 * tmax / ktau, 61)
    for lag in lags:
        x = [0.0, 0.0, 0.0, 0.0, lag, -lag]
        tau = joint_torques(x, torque_model="saturated")
        linear = ktau * lag
        expected = linear if abs(linear) <= tmax else math.copysign(tmax, linear)
        np.testing.assert_allclose(tau, [expected, -expected], rtol=1e-14)
    small = [0.0, 0.0, 0.0, 0.0, 1e-3, 0.0]
    np.testing.assert_array_equal(joint_torques(small, torque_model="saturated"), joint_torques(small))


def test_saturated_state_derivative_uses_saturated_torque():
    x = np.array([0.0, 0.5, 0.0, 0.0, 0.1, 0.5])  # 95 N.m on the linear branch
    f_sat = state_derivative(x, [0, 0], torque_model="saturated")
    expected = joint_accelerations(0.5, 0.0, 0.0, TABLE_II_1.tau_max, 0.0)
    np.testing.assert_allclose(f_sat[2:4], expected, rtol=1e-14)


def test_unknown_torque_model_names_the_allowed_values():
    for call in (lambda: joint_torques(np.zeros(6), torque_model="sine"),
                 lambda: state_derivative(np.zeros(6), [0, 0], torque_model="sine"),
                 lambda: make_rk4_stepper(torque_model="sine"),
                 lambda: make_state_derivative(torque_model="sine"),
                 lambda: make_torque_function(torque_model="sine")):
        with pytest.raises(ValueError, match="'linear', 'saturated'.*'sine'"):
            call()


@pytest.mark.parametrize("model", ["linear", "saturated"])
def test_fast_torque_function_matches(model):
    torques = make_torque_function(torque_model=model)
    for x in _random_states(10, seed=5):
        np.testing.assert_allclose(torques(tuple(x)), joint_torques(x, torque_model=model), rtol=1e-14)


def _roundoff_scale(x, u, f, p):
    """What roundoff can make of theta1'', theta2'' (Eqs. II.2.3-II.2.6), in units of eps.

    Both forms evaluate the same sums in another order (a4 with w2 (w2 + 2 w1) or w2^2 + 2 w1 w2, the
    determinant expanded or as a1 k3 - a2^2) and take cos, sin from different libraries (each within
    an ulp). Each sum's error is then at most a few eps times the sum of its terms' magnitudes, and
    ``N / D`` inherits ``|dN| / D + |f| |dD| / D``. The torques are the same operations in both.
    """
    k1, k2, k3, kf = p.k1, p.k2, p.k3, p.kf
    th2, w1, w2 = x[1], x[2], x[3]
    tau = joint_torques(x, p, "linear")  # |tau| bounds the saturated torque too
    c, s = abs(math.cos(th2)), abs(math.sin(th2))
    a1, a2 = k2 + 2 * k1 * c, k3 + k1 * c  # magnitudes of the terms of Eq. II.2.4
    a4 = abs(tau[0]) + k1 * s * (w2 * w2 + 2 * abs(w1 * w2)) + kf * abs(w1)
    a5 = abs(tau[1]) + k1 * s * w1 * w1 + kf * abs(w2)
    det = k2 * k3 - k3 * k3 - (k1 * math.cos(th2)) ** 2  # Eq. II.2.6
    det_terms = a1 * k3 + a2 * a2
    return (
        (k3 * a4 + a2 * a5 + abs(f[2]) * det_terms) / det,
        (a1 * a5 + a2 * a4 + abs(f[3]) * det_terms) / det,
    )


@pytest.mark.parametrize("model", ["linear", "saturated"])
def test_fast_state_derivative_matches_state_derivative(model):
    """make_state_derivative (plain floats, the reference loop's and the FMU's form) against
    state_derivative (numpy): rates and drive rates identical (the same operation), accelerations
    within 16 eps of the magnitudes of the terms that make them (``_roundoff_scale``), over theta2
    around the circle (the multiples of pi/4 included), lags on the linear branch, at the plateau's
    edge and far on both plateaus."""
    p = TABLE_II_1
    f = make_state_derivative(p, model)
    rng = np.random.default_rng(RNG_SEED)
    edge = p.tau_max / p.ktau
    lags = edge * np.array([0.0, 0.3, -0.7, 1.0, -1.0, 1.0 + 1e-9, 2.5, -40.0])
    eps = np.finfo(float).eps
    plateau = 0
    for th2 in np.linspace(-2 * math.pi, 2 * math.pi, 33):
        for lag1 in lags:
            lag2 = rng.choice(lags)
            th1 = rng.uniform(-math.pi, math.pi)
            w1, w2 = rng.uniform(-6.0, 6.0, 2)
            x = np.array([th1, th2, w1, w2, th1 + lag1, th2 + lag2])
            u = rng.uniform(-0.5, 0.5, 2)
            expected = state_derivative(x, u, p, model)
            fast = f(x.tolist(), u.tolist())
            assert len(fast) == 6 and all(type(d) is float for d in fast)
            assert [fast[k] for k in (0, 1, 4, 5)] == expected[[0, 1, 4, 5]].tolist()
            scale = _roundoff_scale(x, u, expected, p)
            for k in (2, 3):
                assert abs(fast[k] - expected[k]) <= 16 * eps * scale[k - 2], (model, th2, lag1, lag2, k)
            plateau += abs(p.ktau * lag1) > p.tau_max
    assert plateau > 0  # the plateaus were visited


def test_electrical_torque_angle():
    assert electrical_torque_angle(4.3) == pytest.approx(math.pi / 4, rel=1e-15)
    assert electrical_torque_angle(-2.15) == pytest.approx(-math.pi / 8, rel=1e-15)
    np.testing.assert_allclose(electrical_torque_angle([0.0, 8.6]), [0.0, math.pi / 2])


def test_torque_angle_of_a_lag_and_the_slip_criterion():
    """Fig. II.2: 45 deg(el) where the linear branch reaches tau_max (4.3 N.m at ktau = 949.2 N.m/rad)."""
    lag_at_tau_max = 4.3 / 949.2
    assert torque_angle(lag_at_tau_max) == pytest.approx(math.pi / 4, rel=1e-14)
    lags = np.linspace(-2.0, 2.0, 9) * lag_at_tau_max  # on the linear branch the angle follows the torque
    np.testing.assert_allclose(torque_angle(lags), electrical_torque_angle(949.2 * lags), rtol=1e-14)
    assert not slipping(torque_angle(0.999 * lag_at_tau_max))
    assert slipping(torque_angle(-1.001 * lag_at_tau_max))


# ---------------------------------------------------------------------------------- bad input
def test_bad_state_and_input_reported_together():
    with pytest.raises(InvalidParameterError) as info:
        state_derivative([0.0, float("nan"), 0, 0, 0, 0], [0.0, 0.0, 1.0])
    assert len(info.value.problems) == 2
    assert "state must be finite" in str(info.value)
    assert "u must have shape (2,)" in str(info.value)
    with pytest.raises(InvalidParameterError, match=r"state must have shape \(6,\)"):
        joint_torques(np.zeros(5))
    with pytest.raises(InvalidParameterError, match="state must be numeric"):
        state_derivative(["a"] * 6, [0.0, 0.0])


def test_advance_bad_arguments_all_listed():
    advance = make_rk4_stepper()
    with pytest.raises(InvalidParameterError) as info:
        advance((0.0,) * 6, (0.0, 0.0, 0.0, 0.0), (float("nan"),), -1e-3, 0.0)
    text = str(info.value)
    assert len(info.value.problems) == 4
    for part in ("u1_coeffs", "u2_coeffs", "h must", "max_substep must"):
        assert part in text
    with pytest.raises(InvalidParameterError, match="u1_coeffs must be a sequence"):
        advance((0.0,) * 6, 0.1, (0.0,), 1e-3, 1e-4)


# --------------------------------------------------------------------------------- fast stepper
def test_advance_zero_step_returns_state():
    advance = make_rk4_stepper()
    x = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)
    assert advance(x, (1.0,), (1.0,), 0.0, DEFAULT_MAX_SUBSTEP) == x


def test_advance_drive_angles_are_exact_polynomial_integrals():
    advance = make_rk4_stepper()
    h, kv = 1e-3, TABLE_II_1.kv
    c, d = (0.1, -2.0, 30.0), (-0.05, 1.0)
    x = advance((0.0, 0.0, 0.0, 0.0, 0.3, -0.2), c, d, h, DEFAULT_MAX_SUBSTEP)
    assert x[4] == pytest.approx(0.3 + kv * (c[0] * h + c[1] * h**2 / 2 + c[2] * h**3 / 3), rel=1e-14)
    assert x[5] == pytest.approx(-0.2 + kv * (d[0] * h + d[1] * h**2 / 2), rel=1e-14)


def test_advance_accepts_1_to_3_coefficients_equivalently():
    advance = make_rk4_stepper()
    x0 = (0.1, 0.5, 0.2, -0.1, 0.1, 0.5)
    a = advance(x0, (0.1,), [0.2, 0.0], 1e-3, 2.5e-4)
    b = advance(x0, (0.1, 0.0, 0.0), (0.2, 0.0), 1e-3, 2.5e-4)
    assert a == b


def test_advance_substep_count_is_ceil():
    advance = make_rk4_stepper()
    x0 = (0.0, 0.3, 0.5, -0.5, 0.01, 0.29)
    u = (0.1, 1.0, -5.0)
    # 3e-4 / 2.5e-4 -> 2 substeps, the same as 3e-4 / 1.5e-4
    np.testing.assert_allclose(advance(x0, u, u, 3e-4, 2.5e-4), advance(x0, u, u, 3e-4, 1.5e-4),
                               rtol=1e-13, atol=1e-16)
    # h a whole multiple of max_substep (up to rounding) is not split further
    np.testing.assert_allclose(advance(x0, u, u, 2.5e-4, 2.5e-4 * (1 - 1e-13)),
                               advance(x0, u, u, 2.5e-4, 2.5e-4), rtol=1e-13, atol=1e-16)
    # and it differs from 3 substeps
    assert not np.allclose(advance(x0, u, u, 3e-4, 2.5e-4), advance(x0, u, u, 3e-4, 1e-4),
                           rtol=1e-15, atol=0)


def test_advance_split_in_two_calls_equals_one_call():
    # one call over h with 2 substeps == two calls over h/2 with the shifted polynomial
    advance = make_rk4_stepper()
    x0 = (0.0, 0.3, 0.5, -0.5, 0.01, 0.29)
    c0, c1, c2 = 0.1, 2.0, -40.0
    h = 5e-4
    one = advance(x0, (c0, c1, c2), (c0, c1, c2), h, h / 2)
    s = h / 2
    shifted = (c0 + c1 * s + c2 * s * s, c1 + 2 * c2 * s, c2)
    half = advance(x0, (c0, c1, c2), (c0, c1, c2), s, s)
    two = advance(half, shifted, shifted, s, s)
    np.testing.assert_allclose(one, two, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("model", ["linear", "saturated"])
def test_advance_tiny_step_slope_is_state_derivative(model):
    # Richardson: 2 D(h/2) - D(h) = f(x0, u) + O(h^2), D(h) = (x(h) - x0) / h
    advance = make_rk4_stepper(torque_model=model)
    for x in _random_states(5, seed=9):
        h = 1e-6

        def slope(step):
            return (np.array(advance(tuple(x), (0.2,), (-0.1,), step, step)) - x) / step

        np.testing.assert_allclose(2 * slope(h / 2) - slope(h),
                                   state_derivative(x, [0.2, -0.1], torque_model=model),
                                   rtol=1e-6, atol=1e-6)


@pytest.fixture(scope="module")
def references():
    """DOP853 references (rtol 1e-12, atol 1e-14) of the representative cases of plant_fmu.accuracy."""
    t_end, h = 0.25, 1e-3  # `python -m plant_fmu.accuracy` prints the errors over 1 s
    refs = {}
    for model in ("linear", "saturated"):
        for input_name, derivs in accuracy.INPUTS.items():
            u_pw = accuracy.piecewise_taylor_input(derivs, h, t_end)
            for start_name, (th1, th2) in accuracy.START_ANGLES.items():
                x0 = (th1, th2, 0.0, 0.0, th1, th2)
                times = np.arange(int(round(t_end / h)) + 1) * h
                refs[(model, input_name, start_name)] = (
                    x0, derivs, accuracy.reference_solution(x0, u_pw, t_end, times, torque_model=model)
                )
    return t_end, h, refs


def _errors(references, substep, model):
    t_end, h, refs = references
    out = {}
    for (m, input_name, start_name), (x0, derivs, ref) in refs.items():
        if m != model:
            continue
        _, x = accuracy.stepper_solution(x0, derivs, t_end, h, substep, torque_model=model)
        out[(input_name, start_name)] = np.max(np.abs(x[:2] - ref[:2])) / t_end
    return out


@pytest.mark.parametrize("model", ["linear", "saturated"])
def test_default_substep_accuracy_against_solve_ivp(references, model):
    errors = _errors(references, DEFAULT_MAX_SUBSTEP, model)
    assert len(errors) == 4
    for case, err in errors.items():
        assert err < 1e-6, (model, case, err)  # rad per simulated second
    if model == "linear":
        assert max(errors.values()) < 1e-7  # well inside the target, as DEFAULT_MAX_SUBSTEP promises


def test_rk4_is_fourth_order(references):
    coarse = _errors(references, 1e-3, "linear")[("step 0.1 V", "theta=(0,0)")]
    fine = _errors(references, 5e-4, "linear")[("step 0.1 V", "theta=(0,0)")]
    assert 10.0 < coarse / fine < 24.0  # 2^4 = 16


def test_cost_per_substep_is_small():
    # measured ~3.6 us (one substep per call) on the project's machine; generous bound for CI noise
    assert accuracy.microseconds_per_substep(substeps_per_call=2, calls=2000) < 25.0
