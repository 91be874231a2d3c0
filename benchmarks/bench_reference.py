"""Cost of the monolithic reference loop, and its reproduction of Table V.8.

Usage::

    python benchmarks/bench_reference.py                 # wall time per simulated second
    python benchmarks/bench_reference.py --table         # + the 14 rows of Table V.8, thesis vs ours
    python benchmarks/bench_reference.py --settling      # + candidate settling-time definitions

The timing runs 15 s of the loop at theta = (0, 0) for 10 and 50 deg steps on both joints (output every
10 ms), for the linear and the nonlinear plant, with LSODA (the default), ``repeat`` times each, and
reports the best wall time per simulated second. The design is computed once, outside the timing.
"""

from __future__ import annotations

import argparse
import csv
import math
import time

import numpy as np

from controller_fmu import manipulator_design
from cosim.thesis import metrics
from cosim.thesis.printed import THESIS_DATA
from cosim.analysis.reference import simulate_reference
from cosim.thesis.signals import step_command_deg

TABLE_V8 = THESIS_DATA / "table_V8.csv"

#: Candidate settling bands compared with Table V.8 (--settling).
CANDIDATE_BANDS = {
    "5 % of step": metrics.SettlingBand(relative=0.05),
    "2 % of step": metrics.SettlingBand(relative=0.02),
    "1 % of step": metrics.SettlingBand(relative=0.01),
    "0.6 % of step": metrics.SettlingBand(relative=0.006),
    "0.5 % of step": metrics.SettlingBand(relative=0.005),
    "0.3 % of step": metrics.SettlingBand(relative=0.003),
    "0.1 deg": metrics.SettlingBand(absolute=math.radians(0.1)),
    "0.2 deg": metrics.SettlingBand(absolute=math.radians(0.2)),
}


def time_loop(stop_time=15.0, output_interval=0.01, repeat=3, method="LSODA"):
    """Best wall time per simulated second for 10 and 50 deg steps, linear and nonlinear plant.

    Parameters
    ----------
    stop_time : float
        Simulated time [s].
    output_interval : float
        [s].
    repeat : int
        Runs per case; the best is reported.
    method : str
        solve_ivp method.

    Returns
    -------
    list of dict
        ``step_deg``, ``plant``, ``wall_s``, ``wall_per_sim_s``.
    """
    design = manipulator_design(0.0)
    rows = []
    for step in (10.0, 50.0):
        command = step_command_deg((0.0, 0.0), step)
        for plant in ("linear", "nonlinear"):
            best = math.inf
            for _ in range(repeat):
                start = time.perf_counter()
                simulate_reference(
                    (0.0, 0.0), command, stop_time, output_interval, plant=plant, design=design, method=method
                )
                best = min(best, time.perf_counter() - start)
            rows.append({"step_deg": step, "plant": plant, "wall_s": best, "wall_per_sim_s": best / stop_time})
    return rows


def table_v8(stop_time=30.0, output_interval=5e-4, band=metrics.SETTLING_BAND, bands=None):
    """Every row of Table V.8 (cosim/thesis/data/table_V8.csv) recomputed with the monolithic loop.

    Parameters
    ----------
    stop_time, output_interval : float
        [s]. 0.5 ms resolves the torque peak 5.7 ms after the step.
    band : metrics.SettlingBand
        Settling definition for the main table.
    bands : dict, optional
        Further settling bands to evaluate (name -> SettlingBand).

    Returns
    -------
    list of (dict, dict, dict)
        The thesis' row (strings from the CSV), ours (:func:`cosim.thesis.metrics.table_v8_row`), and the
        linear/nonlinear settling times for each of ``bands``.
    """
    with open(TABLE_V8, newline="") as handle:
        thesis_rows = list(csv.DictReader(handle))
    out = []
    designs = {}
    for row in thesis_rows:
        theta = (float(row["theta10"]), float(row["theta20"]))
        if theta[1] not in designs:
            designs[theta[1]] = manipulator_design(math.radians(theta[1]))
        command = step_command_deg(theta, float(row["dv"]))
        theta0 = tuple(np.radians(theta))
        runs = {
            plant: simulate_reference(
                theta0, command, stop_time, output_interval, plant=plant, design=designs[theta[1]]
            )
            for plant in ("linear", "nonlinear")
        }
        ours = metrics.table_v8_row(runs["linear"], runs["nonlinear"], command.initial, command.target, band=band)
        extra = {
            name: (
                metrics.response_settling_time(runs["linear"], command.initial, command.target, b),
                metrics.response_settling_time(runs["nonlinear"], command.initial, command.target, b),
            )
            for name, b in (bands or {}).items()
        }
        out.append((row, ours, extra))
    return out


def main(argv=None):
    """Command line entry point (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--method", default="LSODA", choices=("LSODA", "Radau", "BDF"))
    parser.add_argument("--table", action="store_true", help="recompute Table V.8")
    parser.add_argument("--settling", action="store_true", help="compare settling-time definitions")
    args = parser.parse_args(argv)

    print(f"monolithic loop, 15 s simulated, output 10 ms, {args.method}, best of {args.repeat}")
    print(f"{'step [deg]':>10} {'plant':>10} {'wall [s]':>9} {'wall per sim. s [ms]':>21}")
    for r in time_loop(repeat=args.repeat, method=args.method):
        print(f"{r['step_deg']:10.0f} {r['plant']:>10} {r['wall_s']:9.3f} {1e3 * r['wall_per_sim_s']:21.2f}")

    if args.table or args.settling:
        rows = table_v8(bands=CANDIDATE_BANDS if args.settling else None)
    if args.table:
        print(f"\nTable V.8, thesis / ours (settling band: {metrics.SETTLING_BAND.describe()}; max err: "
              "nonlinear - linear, thesis prints magnitudes)")
        print(f"{'th10':>4} {'th20':>5} {'dv':>3} | {'L.PO':>11} {'L.ST':>11} | {'NL.PO':>12} {'NL.ST':>12} | "
              f"{'max err':>14} | {'slip':>5} | {'el. angle':>9}")
        for row, ours, _ in rows:
            print(
                f"{row['theta10']:>4} {row['theta20']:>5} {row['dv']:>3} | "
                f"{float(row['lin_po']):4.2g}/{ours['lin_po_deg']:6.3f} {float(row['lin_st']):4.2g}/{ours['lin_st_s']:6.2f} | "
                f"{float(row['nl_po']):4.2g}/{ours['nl_po_deg']:7.2f} {float(row['nl_st']):4.3g}/{ours['nl_st_s']:7.2f} | "
                f"{float(row['max_err']):5.3g}/{ours['max_err_deg']:8.3f} | {row['slip']:>2}/{ours['slip']:<2} | "
                f"{ours['max_el_angle_deg']:9.1f}"
            )
    if args.settling:
        print("\nsettling-time candidates: linear time of each row; nonlinear ours - thesis over 14 rows")
        thesis_nl = np.array([float(row["nl_st"]) for row, _, _ in rows])
        thesis_lin = np.array([float(row["lin_st"]) for row, _, _ in rows])
        for name in CANDIDATE_BANDS:
            lin = np.array([extra[name][0] for _, _, extra in rows])
            nl = np.array([extra[name][1] for _, _, extra in rows])
            d = nl - thesis_nl
            print(
                f"{name:>14}: linear {np.min(lin):.2f}-{np.max(lin):.2f} s (RMS vs 2.5: "
                f"{np.sqrt(np.mean((lin - thesis_lin) ** 2)):.2f}); nonlinear RMS {np.sqrt(np.mean(d ** 2)):.2f} s, "
                f"mean {np.mean(d):+.2f} s, max |.| {np.max(np.abs(d)):.2f} s"
            )


if __name__ == "__main__":
    main()
