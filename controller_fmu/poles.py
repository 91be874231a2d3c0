"""Validation of pole sets: s-plane (closed-loop poles, roots of |Q(s)|) and z-plane (digital design)."""
import numpy as np

from .errors import InvalidPoleSetError

__all__ = ["validate_pole_set", "validate_discrete_pole_set", "CONJUGATE_TOLERANCE"]

#: Two poles are each other's conjugates when they differ by less than this, relative to their size.
CONJUGATE_TOLERANCE = 1e-9


def _unmatched_conjugates(poles):
    """Poles whose complex conjugate is not in the set (with multiplicity)."""
    remaining = list(poles)
    unmatched = []
    while remaining:
        pole = remaining.pop(0)
        tolerance = CONJUGATE_TOLERANCE * max(1.0, abs(pole))
        if abs(pole.imag) <= tolerance:
            continue
        distances = [abs(other - np.conj(pole)) for other in remaining]
        if distances and min(distances) <= tolerance:
            remaining.pop(int(np.argmin(distances)))
        else:
            unmatched.append(pole)
    return unmatched


def validate_pole_set(poles, count, name="poles"):
    """Check a wanted pole set and return it as a complex array.

    Parameters
    ----------
    poles : sequence of complex
        The roots wanted.
    count : int
        How many are needed.
    name : str
        The parameter's name in messages.

    Returns
    -------
    numpy.ndarray of complex, shape (count,)

    Raises
    ------
    InvalidPoleSetError
        Listing every problem at once: wrong count, non-finite entries, entries without their
        complex conjugate, entries with a non-negative real part.

    Examples
    --------
    >>> validate_pole_set([-1, -2 + 1j, -2 - 1j], 3).real.tolist()
    [-1.0, -2.0, -2.0]
    >>> validate_pole_set([-1, 1], 3)
    Traceback (most recent call last):
    ...
    controller_fmu.errors.InvalidPoleSetError: poles: expected 3 values, got 2; poles: every pole must have a negative real part (Re(s) < 0); got 1
    """
    return _validate(poles, count, name, _is_unstable_s, "have a negative real part (Re(s) < 0)")


def validate_discrete_pole_set(poles, count, name="poles"):
    """Check a wanted z-plane pole set (inside the unit circle) and return it as a complex array.

    Parameters
    ----------
    poles : sequence of complex
        The z-plane roots wanted; z = 0 (deadbeat) is allowed.
    count : int
        How many are needed.
    name : str
        The parameter's name in messages.

    Returns
    -------
    numpy.ndarray of complex, shape (count,)

    Raises
    ------
    InvalidPoleSetError
        Listing every problem at once: wrong count, non-finite entries, entries without their
        complex conjugate, entries with ``|z| >= 1``.

    Examples
    --------
    >>> validate_discrete_pole_set([0, 0.5], 2).real.tolist()
    [0.0, 0.5]
    >>> validate_discrete_pole_set([0.2, -1.0], 2, name="delay_observer_poles")
    Traceback (most recent call last):
    ...
    controller_fmu.errors.InvalidPoleSetError: delay_observer_poles: every pole must lie inside the unit circle (|z| < 1); got -1
    """
    return _validate(poles, count, name, _is_unstable_z, "lie inside the unit circle (|z| < 1)")


def _is_unstable_s(values):
    return values.real >= 0


def _is_unstable_z(values):
    return np.abs(values) >= 1


def _validate(poles, count, name, is_unstable, stable_region):
    """Shared checks: count, finiteness, stability region, self-conjugacy; raise once."""
    try:
        values = np.atleast_1d(np.asarray(poles, dtype=complex)).ravel()
    except (TypeError, ValueError) as error:
        raise InvalidPoleSetError(f"{name}: expected {count} complex numbers; got {poles!r}") from error
    problems = []
    if values.size != count:
        problems.append(f"{name}: expected {count} values, got {values.size}")
    finite = np.isfinite(values)
    if not np.all(finite):
        problems.append(f"{name}: every pole must be finite; got {_format(values[~finite])}")
    values_finite = values[finite]
    unstable = values_finite[is_unstable(values_finite)]
    if unstable.size:
        problems.append(f"{name}: every pole must {stable_region}; got {_format(unstable)}")
    unmatched = _unmatched_conjugates(list(values_finite))
    if unmatched:
        problems.append(
            f"{name}: the set must be self-conjugate; no conjugate for {_format(unmatched)}"
        )
    if problems:
        raise InvalidPoleSetError(problems)
    return values


def _format(values):
    def one(value):
        value = complex(value)
        if value.imag == 0:
            return f"{value.real:g}"
        return f"{value.real:g}{value.imag:+g}j"

    return ", ".join(one(v) for v in values)
