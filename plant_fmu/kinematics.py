"""Planar two-link kinematics of the arm tip, and the straight-line task of Figs. V.16/V.17.

Angles follow Fig. II.3: ``theta1`` from the x axis to link 1, ``theta2`` from link 1 to link 2
(relative). The tip is at the end of link 2 (Eq. A.2.2 with the centre-of-mass distance lc2 replaced
by the link length l2).
"""

from __future__ import annotations

import math

import numpy as np

from plant_fmu.errors import InvalidParameterError
from plant_fmu.parameters import TABLE_II_1

#: Table V.6's equilibrium, the start of the straight-line task [rad]: (133.95 deg, 32.61 deg).
THESIS_LINE_EQUILIBRIUM = (math.radians(133.95), math.radians(32.61))

#: End-effector segment of Figs. V.16/V.17 [m]: x from -70 cm to +70 cm. The thesis states only x;
#: y = 0.40 m is the tip at THESIS_LINE_EQUILIBRIUM (to 1e-5 m). Along the line (elbow +1) theta1 and
#: the absolute link-2 angle theta1 + theta2 each sweep about 137 deg, the relative theta2 about 90 deg:
#: the thesis' "both v1 and v2 have changed more than 130 deg" speaks of the absolute angles.
THESIS_LINE = ((-0.70, 0.40), (0.70, 0.40))

#: Durations of the straight-line task in Figs. V.16 and V.17 [s].
THESIS_LINE_DURATIONS = (20.0, 60.0)


def _finite_array(value, name, problems):
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        problems.append(f"{name} must be finite numbers [m or rad], got {value!r}")
        return None
    if not np.all(np.isfinite(arr)):
        problems.append(f"{name} must be finite, got {value!r}")
        return None
    return arr


def _check_elbow(elbow, problems):
    if elbow not in (1, -1) or isinstance(elbow, bool):
        problems.append(f"elbow must be +1 or -1 (the sign of theta2), got {elbow!r}")


def forward_kinematics(theta1, theta2, params=TABLE_II_1):
    """Tip position from joint angles (Eq. A.2.2 with lc2 -> l2).

    Parameters
    ----------
    theta1, theta2 : float or array_like
        Joint angles [rad] (theta2 relative to link 1); broadcast together.
    params : ArmParameters, optional
        Arm constants (default Table II.1).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``x_tip = l1 cos theta1 + l2 cos(theta1 + theta2)``,
        ``y_tip = l1 sin theta1 + l2 sin(theta1 + theta2)`` [m].

    Examples
    --------
    >>> x, y = forward_kinematics(0.0, 0.0)
    >>> float(x), float(y)
    (0.84, 0.0)
    """
    theta1 = np.asarray(theta1, dtype=float)
    theta12 = theta1 + np.asarray(theta2, dtype=float)
    x = params.l1 * np.cos(theta1) + params.l2 * np.cos(theta12)  # Eq. A.2.2, lc2 -> l2
    y = params.l1 * np.sin(theta1) + params.l2 * np.sin(theta12)
    return x, y


def inverse_kinematics(x, y, params=TABLE_II_1, elbow=+1):
    """Joint angles that put the tip at ``(x, y)``, vectorised.

    Parameters
    ----------
    x, y : float or array_like
        Tip position [m]; broadcast together.
    params : ArmParameters, optional
        Arm constants (default Table II.1).
    elbow : {+1, -1}, optional
        Sign of theta2: +1 gives ``theta2`` in ``[0, pi]``, -1 in ``[-pi, 0]``.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``theta1`` in ``(-pi, pi]`` and ``theta2`` [rad]. At the centre of a full annulus
        (``r = 0`` with ``l1 = l2``) every theta1 is a solution; one is returned.

    Raises
    ------
    InvalidParameterError
        For non-finite input, a bad ``elbow``, or points outside the reachable annulus
        ``|l1 - l2| <= r <= l1 + l2`` (the message names x, y, r and the annulus; all offending points
        counted, the first five listed).

    Examples
    --------
    >>> th1, th2 = inverse_kinematics(0.42, 0.42)
    >>> round(math.degrees(float(th1)), 9), round(math.degrees(float(th2)), 9)
    (0.0, 90.0)
    """
    problems = []
    _check_elbow(elbow, problems)
    xa = _finite_array(x, "x", problems)
    ya = _finite_array(y, "y", problems)
    if xa is not None and ya is not None:
        try:
            xa, ya = np.broadcast_arrays(xa, ya)
        except ValueError:
            problems.append(f"x and y must broadcast together, got shapes {xa.shape} and {ya.shape}")
    if problems:
        raise InvalidParameterError(problems)
    l1, l2 = params.l1, params.l2
    r2 = xa * xa + ya * ya
    c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)  # law of cosines
    tol = 1e-12
    bad = np.abs(c2) > 1.0 + tol
    if np.any(bad):
        r_min, r_max = abs(l1 - l2), l1 + l2
        bx, by = np.atleast_1d(xa)[np.atleast_1d(bad)], np.atleast_1d(ya)[np.atleast_1d(bad)]
        listed = ", ".join(
            f"(x={px:.6g}, y={py:.6g}, r={math.hypot(px, py):.6g})" for px, py in zip(bx[:5], by[:5])
        )
        raise InvalidParameterError(
            [
                f"{bx.size} point(s) out of reach: the tip distance r from joint 1 must lie in the "
                f"annulus [|l1 - l2|, l1 + l2] = [{r_min:.6g}, {r_max:.6g}] m, got {listed}"
            ]
        )
    theta2 = elbow * np.arccos(np.clip(c2, -1.0, 1.0))
    theta1 = np.arctan2(ya, xa) - np.arctan2(l2 * np.sin(theta2), l1 + l2 * np.cos(theta2))
    theta1 = np.pi - np.mod(np.pi - theta1, 2.0 * np.pi)  # wrap to (-pi, pi]
    return theta1, theta2


def straight_line_trajectory(start_xy, end_xy, duration, times, params=TABLE_II_1, elbow=+1):
    """Joint angles that move the tip along a segment at constant speed, then hold it.

    The tip is at ``start + s (end - start)``, ``s = clip(t / duration, 0, 1)``: at the start for
    ``t <= 0``, at constant speed during ``[0, duration]``, held at the end afterwards (the task of
    Figs. V.16/V.17 with :data:`THESIS_LINE` and 20 s or 60 s). ``theta1`` is unwrapped along time
    order, so it is continuous (it may leave ``(-pi, pi]``).

    Parameters
    ----------
    start_xy, end_xy : sequence of 2 floats
        Segment ends [m].
    duration : float
        Travel time [s], > 0.
    times : array_like
        1-D times [s] (any order).
    params : ArmParameters, optional
        Arm constants (default Table II.1).
    elbow : {+1, -1}, optional
        Sign of theta2 along the whole path.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``theta1(t)``, ``theta2(t)`` [rad], shaped like ``times``.

    Raises
    ------
    InvalidParameterError
        For bad ends, duration, times or elbow (all listed), or a segment that leaves the reachable
        annulus.

    Examples
    --------
    >>> th1, th2 = straight_line_trajectory(*THESIS_LINE, 20.0, [0.0, 20.0])
    >>> [round(math.degrees(v), 2) for v in th1], [round(math.degrees(v), 2) for v in th2]
    ([133.95, 13.44], [32.61, 32.61])
    """
    problems = []
    _check_elbow(elbow, problems)
    p0 = _finite_array(start_xy, "start_xy", problems)
    p1 = _finite_array(end_xy, "end_xy", problems)
    for name, p in (("start_xy", p0), ("end_xy", p1)):
        if p is not None and p.shape != (2,):
            problems.append(f"{name} must be (x, y) [m], got shape {p.shape}")
    try:
        duration_ok = math.isfinite(float(duration)) and float(duration) > 0.0
    except (TypeError, ValueError):
        duration_ok = False
    if not duration_ok:
        problems.append(f"duration must be a finite number > 0 [s], got {duration!r}")
    t = _finite_array(times, "times", problems)
    if t is not None and t.ndim != 1:
        problems.append(f"times must be 1-D [s], got shape {t.shape}")
    if problems:
        raise InvalidParameterError(problems)
    s = np.clip(t / float(duration), 0.0, 1.0)
    theta1, theta2 = inverse_kinematics(
        p0[0] + s * (p1[0] - p0[0]), p0[1] + s * (p1[1] - p0[1]), params, elbow
    )
    order = np.argsort(t, kind="stable")
    theta1 = np.array(theta1, dtype=float)
    theta1[order] = np.unwrap(theta1[order])
    return theta1, np.asarray(theta2, dtype=float)
