"""Response metrics of Table V.8: peak overshoot, settling time, linear/nonlinear error, slip, stepper angle.

The metrics read the structured arrays of :func:`cosim.analysis.reference.simulate_reference` (fields ``time``,
``theta1``, ``theta2`` [rad], ``tau1``, ``tau2`` [N.m], ...). Inside, everything is SI; the values
*returned* are in the units Table V.8 prints, named in each function: deg, s, deg(el).

Definitions (the thesis names the quantities, Table V.8, but not how it measured them):

* **Peak overshoot** of joint i: ``max(0, max_t sign(dv_i) (theta_i(t) - v_i,final))`` in deg, i.e. how
  far the joint goes past its target in the direction of the commanded change ``dv_i``. Table V.8
  prints one number per row: the larger of the two joints (:func:`max_peak_overshoot`).
* **Settling time**: the time, from the step, after which *both* joints stay within a band around
  their targets: :data:`SETTLING_BAND`, 0.5 % of the commanded step (chosen by comparing candidates
  with Table V.8; see its comment). The crossing into the band is interpolated linearly between output samples; a
  response still outside the band at the end of the record has settling time ``inf``.
* **Maximum error** between the linear and the nonlinear model responses:
  ``theta_nonlinear - theta_linear`` (deg), the signed entry of largest magnitude over both joints and
  all times (:func:`max_error`). With this sign the joint-2-only 50 deg step of Fig. V.19 gives
  -3.32 deg, as the thesis prints (-3.3 deg); Table V.8 prints magnitudes only.
* **Slip** (Table V.8's "S.M. slip?"): ``'Y'`` if a stepper's electrical torque angle exceeds
  45 deg(el) (the end of its linear range, Fig. II.2) on either joint at any output sample, else
  ``'N'`` (:func:`slip_flag`). With the thesis' linear torque model that is ``|tau| > tau_max``
  (4.3 N.m). The criterion is :func:`plant_fmu.dynamics.slipping`, the same one the plant FMUs' ``slip``
  output uses.
* **Largest electrical torque angle** of the steppers (:func:`max_electrical_angle`; Section V: "the
  maximum delta theta of the stepper motor ... was 43.2 deg" for the ramp of Fig. V.15).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from cosim.errors import InputError
from plant_fmu.dynamics import slipping

__all__ = [
    "MetricsError",
    "SettlingBand",
    "SETTLING_BAND",
    "MaxError",
    "joint_angles",
    "peak_overshoot",
    "max_peak_overshoot",
    "settling_time",
    "response_settling_time",
    "max_error",
    "max_abs_torque",
    "max_torque_angle",
    "slips",
    "slip_flag",
    "max_electrical_angle",
    "table_v8_row",
    "table_v8_record",
]


class MetricsError(InputError):
    """Inputs of a metric are inconsistent or invalid (messages name the argument)."""


def _check_result(result, name, fields=("time", "theta1", "theta2")):
    names = getattr(getattr(result, "dtype", None), "names", None)
    if names is None:
        raise MetricsError(f"{name} must be a structured array from simulate_reference, got {type(result).__name__}")
    missing = [f for f in fields if f not in names]
    if missing:
        raise MetricsError(f"{name} lacks the field(s) {', '.join(missing)} (has {', '.join(names)})")
    if result.shape[0] < 1:
        raise MetricsError(f"{name} is empty")


def _pair(value, name):
    arr = np.asarray(value, dtype=float)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise MetricsError(f"{name} must be a pair of finite angles [rad], got {value!r}")
    return arr


def joint_angles(result):
    """Joint angles of a result as an array of shape (N, 2) [rad].

    Parameters
    ----------
    result : numpy.ndarray
        Structured array with fields ``theta1``, ``theta2``.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
    """
    _check_result(result, "result")
    return np.column_stack([result["theta1"], result["theta2"]])


@dataclass(frozen=True)
class SettlingBand:
    """Half-width of the settling band of joint i: ``relative * |dv_i| + absolute``.

    A joint that is not commanded to move (``dv_i = 0``) uses the largest commanded change of the two
    joints for the relative part, so that "settled" means the same thing for both joints.

    Parameters
    ----------
    relative : float
        Fraction of the commanded change, >= 0 (0.02 is the textbook 2 % band).
    absolute : float
        Fixed part [rad], >= 0.

    Raises
    ------
    MetricsError
        If a part is negative or not finite, or both are zero.

    Examples
    --------
    >>> SettlingBand(relative=0.02).half_width([0.5, 0.0]).tolist()
    [0.01, 0.01]
    """

    relative: float = 0.0
    absolute: float = 0.0

    def __post_init__(self):
        problems = []
        for name in ("relative", "absolute"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or not math.isfinite(value) or value < 0.0:
                problems.append(f"{name} must be a finite number >= 0, got {value!r}")
        if not problems and self.relative == 0.0 and self.absolute == 0.0:
            problems.append("relative and absolute must not both be 0 (the band would be empty)")
        if problems:
            raise MetricsError("; ".join(problems))

    def half_width(self, change):
        """Band half-widths [rad] for the commanded changes ``change`` (pair, rad).

        Parameters
        ----------
        change : array_like, shape (2,)
            Commanded change of each joint [rad].

        Returns
        -------
        numpy.ndarray, shape (2,)
        """
        magnitude = np.abs(np.asarray(change, dtype=float))
        magnitude = np.where(magnitude > 0.0, magnitude, magnitude.max())
        return self.relative * magnitude + self.absolute

    def describe(self):
        """A short human description, e.g. ``'2 % of the step'`` or ``'0.1 deg'``."""
        parts = []
        if self.relative:
            parts.append(f"{100.0 * self.relative:g} % of the step")
        if self.absolute:
            parts.append(f"{math.degrees(self.absolute):g} deg")
        return " + ".join(parts)


#: The settling band used for Table V.8: ``|theta_i - v_i| <= 0.5 %`` of the commanded step, on both
#: joints, kept to the end of the record. This project's choice (the thesis gives no definition): of
#: the candidate bands, the one closest to Table V.8's nonlinear column while near its linear 2.5 s; no
#: band fits both columns, and a band fixed in degrees would make the linear time depend on the step
#: size, which the thesis' constant 2.5 s does not show. ``python benchmarks/bench_reference.py
#: --settling`` prints the candidates against the 14 rows of Table V.8.
SETTLING_BAND = SettlingBand(relative=0.005)


def peak_overshoot(result, start, target):
    """Peak overshoot of each joint past its target, in the direction of the commanded change [deg].

    Parameters
    ----------
    result : numpy.ndarray
        Structured array (fields ``theta1``, ``theta2`` [rad]).
    start, target : pair of float
        Command before and after the change [rad] (``StepCommand.initial``, ``.target``).

    Returns
    -------
    numpy.ndarray, shape (2,)
        ``max(0, max_t sign(dv_i)(theta_i(t) - target_i))`` in deg; NaN for a joint with ``dv_i = 0``
        (an overshoot relative to no change is undefined; see :func:`max_error` for such joints).

    Raises
    ------
    MetricsError
        For a result without the angle fields or invalid ``start`` / ``target``.

    Examples
    --------
    >>> r = np.zeros(3, dtype=[("time", float), ("theta1", float), ("theta2", float)])
    >>> r["theta1"] = [0.0, 1.1, 1.0]; r["theta2"] = [0.0, 0.5, 1.0]
    >>> np.round(peak_overshoot(r, (0, 0), (1, 1)), 4).tolist()
    [5.7296, 0.0]
    """
    theta = joint_angles(result)
    start, target = _pair(start, "start"), _pair(target, "target")
    direction = np.sign(target - start)
    excess = np.max(direction[None, :] * (theta - target[None, :]), axis=0)
    overshoot = np.degrees(np.maximum(excess, 0.0))
    return np.where(direction != 0.0, overshoot, np.nan)


def max_peak_overshoot(result, start, target):
    """The larger of the two joints' peak overshoots [deg] (Table V.8's P.O. column).

    Parameters
    ----------
    result : numpy.ndarray
    start, target : pair of float
        [rad].

    Returns
    -------
    float
        [deg]; joints not commanded to move are ignored.
    """
    return float(np.nanmax(peak_overshoot(result, start, target)))


def settling_time(result, start, target, band=SETTLING_BAND, step_time=0.0):
    """Settling time of each joint: from ``step_time`` until it stays inside its band [s].

    Parameters
    ----------
    result : numpy.ndarray
        Structured array (fields ``time`` [s], ``theta1``, ``theta2`` [rad]).
    start, target : pair of float
        Command before and after the change [rad].
    band : SettlingBand, optional
        Default :data:`SETTLING_BAND`.
    step_time : float, optional
        Time of the commanded change [s]; default 0.

    Returns
    -------
    numpy.ndarray, shape (2,)
        [s]; 0 if a joint never leaves its band after ``step_time``; ``inf`` if it is still outside at the
        last sample. The entry into the band is interpolated linearly between samples.

    Raises
    ------
    MetricsError
        For an invalid result, ``start``, ``target`` or ``band``.
    """
    if not isinstance(band, SettlingBand):
        raise MetricsError(f"band must be a SettlingBand, got {band!r}")
    theta = joint_angles(result)
    start, target = _pair(start, "start"), _pair(target, "target")
    time = np.asarray(result["time"], dtype=float)
    keep = time >= step_time
    time, theta = time[keep], theta[keep]
    if time.size == 0:
        raise MetricsError(f"result has no samples at or after step_time = {step_time!r} s")
    width = band.half_width(target - start)
    settle = np.zeros(2)
    for j in range(2):
        distance = np.abs(theta[:, j] - target[j]) - width[j]  # > 0: outside the band
        outside = np.flatnonzero(distance > 0.0)
        if outside.size == 0:
            settle[j] = 0.0
            continue
        last = outside[-1]
        if last == time.size - 1:
            settle[j] = math.inf
            continue
        d0, d1 = distance[last], distance[last + 1]  # d0 > 0 >= d1
        fraction = d0 / (d0 - d1)
        settle[j] = time[last] + fraction * (time[last + 1] - time[last]) - step_time
    return settle


def response_settling_time(result, start, target, band=SETTLING_BAND, step_time=0.0):
    """Settling time of the response: both joints inside their bands from then on [s].

    Parameters
    ----------
    result, start, target, band, step_time
        As :func:`settling_time`.

    Returns
    -------
    float
        The larger of the two joints' settling times [s].
    """
    return float(np.max(settling_time(result, start, target, band, step_time)))


@dataclass(frozen=True)
class MaxError:
    """The signed nonlinear-minus-linear joint-angle difference of largest magnitude.

    Attributes
    ----------
    value_deg : float
        ``theta_nonlinear - theta_linear`` at that sample [deg].
    joint : int
        1 or 2.
    time : float
        [s].
    """

    value_deg: float
    joint: int
    time: float


def max_error(linear, nonlinear):
    """Largest difference between the linear and the nonlinear model responses (Table V.8, Max. Err.).

    Parameters
    ----------
    linear, nonlinear : numpy.ndarray
        Structured arrays on the same time grid (fields ``time``, ``theta1``, ``theta2``).

    Returns
    -------
    MaxError
        ``theta_nonlinear - theta_linear`` [deg], the entry of largest magnitude over both joints and
        all samples, with its joint and time (the thesis' sign: Fig. V.19's -3.3 deg).

    Raises
    ------
    MetricsError
        If the two results do not share their time grid.
    """
    _check_result(linear, "linear")
    _check_result(nonlinear, "nonlinear")
    if linear.shape != nonlinear.shape or not np.allclose(
        linear["time"], nonlinear["time"], rtol=0.0, atol=1e-9
    ):
        raise MetricsError(
            f"linear and nonlinear must share their time grid; got {linear.shape[0]} and "
            f"{nonlinear.shape[0]} samples"
        )
    difference = joint_angles(nonlinear) - joint_angles(linear)
    row, column = np.unravel_index(np.argmax(np.abs(difference)), difference.shape)
    return MaxError(
        value_deg=float(np.degrees(difference[row, column])),
        joint=int(column) + 1,
        time=float(linear["time"][row]),
    )


def max_abs_torque(result):
    """Largest joint torque magnitude of each joint [N.m].

    Parameters
    ----------
    result : numpy.ndarray
        Structured array with fields ``tau1``, ``tau2`` [N.m].

    Returns
    -------
    numpy.ndarray, shape (2,)
    """
    return _largest_magnitudes(result, ("tau1", "tau2"))


def max_torque_angle(result):
    """Largest electrical torque angle magnitude of each stepper [rad(el)] (fields dtheta_e1, dtheta_e2).

    Parameters
    ----------
    result : numpy.ndarray
        Fields ``dtheta_e1``, ``dtheta_e2`` [rad(el)], as our plant FMUs and the reference record them
        (:func:`plant_fmu.dynamics.torque_angle`).

    Returns
    -------
    numpy.ndarray, shape (2,)
    """
    return _largest_magnitudes(result, ("dtheta_e1", "dtheta_e2"))


def _largest_magnitudes(result, fields):
    """max |result[field]| over the samples, per field (the fields checked first)."""
    _check_result(result, "result", fields=fields)
    return np.array([np.max(np.abs(result[field])) for field in fields])


def slips(result):
    """Whether a stepper leaves its linear range at any output sample: the thesis' criterion,
    ``|torque angle| > 45 deg(el)`` (Fig. II.2; :func:`plant_fmu.dynamics.slipping`), on either joint.

    With the thesis' linear torque model this is ``|tau| > tau_max`` (4.3 N.m); with PlanarArm's
    saturating model the torque stays at 4.3 N.m while the angle grows, and the criterion still
    fires. Evaluated on the output samples: after a step the torque peaks within milliseconds (the
    -900/-800 poles), so sample at 1 ms or finer near steps; a coarser grid under-reads the peak,
    which decides the rows of Table V.8 whose peak lies near the limit.

    Parameters
    ----------
    result : numpy.ndarray
        Fields ``dtheta_e1``, ``dtheta_e2`` [rad(el)].

    Returns
    -------
    bool
    """
    return bool(np.any(slipping(max_torque_angle(result))))


def slip_flag(result):
    """Table V.8's "S.M. slip?" entry: ``'Y'`` if either motor slips (:func:`slips`), else ``'N'``.

    Parameters
    ----------
    result : numpy.ndarray

    Returns
    -------
    str
        ``'Y'`` or ``'N'``.
    """
    return "Y" if slips(result) else "N"


def max_electrical_angle(result):
    """Largest stepper torque angle over both joints [deg(el)] (Section V: "the maximum delta theta
    of the stepper motor ... was 43.2 deg" for the ramp of Fig. V.15).

    Parameters
    ----------
    result : numpy.ndarray
        Fields ``dtheta_e1``, ``dtheta_e2`` [rad(el)].

    Returns
    -------
    float
        [deg(el)]; above 45 the stepper is past its linear range.

    Examples
    --------
    >>> r = np.zeros(1, dtype=[("time", float), ("dtheta_e1", float), ("dtheta_e2", float)])
    >>> r["dtheta_e1"] = -math.pi / 4
    >>> max_electrical_angle(r)
    45.0
    """
    return float(np.degrees(np.max(max_torque_angle(result))))


def table_v8_row(linear, nonlinear, start, target, band=SETTLING_BAND, step_time=0.0):
    """One row of Table V.8 from a linear and a nonlinear response to the same step.

    Parameters
    ----------
    linear, nonlinear : numpy.ndarray
        Results of :func:`cosim.analysis.reference.simulate_reference` with ``plant="linear"`` / ``"nonlinear"``.
    start, target : pair of float
        Command before and after the step [rad].
    band : SettlingBand, optional
        Default :data:`SETTLING_BAND`.
    step_time : float, optional
        [s].

    Returns
    -------
    dict
        ``lin_po_deg``, ``lin_st_s``, ``nl_po_deg``, ``nl_st_s``, ``max_err_deg``, ``slip``
        (``'Y'``/``'N'``), ``max_el_angle_deg`` (nonlinear response).
    """
    return {
        "lin_po_deg": max_peak_overshoot(linear, start, target),
        "lin_st_s": response_settling_time(linear, start, target, band, step_time),
        "nl_po_deg": max_peak_overshoot(nonlinear, start, target),
        "nl_st_s": response_settling_time(nonlinear, start, target, band, step_time),
        "max_err_deg": max_error(linear, nonlinear).value_deg,
        "slip": slip_flag(nonlinear),
        "max_el_angle_deg": max_electrical_angle(nonlinear),
    }


def table_v8_record(linear, nonlinear, start, target, band=SETTLING_BAND, step_time=0.0, row=None):
    """One row of ``table_V8.csv`` (and of a sweep): :func:`table_v8_row` in the units and roundings
    of the file, plus the largest torque and torque angle (``row``: that :func:`table_v8_row`, if it
    was computed already).

    Returns
    -------
    dict
        ``lin_po``, ``nl_po`` [deg, 3 decimals], ``lin_st``, ``nl_st`` [s, 2 decimals], ``max_err``
        [deg, magnitude, 3 decimals], ``slip`` ("Y"/"N"), ``max_tau`` [N.m, 3 decimals] and
        ``max_dtheta_e`` [deg(el), 2 decimals] of the nonlinear response.
    """
    row = table_v8_row(linear, nonlinear, start, target, band, step_time) if row is None else row
    return {
        "lin_po": round(row["lin_po_deg"], 3), "lin_st": round(row["lin_st_s"], 2),
        "nl_po": round(row["nl_po_deg"], 3), "nl_st": round(row["nl_st_s"], 2),
        "max_err": round(abs(row["max_err_deg"]), 3), "slip": row["slip"],
        "max_tau": round(float(np.max(max_abs_torque(nonlinear))), 3),
        "max_dtheta_e": round(row["max_el_angle_deg"], 2),
    }
