"""Validation of pole sets: s-plane (closed-loop poles, roots of |Q(s)|) and z-plane (digital design)."""
import numpy as np

from .errors import InvalidPoleSetError

__all__ = ["validate_pole_set", "validate_discrete_pole_set", "exact_conjugates", "CONJUGATE_TOLERANCE"]

#: Two poles are each other's conjugates when they differ by less than this, relative to their size.
CONJUGATE_TOLERANCE = 1e-9


def _conjugate_groups(poles):
    """The poles in order, each real one alone and each complex one with its nearest conjugate partner.

    Returns a list of 1-tuples (a pole real within :data:`CONJUGATE_TOLERANCE`), 2-tuples (a pole and
    the pole nearest its conjugate) and, for a complex pole with no partner within the tolerance, a
    1-tuple ``(pole, None)``.
    """
    remaining = list(poles)
    groups = []
    while remaining:
        pole = remaining.pop(0)
        tolerance = CONJUGATE_TOLERANCE * max(1.0, abs(pole))
        if abs(pole.imag) <= tolerance:
            groups.append((pole,))
            continue
        distances = [abs(other - np.conj(pole)) for other in remaining]
        if distances and min(distances) <= tolerance:
            groups.append((pole, remaining.pop(int(np.argmin(distances)))))
        else:
            groups.append((pole, None))
    return groups


def exact_conjugates(poles):
    """A self-conjugate pole set with its pairs made exact conjugates and its real poles exactly real.

    A wanted pole set comes from a user or from arithmetic (``e^(pT)``, ``(e^(pT) - 1)/T``), so the
    partners of a pair may differ in their last bits; a polynomial built from them would then have
    complex coefficients. Each pair ``(p, q)`` becomes ``(c, conj c)``, ``c = (p + conj q)/2``, and
    each pole real within :data:`CONJUGATE_TOLERANCE` loses its imaginary part; the order is kept.

    Parameters
    ----------
    poles : sequence of complex
        A self-conjugate set (:func:`validate_pole_set` checks that).

    Returns
    -------
    numpy.ndarray of complex

    Raises
    ------
    InvalidPoleSetError
        If a complex pole has no conjugate partner within the tolerance.

    Examples
    --------
    >>> exact_conjugates([-1 + 1e-13j, -2 + 1j, -2 - 1.000000000001j]).tolist()
    [(-1+0j), (-2+1.0000000000005j), (-2-1.0000000000005j)]
    """
    result = []
    unmatched = []
    for group in _conjugate_groups(np.atleast_1d(np.asarray(poles, dtype=complex)).ravel()):
        if len(group) == 1:
            result.append(complex(group[0].real, 0.0))
        elif group[1] is None:
            unmatched.append(group[0])
        else:
            mean = 0.5 * (group[0] + np.conj(group[1]))
            result += [mean, np.conj(mean)]
    if unmatched:
        raise InvalidPoleSetError(f"poles: the set must be self-conjugate; no conjugate for {_format(unmatched)}")
    return np.array(result, dtype=complex)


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
    unmatched = [group[0] for group in _conjugate_groups(values_finite) if group[-1] is None]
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
