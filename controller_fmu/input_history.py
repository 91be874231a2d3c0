"""The last communication points of a pair of inputs, and the polynomial that extrapolates them.

An FMU that extrapolates its inputs over a communication step ``[t, t + h]`` (FMI 2.0 lets a master
pass input derivatives, but pythonfmu answers fmi2SetRealInputDerivatives with fmi2Error, so an FMU
can only extrapolate what it was given) keeps the inputs of its last 1, 2 or 3 communication points
and fits the polynomial through them: :func:`controller_fmu.discretization.extrapolation_coefficients`,
the one definition that the coupling analysis shares. Its coefficients feed the exact step map of
:func:`controller_fmu.discretization.polynomial_hold_discretization`.

Plain Python floats and lists: this runs in every communication step of the FMUs, where numpy's
per-call cost on two-element arrays would exceed the arithmetic.
"""
from __future__ import annotations

import math
from typing import List

from .discretization import InvalidDiscretizationError, extrapolation_coefficients

__all__ = ["InputHistory", "EXTRAPOLATION_ORDERS"]

#: The extrapolation orders an input history takes: 0 hold, 1 linear, 2 quadratic.
EXTRAPOLATION_ORDERS = (0, 1, 2)


def _is_finite_number(value):
    """A JSON number that is finite (``true``/``false`` are not numbers here)."""
    return type(value) in (int, float) and math.isfinite(value)


class InputHistory:
    """The two inputs of a pair (u1, u2 or y1, y2) at the last (up to ``order + 1``) communication
    points, for extrapolation over the next step.

    The polynomial through the last ``order + 1`` points (fewer while the history is short) is
    ``p(tau) = c0 + c1 tau + c2 tau^2`` in the local time ``tau = s - t`` of the step starting at the
    newest point ``t`` (:func:`controller_fmu.discretization.extrapolation_coefficients`).

    Parameters
    ----------
    channels : int
        Number of inputs: 2.
    order : int
        0 hold, 1 linear, 2 quadratic.

    Raises
    ------
    InvalidDiscretizationError
        For another number of channels or an order not in :data:`EXTRAPOLATION_ORDERS`.

    Examples
    --------
    >>> history = InputHistory(2, 1)
    >>> history.push_coefficients(0.0, (1.0, 5.0))     # one point: held
    [1.0, 5.0]
    >>> history.push_coefficients(0.5, (2.0, 5.0))     # two points: linear in tau
    [2.0, 5.0, 2.0, 0.0]
    >>> history.evaluate(history.coefficients(), 0.25)
    [2.5, 5.0]
    """

    __slots__ = ("channels", "order", "times", "values")

    def __init__(self, channels, order):
        problems = []
        if channels != 2:
            problems.append(f"an input history holds a pair of inputs; got {channels!r} channels")
        if isinstance(order, bool) or order not in EXTRAPOLATION_ORDERS:
            problems.append(f"order must be 0 (hold), 1 (linear) or 2 (quadratic); got {order!r}")
        if problems:
            raise InvalidDiscretizationError(problems)
        self.channels = channels
        self.order = order
        self.times: List[float] = []
        self.values: List[tuple] = []

    def clear(self):
        """Forget every point."""
        self.times = []
        self.values = []

    def push(self, t, values):
        """Record the inputs at communication point ``t`` (newest first; a repeated t replaces)."""
        times, past = self.times, self.values
        if times and times[0] == t:
            past[0] = tuple(values)
            return
        times.insert(0, t)
        past.insert(0, tuple(values))
        if len(times) > self.order + 1:
            times.pop()
            past.pop()

    def coefficients(self):
        """``[c0 of every channel, c1 of every channel, ...]`` up to the order the history allows.

        Returns
        -------
        list of float
            Length ``2 (effective order + 1)``, a new list.

        Raises
        ------
        InvalidDiscretizationError
            If no point has been pushed.
        """
        if not self.times:
            raise InvalidDiscretizationError("input history is empty: push a point first")
        return extrapolation_coefficients(self.times, self.values)

    def push_coefficients(self, t, values):
        """:meth:`push` then :meth:`coefficients` (the hot path of a doStep)."""
        self.push(t, values)
        return extrapolation_coefficients(self.times, self.values)

    @staticmethod
    def evaluate(coefficients, tau):
        """The pair at local time ``tau`` from coefficients of :meth:`coefficients`."""
        n = len(coefficients)
        if n == 6:
            a0, b0, a1, b1, a2, b2 = coefficients
            return [a0 + tau * (a1 + tau * a2), b0 + tau * (b1 + tau * b2)]
        if n == 4:
            a0, b0, a1, b1 = coefficients
            return [a0 + tau * a1, b0 + tau * b1]
        return list(coefficients)

    def to_json(self):
        """The points as a JSON object (for an FMU state): ``{"times": [...], "values": [[...], ...]}``."""
        return {"times": list(self.times), "values": [list(v) for v in self.values]}

    def problems(self, data):
        """What is wrong with ``data`` as this history's :meth:`to_json` (None if nothing): at most
        ``order + 1`` points, times finite and strictly decreasing (newest first), pairs of finite values."""
        if not (isinstance(data, dict) and set(data) == {"times", "values"}):
            return f"must be an object with times and values; got {data!r}"
        times, values = data["times"], data["values"]
        if not (isinstance(times, list) and isinstance(values, list) and len(times) == len(values)
                and len(times) <= self.order + 1):
            return (f"must hold as many times as values, at most {self.order + 1} (input_extrapolation_order "
                    f"{self.order} + 1); got {times!r} and {values!r}")
        if not (all(map(_is_finite_number, times)) and all(a > b for a, b in zip(times, times[1:]))):
            return f"times must be finite and strictly decreasing (newest first); got {times!r}"
        if not all(isinstance(v, list) and len(v) == self.channels and all(map(_is_finite_number, v)) for v in values):
            return f"values must be pairs of finite numbers; got {values!r}"
        return None

    def restore(self, data):
        """Take the points of ``data``, a :meth:`to_json` that :meth:`problems` accepted."""
        self.times = [float(t) for t in data["times"]]
        self.values = [tuple(float(x) for x in v) for v in data["values"]]
