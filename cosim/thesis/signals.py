"""Command signals v(t) of Chapter V: steps, ramps, the straight line, and tabulated commands.

Every signal is an absolute joint-angle command ``v(t) = [v1(t), v2(t)]`` in rad (CONVENTIONS.md: SI
inside). A signal is a small immutable object:

* ``signal(t)`` gives ``v(t)``: shape ``(2,)`` for a scalar ``t``, ``(2, N)`` for an array of N times.
  Signals are right-continuous: at a step time the new value applies.
* ``signal.breakpoints`` lists the times at which ``v`` or its slope jumps. Integrators must stop
  there and restart (:func:`cosim.analysis.reference.simulate_reference` integrates piecewise across them);
  ``signal.left_limit(t)`` gives ``v(t-)`` for the end of a piece.
* ``signal.initial`` is ``v`` at ``t = -inf`` (before anything happens): the rest position.

The signals of the thesis:

* :class:`StepCommand` - Figs. V.1-V.14, V.18-V.20 and Table V.8 (``delta v1 = delta v2``, or one
  joint only);
* :class:`RampCommand` - Fig. V.15 (50 deg in 0.625 s);
* :class:`StraightLineCommand` - Figs. V.16/V.17 (x from -0.70 m to 0.70 m in 20 s or 60 s from
  theta = (133.95, 32.61) deg, by inverse kinematics);
* :class:`TabulatedCommand` - any command from a CSV file (columns ``time, v1, v2``, SI units).

Examples
--------
>>> import math
>>> step = StepCommand((0.0, 0.0), (math.radians(10), math.radians(10)))
>>> [round(math.degrees(x), 6) for x in step(1.0)]
[10.0, 10.0]
>>> ramp = RampCommand((0.0, 0.0), (math.radians(50),) * 2, ramp_time=0.625)
>>> round(math.degrees(ramp(0.3125)[0]), 6), ramp.breakpoints
(25.0, (0.0, 0.625))
"""

from __future__ import annotations

import csv
import math
import numbers
import os

import numpy as np

from cosim.errors import InputError
from plant_fmu import kinematics
from plant_fmu.kinematics import THESIS_LINE_DURATIONS
from plant_fmu.parameters import TABLE_II_1

__all__ = [
    "InvalidSignalError",
    "CommandFileError",
    "CommandSignal",
    "StepCommand",
    "RampCommand",
    "StraightLineCommand",
    "TabulatedCommand",
    "THESIS_RAMP_TIME",
    "THESIS_LINE_DURATIONS",
    "step_command_deg",
]

#: Length of the ramp of Fig. V.15 [s].
THESIS_RAMP_TIME = 0.625

#: Column names a command file must have (Examples in :class:`TabulatedCommand`).
CSV_COLUMNS = ("time", "v1", "v2")


class InvalidSignalError(InputError):
    """A parameter of a command signal is invalid; ``problems`` lists every one found (each names
    the parameter, what is allowed and what came)."""


class CommandFileError(InvalidSignalError):
    """A command file cannot be read or holds invalid data (messages name the column and row)."""


def _is_real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _finite_scalar(value, name, unit, problems, minimum=None, strict=False):
    """Append a problem unless ``value`` is a finite real (and above ``minimum``); return a float."""
    if not _is_real(value) or not math.isfinite(float(value)):
        problems.append(f"{name} must be a finite number [{unit}], got {value!r}")
        return float("nan")
    value = float(value)
    if minimum is not None:
        if strict and not value > minimum:
            problems.append(f"{name} must be > {minimum} [{unit}], got {value!r}")
        elif not strict and not value >= minimum:
            problems.append(f"{name} must be >= {minimum} [{unit}], got {value!r}")
    return value


def _finite_pair(value, name, unit, problems):
    """Append a problem unless ``value`` is a pair of finite reals; return an array (2,)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        problems.append(f"{name} must be a pair of finite numbers [{unit}], got {value!r}")
        return np.full(2, np.nan)
    if arr.shape != (2,):
        problems.append(f"{name} must be a pair (joint 1, joint 2) [{unit}], got shape {arr.shape}")
        return np.full(2, np.nan)
    if not np.all(np.isfinite(arr)):
        problems.append(f"{name} must be finite [{unit}], got {value!r}")
    return arr


class CommandSignal:
    """Base class of the command signals: absolute joint-angle commands v(t) [rad].

    Subclasses implement :meth:`_evaluate` for an array of times and set ``initial`` and
    ``breakpoints``.

    Attributes
    ----------
    initial : numpy.ndarray, shape (2,)
        The command before anything happens [rad] (the rest position it starts from).
    breakpoints : tuple of float
        Times [s] at which v(t) or its slope is discontinuous, increasing.
    """

    breakpoints = ()

    def __call__(self, t):
        """Command at time(s) ``t``.

        Parameters
        ----------
        t : float or array_like
            Time(s) [s].

        Returns
        -------
        numpy.ndarray
            Shape (2,) for scalar ``t``, (2, N) for N times [rad].

        Raises
        ------
        InvalidSignalError
            If a time is not finite.
        """
        if isinstance(t, float):  # one time (numpy's float64 too): an integrator's call, kept cheap
            if not math.isfinite(t):
                raise InvalidSignalError(f"t must be finite [s], got {t!r}")
            return self._evaluate_one(t)
        times = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(times)):
            raise InvalidSignalError(f"t must be finite [s], got {t!r}")
        values = self._evaluate(np.atleast_1d(times))
        return values[:, 0] if times.ndim == 0 else values

    def _evaluate_one(self, t):
        """The command at one finite time ``t`` [s], shape (2,): the same numbers as :meth:`_evaluate`."""
        return self._evaluate(np.array((t,)))[:, 0]

    def left_limit(self, t):
        """``v(t-)``: the command just before ``t`` (differs from ``v(t)`` at a step).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        numpy.ndarray, shape (2,)
            [rad].
        """
        return self(np.nextafter(float(t), -math.inf))

    def _evaluate(self, times):  # pragma: no cover - abstract
        raise NotImplementedError

    def final(self, stop_time):
        """Command at ``stop_time`` [rad] (the target of a step or ramp).

        Parameters
        ----------
        stop_time : float
            [s].

        Returns
        -------
        numpy.ndarray, shape (2,)
        """
        return self(stop_time)


class StepCommand(CommandSignal):
    """Step of each joint command by ``delta`` at ``step_time`` (Figs. V.1-V.14, V.18-V.20).

    ``v(t) = initial`` for ``t < step_time``, ``initial + delta`` for ``t >= step_time``.

    Parameters
    ----------
    initial : pair of float
        Command before the step [rad], normally the equilibrium angles (theta10, theta20).
    delta : pair of float
        Per-joint step sizes [rad] (``delta v1``, ``delta v2``; zero for a joint that stays).
    step_time : float, optional
        Time of the step [s], >= 0. Default 0 (the step applies from t = 0 on).

    Raises
    ------
    InvalidSignalError
        Naming each parameter that is not finite, of the wrong shape, or (``step_time``) negative.

    Examples
    --------
    >>> s = StepCommand((0.0, 0.0), (0.0, 1.0), step_time=0.5)
    >>> s(0.25).tolist(), s(0.5).tolist(), s.left_limit(0.5).tolist(), s.breakpoints
    ([0.0, 0.0], [0.0, 1.0], [0.0, 0.0], (0.5,))
    >>> StepCommand((0.0, 0.0), (float("nan"), 0.0))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    cosim.thesis.signals.InvalidSignalError: delta must be finite [rad], got ...
    """

    def __init__(self, initial, delta, step_time=0.0):
        problems = []
        self.initial = _finite_pair(initial, "initial", "rad", problems)
        self.delta = _finite_pair(delta, "delta", "rad", problems)
        self.step_time = _finite_scalar(step_time, "step_time", "s", problems, minimum=0.0)
        if problems:
            raise InvalidSignalError(problems)
        self.target = self.initial + self.delta
        self.breakpoints = (self.step_time,)

    def _evaluate(self, times):
        after = times >= self.step_time
        return self.initial[:, None] + self.delta[:, None] * after[None, :]

    def _evaluate_one(self, t):
        return self.initial + self.delta * float(t >= self.step_time)

    def __repr__(self):
        return (
            f"StepCommand(initial={self.initial.tolist()}, delta={self.delta.tolist()}, "
            f"step_time={self.step_time})"
        )


def step_command_deg(theta0_deg, delta_deg, step_time=0.0):
    """A :class:`StepCommand` from angles in degrees (a human edge: CLI, tables of Chapter V).

    Parameters
    ----------
    theta0_deg : pair of float
        Initial angles (theta10, theta20) [deg].
    delta_deg : pair of float or float
        Step sizes [deg]; a scalar applies to both joints (``delta v1 = delta v2`` of Table V.8).
    step_time : float, optional
        [s], default 0.

    Returns
    -------
    StepCommand

    Examples
    --------
    >>> s = step_command_deg((0, 135), 30)
    >>> [round(math.degrees(x), 9) for x in s.target]
    [30.0, 165.0]
    """
    delta = np.broadcast_to(np.asarray(delta_deg, dtype=float), (2,))
    return StepCommand(np.radians(np.asarray(theta0_deg, dtype=float)), np.radians(delta), step_time)


class RampCommand(CommandSignal):
    """Ramp of each joint command by ``delta`` over ``ramp_time``, then hold (Fig. V.15).

    ``v(t) = initial`` for ``t <= start_time``, ``initial + delta (t - start_time) / ramp_time`` on the
    ramp, ``initial + delta`` after ``start_time + ramp_time``.

    Parameters
    ----------
    initial : pair of float
        Command before the ramp [rad].
    delta : pair of float
        Per-joint change [rad].
    ramp_time : float
        Length of the ramp [s], > 0 (Fig. V.15: :data:`THESIS_RAMP_TIME` = 0.625 s).
    start_time : float, optional
        Start of the ramp [s], >= 0; default 0.

    Raises
    ------
    InvalidSignalError
        Naming each invalid parameter (NaN, wrong shape, ``ramp_time <= 0``, ``start_time < 0``).

    Examples
    --------
    >>> r = RampCommand((0.0, 0.0), (1.0, 2.0), ramp_time=0.5, start_time=1.0)
    >>> r(1.25).tolist(), r(3.0).tolist(), r.breakpoints
    ([0.5, 1.0], [1.0, 2.0], (1.0, 1.5))
    >>> RampCommand((0, 0), (1, 1), ramp_time=-1.0)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    cosim.thesis.signals.InvalidSignalError: ramp_time must be > 0.0 [s], got -1.0
    """

    def __init__(self, initial, delta, ramp_time, start_time=0.0):
        problems = []
        self.initial = _finite_pair(initial, "initial", "rad", problems)
        self.delta = _finite_pair(delta, "delta", "rad", problems)
        self.ramp_time = _finite_scalar(ramp_time, "ramp_time", "s", problems, minimum=0.0, strict=True)
        self.start_time = _finite_scalar(start_time, "start_time", "s", problems, minimum=0.0)
        if problems:
            raise InvalidSignalError(problems)
        self.target = self.initial + self.delta
        self.breakpoints = (self.start_time, self.start_time + self.ramp_time)

    def _evaluate(self, times):
        fraction = np.clip((times - self.start_time) / self.ramp_time, 0.0, 1.0)
        return self.initial[:, None] + self.delta[:, None] * fraction[None, :]

    def _evaluate_one(self, t):
        return self.initial + self.delta * min(max((t - self.start_time) / self.ramp_time, 0.0), 1.0)

    def __repr__(self):
        return (
            f"RampCommand(initial={self.initial.tolist()}, delta={self.delta.tolist()}, "
            f"ramp_time={self.ramp_time}, start_time={self.start_time})"
        )


class StraightLineCommand(CommandSignal):
    """Joint commands that move the tip along a straight line, by inverse kinematics (Figs. V.16/V.17).

    ``v(t)`` are the joint angles of :func:`plant_fmu.kinematics.straight_line_trajectory`: the tip
    goes at constant speed from the tip position of ``start_angles`` (forward kinematics) to
    ``end_point`` in ``duration`` seconds from ``start_time`` on; before that the command holds
    ``start_angles``, afterwards the end of the line. The elbow branch is the sign of
    ``start_angles[1]``, and theta1 is kept continuous along the path (the 2 pi branch of each
    evaluation is taken from a reference path computed once), so ``v(start_time) = start_angles``
    exactly. The kinematics are the plant's; nothing is re-derived here.

    Parameters
    ----------
    start_angles : pair of float
        Joint angles at the start of the line [rad] (Fig. V.16: (133.95, 32.61) deg, tip at
        (-0.70, 0.40) m).
    end_point : pair of float
        Tip position at the end of the line [m] (Fig. V.16: (0.70, 0.40) m).
    duration : float
        Time to travel the line [s], > 0 (Figs. V.16/V.17: 20 s, 60 s).
    start_time : float, optional
        [s], >= 0; default 0.
    params : plant_fmu.parameters.ArmParameters, optional
        Link lengths; default Table II.1.

    Raises
    ------
    InvalidSignalError
        Naming each invalid parameter; also when the line leaves the workspace.

    Examples
    --------
    >>> line = StraightLineCommand.thesis(20.0)
    >>> [round(math.degrees(x), 2) for x in line(0.0)], [round(math.degrees(x), 2) for x in line(20.0)]
    ([133.95, 32.61], [13.44, 32.61])
    """

    def __init__(self, start_angles, end_point, duration, start_time=0.0, params=None):
        problems = []
        self.initial = _finite_pair(start_angles, "start_angles", "rad", problems)
        self.end_point = _finite_pair(end_point, "end_point", "m", problems)
        self.duration = _finite_scalar(duration, "duration", "s", problems, minimum=0.0, strict=True)
        self.start_time = _finite_scalar(start_time, "start_time", "s", problems, minimum=0.0)
        if problems:
            raise InvalidSignalError(problems)
        self.params = TABLE_II_1 if params is None else params
        self.start_point = np.array(
            [float(c) for c in kinematics.forward_kinematics(self.initial[0], self.initial[1], self.params)]
        )
        self.elbow = 1 if self.initial[1] >= 0.0 else -1
        self.breakpoints = (self.start_time, self.start_time + self.duration)
        # Reference path, unwrapped in time order and anchored at start_angles[0]: it fixes the 2 pi
        # branch of theta1 for evaluations at single times.
        grid = np.linspace(0.0, self.duration, 2001)
        try:
            theta1, _ = kinematics.straight_line_trajectory(
                self.start_point, self.end_point, self.duration, grid, self.params, self.elbow
            )
        except ValueError as error:
            raise InvalidSignalError(
                f"end_point {self.end_point.tolist()} m: the straight line from "
                f"{self.start_point.tolist()} m is not reachable: {error}"
            ) from error
        theta1 = theta1 + 2.0 * math.pi * np.round((self.initial[0] - theta1[0]) / (2.0 * math.pi))
        self._grid, self._theta1_reference = grid, theta1
        self.target = self(self.start_time + self.duration)

    @classmethod
    def thesis(cls, duration, start_time=0.0, params=None):
        """The task of Figs. V.16/V.17: from (133.95, 32.61) deg to x = 0.70 m along y = 0.40 m.

        Parameters
        ----------
        duration : float
            [s]: 20 (Fig. V.16) or 60 (Fig. V.17), :data:`THESIS_LINE_DURATIONS`.
        start_time : float, optional
            [s], default 0.
        params : plant_fmu.parameters.ArmParameters, optional

        Returns
        -------
        StraightLineCommand
        """
        return cls(kinematics.THESIS_LINE_EQUILIBRIUM, kinematics.THESIS_LINE[1], duration, start_time, params)

    def _evaluate(self, times):
        local = times - self.start_time
        theta1, theta2 = kinematics.straight_line_trajectory(
            self.start_point, self.end_point, self.duration, local, self.params, self.elbow
        )
        reference = np.interp(np.clip(local, 0.0, self.duration), self._grid, self._theta1_reference)
        theta1 = theta1 + 2.0 * math.pi * np.round((reference - theta1) / (2.0 * math.pi))
        return np.vstack([theta1, theta2])

    def __repr__(self):
        return (
            f"StraightLineCommand(start_angles={self.initial.tolist()}, "
            f"end_point={self.end_point.tolist()}, duration={self.duration}, "
            f"start_time={self.start_time})"
        )


class TabulatedCommand(CommandSignal):
    """A command tabulated at given times, linearly interpolated (held before the first / after the last).

    Parameters
    ----------
    time : array_like, shape (N,)
        Strictly increasing, finite times [s], N >= 1.
    values : array_like, shape (N, 2)
        Commands (v1, v2) [rad] at those times.

    Raises
    ------
    InvalidSignalError
        Naming the offending array and row.

    Examples
    --------
    >>> c = TabulatedCommand([0.0, 1.0], [[0.0, 0.0], [1.0, -1.0]])
    >>> c(0.5).tolist(), c(5.0).tolist(), c.breakpoints
    ([0.5, -0.5], [1.0, -1.0], (0.0, 1.0))
    """

    def __init__(self, time, values):
        problems = []
        t = np.asarray(time, dtype=float)
        v = np.asarray(values, dtype=float)
        if t.ndim != 1 or t.size < 1:
            problems.append(f"time must be a 1-D array with at least one entry [s], got shape {t.shape}")
        if v.ndim != 2 or v.shape[1] != 2 or (t.ndim == 1 and v.shape[0] != t.size):
            problems.append(f"values must have shape ({t.size}, 2) [rad], got {v.shape}")
        if problems:
            raise InvalidSignalError(problems)
        for row in np.flatnonzero(~np.isfinite(t)):
            problems.append(f"time must be finite [s]: row {row} has {t[row]!r}")
        for row, column in zip(*np.nonzero(~np.isfinite(v))):
            problems.append(f"v{column + 1} must be finite [rad]: row {row} has {v[row, column]!r}")
        for row in np.flatnonzero(np.diff(t) <= 0.0):
            problems.append(
                f"time must be strictly increasing [s]: row {row + 1} has {t[row + 1]!r} after {t[row]!r}"
            )
        if problems:
            raise InvalidSignalError(problems)
        self.time = t
        self.values = v
        self.initial = v[0].copy()
        self.breakpoints = tuple(float(x) for x in t)

    @classmethod
    def from_csv(cls, path):
        """Read a command file: a header with columns ``time, v1, v2`` (any order, more allowed), SI.

        Parameters
        ----------
        path : str or os.PathLike
            CSV file; ``time`` [s] strictly increasing, ``v1``, ``v2`` [rad] absolute joint commands.
            Blank lines and lines starting with ``#`` are skipped.

        Returns
        -------
        TabulatedCommand

        Raises
        ------
        CommandFileError
            If the file cannot be read, a column is missing, or a cell is not a finite number / time
            is not increasing (each problem names the column and the file's line number).

        Examples
        --------
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> _ = (d / "v.csv").write_text("time,v1,v2\\n0,0,0\\n1,0.5,0.25\\n")
        >>> TabulatedCommand.from_csv(d / "v.csv")(0.5).tolist()
        [0.25, 0.125]
        >>> _ = (d / "bad.csv").write_text("time,v1\\n0,0\\n")
        >>> TabulatedCommand.from_csv(d / "bad.csv")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        cosim.thesis.signals.CommandFileError: ...: missing column 'v2' ...
        """
        name = os.fspath(path)
        try:
            with open(name, newline="", encoding="utf-8") as handle:
                lines = [
                    (number, line)
                    for number, line in enumerate(handle, start=1)
                    if line.strip() and not line.lstrip().startswith("#")
                ]
        except (OSError, UnicodeDecodeError) as error:
            raise CommandFileError(f"{name}: cannot read command file: {error}") from error
        if not lines:
            raise CommandFileError(f"{name}: empty command file; expected a header {', '.join(CSV_COLUMNS)}")
        rows = list(csv.reader(line for _, line in lines))
        header = [cell.strip().lower() for cell in rows[0]]
        problems = []
        index = {}
        for column in CSV_COLUMNS:
            if column not in header:
                problems.append(
                    f"{name}: missing column {column!r} (header on line {lines[0][0]} is {rows[0]!r}; "
                    f"need {', '.join(CSV_COLUMNS)})"
                )
            else:
                index[column] = header.index(column)
        if problems:
            raise CommandFileError(problems)
        if len(rows) < 2:
            raise CommandFileError(f"{name}: no data rows after the header")
        data = np.full((len(rows) - 1, 3), np.nan)
        for k, row in enumerate(rows[1:]):
            line_number = lines[k + 1][0]
            for j, column in enumerate(CSV_COLUMNS):
                position = index[column]
                if position >= len(row):
                    problems.append(f"{name}: line {line_number}: column {column!r} is missing")
                    continue
                cell = row[position].strip()
                try:
                    value = float(cell)
                except ValueError:
                    problems.append(f"{name}: line {line_number}: column {column!r} is not a number: {cell!r}")
                    continue
                if not math.isfinite(value):
                    problems.append(f"{name}: line {line_number}: column {column!r} is not finite: {cell!r}")
                    continue
                data[k, j] = value
        if not problems:
            for k in np.flatnonzero(np.diff(data[:, 0]) <= 0.0):
                problems.append(
                    f"{name}: line {lines[k + 2][0]}: column 'time' must increase strictly, "
                    f"got {data[k + 1, 0]!r} after {data[k, 0]!r}"
                )
        if problems:
            raise CommandFileError(problems)
        return cls(data[:, 0], data[:, 1:])

    def _evaluate(self, times):
        return np.vstack(
            [np.interp(times, self.time, self.values[:, j]) for j in range(2)]
        )

    def __repr__(self):
        return f"TabulatedCommand({self.time.size} rows, t in [{self.time[0]}, {self.time[-1]}] s)"
