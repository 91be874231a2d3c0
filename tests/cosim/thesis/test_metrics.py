"""Metrics of Table V.8 on synthetic responses whose answers are known in closed form."""

import math

import numpy as np
import pytest

from cosim.thesis.metrics import (
    SETTLING_BAND,
    MetricsError,
    SettlingBand,
    max_electrical_angle,
    max_error,
    max_peak_overshoot,
    peak_overshoot,
    response_settling_time,
    settling_time,
    slip_flag,
    slips,
    table_v8_row,
)
from plant_fmu.parameters import TABLE_II_1

FIELDS = ("time", "theta1", "theta2", "tau1", "tau2", "dtheta_e1", "dtheta_e2")


def record(time, theta1, theta2, tau1=0.0, tau2=0.0, angles=None):
    """A result; the torque angles default to those of the linear spring: 45 deg(el) at 4.3 N.m."""
    out = np.zeros(np.size(time), dtype=[(name, float) for name in FIELDS])
    out["time"], out["theta1"], out["theta2"], out["tau1"], out["tau2"] = time, theta1, theta2, tau1, tau2
    if angles is None:
        angles = (math.pi / 4 * np.asarray(tau1) / 4.3, math.pi / 4 * np.asarray(tau2) / 4.3)
    out["dtheta_e1"], out["dtheta_e2"] = angles
    return out


T = np.linspace(0.0, 10.0, 100001)


def second_order(zeta, wn, amplitude):
    wd = wn * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return amplitude * (1 - np.exp(-zeta * wn * T) * np.sin(wd * T + phi) / math.sqrt(1 - zeta**2))


def test_overshoot_of_an_underdamped_response():
    """Peak overshoot of a standard second-order step: A exp(-pi zeta / sqrt(1 - zeta^2)), in deg."""
    zeta, a = 0.5, math.radians(30.0)
    r = record(T, second_order(zeta, 3.0, a), second_order(zeta, 3.0, -a))
    expected = 30.0 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    po = peak_overshoot(r, (0.0, 0.0), (a, -a))
    assert po == pytest.approx([expected, expected], rel=1e-6)  # a negative step overshoots downwards
    assert max_peak_overshoot(r, (0.0, 0.0), (a, -a)) == pytest.approx(expected, rel=1e-6)


def test_overshoot_zero_when_monotone_and_nan_for_still_joint():
    a = math.radians(10.0)
    r = record(T, a * (1 - np.exp(-T)), np.zeros_like(T))
    po = peak_overshoot(r, (0.0, 0.0), (a, 0.0))
    assert po[0] == 0.0 and math.isnan(po[1])
    assert max_peak_overshoot(r, (0.0, 0.0), (a, 0.0)) == 0.0


def test_settling_time_of_a_first_order_response():
    """1 - exp(-t/tau) enters a band of fraction f of the step at t = -tau ln f."""
    a, tau = math.radians(20.0), 0.5
    r = record(T, a * (1 - np.exp(-T / tau)), a * (1 - np.exp(-T / (2 * tau))))
    for fraction in (0.02, 0.005):
        band = SettlingBand(relative=fraction)
        per_joint = settling_time(r, (0.0, 0.0), (a, a), band)
        assert per_joint == pytest.approx([-tau * math.log(fraction), -2 * tau * math.log(fraction)], abs=1e-6)
        assert response_settling_time(r, (0.0, 0.0), (a, a), band) == pytest.approx(per_joint[1])
    fixed = SettlingBand(absolute=math.radians(0.1))
    assert settling_time(r, (0.0, 0.0), (a, a), fixed)[0] == pytest.approx(-tau * math.log(0.1 / 20.0), abs=1e-6)


def test_settling_time_measured_from_the_step_and_unsettled_is_inf():
    a = math.radians(10.0)
    shifted = np.where(T >= 1.0, a * (1 - np.exp(-(T - 1.0))), 0.0)
    r = record(T, shifted, shifted)
    band = SettlingBand(relative=0.02)
    assert settling_time(r, (0.0, 0.0), (a, a), band, step_time=1.0)[0] == pytest.approx(-math.log(0.02), abs=1e-6)
    slow = record(T, a * (1 - np.exp(-T / 10.0)), a * np.ones_like(T))
    assert settling_time(slow, (0.0, 0.0), (a, a), band).tolist() == [math.inf, 0.0]


def test_chosen_settling_band_is_documented():
    assert SETTLING_BAND == SettlingBand(relative=0.005)
    assert SETTLING_BAND.describe() == "0.5 % of the step"
    with pytest.raises(MetricsError):
        SettlingBand()
    with pytest.raises(MetricsError, match="relative"):
        SettlingBand(relative=-0.1)


def test_max_error_is_signed_nonlinear_minus_linear():
    linear = record(T, np.sin(T), np.zeros_like(T))
    nonlinear = record(T, np.sin(T) + 0.01 * np.sin(2 * T), -0.05 * np.sin(T) ** 2)
    error = max_error(linear, nonlinear)
    assert error.joint == 2
    assert error.value_deg == pytest.approx(math.degrees(-0.05), rel=1e-6)
    assert error.time == pytest.approx(math.pi / 2, abs=1e-3)
    with pytest.raises(MetricsError, match="time grid"):
        max_error(linear, nonlinear[:-1])


def test_slip_and_electrical_angle():
    tau_max = TABLE_II_1.tau_max
    below = record(T, 0.0, 0.0, tau1=0.99 * tau_max * np.sin(T), tau2=-0.5)
    above = record(T, 0.0, 0.0, tau1=0.0, tau2=-1.01 * tau_max * np.sin(T))
    assert slip_flag(below) == "N" and not slips(below)
    assert slip_flag(above) == "Y"
    assert max_electrical_angle(below) == pytest.approx(0.99 * 45.0, rel=1e-6)
    assert max_electrical_angle(above) == pytest.approx(1.01 * 45.0, rel=1e-6)


def test_slip_fires_when_the_torque_saturates():
    """With a saturating torque model the torque stays at tau_max while the rotor lags ever more:
    the criterion is the torque angle (Fig. II.2), so slip is still seen."""
    saturated = record(T, 0.0, 0.0, tau1=np.full(T.size, 4.3), angles=(np.radians(60.0) * np.sin(T), 0.0 * T))
    assert slip_flag(saturated) == "Y"
    assert max_electrical_angle(saturated) == pytest.approx(60.0, rel=1e-6)


def test_table_row_and_bad_input():
    a = math.radians(10.0)
    linear = record(T, a * (1 - np.exp(-T)), a * (1 - np.exp(-T)))
    nonlinear = record(T, a * (1 - np.exp(-T)), a * (1 - np.exp(-T)) + 0.001 * np.exp(-T) * np.sin(T), tau1=5.0)
    row = table_v8_row(linear, nonlinear, (0.0, 0.0), (a, a))
    assert row["slip"] == "Y"
    assert row["lin_po_deg"] == 0.0
    assert row["lin_st_s"] == pytest.approx(-math.log(0.005), abs=1e-4)
    assert row["max_el_angle_deg"] == pytest.approx(45.0 * 5.0 / 4.3)
    with pytest.raises(MetricsError, match="structured"):
        peak_overshoot(np.zeros(3), (0, 0), (1, 1))
    with pytest.raises(MetricsError, match="target"):
        peak_overshoot(linear, (0, 0), (1, float("nan")))
