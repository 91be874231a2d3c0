"""The tables of ``armcosim conclusions``: what each of Chapter VI's questions is computed from.

Question 1 (:func:`reduced_order_rows`, :func:`fourth_order_design_study`): the closed loop's Hankel
singular values and its fourth-order approximation (:mod:`cosim.analysis.model_reduction`), and the
compensator designed on a fourth-order model of the arm (:mod:`controller_fmu.reduced_order`).
Question 2 (:func:`slip_remedy_rows`, :func:`ramp_search`, :func:`elbow_range`): the holding torque and
the ramp that stop a row's slip, from :mod:`cosim.thesis.threshold_search`'s results.
"""
import math

import numpy as np

from controller_fmu import THESIS_POLES, manipulator_design
from controller_fmu.reduced_order import fourth_order_design
from cosim.analysis.coupling import stability_limit
from cosim.analysis.model_reduction import (
    command_to_angle_loop,
    hankel_singular_values,
    minimal_loop,
    reduce_loop,
    step_response,
)
from plant_fmu.dynamics import SLIP_ANGLE
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from .cases import Case
from .experiments import DEFAULT_COMM_STEP, STABILITY_MARGIN, coupling_setting
from .signals import THESIS_RAMP_TIME
from .threshold_search import SAVED, round_point, threshold_search

__all__ = [
    "REAL_POLE_PAIRS",
    "REDUCED_ORDER_COLUMNS",
    "SLIP_REMEDY_COLUMNS",
    "REDUCED_STEP_DEG",
    "REDUCED_STOP_TIME",
    "COMM_STEP_FRACTION",
    "REDUCTION_METHOD",
    "TORQUE_LIMIT",
    "RAMP_LIMIT",
    "NOT_SAVED",
    "RAMP_CURVE",
    "pole_set",
    "communication_step",
    "reduced_order_case",
    "reduced_order_rows",
    "fourth_order_design_study",
    "slip_remedy_rows",
    "elbow_range",
    "ramp_search",
]

#: The pairs of real closed-loop poles (p_d3, p_d6) [1/s] of question 1, at theta20 = 0.
REAL_POLE_PAIRS = ((-90.0, -80.0), (-900.0, -800.0), (-9000.0, -8000.0))
REDUCED_ORDER_COLUMNS = ("real_pole_1", "real_pole_2", "hsv_5", "hsv_6", "max_dev_linear", "max_dev_nonlinear")
SLIP_REMEDY_COLUMNS = ("theta10", "theta20", "dv", "slip", "tau_max_needed", "ramp_needed")
#: The step of question 1 (both joints) [deg] and how long its responses are compared [s] (the
#: slowest designed pole, -3 1/s, has decayed to e^-18 by then).
REDUCED_STEP_DEG = 10.0
REDUCED_STOP_TIME = 6.0
#: Question 1's communication step where the default is too close to the coupling's stability limit: this
#: fraction of the limit (cosim.analysis.coupling).
COMM_STEP_FRACTION = 0.4
#: The fourth-order approximation: balanced residualisation (cosim.analysis.model_reduction).
REDUCTION_METHOD = "matchdc"
#: The sane brackets: a stepper up to 20 times the laboratory's (4.3 N.m at the joint), a ramp up
#: to 10 s (a 15 s run must still see it settle). Beyond them a row "cannot be saved".
TORQUE_LIMIT = 20.0 * TABLE_II_1.tau_max
RAMP_LIMIT = 10.0
#: What a row that cannot be saved gets in slip_remedies.csv (and what it means, for the report).
NOT_SAVED = math.inf
#: Ramps run beside the first one, as multiples of it: the slip-margin figure's curve.
RAMP_CURVE = (0.25, 0.5, 2.0)


# ----------------------------------------------------------------------------- question 1


def communication_step(design):
    """(communication step [s], predicted stability limit [s]) of question 1's co-simulation: the default coupling's step, or COMM_STEP_FRACTION of the predicted stability limit where that is smaller.

    The limit scales as 1/|fastest pole| (cosim.analysis.coupling): 5.8 ms for (-90, -80), 0.60 ms
    for the thesis' (-900, -800), 61 us for (-9000, -8000).
    """
    limit = stability_limit(linearize(0.0, design.theta2_eq), design.compensator.state_space(),
                            coupling_setting(2, True))
    if DEFAULT_COMM_STEP < STABILITY_MARGIN * limit:
        return DEFAULT_COMM_STEP, limit
    return float(f"{COMM_STEP_FRACTION * limit:.1g}"), limit


def pole_set(real_poles):
    """The thesis' six closed-loop poles with the two real ones (p_d3, p_d6) replaced [1/s].

    Examples
    --------
    >>> pole_set((-90.0, -80.0))[2], pole_set((-90.0, -80.0))[5]
    ((-90+0j), (-80+0j))
    """
    poles = list(THESIS_POLES)
    poles[2], poles[5] = complex(real_poles[0]), complex(real_poles[1])
    return tuple(poles)


def reduced_order_case(real_poles, comm_step):
    """The nonlinear 10 deg step of the loop with these real poles (for :func:`run_case`)."""
    name = f"reduced_order_{-real_poles[0]:g}_{-real_poles[1]:g}_nonlinear"
    return Case(name, theta0_deg=(0.0, 0.0), kind="step", delta_deg=(REDUCED_STEP_DEG, REDUCED_STEP_DEG),
                plant="nonlinear", stop_time=REDUCED_STOP_TIME, poles=pole_set(real_poles), comm_step=comm_step,
                reference=False)


def reduced_order_rows(runs, pole_pairs=REAL_POLE_PAIRS):
    """``reduced_order.csv``'s rows and the figure's panels, from the nonlinear runs.

    Parameters
    ----------
    runs : dict
        ``{real pole pair: run_case result}`` (``cosim`` None where the run failed).

    Returns
    -------
    rows : list of dict
        REDUCED_ORDER_COLUMNS [1/s, rad] and, for the report, ``hsv`` (all six), ``comm_step`` [s],
        ``limit`` (the coupling's predicted stability limit [s]), ``failure``, and the nonlinear run's
        ``peak_torque`` [N.m] and ``peak_angle`` (largest torque angle [deg(el)]).
    panels : list of dict
        For :func:`cosim.thesis.figures.reduced_order_figure`.
    """
    rows, panels = [], []
    step = math.radians(REDUCED_STEP_DEG)
    for real_poles in pole_pairs:
        design = manipulator_design(0.0, poles=pole_set(real_poles))
        sixth = minimal_loop(command_to_angle_loop((0.0, 0.0), design), order=6)
        hsv = hankel_singular_values(sixth)
        fourth = reduce_loop(sixth, 4, REDUCTION_METHOD)
        run = runs[real_poles]
        comm_step, limit = communication_step(design)
        if run["cosim"] is not None:
            times = run["cosim"]["time"]
            nonlinear = np.column_stack([run["cosim"]["theta1"], run["cosim"]["theta2"]])
        else:
            times, nonlinear = np.linspace(0.0, REDUCED_STOP_TIME, 601), None
        y6 = step_response(sixth, times, [step, step])
        y4 = step_response(fourth, times, [step, step])
        if run["cosim"] is not None:
            peak_torque = float(max(np.max(np.abs(run["cosim"]["tau1"])), np.max(np.abs(run["cosim"]["tau2"]))))
            peak_angle = math.degrees(max(np.max(np.abs(run["cosim"]["dtheta_e1"])),
                                          np.max(np.abs(run["cosim"]["dtheta_e2"]))))
        else:
            peak_torque = peak_angle = math.nan
        rows.append({
            "real_pole_1": float(real_poles[0]), "real_pole_2": float(real_poles[1]),
            "hsv_5": float(hsv[4]), "hsv_6": float(hsv[5]),
            "max_dev_linear": float(np.max(np.abs(y6 - y4))),
            "max_dev_nonlinear": float(np.max(np.abs(nonlinear - y4))) if nonlinear is not None else math.nan,
            "hsv": hsv.tolist(), "comm_step": comm_step, "limit": limit, "failure": run["failure"],
            "peak_torque": peak_torque, "peak_angle": peak_angle,
        })
        panels.append({"title": f"real poles {real_poles[0]:g}, {real_poles[1]:g} 1/s", "time": times, "sixth": y6,
                       "fourth": y4, "nonlinear": nonlinear})
    return rows, panels


def fourth_order_design_study(theta2_values):
    """The linearised loops of the fourth-order design on the sixth-order arm, per equilibrium.

    Returns
    -------
    dict
        ``model`` (the open-loop modes at theta20 = 0: ``fast``, ``slow`` [rad/s], damping ratios,
        mode shapes theta1 : theta2) and ``loops``: per theta20 [deg], the largest real part of
        the loop's poles [1/s] and the frequency [rad/s] and damping ratio of its least damped pair.
    """
    A, _, _, _ = linearize(0.0, 0.0)
    values, vectors = np.linalg.eig(A)
    upper = [k for k in range(values.size) if values[k].imag > 0]
    slow, fast = sorted(upper, key=lambda k: abs(values[k]))

    def shape(k):
        angles = vectors[:2, k]
        return float((angles[0] / angles[1]).real) if abs(angles[1]) >= abs(angles[0]) else float(
            (angles[1] / angles[0]).real)

    model = {name: {"frequency": float(abs(values[k])), "damping": float(-values[k].real / abs(values[k])),
                    "shape": shape(k), "link": 2 if abs(vectors[1, k]) >= abs(vectors[0, k]) else 1}
             for name, k in (("slow", slow), ("fast", fast))}
    loops = {}
    for theta2 in theta2_values:
        design = fourth_order_design(math.radians(theta2))
        poles = np.linalg.eigvals(design.compensator.closed_loop_system(*linearize(0.0, math.radians(theta2)))[0])
        damping = -poles.real / np.abs(poles)
        least = int(np.argmin(np.where(np.abs(poles.imag) > 0, damping, np.inf)))
        loops[theta2] = {"margin": float(np.max(poles.real)), "frequency": float(abs(poles[least])),
                         "damping": float(damping[least])}
    return {"model": model, "loops": loops}


# ----------------------------------------------------------------------------- question 2


def slip_remedy_rows(rows, base, torque_results, ramp_results):
    """``slip_remedies.csv``'s rows (SI; ``inf`` where the row cannot be saved) and the report's details.

    Parameters
    ----------
    rows : sequence of (theta10, theta20, dv) [deg]
    base : dict
        The sweep row of each printed case (the laboratory's stepper, the step).
    torque_results, ramp_results : dict
        :func:`threshold_search` results by row (no ramp search for a row whose step does not slip).

    Returns
    -------
    list of dict
        SLIP_REMEDY_COLUMNS, and ``torque``, ``ramp`` (the searches), ``peak_torque`` [N.m] and
        ``peak_angle`` [deg(el)] of the printed run, ``travel`` (dv plus its overshoot [deg]), and
        ``range``, ``answer_range`` (:func:`elbow_range` with the laboratory's stepper and with the
        torque the search ended at).
    """
    table = []
    for theta1, theta2, dv in rows:
        key = (theta1, theta2, dv)
        torque, ramp = torque_results[key], ramp_results.get(key)
        tau_needed = torque["answer"] if torque["outcome"] == SAVED else NOT_SAVED
        if ramp is None:  # the step does not slip
            ramp_needed = 0.0
        else:
            ramp_needed = ramp["answer"] if ramp["outcome"] == SAVED else NOT_SAVED
        table.append({
            "theta10": float(theta1), "theta20": float(theta2), "dv": float(dv), "slip": base[key]["slip"],
            "tau_max_needed": tau_needed, "ramp_needed": ramp_needed, "torque": torque, "ramp": ramp,
            "peak_torque": float(base[key]["max_tau"]), "peak_angle": float(base[key]["max_dtheta_e"]),
            "travel": float(dv) + float(base[key]["nl_po"]),
            "range": elbow_range(theta2, TABLE_II_1.tau_max, dv),
            "answer_range": elbow_range(theta2, torque["answer"], dv) if torque["answer"] is not None else None,
        })
    return table


def elbow_range(theta2, tau_max, direction=1.0, resolution=1.0, span=180.0):
    """How far the elbow may leave the design angle before the frozen linear loop goes unstable [deg].

    The design is made at theta20 = ``theta2`` [deg] for a stepper of holding torque ``tau_max``
    [N.m] (stiffness scaled, as in the study); the arm is linearised at theta2 + k * ``resolution``
    (k = 0, 1, ... in ``direction``) and the loop's poles computed.

    Returns
    -------
    float or None
        The first such offset [deg] at which a pole has a positive real part; None if none up to
        ``span``.

    Examples
    --------
    >>> elbow_range(90.0, 4.3) is None, elbow_range(0.0, 4.3) > elbow_range(0.0, 8.6)
    (True, True)
    """
    params = TABLE_II_1.replace(tau_max=tau_max, ktau=TABLE_II_1.ktau * tau_max / TABLE_II_1.tau_max)
    compensator = manipulator_design(math.radians(theta2), params=params).compensator
    for step in range(int(span / resolution) + 1):
        offset = step * resolution
        plant = linearize(0.0, math.radians(theta2 + math.copysign(offset, direction)), params)
        if np.max(np.linalg.eigvals(compensator.closed_loop_system(*plant)[0]).real) > 0.0:
            return offset
    return None


def ramp_search(row, base_row):
    """A :func:`~cosim.thesis.threshold_search.threshold_search` generator for the shortest ramp to the row's step at which it does not slip: a first ramp T1 at the rate of
    the thesis' (50 deg in 0.625 s), with RAMP_CURVE * T1 beside it for the slip-margin figure, then
    :func:`threshold_search` around T1 * angle(T1) / 45 deg(el)."""
    first = round_point(THESIS_RAMP_TIME * row[2] / 50.0, DEFAULT_COMM_STEP)
    got = yield sorted({first} | {round_point(first * factor, DEFAULT_COMM_STEP) for factor in RAMP_CURVE})
    angle = float(got[first]["max_dtheta_e"])
    guess = first * angle / math.degrees(SLIP_ANGLE) if math.isfinite(angle) and angle > 0 else first
    known = {0.0: base_row, **got}
    return (yield from threshold_search(guess, known, RAMP_LIMIT, quantum=DEFAULT_COMM_STEP))
