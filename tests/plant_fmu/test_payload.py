"""The payload, a point mass at the tip of link 2: checked against a derivation of its own.

Nothing here uses plant_fmu's k1, k2, k3. The mass matrix is built from the positions of the two
centres of mass and of the tip as functions of (theta1, theta2) (Fig. II.3, theta2 relative to link
1) and the absolute angles of the links, differentiated by complex step:

    M(q) = sum_b m_b J_vb^T J_vb + I_b J_wb^T J_wb

(link 1: m1, I1 at lc1; link 2: m2, I2 at lc2 along link 2; the payload: a point mass at l2, no
inertia of its own). The accelerations follow from Lagrange's equations with that M (Eq. A.1.6),

    M(q) q'' + c(q, q') = tau - kf q',   c_i = sum_jk Gamma_ijk q'_j q'_k,
    Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2,

dM/dq by central differences, and the stepper torques tau_i = ktau (x_{i+4} - theta_i) (Fig. II.1).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from plant_fmu.dynamics import DEFAULT_MAX_SUBSTEP, make_rk4_stepper, mass_matrix, state_derivative
from plant_fmu.errors import InvalidParameterError
from plant_fmu.kinematics import forward_kinematics
from plant_fmu.linearization import linearize
from plant_fmu.parameters import PARAMETER_INFO, TABLE_II_1, ArmParameters

from ..error_bounds import gamma
from .test_dynamics import RNG_SEED, _random_states
from .test_linearization import complex_step_jacobians

PAYLOADS = (0.0, 0.5, 2.0)  # kg
THETA2S = (0.0, 0.57, math.pi / 2, 2.356, -0.785, math.pi, -3.0)  # rad


# ------------------------------------------------------------------ the independent derivation
def _points(q, p):
    """(x, y) of link 1's centre of mass, link 2's and the tip, for q = (theta1, theta2) [m]."""
    q1, q12 = q[0], q[0] + q[1]  # q12: absolute angle of link 2
    return np.array(
        [
            [p.lc1 * np.cos(q1), p.lc1 * np.sin(q1)],
            [p.l1 * np.cos(q1) + p.lc2 * np.cos(q12), p.l1 * np.sin(q1) + p.lc2 * np.sin(q12)],
            [p.l1 * np.cos(q1) + p.l2 * np.cos(q12), p.l1 * np.sin(q1) + p.l2 * np.sin(q12)],
        ]
    )


def _link_angles(q):
    """Absolute angles of link 1 and link 2 [rad]."""
    return np.array([q[0], q[0] + q[1]])


def _complex_step_jacobian(function, q, h=1e-30):
    """d function / dq by complex step: shape function(q).shape + (2,)."""
    columns = [function(np.asarray(q, float) + 1j * h * e).imag / h for e in np.eye(2)]
    return np.stack(columns, axis=-1)


def independent_mass_matrix(q, p):
    """M(q) = sum_b m_b J_vb^T J_vb + I_b J_wb^T J_wb, Jacobians by complex step [kg.m^2]."""
    jv = _complex_step_jacobian(lambda qq: _points(qq, p), q)  # (body, x/y, joint)
    jw = _complex_step_jacobian(_link_angles, q)  # (link, joint)
    masses = (p.m1, p.m2, p.payload)
    M = sum(m * jv[b].T @ jv[b] for b, m in enumerate(masses))
    return M + p.I1 * np.outer(jw[0], jw[0]) + p.I2 * np.outer(jw[1], jw[1])


def _mass_matrix_tolerance(q, p):
    """The rounding both mass matrices may carry, entry by entry: gamma(16) of the magnitude of the
    terms each entry sums, ``sum_b m_b |J_vb|^T |J_vb| + I_b |J_wb|^T |J_wb|`` (three bodies, two
    products each, Jacobians of sin/cos within a few ulp; at theta2 = pi the off-diagonal entry
    k3 + k1 cos(theta2) is 1/14 to 1/30 of its terms, so a bound relative to the entry would not
    hold)."""
    jv = np.abs(_complex_step_jacobian(lambda qq: _points(qq, p), q))
    jw = np.abs(_complex_step_jacobian(_link_angles, q))
    terms = sum(m * jv[b].T @ jv[b] for b, m in enumerate((p.m1, p.m2, p.payload)))
    return gamma(16) * (terms + p.I1 * np.outer(jw[0], jw[0]) + p.I2 * np.outer(jw[1], jw[1]))


def lagrange_accelerations(x, p, eps=1e-6):
    """theta'' from Lagrange's equations of :func:`independent_mass_matrix` (Eq. A.1.6)."""
    q, qd = np.asarray(x[:2], float), np.asarray(x[2:4], float)
    e = np.eye(2)
    # dM[k, i, j] = dM_ij / dq_k, central differences
    dM = np.array([(independent_mass_matrix(q + eps * e[k], p) - independent_mass_matrix(q - eps * e[k], p))
                   / (2 * eps) for k in range(2)])
    gamma = 0.5 * (np.einsum("kij->ijk", dM) + np.einsum("jik->ijk", dM) - np.einsum("ijk->ijk", dM))
    coriolis = np.einsum("ijk,j,k->i", gamma, qd, qd)
    tau = p.ktau * (np.asarray(x[4:6], float) - q)  # Fig. II.1, linear stepper
    return np.linalg.solve(independent_mass_matrix(q, p), tau - p.kf * qd - coriolis)


# ------------------------------------------------------------------------------ (1) mass matrix
@pytest.mark.parametrize("payload", PAYLOADS)
@pytest.mark.parametrize("theta2", THETA2S)
def test_mass_matrix_matches_the_independent_derivation(theta2, payload):
    p = TABLE_II_1.replace(payload=payload)
    expected = independent_mass_matrix([0.4, theta2], p)
    tolerance = _mass_matrix_tolerance([0.4, theta2], p)
    assert np.all(np.abs(mass_matrix(theta2, p) - expected) <= tolerance)
    assert np.all(np.abs(independent_mass_matrix([-2.0, theta2], p) - expected) <= 2 * tolerance)  # both rounded


def test_mass_matrix_of_another_arm_with_payload():
    p = ArmParameters(m1=1.2, m2=0.8, I1=0.01, I2=0.02, lc1=0.2, lc2=0.25, l1=0.35, l2=0.6, payload=0.9)
    for theta2 in THETA2S:
        error = np.abs(mass_matrix(theta2, p) - independent_mass_matrix([0.1, theta2], p))
        assert np.all(error <= _mass_matrix_tolerance([0.1, theta2], p)), error


# ---------------------------------------------------------------------- (2) full accelerations
@pytest.mark.parametrize("payload", PAYLOADS)
def test_state_derivative_matches_lagrange_with_payload(payload):
    p = TABLE_II_1.replace(payload=payload)
    states = _random_states(12, RNG_SEED + int(10 * payload))
    u = np.array([0.05, -0.02])
    f = state_derivative(states.T, np.tile(u[:, None], (1, len(states))), p)
    for k, x in enumerate(states):
        np.testing.assert_allclose(f[2:4, k], lagrange_accelerations(x, p), rtol=1e-8, atol=1e-8)
        np.testing.assert_array_equal(f[:2, k], x[2:4])
        np.testing.assert_allclose(f[4:, k], p.kv * u, rtol=1e-15)


def test_rk4_stepper_with_payload_agrees_with_solve_ivp():
    p = TABLE_II_1.replace(payload=2.0)
    x0 = [0.3, -0.6, 0.5, -1.0, 0.3, -0.6]
    u = (0.05, -0.04)
    sol = solve_ivp(lambda t, x: state_derivative(x, u, p), (0.0, 0.5), x0, method="DOP853",
                    rtol=1e-12, atol=1e-13)
    advance = make_rk4_stepper(p)
    x = advance(tuple(x0), (u[0],), (u[1],), 0.5, DEFAULT_MAX_SUBSTEP)
    np.testing.assert_allclose(x[:2], sol.y[:2, -1], rtol=0, atol=1e-8)
    np.testing.assert_allclose(x[2:4], sol.y[2:4, -1], rtol=0, atol=1e-6)
    without = make_rk4_stepper(TABLE_II_1)(tuple(x0), (u[0],), (u[1],), 0.5, DEFAULT_MAX_SUBSTEP)
    assert np.max(np.abs(np.subtract(without[:2], x[:2]))) > 1e-3  # the payload does change the motion


@pytest.mark.parametrize("theta2", [0.0, 0.57, 2.356])
def test_linearization_with_payload_is_the_jacobian(theta2):
    p = TABLE_II_1.replace(payload=1.5)
    x_eq = np.array([0.2, theta2, 0.0, 0.0, 0.2, theta2])
    jac_x, jac_u = complex_step_jacobians(x_eq, np.zeros(2), p)
    A, B, _, _ = linearize(0.2, theta2, p)
    np.testing.assert_allclose(A, jac_x, rtol=1e-13, atol=1e-10)
    np.testing.assert_allclose(B, jac_u, rtol=1e-15)


# ------------------------------------------------------------------- (3) the inertia it adds
@pytest.mark.parametrize("theta2", THETA2S)
def test_payload_adds_its_inertia_at_both_joints(theta2):
    """Each joint, the other locked, sees payload r^2 more: r from it to the tip."""
    for payload in PAYLOADS[1:]:
        added = mass_matrix(theta2, TABLE_II_1.replace(payload=payload)) - mass_matrix(theta2, TABLE_II_1)
        x_tip, y_tip = forward_kinematics(0.0, theta2, TABLE_II_1)  # r from joint 1
        assert added[0, 0] == pytest.approx(payload * float(x_tip**2 + y_tip**2), rel=1e-12, abs=1e-14)
        assert added[1, 1] == pytest.approx(payload * TABLE_II_1.l2**2, rel=1e-12)  # r from joint 2: l2
        assert np.all(np.linalg.eigvalsh(added) >= -1e-14)  # a point mass only adds inertia


def _spring_mode_frequencies(theta2, p):
    """Undamped frequencies of the linearised arm on its stepper springs [rad/s], ascending."""
    A = linearize(0.0, theta2, p)[0]
    stiffness_over_inertia = -A[2:4, 0:2]  # Eq. II.3.8: [[a, b], [b, c]] = -ktau M^-1
    return np.sqrt(np.sort(np.linalg.eigvals(stiffness_over_inertia).real))


@pytest.mark.parametrize("theta2", [0.0, 0.57, math.pi / 2, 2.356, math.pi])
def test_payload_lowers_the_spring_modes(theta2):
    slow, fast = [], []
    for payload in PAYLOADS:
        p = TABLE_II_1.replace(payload=payload)
        omega = _spring_mode_frequencies(theta2, p)
        M = independent_mass_matrix([0.0, theta2], p)
        expected = np.sqrt(np.sort(np.linalg.eigvalsh(p.ktau * np.linalg.inv(M))))
        np.testing.assert_allclose(omega, expected, rtol=1e-12)
        slow.append(omega[0])
        fast.append(omega[1])
    assert slow[0] > slow[1] > slow[2]  # the slowest mode falls with the payload
    assert fast[0] >= fast[1] >= fast[2]


def test_table_ii_1_spring_modes_with_two_kilograms():
    # Table II.1's arm stretched out (theta2 = 0): 21.39 and 111.12 rad/s (test_linearization). 2 kg at
    # the tip add 2 * 0.84^2 = 1.41 kg.m^2 to joint 1's 1.87 (k2 + 2 k1): the slow mode, mostly the
    # whole arm swinging about joint 1, falls to 15.76 rad/s (sqrt(1.87 / 3.28) * 21.39 = 16.2).
    np.testing.assert_allclose(_spring_mode_frequencies(0.0, TABLE_II_1), [21.39, 111.12], rtol=1e-3)
    p = TABLE_II_1.replace(payload=2.0)
    omega = _spring_mode_frequencies(0.0, p)
    np.testing.assert_allclose(omega, [15.76, 99.90], rtol=1e-3)
    # the same from the independent mass matrix: omega^2 the eigenvalues of ktau M^-1 (drives held)
    independent = np.sqrt(np.sort(np.linalg.eigvals(p.ktau * np.linalg.inv(independent_mass_matrix(np.zeros(2), p))).real))
    np.testing.assert_allclose(omega, independent, rtol=1e-10)


# ------------------------------------------------------------------------ (4) the parameter
def test_default_payload_is_zero_and_the_thesis_arm():
    assert TABLE_II_1.payload == 0.0
    assert ArmParameters(payload=0.0) == TABLE_II_1
    assert TABLE_II_1.as_tuple()[-1] == 0.0
    assert PARAMETER_INFO["payload"] == (
        "kg", "point mass at the tip of link 2 (end effector), not in the thesis: Ch. VI's recommended "
        "robustness study")


@pytest.mark.parametrize(
    "p", [TABLE_II_1, ArmParameters(m1=1.2, m2=0.8, I1=0.01, I2=0.02, lc1=0.2, lc2=0.25, l1=0.35, l2=0.6)]
)
def test_zero_payload_keeps_eq_ii_2_2_bit_for_bit(p):
    assert p.k1 == p.m2 * p.l1 * p.lc2  # Eq. II.2.2 as the thesis writes it, exactly
    assert p.k2 == p.I1 + p.I2 + p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2)
    assert p.k3 == p.I2 + p.m2 * p.lc2**2


def test_payload_constants():
    p = TABLE_II_1.replace(payload=1.5)
    q = TABLE_II_1
    assert p.k1 == pytest.approx(q.l1 * (q.m2 * q.lc2 + 1.5 * q.l2), rel=1e-15)
    assert p.k2 == pytest.approx(q.k2 + 1.5 * (q.l1**2 + q.l2**2), rel=1e-15)
    assert p.k3 == pytest.approx(q.k3 + 1.5 * q.l2**2, rel=1e-15)


def test_payload_is_coerced_to_float():
    p = ArmParameters(payload=2)
    assert isinstance(p.payload, float) and p.payload == 2.0


@pytest.mark.parametrize("bad", [-1, -1e-9, float("nan"), float("inf"), "1.5", None])
def test_bad_payload_is_named(bad):
    with pytest.raises(InvalidParameterError) as info:
        ArmParameters(payload=bad)
    assert isinstance(info.value, ValueError)
    assert len(info.value.problems) == 1
    message = info.value.problems[0]
    assert message.startswith("payload must be a finite number >= 0 [kg], got ")
    assert repr(float(bad) if isinstance(bad, int) else bad) in message


def test_negative_payload_reported_with_the_other_problems():
    with pytest.raises(InvalidParameterError) as info:
        TABLE_II_1.replace(payload=-1.0, m2=0.0)
    assert len(info.value.problems) == 2
    assert any(p.startswith("payload ") and "-1.0" in p for p in info.value.problems)


def test_the_payload_is_bounded_by_ten_times_the_arms_mass():
    """A payload of 1e9 kg is a typing error; the bound scales with the arm (10 (m1 + m2)), and a
    payload-free arm's invalid masses are reported without a bound computed from them."""
    bound = 10.0 * (TABLE_II_1.m1 + TABLE_II_1.m2)
    assert TABLE_II_1.max_payload == pytest.approx(81.56)
    assert TABLE_II_1.replace(payload=bound).payload == bound
    for mass in (bound * (1 + 1e-9), 1e9):
        with pytest.raises(InvalidParameterError, match=r"payload must be at most 10 \(m1 \+ m2\) = 81.56 kg"):
            TABLE_II_1.replace(payload=mass)
    assert ArmParameters(m1=1.0, m2=1.0, payload=15.0).payload == 15.0
    with pytest.raises(InvalidParameterError) as raised:
        ArmParameters(m1=-1.0, payload=1e9)
    assert [p.split()[0] for p in raised.value.problems] == ["m1"]
