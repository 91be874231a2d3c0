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

This module runs the study (:func:`conclusions`) and writes its files; the tables' computations are
in :mod:`cosim.thesis.conclusions_tables`, the bisection in :mod:`cosim.thesis.threshold_search`, the
report in :mod:`cosim.thesis.conclusions_report`. Their public names are importable from here too.
"""
import csv
import logging
import math
import time
from pathlib import Path

from controller_fmu import manipulator_design
from cosim.errors import InputError
from plant_fmu.dynamics import SLIP_ANGLE
from plant_fmu.parameters import TABLE_II_1

from .cases import STOP_TIME, TABLE_V8_CASES
from .conclusions_report import report_constants, report_text
from .conclusions_tables import (
    NOT_SAVED,
    RAMP_LIMIT,
    REAL_POLE_PAIRS,
    REDUCED_ORDER_COLUMNS,
    SLIP_REMEDY_COLUMNS,
    TORQUE_LIMIT,
    communication_step,
    elbow_range,
    fourth_order_design_study,
    pole_set,
    ramp_search,
    reduced_order_case,
    reduced_order_rows,
    slip_remedy_rows,
)
from .figures import reduced_order_figure, slip_margin_figure
from .printed import printed_figures, printed_table_v8
from .reproduce import run_case
from .signals import THESIS_RAMP_TIME
from .sweep import SweepCase, local_cluster, run_sweep
from .threshold_search import FAILED, SAVED, SLIPS, TOLERANCE, UNSTABLE, outcome, run_searches, threshold_search

__all__ = [
    "REAL_POLE_PAIRS",
    "QUICK_ROWS",
    "QUICK_POLE_PAIRS",
    "REDUCED_ORDER_COLUMNS",
    "SLIP_REMEDY_COLUMNS",
    "TOLERANCE",
    "TORQUE_LIMIT",
    "RAMP_LIMIT",
    "NOT_SAVED",
    "SAVED",
    "SLIPS",
    "UNSTABLE",
    "FAILED",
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

#: ``armcosim conclusions --quick``: two rows (one that slips) and one pair of real poles.
QUICK_ROWS = ((0, 0, 10), (0, 0, 30))
QUICK_POLE_PAIRS = ((-90.0, -80.0),)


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
        ``reduced``, ``remedies``, ``design_rows`` (the tables), ``elapsed`` [s], ``cases`` (sweep cases
        the study needed) and ``reused`` (how many of them an earlier run on ``out_dir`` had stored).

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

    cases_dir = out_dir / "sweep" / "cases"
    stored_before = {path.name: path.stat().st_mtime_ns for path in cases_dir.glob("*.json")}  # an earlier run's
    reused = set()

    def run(cases, retry=retry_failed, report=progress):
        evaluated.extend(cases)
        found = run_sweep(cases, out_dir / "sweep", fmu_dir, swept=swept, scheduler=address, progress=False,
                          stop_time=stop_time, retry_failed=retry)
        keys = list(dict.fromkeys(case.key() for case in cases))
        kept = [key for key in keys if f"{key}.json" in stored_before
                and (cases_dir / f"{key}.json").stat().st_mtime_ns == stored_before[f"{key}.json"]]
        reused.update(kept)
        if report:
            print(f"  {len(keys)} cases done, {len(kept)} of them stored by an earlier run and reused "
                  f"({len(dict.fromkeys(evaluated))} in all, {time.perf_counter() - started:.0f} s)", flush=True)
        return found

    try:
        # question 1's time series first: the longest runs (the fastest poles need the smallest steps)
        futures = {}
        for pair in pole_pairs:
            case = reduced_order_case(pair, communication_step(manipulator_design(0.0, poles=pole_set(pair)))[0])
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
                searches[("ramp", row)] = ramp_search(row, base[row])

        def make_case(name, x):  # the nonlinear arm only: slip and settling are all a search needs
            _, row = name
            if name[0] == "torque":
                return SweepCase(row[0], row[1], row[2], row[2], tau_max=None if x == TABLE_II_1.tau_max else x,
                                 linear=False)
            return SweepCase(row[0], row[1], row[2], row[2], ramp=x, linear=False)

        results = run_searches(searches, make_case, run_with_extra)
        run_with_extra([])  # (if no search ran)
        design_rows = {row: {"sixth": base[row], "fourth": by_key[fourth_cases[row].key()]} for row in rows}
        run(list(dict.fromkeys(evaluated)), retry=False, report=False)  # sweep.csv of every case (nothing to compute)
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
    return {"reduced": reduced, "remedies": remedies, "design_rows": design_rows, "elapsed": elapsed,
            "cases": facts["cases"], "reused": len(reused)}
