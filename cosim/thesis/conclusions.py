"""``armcosim conclusions``: the questions Chapter VI leaves open, answered with our design, FMUs and sweeps.

1. "as the two real poles of the closed loop system are moved away from the origin of the s plane,
   better responses are obtained. This suggests that the sixth order system can be approximated by
   a fourth order system. However this is still questionable and it is left for further research."

   * The closed loop: for the real poles at (-90, -80) (Table V.7), (-900, -800) (the thesis') and
     (-9000, -8000) 1/s at theta20 = 0, the Hankel singular values of the loop from v to theta
     (:mod:`cosim.analysis.model_reduction`: its minimal sixth-order realisation, python-control),
     its balanced residualisation to four states, and how far the fourth-order model's 10 deg step
     is from the sixth-order loop's on the linear arm (exactly) and on the nonlinear arm (the
     co-simulation of PlanarArm.fmu and PolePlacementController.fmu): ``reduced_order.csv``.
   * The other reading: the compensator designed on a fourth-order model of the arm
     (:mod:`controller_fmu.reduced_order`: the fast elastic mode dropped), run on the sixth-order
     nonlinear FMU (PolePlacementController's ``design_order`` = 4) for every row of Table V.8,
     beside the thesis' design.

2. "To compensate for the slippage of the stepper motors ... 1- Use a stepper motor which is capable of
   producing higher torque. 2- Apply ramp inputs instead of step inputs." -- by how much: for every
   row of Table V.8 (nonlinear co-simulation, 15 s, the thesis' slip criterion: a torque angle above
   45 deg(el)), the smallest holding torque of a stepper of the same step angle (its stiffness
   ktau proportional to its torque, the design recomputed for it) at which the step no longer slips,
   and the shortest ramp to the same step at which the laboratory's steppers do not slip:
   ``slip_remedies.csv``. Each is a bisection to 1 % (:func:`threshold_search`) whose every point is
   a case of the sweep engine (:mod:`cosim.thesis.sweep`: Dask, each case written as it finishes,
   so a rerun on the same folder does only what is missing).

Every number in ``conclusions.md`` is computed from the tables it shows (:func:`report_text`).
"""
import csv
import logging
import math
import time
from pathlib import Path

import numpy as np

from controller_fmu import THESIS_POLES, manipulator_design
from controller_fmu.reduced_order import REDUCED_POLES, fourth_order_design
from cosim.analysis.coupling import stability_limit
from cosim.analysis.model_reduction import (
    command_to_angle_loop,
    hankel_singular_values,
    minimal_loop,
    reduce_loop,
    step_response,
)
from cosim.errors import InputError
from plant_fmu.dynamics import SLIP_ANGLE
from plant_fmu.linearization import linearize
from plant_fmu.parameters import TABLE_II_1

from .cases import STOP_TIME, TABLE_V8_CASES, Case
from .experiments import DEFAULT_COMM_STEP, STABILITY_MARGIN, coupling_setting
from .figures import reduced_order_figure, slip_margin_figure
from .printed import printed_figures, printed_table_v8
from .reproduce import run_case
from .signals import THESIS_RAMP_TIME
from .sweep import SETTLE_LIMIT_DEG, SweepCase, local_cluster, run_sweep

__all__ = [
    "REAL_POLE_PAIRS",
    "QUICK_ROWS",
    "QUICK_POLE_PAIRS",
    "REDUCED_ORDER_COLUMNS",
    "SLIP_REMEDY_COLUMNS",
    "TOLERANCE",
    "TORQUE_LIMIT",
    "RAMP_LIMIT",
    "outcome",
    "threshold_search",
    "run_searches",
    "reduced_order_rows",
    "fourth_order_design_study",
    "slip_remedy_rows",
    "report_constants",
    "report_text",
    "elbow_range",
    "conclusions",
]

#: The pairs of real closed-loop poles (p_d3, p_d6) [1/s] of question 1, at theta20 = 0.
REAL_POLE_PAIRS = ((-90.0, -80.0), (-900.0, -800.0), (-9000.0, -8000.0))
REDUCED_ORDER_COLUMNS = ("real_pole_1", "real_pole_2", "hsv_5", "hsv_6", "max_dev_linear", "max_dev_nonlinear")
SLIP_REMEDY_COLUMNS = ("theta10", "theta20", "dv", "slip", "tau_max_needed", "ramp_needed")
#: ``armcosim conclusions --quick``: two rows (one that slips) and one pair of real poles.
QUICK_ROWS = ((0, 0, 10), (0, 0, 30))
QUICK_POLE_PAIRS = ((-90.0, -80.0),)
#: The step of question 1 (both joints) [deg] and how long its responses are compared [s] (the
#: slowest designed pole, -3 1/s, has decayed to e^-18 by then).
REDUCED_STEP_DEG = 10.0
REDUCED_STOP_TIME = 6.0
#: Question 1's communication step where the default is too close to the coupling's stability limit: this
#: fraction of the limit (cosim.analysis.coupling).
COMM_STEP_FRACTION = 0.4
#: The fourth-order approximation: balanced residualisation (cosim.analysis.model_reduction).
REDUCTION_METHOD = "matchdc"
#: The fourth-order model is "as good as the sixth-order one" on the real arm when its error is at most
#: this fraction of the nonlinear arm's departure from it.
ADEQUATE = 0.1
#: A pair of poles with a damping ratio below this "rings" (the report's wording).
RINGING = 0.05
#: Bisection: stop when the bracket is within this fraction of its upper end.
TOLERANCE = 0.01
#: First bracket around a prediction: prediction * (1 -+ SPREAD); widened by GROWTH while it does not
#: bracket.
SPREAD = 0.01
GROWTH = 1.1
#: The sane brackets: a stepper up to 20 times the laboratory's (4.3 N.m at the joint), a ramp up
#: to 10 s (a 15 s run must still see it settle). Beyond them a row "cannot be saved".
TORQUE_LIMIT = 20.0 * TABLE_II_1.tau_max
RAMP_LIMIT = 10.0
#: What a row that cannot be saved gets in slip_remedies.csv (and what it means, for the report).
NOT_SAVED = math.inf
#: Outcomes of a run (:func:`outcome`).
SAVED, SLIPS, UNSTABLE, FAILED = "saved", "slips", "unstable", "failed"
#: Ramps run beside the first one, as multiples of it: the slip-margin figure's curve.
RAMP_CURVE = (0.25, 0.5, 2.0)
#: The smallest x a search tries, as a fraction of its bracket's upper end.
FLOOR = 1e-3
#: Significant digits of a searched value (the case key is the same on every rerun).
DIGITS = 6


def outcome(row):
    """How a sweep row ended: ``"saved"`` (settled, no slip), ``"slips"`` (settled, slipped),
    ``"unstable"`` (the nonlinear loop diverged in a step, or was not within 1 deg of its command at
    the end) or ``"failed"`` (anything else: the linear loop is stable by design, so its failure, or a
    setting refused before a run -- an off-grid ramp, a bad parameter -- is an error, no finding).

    Examples
    --------
    >>> outcome({"stable": "Y", "slip": "N"}), outcome({"stable": "N", "slip": "-", "reason": "ends 2 deg from"})
    ('saved', 'unstable')
    >>> outcome({"stable": "N", "slip": "-", "reason": "linear arm: breakpoint 0.3 s is not on the grid"})
    'failed'
    """
    if row["stable"] != "Y":
        reason = str(row.get("reason", ""))
        lost = reason.startswith("ends ") or (reason.startswith("nonlinear arm") and "fmi2DoStep" in reason)
        return UNSTABLE if lost else FAILED
    return SLIPS if row["slip"] == "Y" else SAVED


def _rounded(value, quantum=None):
    """``value`` to DIGITS significant digits, or to a whole multiple (>= 1) of ``quantum``."""
    if quantum:
        return float(f"{max(1, round(value / quantum)) * quantum:.{DIGITS + 3}g}")
    return float(f"{value:.{DIGITS}g}")


def _bracket(results):
    """(largest x that still slips, smallest x that does not) of the rows so far, None if there is none."""
    stopped = sorted(x for x, row in results.items() if outcome(row) in (SAVED, UNSTABLE))
    high = stopped[0] if stopped else None
    slipping = [x for x, row in results.items() if outcome(row) == SLIPS and (high is None or x < high)]
    return (max(slipping) if slipping else None), high


def threshold_search(guess, known, limit, tolerance=TOLERANCE, spread=SPREAD, growth=GROWTH, quantum=None):
    """Bisection for the smallest x (a holding torque, a ramp duration) at which a run no longer slips.

    A generator: it yields lists of x to run and is sent ``{x: row}`` (sweep rows) for them. Larger x
    is assumed to help (monotone), and a run that is lost (:func:`outcome` ``"unstable"``) counts as
    not slipping any more -- so the bracket closes on the first x at which the run either is saved
    or is lost, and which of the two it is decides the answer.

    The search ends: going up stops at ``limit``, going down (only while the lowest x tried is saved)
    at ``limit * FLOOR``, and the bisection halves a bracket of positive width.

    Parameters
    ----------
    guess : float
        A prediction of the answer: the first bracket is ``guess * (1 -+ spread)``, widened by
        ``growth`` until it brackets (a guess that is not a positive number: ``limit * FLOOR``).
    known : dict
        ``{x: row}`` already run (the printed case: torque 4.3 N.m, or ramp 0).
    limit : float
        The largest x tried (> 0).
    tolerance : float
        The search stops when ``high - low <= tolerance * high``.
    quantum : float, optional
        Every x a whole multiple of it (a ramp must end on the communication grid).

    Returns
    -------
    dict
        ``answer`` (the smallest x found not to slip, None if none up to ``limit``), ``below``
        (the largest x found to slip, None if none above the floor), ``outcome`` at ``answer``
        (``"saved"`` or ``"unstable"``, ``"slips"`` when even ``limit`` slips, ``"failed"`` with a
        ``reason`` when a case did not run), ``results`` (every row, by x).

    Examples
    --------
    A run slips below x = 3.3 (a stand-in for the co-simulation):

    >>> search = threshold_search(3.0, {}, 100.0)
    >>> points = next(search)
    >>> try:
    ...     while True:
    ...         points = search.send({x: {"stable": "Y", "slip": "Y" if x < 3.3 else "N"} for x in points})
    ... except StopIteration as stop:
    ...     result = stop.value
    >>> 3.3 <= result["answer"] <= 3.3 / (1 - TOLERANCE), result["outcome"]
    (True, 'saved')
    """
    results = dict(known)
    floor = limit * FLOOR

    def point(x):
        return _rounded(min(limit, max(floor, x)), quantum)

    def failure():
        failed = [x for x, row in results.items() if outcome(row) == FAILED]
        if failed:
            return {"answer": None, "below": None, "outcome": FAILED, "results": results,
                    "reason": results[failed[0]]["reason"]}
        return None

    if not (isinstance(guess, (int, float)) and math.isfinite(guess) and guess > 0):
        guess = floor
    results.update((yield sorted({point(guess * (1.0 - spread)), point(guess * (1.0 + spread))})))
    low, high = _bracket(results)
    while high is None and not failure():  # everything tried slips: go up
        top = max(results)
        if top >= limit:
            return {"answer": None, "below": top, "outcome": SLIPS, "results": results}
        results.update((yield [point(top * growth)]))
        low, high = _bracket(results)
    while low is None and not failure():  # nothing tried slips: go down, while what was tried is saved
        if outcome(results[high]) != SAVED or high <= floor:
            return {"answer": high, "below": None, "outcome": outcome(results[high]), "results": results}
        results.update((yield [point(high / growth)]))
        low, high = _bracket(results)
    while not failure() and high - low > max(tolerance * high, quantum or 0.0):
        middle = point(0.5 * (low + high))
        if not low < middle < high:  # the grid or the floor allows no point in between
            break
        results.update((yield [middle]))
        low, high = _bracket(results)
    return failure() or {"answer": high, "below": low, "outcome": outcome(results[high]), "results": results}


def run_searches(searches, make_case, run):
    """Drive several :func:`threshold_search` generators together, one batch of cases per round.

    Parameters
    ----------
    searches : dict
        ``{name: generator}``.
    make_case : callable
        ``make_case(name, x)`` -> :class:`SweepCase`.
    run : callable
        ``run(cases)`` -> the sweep rows of the cases, in order (:func:`cosim.thesis.sweep.run_sweep`).

    Returns
    -------
    dict
        ``{name: the search's result}``.
    """
    pending, done = {}, {}
    for name, search in searches.items():
        try:
            pending[name] = next(search)
        except StopIteration as stop:
            done[name] = stop.value
    while pending:
        wanted = {(name, x): make_case(name, x) for name, xs in pending.items() for x in xs}
        cases = list(dict.fromkeys(wanted.values()))
        rows = {case.key(): row for case, row in zip(cases, run(cases))}
        following = {}
        for name, xs in pending.items():
            try:
                following[name] = searches[name].send({x: rows[wanted[(name, x)].key()] for x in xs})
            except StopIteration as stop:
                done[name] = stop.value
        pending = following
    return done


# ----------------------------------------------------------------------------- question 1


def _comm_step(design):
    """The default coupling's step, or COMM_STEP_FRACTION of the predicted stability limit where that is smaller.

    The limit scales as 1/|fastest pole| (cosim.analysis.coupling): 5.8 ms for (-90, -80), 0.60 ms
    for the thesis' (-900, -800), 61 us for (-9000, -8000).
    """
    limit = stability_limit(linearize(0.0, design.theta2_eq), design.compensator.state_space(),
                            coupling_setting(2, True))
    if DEFAULT_COMM_STEP < STABILITY_MARGIN * limit:
        return DEFAULT_COMM_STEP, limit
    return float(f"{COMM_STEP_FRACTION * limit:.1g}"), limit


def _pole_set(real_poles):
    poles = list(THESIS_POLES)
    poles[2], poles[5] = complex(real_poles[0]), complex(real_poles[1])
    return tuple(poles)


def reduced_order_case(real_poles, comm_step):
    """The nonlinear 10 deg step of the loop with these real poles (for :func:`run_case`)."""
    name = f"reduced_order_{-real_poles[0]:g}_{-real_poles[1]:g}_nonlinear"
    return Case(name, (0.0, 0.0), "step", (REDUCED_STEP_DEG, REDUCED_STEP_DEG), "nonlinear",
                stop_time=REDUCED_STOP_TIME, poles=_pole_set(real_poles), comm_step=comm_step, reference=False)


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
        design = manipulator_design(0.0, poles=_pole_set(real_poles))
        sixth = minimal_loop(command_to_angle_loop((0.0, 0.0), design), order=6)
        hsv = hankel_singular_values(sixth)
        fourth = reduce_loop(sixth, 4, REDUCTION_METHOD)
        run = runs[real_poles]
        comm_step, limit = _comm_step(design)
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


# ----------------------------------------------------------------------------- the report


def _g(value, digits=3):
    """A number as the report prints it, in tables and text alike (``inf``: never; ``-``: none)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return f"{value:.{digits}g}"


def _number(value):
    """A sweep row's field (a number, or "inf"/"nan" read back from JSON) as a float."""
    return float(value)


def _span(values):
    """``a to b`` (or ``a``) of already printed numbers, smallest to largest."""
    values = sorted(values)
    if not values:
        return "-"
    return _g(values[0]) if _g(values[0]) == _g(values[-1]) else f"{_g(values[0])} to {_g(values[-1])}"


def _row_name(row):
    return f"{row['theta20']:g}/{row['dv']:g}"


def _names(rows):
    return ", ".join(_row_name(row) for row in rows) or "none"


def _table(header, rows):
    return ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"] + [
        "| " + " | ".join(cells) + " |" for cells in rows]


def _pair_name(row):
    return f"({row['real_pole_1']:g}, {row['real_pole_2']:g})"


def _shape_text(mode):
    return f"1 : {_g(mode['shape'], 2)}" if mode["link"] == 1 else f"{_g(mode['shape'], 2)} : 1"


def _range_text(offset):
    return "none within 180" if offset is None else f"{offset:g}"


def report_constants(facts):
    """The numbers the report's text may state without a table: the study's settings and the thesis'."""
    return {_g(value) for value in (
        REDUCED_STEP_DEG, REDUCED_STOP_TIME, facts["stop_time"], math.degrees(SLIP_ANGLE), 100 * TOLERANCE,
        TORQUE_LIMIT, RAMP_LIMIT, ADEQUATE, TABLE_II_1.tau_max, SETTLE_LIMIT_DEG, THESIS_RAMP_TIME, 180.0,
        COMM_STEP_FRACTION, 4, 6,  # the model orders
        facts["cases"], round(facts["elapsed"]),
    )} | ({_g(facts["ramp_printed"]["angle"])} if facts.get("ramp_printed") else set())


def report_text(reduced, design_study, design_rows, remedies, facts):
    """``conclusions.md``: every sentence generated from the tables it shows.

    A number in the text is one printed in a table of the report (the same digits) or one of
    :func:`report_constants` (the study's settings, the thesis' quoted values), or a count of table
    rows: the tests hold the report to that.

    Parameters
    ----------
    reduced : list of dict
        :func:`reduced_order_rows`.
    design_study : dict
        :func:`fourth_order_design_study`.
    design_rows : dict
        ``{(theta10, theta20, dv): {"sixth": sweep row, "fourth": sweep row}}``.
    remedies : list of dict
        :func:`slip_remedy_rows`.
    facts : dict
        ``stop_time`` [s], ``elapsed`` [s], ``cases`` (co-simulated sweep cases), ``printed`` (Table
        V.8's slip column, ``{(theta10, theta20, dv): "Y"/"N"}``), ``ramp_printed`` (``duration`` [s]
        and ``angle`` [deg(el)] of the thesis' ramp of Fig. V.15, or None).

    Returns
    -------
    str
    """
    limit_deg = math.degrees(SLIP_ANGLE)
    lines = ["# Chapter VI's open questions, answered", "",
             f"Written by `armcosim conclusions` from {facts['cases']} co-simulated cases (sweep/sweep.csv, each "
             f"computed once: a rerun reuses them) and the linear analysis below; this run took "
             f"{round(facts['elapsed'])} s. The tables reduced_order.csv and slip_remedies.csv are in SI units; "
             "every number in this text is one of the tables below or a setting of the study.", ""]
    lines += _question_1(reduced, limit_deg)
    lines += _other_reading(design_study, design_rows)
    lines += _question_2(remedies, facts, limit_deg)
    return "\n".join(lines) + "\n"


def _question_1(reduced, limit_deg):
    lines = ["## 1. Can the sixth-order system be approximated by a fourth-order one?", "",
             "> \"as the two real poles of the closed loop system are moved away from the origin of the s plane, "
             "better responses are obtained. This suggests that the sixth order system can be approximated by a "
             "fourth order system. However this is still questionable and it is left for further research.\" (Ch. VI)",
             "", "### The closed loop without its two real poles", "",
             "**Method.** The linear loop of Figure I.2 at theta20 = 0, from the command v to the angles theta, has ten "
             "states; the four compensator modes (the roots of |Q(s)|) are not excited by v, and its minimal "
             "realisation (python-control's `minreal`) has six. Its Hankel singular values are those of that minimal "
             "realisation (on the ten-state loop its singular Gramians spoil the small ones), by SLICOT's "
             "square-root method (AB09AD through slycot; `control.hsvd` multiplies the two Gramians and loses the "
             "small values to roundoff). The fourth-order model is its balanced residualisation "
             "(`control.balred`, `matchdc`), chosen over balanced truncation because a position servo is judged by "
             "where it stops: residualisation keeps the DC gain (the identity), truncation does not. Its response "
             f"to a {_g(REDUCED_STEP_DEG)} deg step of both joints is compared over {_g(REDUCED_STOP_TIME)} s with "
             "the sixth-order loop's (exactly, on the linearised arm) and with the co-simulation of PlanarArm.fmu "
             "(the nonlinear arm) and PolePlacementController.fmu under the same design (the communication step "
             f"{_g(COMM_STEP_FRACTION)} of the coupling's predicted stability limit where the default is too large).", ""]
    cells = []
    for r in reduced:
        ratio = r["max_dev_linear"] / r["max_dev_nonlinear"]
        slip = "-" if not math.isfinite(r["peak_angle"]) else ("Y" if r["peak_angle"] > limit_deg else "N")
        cells.append([f"{r['real_pole_1']:g}, {r['real_pole_2']:g}", _g(r["hsv"][3]), _g(r["hsv_5"]), _g(r["hsv_6"]),
                      _g(r["hsv_5"] / r["hsv"][3]), _g(r["max_dev_linear"]), _g(math.degrees(r["max_dev_linear"])),
                      _g(r["max_dev_nonlinear"]), _g(ratio), _g(r["peak_torque"]), _g(r["peak_angle"]), slip,
                      _g(r["comm_step"])])
    lines += _table(["real poles [1/s]", "hsv_4", "hsv_5", "hsv_6", "hsv_5 / hsv_4", "max dev., linear arm [rad]",
                     "[deg]", "max dev., nonlinear arm [rad]", "linear / nonlinear dev.", "nonlinear: peak torque [N.m]",
                     "largest torque angle [deg(el)]", "slip", "communication step [s]"], cells) + [""]
    ordered = sorted(reduced, key=lambda r: -r["real_pole_1"])  # the slowest real poles first
    steps = list(zip(ordered, ordered[1:]))
    trend_cells = [[_pair_name(a), _pair_name(b), _g(b["real_pole_1"] / a["real_pole_1"]), _g(a["hsv_5"] / b["hsv_5"]),
                    _g(a["max_dev_linear"] / b["max_dev_linear"]), _g(a["max_dev_nonlinear"] / b["max_dev_nonlinear"])]
                   for a, b in steps]
    if trend_cells:
        lines += ["Moving the real poles out (each ratio: the first pair's value over the second's):", ""]
        lines += _table(["from [1/s]", "to [1/s]", "times further out", "hsv_5 ratio", "linear dev. ratio",
                         "nonlinear dev. ratio"], trend_cells) + [""]
    thesis = min(reduced, key=lambda r: abs(r["real_pole_1"] - complex(THESIS_POLES[2]).real))
    adequate = [r for r in reduced if r["max_dev_linear"] <= ADEQUATE * r["max_dev_nonlinear"]]
    good = thesis in adequate
    answer = (f"**Answer.** {'Yes' if good else 'No'}. With the thesis' real poles {_pair_name(thesis)} 1/s the "
              f"fourth-order model follows the sixth-order loop's {_g(REDUCED_STEP_DEG)} deg step within "
              f"{_g(thesis['max_dev_linear'])} rad ({_g(math.degrees(thesis['max_dev_linear']))} deg) on the linear "
              f"arm, and the nonlinear arm within {_g(thesis['max_dev_nonlinear'])} rad: the model's own error is "
              f"{_g(thesis['max_dev_linear'] / thesis['max_dev_nonlinear'])} of what the nonlinearity adds, so "
              + ("the two real poles can be ignored." if good else "the two real poles cannot be ignored."))
    if steps:
        tenfold = all(_g(b["real_pole_1"] / a["real_pole_1"]) == "10" for a, b in steps)
        answer += (" On the linear arm every tenfold move of the real poles divides hsv_5 by "
                   f"{_span([a['hsv_5'] / b['hsv_5'] for a, b in steps])} and the deviation by "
                   f"{_span([a['max_dev_linear'] / b['max_dev_linear'] for a, b in steps])} (nearly 1/|p|^2)."
                   if tenfold else " How the linear deviation changes with the real poles is in the table above.")
    lines += [answer, ""]
    sentence = (f"The fourth-order model's error is at most {_g(ADEQUATE)} of the nonlinear arm's departure at "
                f"{', '.join(_pair_name(r) for r in adequate) or 'none of the pairs'} 1/s"
                + "".join(f"; at {_pair_name(r)} 1/s it is {_g(r['max_dev_linear'] / r['max_dev_nonlinear'])} of it"
                          for r in reduced if r not in adequate) + ".")
    if steps:
        moves = [("falls" if a["max_dev_nonlinear"] >= b["max_dev_nonlinear"] else "grows") for a, b in steps]
        sentence += (" What the real poles change is the nonlinear arm's departure from the linear response: it "
                     + "; ".join(f"{move} from {_pair_name(a)} to {_pair_name(b)} 1/s (ratio "
                                 f"{_g(a['max_dev_nonlinear'] / b['max_dev_nonlinear'])})"
                                 for move, (a, b) in zip(moves, steps)) + ".")
    slipping = [r for r in reduced if math.isfinite(r["peak_angle"]) and r["peak_angle"] > limit_deg]
    if slipping:
        sentence += (f" The {_g(REDUCED_STEP_DEG)} deg step slips at {', '.join(_pair_name(r) for r in slipping)} 1/s "
                     f"(largest torque angle {', '.join(_g(r['peak_angle']) for r in slipping)} deg(el)).")
    lines += [sentence, ""]
    for r in reduced:
        if r["failure"]:
            lines += [f"The nonlinear run with the real poles at {_pair_name(r)} 1/s failed: {r['failure']}", ""]
    return lines + ["![step responses](figures/reduced_order_steps.png)", ""]


def _other_reading(design_study, design_rows):
    model, loops = design_study["model"], design_study["loops"]
    fast, slow = model["fast"], model["slow"]
    lines = ["### The other reading: a compensator designed on a fourth-order model of the arm", "",
             "**Which states.** The arm linearised at theta20 = 0 has two drive integrators (x5, x6: the steppers' "
             "field angles, x5' = kv u1) and two elastic modes, the links swinging on the steppers' springs with the "
             "drives at rest:", ""]
    lines += _table(["mode", "frequency [rad/s]", "damping ratio", "theta1 : theta2", "mainly"],
                    [[name, _g(mode["frequency"]), _g(mode["damping"], 2), _shape_text(mode), f"link {mode['link']}"]
                     for name, mode in (("slow elastic", slow), ("fast elastic", fast))]) + [""]
    lines += ["The integrators carry the steady state and must stay; the fourth-order model drops the fast elastic "
              "pair by modal truncation (the arm's DC gain is infinite, so there is nothing to match; residualising "
              "would give the model a direct path from voltage to angle that the arm does not have). "
              "`controller_fmu.place` on it with the four complex poles of the thesis (the real ones at infinity) "
              "and its four roots of |Q(s)| gives a compensator of the structure of Figure IV.1 (four states); "
              "PolePlacementController.fmu runs it with `design_order = 4`.", ""]
    stable = [t2 for t2, loop in loops.items() if loop["margin"] < 0]
    least = min(loop["damping"] for loop in loops.values())
    lines += [f"On the linearised sixth-order arm the loop is stable at {len(stable)} of the {len(loops)} equilibria "
              f"of Table V.8, and its least damped pair (the fast elastic mode, which the model does not know) keeps "
              f"a damping ratio of {_g(least, 2)} at worst:", ""]
    lines += _table(["theta20 [deg]", "largest real part of the loop's poles [1/s]", "least damped pair [rad/s]",
                     "its damping ratio"],
                    [[f"{t2:g}", _g(loop["margin"]), _g(loop["frequency"]), _g(loop["damping"], 2)]
                     for t2, loop in loops.items()]) + [""]
    cells, both, slips4, slips6, lost = [], [], [], [], []
    for (t1, t2, dv), pair in design_rows.items():
        six, four = pair["sixth"], pair["fourth"]
        named = {"theta20": t2, "dv": dv}
        settle = math.nan
        error = math.nan
        if six["stable"] == "Y" and four["stable"] == "Y" and math.isfinite(_number(six["nl_st"])) and math.isfinite(
                _number(four["nl_st"])):
            settle = _number(four["nl_st"]) / _number(six["nl_st"])
            error = _number(four["max_err"]) / _number(six["max_err"])
            both.append((settle, error))
        slips4 += [named] if four["slip"] == "Y" else []
        slips6 += [named] if six["slip"] == "Y" else []
        lost += [named] if four["stable"] != "Y" else []
        cells.append([f"{t2:g}", f"{dv:g}"] + [_g(_number(pair[which][name])) for name in ("nl_po", "nl_st", "max_err")
                                               for which in ("sixth", "fourth")]
                     + [_g(settle), _g(error), six["slip"], four["slip"], six["stable"], four["stable"]])
    lines += [f"Co-simulated on PlanarArm.fmu (nonlinear), each row as in Table V.8 (sixth: the thesis' design; fourth: "
              "the design on the fourth-order model; P.O. and max. error in deg, S.T. in s, inf: not settled):", ""]
    lines += _table(["theta20", "dv", "P.O. sixth", "P.O. fourth", "S.T. sixth", "S.T. fourth", "max err sixth",
                     "max err fourth", "S.T. fourth / sixth", "max err fourth / sixth", "slip sixth", "slip fourth",
                     "settled sixth", "settled fourth"], cells) + [""]
    works = not lost and len(slips4) <= len(slips6) and len(stable) == len(loops)
    answer = (f"**Answer.** {'It works' if works else 'It does not work'} on the real arm: designed on the "
              f"fourth-order model, the compensator slips in {len(slips4)} of the {len(design_rows)} rows (the "
              f"thesis' design: {len(slips6)}) and does not settle within 1 deg in {len(lost)} ({_names(lost)}, "
              "theta20/dv in deg)")
    if both:
        answer += (f"; where both settle it takes {_span([b[0] for b in both])} times as long and its "
                   f"linear/nonlinear error is {_span([b[1] for b in both])} times the thesis' design's")
    answer += "."
    if least < RINGING:
        answer += (" The thesis' design places all six poles of the arm's loop, the fast elastic mode's among them; "
                   "the design on the fourth-order model does not know that mode and leaves it ringing (damping ratio "
                   f"{_g(least, 2)} at worst, above).")
    return lines + [answer, ""]


def _question_2(remedies, facts, limit_deg):
    printed = facts["printed"]
    slipping = [r for r in remedies if r["slip"] == "Y"]
    agree = [r for r in remedies if printed.get((int(r["theta10"]), int(r["theta20"]), int(r["dv"]))) == r["slip"]]
    lines = ["## 2. How much torque, how long a ramp?", "",
             "> \"To compensate for the slippage of the stepper motor the following are recommended: 1- Use a stepper "
             "motor which is capable of producing higher torque. 2- Apply ramp inputs instead of step inputs.\" (Ch. VI)",
             "", f"**Method.** Every row of Table V.8, co-simulated as there ({_g(facts['stop_time'])} s, the nonlinear "
             f"arm PlanarArm.fmu); a row slips when a stepper's torque angle exceeds {_g(limit_deg)} deg(el) (the end "
             "of its linear range, Fig. II.2). A run is *saved* when it does not slip and ends within "
             f"{_g(SETTLE_LIMIT_DEG)} deg of its command; it is *lost* when it diverges or does not end there. A "
             "stronger stepper of the same step angle has a stiffness ktau proportional to its holding torque "
             "tau_max (the torque angle ties the rotor's lag to the step angle), and the compensator is designed "
             "anew for it (PolePlacementController's ktau). Each answer is a bisection to "
             f"{_g(100 * TOLERANCE)} % on the sweep engine, its first bracket around a prediction (the torque: the "
             "peak torque of the printed run; the ramp: the torque angle taken as inversely proportional to the "
             "ramp duration, from a first ramp at the rate of the thesis' Fig. V.15). A row that no holding torque "
             f"up to {_g(TORQUE_LIMIT)} N.m, or no ramp up to {_g(RAMP_LIMIT)} s, saves is *not saved*: inf in "
             "slip_remedies.csv.", "",
             f"Our slip column agrees with the printed one in {len(agree)} of {len(remedies)} rows.", ""]
    torque_cells = []
    for r in remedies:
        key = (int(r["theta10"]), int(r["theta20"]), int(r["dv"]))
        torque = r["torque"]
        needed = r["tau_max_needed"]
        torque_cells.append([
            f"{r['theta20']:g}", f"{r['dv']:g}", printed.get(key, "-"), r["slip"], _g(r["peak_torque"]), _g(needed),
            _g(needed / TABLE_II_1.tau_max) if math.isfinite(needed) else "-",
            _g(100 * (needed / r["peak_torque"] - 1.0), 2) if math.isfinite(needed) else "-",
            _g(torque["below"]), _g(torque["answer"]), torque["outcome"], _range_text(r["range"]),
            _range_text(r["answer_range"]), _g(r["travel"])])
    lines += ["A stronger stepper (theta10 = 0; the last three columns: how far, linearised, the elbow may go past "
              "theta20 before the loop is unstable, with the laboratory's stepper and with the torque where the "
              "search ended, and how far the printed step goes: dv plus its overshoot):", ""]
    lines += _table(["theta20", "dv", "slip (printed)", "slip", "peak torque of the step [N.m]",
                     "tau_max needed [N.m]", "x the laboratory's", "over the peak torque [%]", "still slips at [N.m]",
                     "search ended at [N.m]", "there", "elbow range, laboratory's [deg]", "elbow range, at the end [deg]",
                     "travel of the step [deg]"], torque_cells) + [""]
    saved = [r for r in slipping if math.isfinite(r["tau_max_needed"])]
    lost = [r for r in slipping if not math.isfinite(r["tau_max_needed"])]
    found = [r for r in remedies if math.isfinite(r["tau_max_needed"])]
    answer = f"**Answer, torque.** A stronger stepper saves {len(saved)} of the {len(slipping)} rows that slip"
    if saved:
        answer += (f", with {_span([r['tau_max_needed'] for r in saved])} N.m at the joint "
                   f"({_span([r['tau_max_needed'] / TABLE_II_1.tau_max for r in saved])} times the laboratory's "
                   f"{_g(TABLE_II_1.tau_max)} N.m)")
    answer += "."
    if found:
        over = [100 * (r["tau_max_needed"] / r["peak_torque"] - 1.0) for r in found]
        answer += (f" Wherever a torque was found (slipping rows or not) it is {_span([float(_g(v, 2)) for v in over])} % "
                   "over the peak torque of the printed step, as the linear theory says: the design recomputed for "
                   "the stiffer stepper keeps theta(t), and with it the torque the links need, as it was; only the "
                   "stepper's lag behind its field shrinks.")
    lines += [answer]
    if lost:
        lines += [f"It cannot save {len(lost)} ({_names(lost)}, theta20/dv in deg): before the step stops slipping "
                  "the loop is lost, from " + ", ".join(f"{_g(r['torque']['answer'])} N.m ({_row_name(r)})" for r in lost)
                  + " on."]
        shrinks = all(r["answer_range"] is not None and (r["range"] is None or r["answer_range"] < r["range"])
                      for r in lost)
        short = all(r["answer_range"] is not None and r["answer_range"] <= r["travel"] for r in lost)
        if shrinks:
            lines += ["Why: the design recomputed for a stiffer stepper tolerates less travel of the elbow away from the "
                      "angle it was made for (elbow range, linearised: "
                      + ", ".join(f"{_range_text(r['answer_range'])} deg at {_g(r['torque']['answer'])} N.m against "
                                  f"{_range_text(r['range'])} deg for {_row_name(r)}" for r in lost) + ")"
                      + (", less than these steps travel." if short else ".")
                      + (" The rows it saves: " + ", ".join(f"{_row_name(r)} {_range_text(r['answer_range'])}"
                                                             for r in saved) + " deg." if saved else "")]
    ramp_cells = []
    for r in slipping:
        ramp = r["ramp"]
        ramp_cells.append([f"{r['theta20']:g}", f"{r['dv']:g}", _g(r["peak_angle"]), _g(r["ramp_needed"]),
                           _g(ramp["below"]), ramp["outcome"], str(len(ramp["results"]) - 1)])
    lines += ["", "Ramps to the same step, the laboratory's steppers (rows that slip; runs: ramps co-simulated):", ""]
    lines += _table(["theta20", "dv", "largest torque angle of the step [deg(el)]", "ramp needed [s]",
                     "still slips at [s]", "there", "runs"], ramp_cells) + [""]
    saved_ramp = [r for r in slipping if math.isfinite(r["ramp_needed"])]
    lost_ramp = [r for r in slipping if not math.isfinite(r["ramp_needed"])]
    answer = f"**Answer, ramp.** A ramp saves {len(saved_ramp)} of the {len(slipping)} rows that slip"
    if saved_ramp:
        answer += f", lasting {_span([r['ramp_needed'] for r in saved_ramp])} s"
    if lost_ramp:
        answer += f"; {_names(lost_ramp)} cannot be saved by a ramp up to {_g(RAMP_LIMIT)} s"
    answer += "."
    thesis_ramp = facts.get("ramp_printed")
    row = next((r for r in saved_ramp if (r["theta10"], r["theta20"], r["dv"]) == (0.0, 0.0, 50.0)), None)
    if thesis_ramp and row is not None:
        answer += (f" For the 50 deg step at theta20 = 0 it is {_g(row['ramp_needed'])} s: the thesis' ramp of Fig. "
                   f"V.15 ({_g(thesis_ramp['duration'])} s, {_g(thesis_ramp['angle'])} deg(el) as printed) is "
                   + ("just long enough." if thesis_ramp["duration"] >= row["ramp_needed"] else "too short."))
    return lines + [answer, "", "![slip margin](figures/slip_margin_ramp.png)", ""]


def _write_csv(path, columns, rows):
    partial = Path(str(path) + ".partial")
    with open(partial, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([row[name] for name in columns])
    partial.replace(path)


def conclusions(out_dir, fmu_dir, scheduler=None, workers=None, rows=TABLE_V8_CASES, pole_pairs=REAL_POLE_PAIRS,
                stop_time=STOP_TIME, progress=True, retry_failed=False):
    """Answer Chapter VI's questions into ``out_dir`` (conclusions.md, the two CSVs, figures/).

    Parameters
    ----------
    out_dir : path-like
        Also holds the sweep (``sweep/``: every co-simulated case, resumable) and the time series of
        question 1 (``runs/``).
    fmu_dir : path-like
        The built FMUs.
    scheduler : str, optional
        A running Dask scheduler (``tcp://HOST:PORT``); default a local cluster of ``workers``
        processes (default one per core).
    rows : sequence of (theta10, theta20, dv) [deg]
        Table V.8's rows (default all 14).
    pole_pairs : sequence of (float, float)
        The real poles of question 1 [1/s].
    stop_time : float
        Each sweep case's duration [s] (Table V.8: 15).
    progress : bool
        A line per round of cases on standard output.
    retry_failed : bool
        Run the sweep cases stored as failed again (:func:`cosim.thesis.sweep.run_sweep`).

    Returns
    -------
    dict
        ``reduced``, ``remedies``, ``design_rows`` (the tables) and ``elapsed`` [s].

    Raises
    ------
    InputError
        For bad arguments (every problem listed).
    """
    problems = []
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        problems.append(f"workers must be a whole number >= 1; got {workers!r}")
    if not (isinstance(stop_time, (int, float)) and math.isfinite(stop_time) and stop_time > 0):
        problems.append(f"stop_time must be a number > 0 [s]; got {stop_time!r}")
    if not rows:
        problems.append("rows: give at least one (theta10, theta20, dv) row")
    if problems:
        raise InputError(problems)
    from dask.distributed import Client  # optional at import: only the studies need it

    started = time.perf_counter()
    out_dir = Path(out_dir)
    figures = out_dir / "figures"
    for folder in (out_dir / "sweep", out_dir / "runs", figures):
        folder.mkdir(parents=True, exist_ok=True)
    rows = [tuple(float(v) for v in row) for row in rows]
    cluster = local_cluster(workers) if scheduler is None else None  # one cluster for every round
    address = scheduler or cluster.scheduler_address
    client = Client(address)
    evaluated = []
    swept = {"theta2", "step1", "ramp", "tau_max", "design_order"}

    def run(cases, retry=retry_failed):
        evaluated.extend(cases)
        found = run_sweep(cases, out_dir / "sweep", fmu_dir, swept=swept, scheduler=address, progress=False,
                          stop_time=stop_time, retry_failed=retry)
        if progress:
            print(f"  {len(cases)} cases done ({len(dict.fromkeys(evaluated))} in all, "
                  f"{time.perf_counter() - started:.0f} s)", flush=True)
        return found

    try:
        # question 1's time series first: the longest runs (the fastest poles need the smallest steps)
        futures = {}
        for pair in pole_pairs:
            case = reduced_order_case(pair, _comm_step(manipulator_design(0.0, poles=_pole_set(pair)))[0])
            futures[pair] = client.submit(run_case, case, str(fmu_dir), str(out_dir / "runs"), pure=False)
        # the printed rows with the thesis' design and with the fourth-order design
        base_cases = {row: SweepCase(row[0], row[1], row[2], row[2]) for row in rows}
        fourth_cases = {row: SweepCase(row[0], row[1], row[2], row[2], design_order=4) for row in rows}
        base = dict(zip(rows, run(list(base_cases.values()))))
        # the fourth-order design's rows go with the first round of the searches (one barrier less)
        extra = list(fourth_cases.values())
        by_key = {}

        def run_with_extra(cases):
            batch = extra + list(cases)
            extra.clear()
            found = run(batch)
            by_key.update((case.key(), row) for case, row in zip(batch, found))
            return found[len(batch) - len(cases):]
        # the two remedies, every row's bisection advancing together
        searches = {}
        for row in rows:
            searches[("torque", row)] = threshold_search(float(base[row]["max_tau"]) or TABLE_II_1.tau_max,
                                                         {TABLE_II_1.tau_max: base[row]}, TORQUE_LIMIT)
            if base[row]["slip"] == "Y":
                searches[("ramp", row)] = _ramp_search(row, base[row])

        def make_case(name, x):  # the nonlinear arm only: slip and settling are all a search needs
            _, row = name
            if name[0] == "torque":
                return SweepCase(row[0], row[1], row[2], row[2], tau_max=None if x == TABLE_II_1.tau_max else x,
                                 linear=False)
            return SweepCase(row[0], row[1], row[2], row[2], ramp=x, linear=False)

        results = run_searches(searches, make_case, run_with_extra)
        run_with_extra([])  # (if no search ran)
        design_rows = {row: {"sixth": base[row], "fourth": by_key[fourth_cases[row].key()]} for row in rows}
        run(list(dict.fromkeys(evaluated)), retry=False)  # sweep.csv of every case (nothing left to compute)
        runs = {pair: future.result() for pair, future in futures.items()}
    except KeyboardInterrupt:  # every finished case is stored; what the stopping cluster logs is no news
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()

    reduced, panels = reduced_order_rows(runs, pole_pairs)
    design_study = fourth_order_design_study(sorted({row[1] for row in rows}))
    remedies = slip_remedy_rows(rows, base, {row: results[("torque", row)] for row in rows},
                                {row: results[("ramp", row)] for row in rows if ("ramp", row) in results})
    _write_csv(out_dir / "reduced_order.csv", REDUCED_ORDER_COLUMNS, reduced)
    _write_csv(out_dir / "slip_remedies.csv", SLIP_REMEDY_COLUMNS, remedies)
    reduced_order_figure(panels, figures / "reduced_order_steps.png")
    curves = []
    for remedy in remedies:
        if remedy["ramp"] is None:
            continue
        points = sorted((x, float(row["max_dtheta_e"])) for x, row in remedy["ramp"]["results"].items()
                        if math.isfinite(float(row["max_dtheta_e"])))
        curves.append((f"theta20 = {remedy['theta20']:g}, dv = {remedy['dv']:g} deg", [p[0] for p in points],
                       [p[1] for p in points]))
    slip_margin_figure(curves, figures / "slip_margin_ramp.png", limit_deg=math.degrees(SLIP_ANGLE))
    elapsed = time.perf_counter() - started
    printed = {key: row["slip"] for key, row in printed_table_v8().items()}
    quoted = printed_figures().get("fig_V15_max_stepper_angle", {})
    facts = {"stop_time": stop_time, "elapsed": elapsed, "cases": len(dict.fromkeys(evaluated)), "printed": printed,
             "ramp_printed": {"duration": THESIS_RAMP_TIME, "angle": float(quoted["value"])} if quoted else None}
    (out_dir / "conclusions.md").write_text(report_text(reduced, design_study, design_rows, remedies, facts))
    return {"reduced": reduced, "remedies": remedies, "design_rows": design_rows, "elapsed": elapsed}


def _ramp_search(row, base_row):
    """The shortest ramp to the row's step at which it does not slip: a first ramp T1 at the rate of
    the thesis' (50 deg in 0.625 s), with RAMP_CURVE * T1 beside it for the slip-margin figure, then
    :func:`threshold_search` around T1 * angle(T1) / 45 deg(el)."""
    first = _rounded(THESIS_RAMP_TIME * row[2] / 50.0, DEFAULT_COMM_STEP)
    got = yield sorted({first} | {_rounded(first * factor, DEFAULT_COMM_STEP) for factor in RAMP_CURVE})
    angle = float(got[first]["max_dtheta_e"])
    guess = first * angle / math.degrees(SLIP_ANGLE) if math.isfinite(angle) and angle > 0 else first
    known = {0.0: base_row, **got}
    return (yield from threshold_search(guess, known, RAMP_LIMIT, quantum=DEFAULT_COMM_STEP))
