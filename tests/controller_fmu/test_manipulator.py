"""The arm's decoupled design (Ch. IV, App. D-E) against Tables V.1-V.7 and the decoupled T_c(s)."""
import math

import numpy as np
import pytest

from controller_fmu import InvalidPoleSetError, THESIS_POLES, manipulator_design, structure_theorem
from controller_fmu import polynomial_matrix as pm
from controller_fmu.manipulator import manipulator_factorisation
from cosim.thesis.printed import printed_tables, read_table
from plant_fmu.linearization import linear_coefficients, linearize
from plant_fmu.parameters import TABLE_II_1

from ..error_bounds import assert_eigenvalues, solve_error_bound

TABLES = printed_tables()
TABLE_V7_POLES = (-3.2 - 0.2j, -3.2 + 0.2j, -90.0, -3.0 - 1.0j, -3.0 + 1.0j, -80.0)
G_NAMES = ("g11", "g12", "g21", "g22")


def _design_for(name):
    table = TABLES[name]
    _, _, poles = read_table(table)
    return manipulator_design(math.radians(table["theta2_deg"]), poles=poles, kv=table["kv"])


@pytest.mark.parametrize("name", sorted(TABLES))
def test_printed_gains_and_sigmas(name):
    table = TABLES[name]
    design = _design_for(name)
    # printed to 3-4 decimals: relative 0.5 % or half a unit of the last printed digit
    np.testing.assert_allclose(
        design.G.ravel(), [table["g"][k] for k in G_NAMES], rtol=5e-3, atol=5e-4
    )
    np.testing.assert_allclose(design.q, [table["q"][f"q{i}"] for i in range(4)], rtol=1e-12)
    _, expected, _ = read_table(table)
    legible = [i for i, value in enumerate(expected) if value is not None]
    assert len(legible) >= 34, "too few legible sigmas to call the table reproduced"
    # 0.5 % of the magnitude of the terms each sigma sums (Eq. IV.2.11): where nothing cancels this
    # is 0.5 % of sigma itself; where terms cancel (V.3's sigma5 and sigma15 are 1/20 of their
    # terms) a 0.1 % difference in the terms shows up 20-fold in the sum.
    scale = _sigma_term_magnitudes(design)
    printed = np.array([expected[i] for i in legible])
    ours = design.sigma[legible]
    tolerance = 5e-3 * np.maximum(np.abs(printed), scale[legible]) + 5e-4
    bad = [(f"sigma{i}", ours[k], printed[k]) for k, i in enumerate(legible) if abs(ours[k] - printed[k]) > tolerance[k]]
    assert not bad, bad
    # and the plain 0.5 % wherever the terms do not cancel by more than a factor 2
    plain = scale[legible] <= 2 * np.abs(printed)
    np.testing.assert_allclose(ours[plain], printed[plain], rtol=5e-3, atol=5e-4)


def _sigma_term_magnitudes(design):
    """|adj Q| |K| and |adj Q| |H| coefficient by coefficient, laid out like sigma0..sigma35."""
    from controller_fmu.manipulator import _SIGMA_LAYOUT, _SIGMA_DEGREES

    adjugate = np.abs(pm.adjugate(design.Q))
    products = {"K": pm.multiply(adjugate, np.abs(design.K)), "H": pm.multiply(adjugate, np.abs(design.H))}
    scale = []
    for _, which, row, column in _SIGMA_LAYOUT:
        coefficients = np.zeros(_SIGMA_DEGREES[which] + 1)
        values = products[which][:, row, column]
        coefficients[: min(values.size, coefficients.size)] = values[: coefficients.size]
        scale.extend(coefficients)
    return np.array(scale)


def test_tables_V2_to_V5_were_computed_with_kv_0_684():
    # with kv = 34.2 every g and every 1/kv-scaled sigma is 50x off from the print (data/README.md, kv)
    table = TABLES["V.2"]
    design = manipulator_design(math.radians(30.0), kv=34.2)
    np.testing.assert_allclose(design.G[0, 0] * 50, table["g"]["g11"], rtol=5e-3)


@pytest.mark.parametrize("theta2_deg", [0.0, 30.0, 90.0, 135.0, -45.0, 32.61])
def test_closed_form_factorisation_equals_the_structure_theorem(theta2_deg):
    A, B, C, D = linearize(0.3, math.radians(theta2_deg), TABLE_II_1)
    R, P, d = structure_theorem(A, B, C, D)
    R_closed, P_closed = manipulator_factorisation(*linear_coefficients(math.radians(theta2_deg), TABLE_II_1), TABLE_II_1.kv)
    np.testing.assert_allclose(pm.trim(R), R_closed, rtol=1e-8)
    np.testing.assert_allclose(P, P_closed, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("theta2_deg, poles", [(0.0, THESIS_POLES), (90.0, THESIS_POLES), (0.0, TABLE_V7_POLES)])
def test_loop_with_the_linearised_arm_is_decoupled_eq_IV_1_4(theta2_deg, poles):
    design = manipulator_design(math.radians(theta2_deg), poles=poles)
    plant = linearize(0.0, math.radians(theta2_deg), TABLE_II_1)
    A, B, C, D = design.compensator.closed_loop_system(*plant)
    w1, w2 = np.poly(poles[:3]).real, np.poly(poles[3:]).real  # highest power first
    c1, c2 = -np.prod(poles[:3]).real, -np.prod(poles[3:]).real  # Eqs. D.2.7-D.2.8
    for s in (0.5j, -1.0 + 2.0j, 10.0):
        # C (sI - A)^-1 B by LU, to the rounding LU allows: the observer's modes, hidden from
        # v -> y (they cancel in T), still make sI - A ill-conditioned (cond up to 1e12 at s = 0.5j)
        T, bound = solve_error_bound(s * np.eye(A.shape[0]) - A, B, C)
        expected = np.diag([c1 / np.polyval(w1, s), c2 / np.polyval(w2, s)])
        assert np.all(np.abs(T + D - expected) <= bound), (T + D - expected, bound)
    # the poles and the roots of |Q(s)|, each within what its condition number allows
    assert_eigenvalues(A, list(poles) + list(design.observer_poles))


def test_sigma_identities_of_eq_IV_2_11():
    design = manipulator_design(0.4)
    s, q, mu = design.sigma, design.q, design.mu
    assert s[19] == pytest.approx(s[7]) and s[23] == pytest.approx(s[3])
    # mu_ij as 1-based in the thesis: mu[i-1, j-1]
    assert s[0] == pytest.approx(q[2] * mu[0, 6] - q[0] * mu[1, 6])  # sigma0 = q2 mu17 - q0 mu27
    assert s[33] == pytest.approx(mu[1, 0] + mu[0, 4])  # sigma33 = mu21 + mu15
    assert np.all(mu[:, 10:] == pytest.approx(0.0, abs=1e-9))  # mu_i,11 = mu_i,12 = 0 (Eq. E.23)


@pytest.mark.parametrize(
    "poles, message",
    [
        ((-3.2, -3.1, -900, -3, -2.9), "expected 6 values, got 5"),
        ((-3.2 - 0.2j, -3.2 + 0.2j, 900, -3 - 1j, -3 + 1j, -800), "negative real part"),
        ((-3.2 - 0.2j, -3.0 + 1.0j, -900, -3.2 + 0.2j, -3 - 1j, -800), r"poles p_d1..p_d3 \(w1\): the set must be self-conjugate"),
    ],
)
def test_bad_pole_sets(poles, message):
    with pytest.raises(InvalidPoleSetError, match=message):
        manipulator_design(0.0, poles=poles)
