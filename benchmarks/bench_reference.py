"""Cost of the monolithic reference loop, and its reproduction of Table V.8.

Usage::

    python benchmarks/bench_reference.py                 # wall time per simulated second
    python benchmarks/bench_reference.py --table         # + the 14 rows of Table V.8, thesis vs ours
    python benchmarks/bench_reference.py --settling      # + candidate settling-time definitions
    python benchmarks/bench_reference.py --chapter-v     # + the 38 references of armcosim reproduce
    python benchmarks/bench_reference.py --chapter-v --save-runs old.npz    # keep their theta1, theta2, u
    python benchmarks/bench_reference.py --chapter-v --compare-runs old.npz # largest change against those

The timing runs 15 s of the loop at theta = (0, 0) for 10 and 50 deg steps on both joints (output every
10 ms), for the linear and the nonlinear plant, with LSODA (the default), ``repeat`` times each, and
reports the best wall time per simulated second. The design is computed once, outside the timing.

``--chapter-v`` times the references of the Chapter V reproduction (every case of ``armcosim
reproduce`` that has one, run as :func:`cosim.thesis.reproduce.run_case` runs it: output every
``REFERENCE_INTERVAL``, the case's poles and torque model; designs built outside the clock) and gives
their total, best of ``repeat``. ``--save-runs`` stores each case's theta1, theta2, u1, u2 in an ``.npz``
file; ``--compare-runs`` reads such a file (from another version of the code, say) and prints the
largest difference per quantity over all cases.

The package is imported from ``sys.path``: run with ``PYTHONPATH=<checkout>`` to time a checkout
rather than the installed copy.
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


#: Quantities of a reference that ``--save-runs`` keeps and ``--compare-runs`` compares.
COMPARED_FIELDS = ("theta1", "theta2", "u1", "u2")


def chapter_v_references(repeat=3):
    """Wall time of the monolithic references of the Chapter V reproduction (``armcosim reproduce``).

    Parameters
    ----------
    repeat : int
        Runs of the whole set; the best total is reported (and each case's best).

    Returns
    -------
    (list of dict, dict)
        Per case ``name``, ``plant``, ``torque_model``, ``stop_time`` [s], ``wall_s`` (best of
        ``repeat``); and the last run's results by case name (structured arrays of
        :func:`cosim.analysis.reference.simulate_reference`). The best total is the sum of the
        ``wall_s`` of the best repetition.
    """
    from cosim.thesis import reproduce  # the study layer: only for this option

    cases = [case for case in reproduce._study_cases(False, "native") if case.reference]
    prepared = []
    for case in cases:
        theta0 = tuple(math.radians(a) for a in case.theta0_deg)
        design = manipulator_design(theta0[1], poles=case.poles)
        prepared.append((case, theta0, design, ("linear", "saturated")[case.torque_model]))
    best_total, best_walls, results = math.inf, None, {}
    for _ in range(repeat):
        walls = []
        for case, theta0, design, torque_model in prepared:
            start = time.perf_counter()
            results[case.name] = simulate_reference(
                theta0, case.command(), case.stop_time, reproduce.REFERENCE_INTERVAL, plant=case.plant,
                design=design, torque_model=torque_model,
            )
            walls.append(time.perf_counter() - start)
        if sum(walls) < best_total:
            best_total, best_walls = sum(walls), walls
    rows = [
        {"name": case.name, "plant": case.plant, "torque_model": torque_model, "stop_time": case.stop_time,
         "wall_s": wall}
        for (case, _, _, torque_model), wall in zip(prepared, best_walls)
    ]
    return rows, results


def save_runs(path, results):
    """Store :data:`COMPARED_FIELDS` and the time of each result in an ``.npz`` file (keys ``case/field``)."""
    np.savez_compressed(
        path, **{f"{name}/{field}": result[field] for name, result in results.items()
                 for field in ("time",) + COMPARED_FIELDS}
    )


def compare_runs(path, results):
    """Largest difference of each of :data:`COMPARED_FIELDS` per case, between stored runs and ``results``.

    Returns
    -------
    dict
        case -> field -> ``(absolute, largest)``: the largest absolute difference and the stored run's
        largest magnitude of the field (a loop that diverges, as the saturated 50 deg step does, grows
        its u to 1e50 V: its differences mean something relative to that). The times must agree
        exactly and the same cases must be there (``ValueError`` otherwise).
    """
    with np.load(path) as stored:
        names = sorted({key.split("/")[0] for key in stored.files})
        if names != sorted(results):
            raise ValueError(f"{path} holds the cases {names}, this run {sorted(results)}")
        out = {}
        for name in results:
            if not np.array_equal(stored[f"{name}/time"], results[name]["time"]):
                raise ValueError(f"{path}: the output times of {name} differ from this run's")
            out[name] = {
                field: (float(np.max(np.abs(stored[f"{name}/{field}"] - results[name][field]))),
                        float(np.max(np.abs(stored[f"{name}/{field}"]))))
                for field in COMPARED_FIELDS
            }
    return out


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
    parser.add_argument("--chapter-v", action="store_true", help="time the references of armcosim reproduce")
    parser.add_argument("--save-runs", metavar="NPZ", help="with --chapter-v: store theta1, theta2, u of each case")
    parser.add_argument("--compare-runs", metavar="NPZ", help="with --chapter-v: largest change against stored runs")
    args = parser.parse_args(argv)
    if (args.save_runs or args.compare_runs) and not args.chapter_v:
        parser.error("--save-runs and --compare-runs need --chapter-v")

    print(f"monolithic loop, 15 s simulated, output 10 ms, {args.method}, best of {args.repeat}")
    print(f"{'step [deg]':>10} {'plant':>10} {'wall [s]':>9} {'wall per sim. s [ms]':>21}")
    for r in time_loop(repeat=args.repeat, method=args.method):
        print(f"{r['step_deg']:10.0f} {r['plant']:>10} {r['wall_s']:9.3f} {1e3 * r['wall_per_sim_s']:21.2f}")

    if args.chapter_v:
        rows, results = chapter_v_references(repeat=args.repeat)
        total = sum(r["wall_s"] for r in rows)
        print(f"\nreferences of armcosim reproduce: {len(rows)} cases, output every 1 ms, best of {args.repeat}")
        for kind in (("linear", "linear"), ("nonlinear", "linear"), ("nonlinear", "saturated")):
            part = [r for r in rows if (r["plant"], r["torque_model"] if r["plant"] == "nonlinear" else "linear") == kind]
            label = kind[0] if kind[0] == "linear" else f"nonlinear, {kind[1]} torque"
            print(f"{label:>27}: {len(part):2d} cases, {sum(r['wall_s'] for r in part):7.3f} s "
                  f"({sum(r['stop_time'] for r in part):.0f} s simulated)")
        print(f"{'total':>27}: {len(rows):2d} cases, {total:7.3f} s")
        if args.save_runs:
            save_runs(args.save_runs, results)
            print(f"saved theta1, theta2, u1, u2 of {len(results)} cases to {args.save_runs}")
        if args.compare_runs:
            differences = compare_runs(args.compare_runs, results)
            print(f"\nlargest difference from {args.compare_runs}, per case: theta1, theta2 [rad], u1, u2 [V] "
                  "(and the largest |value| where the loop diverges)")
            for name, fields in differences.items():
                cells = " ".join(f"{d:9.2e}" for d, _ in fields.values())
                big = max(largest for _, largest in fields.values())
                note = f"   (diverges: |u| up to {big:.1e} V)" if big > 1e3 else ""
                print(f"{name:>24} {cells}{note}")
            bounded = [f for f in differences.values() if max(largest for _, largest in f.values()) <= 1e3]
            print(f"{'largest, bounded cases':>24} " + " ".join(
                f"{max(f[field][0] for f in bounded):9.2e}" for field in COMPARED_FIELDS))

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
