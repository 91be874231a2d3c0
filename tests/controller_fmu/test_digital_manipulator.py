"""The arm's digital pole-placement controller (controller_fmu.digital_manipulator).

The second method throughout is the sampled loop assembled by hand
(:mod:`tests.controller_fmu.sampled_loop_by_hand`): the linear arm sampled with a zero-order hold
straight from scipy.linalg.expm, closed with the controller's difference equation. Nothing of the
design's code path (delta_sampling, structure theorem, eliminant, realisation) enters it.

Run as a script (``python -m tests.controller_fmu.test_digital_manipulator``) to print the numbers
behind the assertions: pole errors against their bounds, the step-response deviations per sample
period for every method, and their stability.
"""
import itertools
import math

import control
import numpy as np
import pytest

from controller_fmu import (
    THESIS_POLES,
    DesignError,
    DigitalDesign,
    InvalidPoleSetError,
    InvalidSamplingError,
    digital_design,
    eliminant_matrix,
    manipulator_design,
    observer_denominator,
)
from controller_fmu import polynomial_matrix as pm
from controller_fmu.delta_design import delta_from_s, delta_from_z, left_coprime_factors
from controller_fmu.digital_manipulator import disturbance_response
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from ..error_bounds import solve_error_bound
from .sampled_loop_by_hand import (
    arm,
    assert_exact_poles,
    characteristic_ratio,
    circle,
    identity_effect,
    pole_check,
    sampled_loop,
    simulate,
    worst,
    zoh,
)
from .test_delta_design import RANDOM_CASES

ARM_ANGLES_DEG = (0.0, 30.0, 90.0, 135.0, -45.0)

ARM_PERIODS = (1e-4, 1e-3, 1e-2)

STEP_PERIODS = (10e-3, 5e-3, 2e-3, 1e-3, 0.5e-3, 0.2e-3, 0.1e-3)

STEP_DEG = 10.0

STEP_DURATION = 5.0


# --- a. the arm's sampled loop has exactly the discrete poles ---------------------------------


@pytest.mark.parametrize("T", ARM_PERIODS)
@pytest.mark.parametrize("theta2_deg", ARM_ANGLES_DEG)
def test_sampled_arm_loop_has_exactly_the_discrete_poles(theta2_deg, T):
    design = digital_design(math.radians(theta2_deg), T)
    plant = arm(theta2_deg)
    assert design.discrete_poles.size == 16 and design.state_size == 10
    # the characteristic polynomial, well-conditioned: within the rounding of det and of the design
    assert characteristic_ratio(design, *plant)[1] <= 1.0
    # each wanted pole an exact eigenvalue of a loop within the rounding of this one's entries
    groups, backward_ratio = pole_check(design, *plant)
    assert backward_ratio <= 1.0
    # the eigenvalues, each within what its conditioning allows: the slow ones (|delta| < 10 1/s,
    # condition numbers up to 1e8) by kappa ||E||, the cluster at z = 0 (six roots; at T = 10 ms
    # e^(-900 T) = 1.2e-4 and e^(-800 T) join it) by its characteristic polynomial and eps^(1/k)
    slow = [g for g in groups if np.all(np.abs(g["wanted"]) < 10.0)]
    assert slow and worst(slow) <= 1.0, slow
    assert worst(groups) <= 1.0, groups
    assert np.max(np.abs(design.discrete_poles)) < 1.0


def test_discrete_poles_are_the_documented_set():
    T = 2e-3
    delay = (0.1, -0.2, 0.3 + 0.2j, 0.3 - 0.2j)
    design = digital_design(0.3, T, delay_observer_poles=delay)
    expected = np.concatenate(
        [np.exp(np.array(THESIS_POLES) * T), np.exp(np.array([-0.5, -1.0, -1.1, -1.5]) * T), delay, [0, 0]]
    )
    np.testing.assert_allclose(design.discrete_poles, expected, rtol=0, atol=1e-15)
    plant = linearize(0.0, 0.3, TABLE_II_1)
    assert characteristic_ratio(design, *plant)[1] <= 1.0
    groups = assert_exact_poles(design, *plant)
    assert max(len(g["members"]) for g in groups) == 2  # only two roots at z = 0 now


def test_delta_compensator_is_strictly_proper_with_Q_of_degree_nu_plus_1():
    design = digital_design(0.0, 1e-3)
    compensator = design.compensator
    assert compensator.nu == 3 and compensator.q_degree == 4
    assert eliminant_matrix(compensator.R, compensator.P).matrix.shape == (12, 12)
    determinant = pm.determinant(compensator.Q)  # degree 8, monic (coefficients up to 1e20: no tolerance test)
    assert determinant.size == 9 and determinant[-1] == pytest.approx(1.0, rel=1e-12)
    _, _, _, D_w = compensator.state_space()
    assert np.all(D_w == 0.0)
    # the polynomial identity of Theorem III.2.1, in delta, to the design's rounding where the loop
    # lives (|z| = 1.5; its terms are 1e3 times larger than Q F, which is why the scale is theirs)
    effect, bound = identity_effect(design, circle(16))
    assert np.all(effect <= bound), effect / bound


def test_unit_dc_gain_of_the_sampled_loop():
    design = digital_design(math.radians(90.0), 5e-3)
    L, L_v, L_y = sampled_loop(design, *arm(90.0))
    # L_y (I - L)^-1 L_v at z = 1, next to the slow poles: to LU's rounding and that of L's entries
    # (each ~1 on the diagonal: an absolute eps against 1 - L_ii ~ T)
    dc_gain, bound = solve_error_bound(np.eye(L.shape[0]) - L, L_v, L_y, entries=np.abs(L))
    assert np.all(np.abs(dc_gain - np.eye(2)) <= bound), (dc_gain, bound)


def test_Q_is_two_delay_factors_times_the_thesis_observer_Q():
    """Q = Z2 Z1 Q_o with Q_o of Eq. III.4.13; deadbeat: Z_i = (delta + 1/T) I = (z/T) I."""
    T = 1e-3
    design = digital_design(0.0, T)
    Q_o, _ = observer_denominator(delta_from_s([-0.5, -1.0, -1.1, -1.5], T).real, 2, 3)
    np.testing.assert_array_equal(Q_o[0, 1, 0], -1.0)  # Eq. III.4.13: -1 below the diagonal
    delay = np.array([1.0 / T**2, 2.0 / T, 1.0])  # (delta + 1/T)^2
    expected = np.einsum("a,bij->abij", delay, Q_o)  # coefficient a + b of the product
    expected = np.array([sum(expected[a, k - a] for a in range(3) if 0 <= k - a < 3) for k in range(5)])
    np.testing.assert_allclose(design.compensator.Q, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))
    roots = (0.1 + 0.1j, 0.1 - 0.1j, 0.2, -0.3)
    complex_pair = digital_design(0.0, T, delay_observer_poles=roots)
    np.testing.assert_allclose(
        pm.determinant(complex_pair.compensator.Q),
        pm.polynomial_from_roots(np.concatenate([delta_from_s([-0.5, -1.0, -1.1, -1.5], T), delta_from_z(roots, T)])),
        rtol=1e-10,
    )
    assert characteristic_ratio(complex_pair, *arm(0.0))[1] <= 1.0


def test_compensator_with_the_fitted_M_solves_theorem_III_2_1():
    """H R + K P = Q F (Theorem III.2.1, in delta) holds for the fitted M: [M P~, -M R~] adds zero."""
    design = digital_design(0.5, 2e-3)
    compensator = design.compensator
    effect, bound = identity_effect(design, circle(16))  # as in the test above
    assert np.all(effect <= bound), effect / bound
    P_left, R_left = left_coprime_factors(compensator.R, compensator.P, compensator.nu)
    np.testing.assert_array_equal(P_left[-1], np.eye(2))
    for point in (-3.0 + 2.0j, 40.0j, 700.0):  # P~^-1 R~ = R P^-1
        np.testing.assert_allclose(
            np.linalg.solve(pm.evaluate(P_left, point), pm.evaluate(R_left, point)),
            pm.evaluate(compensator.R, point) @ np.linalg.inv(pm.evaluate(compensator.P, point)),
            # a requirement, not a rounding bound: the factors found in delta itself (coefficients
            # spanning 1e-3..1e9) gave 3.8e-8 here; in the scaled variable of
            # left_coprime_factors 3e-12. The rounding the identity P~ R = R~ P is owed is checked
            # through the loop it builds (the identity test above and the loop polynomial).
            rtol=1e-6,
        )


@pytest.mark.parametrize("theta2_deg", (0.0, 90.0))
def test_disturbance_response_follows_the_continuous_design(theta2_deg):
    """The fitted M makes the sampled loop reject joint accelerations as the continuous loop does.

    The continuous loop's response comes from manipulator_design's compensator closed around the
    linear arm (state space, s-plane), the sampled one from the hand-built ZOH loop of this file.
    """
    A, B, C, D = arm(theta2_deg)
    E = np.zeros((6, 2))
    E[2, 0] = E[3, 1] = 1.0
    A_c, _, C_c, _ = manipulator_design(math.radians(theta2_deg)).compensator.closed_loop_system(A, B, C, D)
    E_c = np.vstack([E, np.zeros((A_c.shape[0] - 6, 2))])
    omegas = np.logspace(-1.0, 1.0, 7)
    continuous = np.array([C_c @ np.linalg.solve(1j * w * np.eye(A_c.shape[0]) - A_c, E_c) for w in omegas])
    mismatch = []
    for T in (2e-3, 1e-3, 1e-4):
        design = digital_design(math.radians(theta2_deg), T)
        L, _, L_y = sampled_loop(design, A, B, C, D)
        Phi_E = zoh(A, E, T)[1]
        into = np.vstack([Phi_E, np.zeros((design.state_size, 2))])
        sampled = np.array(
            [L_y @ np.linalg.solve(np.exp(1j * w * T) * np.eye(L.shape[0]) - L, into) * np.exp(0.5j * w * T) for w in omegas]
        )
        np.testing.assert_allclose(sampled, disturbance_response(design, A, B, C, E, omegas), rtol=1e-8)
        mismatch.append(np.max(np.abs(sampled - continuous)) / np.max(np.abs(continuous)))
    # first order in T: measured 3.1e-2, 1.8e-2, 2.0e-3
    assert mismatch[0] > mismatch[1] > mismatch[2] and mismatch[1] < 0.03, mismatch


# --- c. the step response tends to the continuous thesis design -------------------------------


def _continuous_step(theta2_deg, T, steps):
    """The continuous closed loop of manipulator_design at the sample instants (exact for a step)."""
    plant = arm(theta2_deg)
    A, B, C, D = manipulator_design(math.radians(theta2_deg)).compensator.closed_loop_system(*plant)
    Phi, Gamma = zoh(A, B, T)
    step = np.radians([STEP_DEG, STEP_DEG])
    outputs = simulate(Phi, Gamma, C, step, steps)
    return outputs + (D @ step)[None, :]


def step_deviation(method, T, theta2_deg=0.0):
    """max |theta_sampled - theta_continuous| [deg] over 5 s of a 10 deg step on both joints; and
    the spectral radius of the sampled loop.

    The command is known in advance: at t_k the controller is given v(t_(k+1)) = theta_eq + 10 deg,
    and at the start (t_0, an FMU's initialisation) v(t_0): the controller starts from
    ``s_0 = S0 e_0``, so its first output already answers the step, as the continuous design does.
    """
    design = digital_design(math.radians(theta2_deg), T, method=method)
    plant = arm(theta2_deg)
    L, L_v, L_y = sampled_loop(design, *plant)
    steps = round(STEP_DURATION / T)
    radius = float(np.max(np.abs(np.linalg.eigvals(L))))
    v = np.radians([STEP_DEG, STEP_DEG])
    start = np.concatenate([np.zeros(plant[0].shape[0]), design.initial_state(np.concatenate([np.zeros(2), v]))])
    with np.errstate(over="ignore", invalid="ignore"):
        sampled = simulate(L, L_v, L_y, v, steps, start=start)
    deviation = np.max(np.abs(sampled - _continuous_step(theta2_deg, T, steps)))
    return math.degrees(deviation) if np.isfinite(deviation) else math.inf, radius


def test_delta_step_response_tends_to_the_continuous_design():
    deviations = []
    for T in STEP_PERIODS:
        deviation, radius = step_deviation("delta", T)
        assert radius < 1.0, (T, radius)
        deviations.append(deviation)
    assert all(later < earlier for earlier, later in itertools.pairwise(deviations)), deviations
    assert deviations[STEP_PERIODS.index(1e-3)] < 0.002  # measured 8.8e-4 deg (goal 0.02)
    assert deviations[0] < 0.2  # stable and close at T = 10 ms: measured 0.047 deg


# --- e. validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "arguments, error, message",
    [
        ({"sample_period": math.nan}, InvalidSamplingError, r"sample_period must be a finite number > 0 \[s\]; got nan"),
        ({"sample_period": -1e-3}, InvalidSamplingError, "sample_period must be a finite number > 0 .* got -0.001"),
        ({"sample_period": math.inf}, InvalidSamplingError, "sample_period must be a finite number > 0"),
        ({"sample_period": 0.0}, InvalidSamplingError, "sample_period must be a finite number > 0"),
        ({"method": "euler"}, InvalidSamplingError, "method must be one of 'delta', 'zoh', 'tustin'; got 'euler'"),
        ({"poles": THESIS_POLES[:5]}, InvalidPoleSetError, "poles: expected 6 values, got 5"),
        (
            {"poles": (-3.2 - 0.2j, -3.2 + 0.2j, 900, -3 - 1j, -3 + 1j, -800)},
            InvalidPoleSetError,
            r"poles: every pole must have a negative real part \(Re\(s\) < 0\); got 900",
        ),
        ({"poles": (-1, -2, math.nan, -1, -2, -3)}, InvalidPoleSetError, "poles: every pole must be finite"),
        ({"observer_poles": (-1, -2, -3)}, InvalidPoleSetError, "observer_poles: expected 4 values, got 3"),
        (
            {"delay_observer_poles": (0.0, 0.0, 0.0, 1.0)},
            InvalidPoleSetError,
            r"delay_observer_poles: every pole must lie inside the unit circle \(\|z\| < 1\); got 1",
        ),
        (
            {"delay_observer_poles": (0.5j, 0.2, 0.0, 0.0)},
            InvalidPoleSetError,
            "delay_observer_poles: the set must be self-conjugate",
        ),
        (
            {"delay_observer_poles": (0.5j, 0.2, -0.5j, 0.0)},
            InvalidPoleSetError,
            r"delay_observer_poles\[0:2\] must be self-conjugate",
        ),
        ({"delay_observer_poles": (0.0, 0.0)}, InvalidPoleSetError, "delay_observer_poles: expected 4 values, got 2"),
        ({"kv": -1.0}, DesignError, "kv must be a positive finite number"),
    ],
)
def test_bad_arguments_raise_a_typed_error_naming_the_parameter(arguments, error, message):
    call = {"theta2_eq": 0.0, "sample_period": 1e-3} | arguments
    with pytest.raises(error, match=message) as info:
        digital_design(**call)
    assert isinstance(info.value, ValueError)


def test_every_problem_is_reported_at_once():
    with pytest.raises(DesignError) as info:
        digital_design(math.nan, -1.0, poles=(-1, -2), method="bilinear", delay_observer_poles=(2.0, 0.0, 0.0, 0.0))
    problems = info.value.problems
    assert len(problems) == 5, problems  # theta2_eq, sample_period, method, poles, delay poles
    assert type(info.value) is DesignError  # problems of several kinds: their common base
    with pytest.raises(InvalidSamplingError) as info:
        digital_design(0.0, math.nan, method="bilinear")
    assert len(info.value.problems) == 2


@pytest.mark.parametrize("T", [1e-300, 1e-6, 10.0])
def test_sample_periods_outside_the_designs_range_are_refused_by_name(T):
    """1e-300 s ended in numpy's 'Array must not contain infs or NaNs'; 1e-6 s and 10 s in errors of the
    polynomial design that do not name the sample period."""
    with pytest.raises(InvalidSamplingError, match=r"sample_period must lie in \[1e-05, 1\] s for the arm's design"):
        digital_design(0.0, T)


# --- f. emulation: zoh and tustin -------------------------------------------------------------


@pytest.mark.parametrize("method", ["zoh", "tustin", "delta"])
def test_difference_equation_is_the_sampled_compensator_with_one_sample_delay(method):
    """u from the DigitalDesign equals the sampled compensator's recursion with one sample of delay, run
    here on python-control's matrices (emulation) or on the delta compensator's realisation."""
    T = 1e-3
    design = digital_design(0.0, T, method=method)
    if method == "delta":  # the delta compensator in z form
        A_w, B_w, C_w, D_w = design.compensator.state_space()
        Ad, Bd, Cd, Dd = np.eye(A_w.shape[0]) + T * A_w, T * B_w, C_w, D_w
        G = design.G
    else:
        continuous = design.continuous_design
        sampled = control.sample_system(control.ss(*continuous.compensator.state_space()), T, method=method)
        Ad, Bd, Cd, Dd = sampled.A, sampled.B, sampled.C, sampled.D
        G = continuous.G
    rng = np.random.default_rng(11)
    inputs = rng.normal(size=(30, 4)) * 0.01  # [y; v] deviations
    xi, u = np.zeros(Ad.shape[0]), np.zeros(2)
    state = design.initial_state()
    for e in inputs:
        np.testing.assert_allclose(design.output(state), u, rtol=1e-9, atol=1e-12 * max(1.0, np.max(np.abs(u))))
        y, v = e[:2], e[2:]
        xi = Ad @ xi + Bd[:, :2] @ u + Bd[:, 2:] @ y
        u = np.linalg.solve(np.eye(2) - Dd[:, :2], G @ v + Cd @ xi + Dd[:, 2:] @ y)
        state = design.update(state, e)
    assert np.any(u != 0.0)


def test_emulation_discrete_poles_and_type():
    T = 1e-4
    design = digital_design(0.0, T, method="tustin")
    assert isinstance(design, DigitalDesign) and design.compensator is None
    assert design.discrete_poles.size == 12 and design.state_size == 6
    continuous = design.continuous_design
    np.testing.assert_allclose(
        design.discrete_poles[:10],
        np.exp(np.concatenate([continuous.poles, continuous.observer_poles]) * T),
        rtol=1e-15,
    )


# --- the numbers behind the assertions --------------------------------------------------------


def report():
    """Print the pole errors against their bounds, the deviation table and the stability of every method."""
    print("a. arm, hand-built sampled loop: poles (worst error/bound; backward error/rounding), characteristic polynomial:")
    for theta2_deg in ARM_ANGLES_DEG:
        for T in ARM_PERIODS:
            plant = arm(theta2_deg)
            design = digital_design(math.radians(theta2_deg), T)
            groups, backward_ratio = pole_check(design, *plant)
            ratio, over_bound = characteristic_ratio(design, *plant)
            print(
                f"   theta20 = {theta2_deg:6.1f} deg  T = {T * 1e3:5.1f} ms:  poles {worst(groups):.1e} "
                f"(backward {backward_ratio:.1e}; clusters {sorted(len(g['members']) for g in groups if len(g['members']) > 1)})  "
                f"char. poly {ratio:.0e} ({over_bound:.1e} of its bound)"
            )
    worst_poles = max(worst(pole_check(c[4], *c[:4])[0]) for c in RANDOM_CASES)
    worst_ratio = max(characteristic_ratio(c[4], *c[:4])[1] for c in RANDOM_CASES)
    print(f"b. {len(RANDOM_CASES)} random plants: poles {worst_poles:.1e} of their bounds, char. poly {worst_ratio:.1e} of its bound")
    print(f"c./f. 10 deg step, theta20 = 0, {STEP_DURATION:g} s: max |theta - theta_continuous| [deg], spectral radius")
    for method in ("delta", "zoh", "tustin"):
        for T in STEP_PERIODS:
            deviation, radius = step_deviation(method, T)
            verdict = "stable" if radius < 1 else "UNSTABLE"
            print(f"   {method:6s} T = {T * 1e3:4.1f} ms: {deviation:10.3e} deg  rho = {radius:.6f}  {verdict}")


if __name__ == "__main__":
    report()
