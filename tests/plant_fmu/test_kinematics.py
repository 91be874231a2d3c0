"""Tip kinematics and the straight-line task of Figs. V.16/V.17."""

import math

import numpy as np
import pytest

from plant_fmu.errors import InvalidParameterError
from plant_fmu.kinematics import (
    THESIS_LINE,
    THESIS_LINE_DURATIONS,
    THESIS_LINE_EQUILIBRIUM,
    forward_kinematics,
    inverse_kinematics,
    straight_line_trajectory,
)
from plant_fmu.parameters import TABLE_II_1

THESIS_EQUILIBRIA_DEG = [(0.0, 30.0), (0.0, 90.0), (0.0, 135.0), (0.0, -45.0), (133.95, 32.61)]


def test_forward_kinematics_known_points():
    np.testing.assert_allclose(forward_kinematics(0.0, 0.0), (0.84, 0.0), atol=1e-15)
    np.testing.assert_allclose(forward_kinematics(math.pi / 2, 0.0), (0.0, 0.84), atol=1e-15)
    np.testing.assert_allclose(forward_kinematics(0.0, math.pi / 2), (0.42, 0.42), atol=1e-15)
    np.testing.assert_allclose(forward_kinematics(0.3, math.pi), (0.0, 0.0), atol=1e-15)


def test_table_v6_equilibrium_is_the_start_of_the_thesis_line():
    assert THESIS_LINE_EQUILIBRIUM == pytest.approx(np.radians([133.95, 32.61]), rel=1e-15)
    x, y = forward_kinematics(*THESIS_LINE_EQUILIBRIUM)
    assert (x, y) == pytest.approx((-0.70, 0.40), abs=2e-5)
    assert THESIS_LINE == ((-0.70, 0.40), (0.70, 0.40))
    assert THESIS_LINE_DURATIONS == (20.0, 60.0)
    th1, th2 = inverse_kinematics(*THESIS_LINE[0])
    assert math.degrees(th1) == pytest.approx(133.95, abs=0.01)
    assert math.degrees(th2) == pytest.approx(32.61, abs=0.01)


@pytest.mark.parametrize("elbow", [1, -1])
def test_inverse_of_forward_is_identity(elbow):
    th1 = np.linspace(-3.1, 3.1, 23)
    th2 = elbow * np.linspace(0.05, 3.09, 17)
    t1, t2 = np.meshgrid(th1, th2)
    r1, r2 = inverse_kinematics(*forward_kinematics(t1, t2), elbow=elbow)
    assert r1.shape == t1.shape
    np.testing.assert_allclose(r1, t1, atol=1e-9)
    np.testing.assert_allclose(r2, t2, atol=1e-9)


@pytest.mark.parametrize("theta_deg", THESIS_EQUILIBRIA_DEG)
def test_inverse_of_forward_at_thesis_equilibria(theta_deg):
    th1, th2 = np.radians(theta_deg)
    elbow = 1 if th2 >= 0 else -1
    r1, r2 = inverse_kinematics(*forward_kinematics(th1, th2), elbow=elbow)
    assert (float(r1), float(r2)) == pytest.approx((th1, th2), abs=1e-12)


def test_forward_of_inverse_is_identity_with_unequal_links():
    p = TABLE_II_1.replace(l2=0.3)
    rng = np.random.default_rng(4)
    r = rng.uniform(0.12 + 1e-6, 0.72 - 1e-6, 200)
    phi = rng.uniform(-math.pi, math.pi, 200)
    x, y = r * np.cos(phi), r * np.sin(phi)
    for elbow in (1, -1):
        th1, th2 = inverse_kinematics(x, y, p, elbow=elbow)
        assert np.all(elbow * th2 >= 0)
        assert np.all((th1 > -math.pi) & (th1 <= math.pi))
        np.testing.assert_allclose(forward_kinematics(th1, th2, p), (x, y), atol=1e-12)


def test_boundary_of_the_workspace_is_reachable():
    th1, th2 = inverse_kinematics(0.84, 0.0)
    assert (float(th1), float(th2)) == pytest.approx((0.0, 0.0), abs=1e-7)


def test_unreachable_point_names_x_y_and_annulus():
    with pytest.raises(InvalidParameterError) as info:
        inverse_kinematics([0.5, 0.9, 0.0], [0.0, 0.1, -1.0])
    text = str(info.value)
    assert "2 point(s)" in text
    assert "x=0.9" in text and "y=0.1" in text and "x=0" in text and "y=-1" in text
    assert "[0, 0.84] m" in text
    p = TABLE_II_1.replace(l2=0.3)
    with pytest.raises(InvalidParameterError, match=r"\[0.12, 0.72\] m.*x=0.05"):
        inverse_kinematics(0.05, 0.0, p)


def test_inverse_kinematics_bad_input_all_reported():
    with pytest.raises(InvalidParameterError) as info:
        inverse_kinematics(float("nan"), [0.1, float("inf")], elbow=0)
    assert len(info.value.problems) == 3
    text = str(info.value)
    assert "elbow" in text and "x must be finite" in text and "y must be finite" in text


def test_straight_line_moves_at_constant_speed_then_holds():
    duration = THESIS_LINE_DURATIONS[0]
    t = np.linspace(-1.0, 25.0, 2601)
    th1, th2 = straight_line_trajectory(*THESIS_LINE, duration, t)
    x, y = forward_kinematics(th1, th2)
    s = np.clip(t / duration, 0.0, 1.0)
    np.testing.assert_allclose(x, -0.70 + 1.40 * s, atol=1e-12)
    np.testing.assert_allclose(y, 0.40, atol=1e-12)
    # starts at Table V.6's equilibrium, continuous, elbow kept
    assert (th1[0], th2[0]) == pytest.approx(THESIS_LINE_EQUILIBRIUM, abs=2e-4)
    assert np.max(np.abs(np.diff(th1))) < 0.01 and np.max(np.abs(np.diff(th2))) < 0.01
    assert np.all(th2 > 0)
    # joint ranges noted at THESIS_LINE
    assert math.degrees(th1.min()) == pytest.approx(-2.73, abs=0.01)
    assert math.degrees(th1[-1]) == pytest.approx(13.44, abs=0.01)
    assert math.degrees(th2.max()) == pytest.approx(123.13, abs=0.01)


def test_straight_line_unwraps_theta1_in_time_order():
    # a line crossing the negative x axis: theta1 passes +-pi and must stay continuous
    t = np.linspace(0.0, 1.0, 201)
    shuffled = np.random.default_rng(2).permutation(t.size)
    th1, th2 = straight_line_trajectory((-0.6, 0.3), (-0.6, -0.3), 1.0, t)
    assert np.max(np.abs(np.diff(th1))) < 0.05
    th1_s, th2_s = straight_line_trajectory((-0.6, 0.3), (-0.6, -0.3), 1.0, t[shuffled])
    np.testing.assert_allclose(th1_s, th1[shuffled], atol=1e-12)
    np.testing.assert_allclose(th2_s, th2[shuffled], atol=1e-12)
    np.testing.assert_allclose(forward_kinematics(th1, th2)[0], -0.6, atol=1e-12)


def test_straight_line_bad_input_all_reported():
    with pytest.raises(InvalidParameterError) as info:
        straight_line_trajectory((0.0, 0.5, 1.0), (float("nan"), 0.0), -1.0, [[0.0]], elbow=2)
    text = str(info.value)
    assert len(info.value.problems) == 5
    for part in ("elbow", "start_xy", "end_xy", "duration", "times"):
        assert part in text
    with pytest.raises(InvalidParameterError, match="out of reach"):
        straight_line_trajectory((0.5, 0.0), (1.0, 0.0), 1.0, [0.0, 1.0])
