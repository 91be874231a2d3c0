"""Command signals: values, breakpoints, validation, CSV files, the straight line."""

import math

import numpy as np
import pytest

from cosim.thesis.signals import (
    THESIS_RAMP_TIME,
    CommandFileError,
    InvalidSignalError,
    RampCommand,
    StepCommand,
    StraightLineCommand,
    TabulatedCommand,
    step_command_deg,
)
from plant_fmu.kinematics import forward_kinematics
from plant_fmu.parameters import TABLE_II_1


def test_step_values_breakpoint_and_left_limit():
    step = StepCommand((0.1, 0.2), (0.5, -0.5), step_time=2.0)
    assert step(1.0).tolist() == [0.1, 0.2]
    assert step(2.0).tolist() == pytest.approx([0.6, -0.3])
    assert step.left_limit(2.0).tolist() == [0.1, 0.2]
    assert step.breakpoints == (2.0,)
    values = step(np.array([0.0, 3.0]))
    assert values.shape == (2, 2)
    assert values[:, 1] == pytest.approx([0.6, -0.3])
    assert StepCommand((0.0, 0.0), (1.0, 1.0))(0.0).tolist() == [1.0, 1.0]  # default: at t = 0


def test_step_in_degrees_is_table_v8_form():
    step = step_command_deg((0.0, 135.0), 30.0)
    assert np.degrees(step.initial) == pytest.approx([0.0, 135.0])
    assert np.degrees(step.target) == pytest.approx([30.0, 165.0])


def test_ramp_of_fig_v15():
    ramp = RampCommand((0.0, 0.0), np.radians([50.0, 50.0]), ramp_time=THESIS_RAMP_TIME)
    assert THESIS_RAMP_TIME == 0.625
    assert np.degrees(ramp(0.3125)) == pytest.approx([25.0, 25.0])
    assert np.degrees(ramp(0.625)) == pytest.approx([50.0, 50.0])
    assert np.degrees(ramp(10.0)) == pytest.approx([50.0, 50.0])
    assert ramp(0.0).tolist() == [0.0, 0.0]
    assert ramp.breakpoints == (0.0, 0.625)


@pytest.mark.parametrize(
    "make, names",
    [
        (lambda: StepCommand((0.0, float("nan")), (1.0, 1.0), step_time=-1.0), ("initial", "step_time")),
        (lambda: StepCommand((0.0, 0.0), (1.0,)), ("delta",)),
        (lambda: RampCommand((0, 0), (1, 1), ramp_time=0.0, start_time=float("nan")), ("ramp_time", "start_time")),
        (lambda: RampCommand((0, 0), (1, 1), ramp_time=-0.5), ("ramp_time",)),
        (lambda: StraightLineCommand((0.0, 0.5), (0.1, 0.1), duration=-20.0), ("duration",)),
        (lambda: TabulatedCommand([0.0, 0.0], [[0, 0], [1, 1]]), ("time", "row 1")),
        (lambda: TabulatedCommand([0.0, 1.0], [[0, 0], [1, float("inf")]]), ("v2", "row 1")),
    ],
)
def test_invalid_parameters_are_named(make, names):
    with pytest.raises(InvalidSignalError) as info:
        make()
    assert isinstance(info.value, ValueError)
    for name in names:
        assert name in str(info.value)


def test_signal_time_must_be_finite():
    with pytest.raises(InvalidSignalError, match="t must be finite"):
        StepCommand((0, 0), (1, 1))(float("nan"))


def test_csv_command(tmp_path):
    path = tmp_path / "command.csv"
    path.write_text("# a comment\nv2,time,v1\n0,0,0\n\n1.0,2,0.5\n", encoding="utf-8")
    command = TabulatedCommand.from_csv(path)
    assert command(1.0).tolist() == pytest.approx([0.25, 0.5])
    assert command(-1.0).tolist() == [0.0, 0.0]  # held before the first row
    assert command(5.0).tolist() == [0.5, 1.0]  # and after the last
    assert command.breakpoints == (0.0, 2.0)


@pytest.mark.parametrize(
    "text, fragments",
    [
        ("time,v1\n0,0\n", ("missing column 'v2'",)),
        ("time,v1,v2\n", ("no data rows",)),
        ("", ("empty",)),
        ("time,v1,v2\n0,0,0\n1,x,0\n", ("line 3", "'v1'", "not a number")),
        ("time,v1,v2\n0,0,0\n1,0,nan\n", ("line 3", "'v2'", "not finite")),
        ("time,v1,v2\n0,0,0\n1,0\n", ("line 3", "'v2'", "missing")),
        ("time,v1,v2\n0,0,0\n1,0,0\n1,0,0\n", ("line 4", "'time'", "increase")),
    ],
)
def test_bad_csv_files_name_column_and_row(tmp_path, text, fragments):
    path = tmp_path / "bad.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CommandFileError) as info:
        TabulatedCommand.from_csv(path)
    for fragment in fragments:
        assert fragment in str(info.value)


def test_missing_csv_file(tmp_path):
    with pytest.raises(CommandFileError, match="cannot read"):
        TabulatedCommand.from_csv(tmp_path / "absent.csv")


@pytest.mark.parametrize("duration", [20.0, 60.0])
def test_straight_line_of_figs_v16_v17(duration):
    """Figs. V.16/V.17: from (133.95, 32.61) deg, the tip moves along y = 0.40 m, x -0.70 -> 0.70 m."""
    line = StraightLineCommand.thesis(duration)
    assert np.degrees(line(0.0)) == pytest.approx([133.95, 32.61], abs=1e-12)
    times = np.linspace(0.0, duration, 41)
    v = line(times)
    x, y = forward_kinematics(v[0], v[1], TABLE_II_1)
    assert y == pytest.approx(np.full(times.size, 0.40), abs=1e-5)
    assert x == pytest.approx(-0.70 + 1.40 * times / duration, abs=1e-5)
    assert line.breakpoints == (0.0, duration)
    # single-time evaluations give the same (continuous) branch as the vector evaluation
    assert np.array([line(t) for t in times]).T == pytest.approx(v, abs=1e-12)
    assert np.degrees(line(duration + 5.0)) == pytest.approx(np.degrees(line.target))


def test_straight_line_out_of_reach():
    with pytest.raises(InvalidSignalError, match="end_point"):
        StraightLineCommand((math.radians(133.95), math.radians(32.61)), (2.0, 0.4), 20.0)


@pytest.mark.parametrize("make", [
    lambda: StepCommand((0.1, -0.3), (math.radians(10.0), -math.radians(50.0)), step_time=0.7),
    lambda: RampCommand((0.0, 0.5), (math.radians(30.0), math.radians(-30.0)), ramp_time=THESIS_RAMP_TIME,
                        start_time=0.25),
    lambda: StraightLineCommand.thesis(4.0),
    lambda: TabulatedCommand(np.array([0.0, 1.0, 2.5]), np.array([[0.0, 0.0], [0.3, -0.2], [0.1, 0.4]])),
], ids=["step", "ramp", "line", "tabulated"])
def test_one_time_gives_the_bits_of_the_vector_evaluation(make):
    """The integrators ask for one time at a time (a float, or numpy's float64); the cheap path for
    that gives exactly the vector evaluation's numbers, at the breakpoints and just beside them too."""
    command = make()
    rng = np.random.default_rng(7)
    edges = [b for p in command.breakpoints for b in (np.nextafter(p, -math.inf), p, np.nextafter(p, math.inf))]
    times = np.concatenate([[-1.0, 0.0], edges, rng.uniform(-0.5, 6.0, 200)])
    vector = command(times)
    for k, t in enumerate(times):
        for one in (float(t), np.float64(t)):
            value = command(one)
            assert value.shape == (2,)
            np.testing.assert_array_equal(value, vector[:, k])
    with pytest.raises(InvalidSignalError, match="t must be finite"):
        command(float("nan"))
