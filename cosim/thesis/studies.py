"""Two studies on the sweep engine, each with its report: the operating envelope of the linear design,
and its robustness to a payload (the thesis' Ch. VI recommendation).

* :func:`envelope_study` -- theta20 against the step size at theta10 = 0: maps of the nonlinear
  overshoot, settling time, linear/nonlinear error and slip, and where the linear design stops being
  good enough.
* :func:`payload_study` -- a point mass at the tip that the design does not know: stability and
  overshoot against payload and theta20, and the payload at which the linearised loop goes unstable
  (the roots of the loop of the arm with the payload under the compensator designed without it).
"""
import math
from pathlib import Path

import numpy as np

from controller_fmu import manipulator_design
from cosim.analysis.linear_loop import linear_closed_loop
from plant_fmu.parameters import TABLE_II_1

from .figures import map_figure, payload_figure
from .sweep import run_sweep, sweep_cases

__all__ = [
    "ENVELOPE_THETA2",
    "ENVELOPE_STEPS",
    "PAYLOADS",
    "PAYLOAD_THETA2",
    "envelope_study",
    "payload_study",
    "unstable_payload",
    "loop_margin",
]

ENVELOPE_THETA2 = tuple(float(a) for a in range(-180, 181, 30))
ENVELOPE_STEPS = tuple(float(s) for s in range(5, 61, 5))
PAYLOADS = (0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 3.0)
PAYLOAD_THETA2 = (-90.0, -45.0, 0.0, 45.0, 90.0, 135.0)
#: "Good enough": no slip, and the nonlinear response within this of the linear one [deg].
GOOD_ENOUGH_ERROR_DEG = 1.0


def _run_study(cases, swept, out_dir, fmu_dir, **options):
    """The sweep of a study into ``out_dir`` (:func:`cosim.thesis.sweep.run_sweep`), and its figures folder.

    Returns
    -------
    rows : list of dict
    figures : pathlib.Path
        ``out_dir/figures``, created.
    """
    rows = run_sweep(cases, out_dir, fmu_dir, swept=swept, **options)
    figures = out_dir / "figures"
    figures.mkdir(exist_ok=True)
    return rows, figures


def envelope_study(out_dir, fmu_dir, theta2=ENVELOPE_THETA2, steps=ENVELOPE_STEPS, scheduler=None, workers=None,
                   stop_time=15.0, retry_failed=False):
    """Sweep theta20 x step at theta10 = 0 and write ``out_dir/envelope.md`` with its maps.

    ``retry_failed``: run the cases recorded as failed again (:func:`cosim.thesis.sweep.run_sweep`).

    Returns
    -------
    list of dict
        The sweep's rows.
    """
    out_dir = Path(out_dir)
    rows, figures = _run_study(sweep_cases(theta2=tuple(theta2), step1=tuple(steps)), {"theta2", "step1"}, out_dir,
                               fmu_dir, scheduler=scheduler, workers=workers, stop_time=stop_time,
                               retry_failed=retry_failed)
    theta2 = sorted({row["theta2"] for row in rows})
    steps = sorted({row["step1"] for row in rows})
    grids = {}
    for field in ("nl_po", "nl_st", "max_err", "slip"):
        grid = np.full((len(steps), len(theta2)), np.nan)
        for row in rows:
            value = row[field]
            if field == "slip":
                value = {"Y": 1.0, "N": 0.0}.get(value, math.nan)
            grid[steps.index(row["step1"]), theta2.index(row["theta2"])] = float(value)
        grids[field] = grid
    titles = {"nl_po": "nonlinear peak overshoot [deg]", "nl_st": "nonlinear settling time [s]",
              "max_err": "max |nonlinear - linear| [deg]", "slip": "stepper slips (1) or not (0)"}
    for field, grid in grids.items():
        map_figure(grid, theta2, steps, figures / f"envelope_{field}.png", titles[field])
    lines = [
        "# The operating envelope of the linear design",
        "",
        f"theta10 = 0, steps of both joints, {len(rows)} cases (sweep.csv), each the linear and the nonlinear arm",
        "under the continuous compensator designed at theta20 (Table V.8's definitions).",
        "",
        f"*Good enough* here: no slip and the nonlinear response within {GOOD_ENOUGH_ERROR_DEG:g} deg of the linear",
        "model's. The largest step that is good enough, per theta20:",
        "",
        "| theta20 [deg] | largest good step [deg] | first step that slips [deg] | unstable cases |",
        "| --- | --- | --- | --- |",
    ]
    for column, angle in enumerate(theta2):
        column_rows = sorted((row for row in rows if row["theta2"] == angle), key=lambda row: row["step1"])
        good = [row["step1"] for row in column_rows
                if row["slip"] == "N" and row["stable"] == "Y" and float(row["max_err"]) <= GOOD_ENOUGH_ERROR_DEG]
        slips = [row["step1"] for row in column_rows if row["slip"] == "Y"]
        unstable = [row["step1"] for row in column_rows if row["stable"] != "Y"]
        lines.append(f"| {angle:g} | {max(good) if good else '-'} | {min(slips) if slips else '-'} | "
                     f"{', '.join(f'{s:g}' for s in unstable) or '-'} |")
    lines += [""] + [f"![{titles[f]}](figures/envelope_{f}.png)" for f in grids] + [""]
    (out_dir / "envelope.md").write_text("\n".join(lines) + "\n")
    return rows


def loop_margin(theta2_eq, payload, params=TABLE_II_1):
    """The largest real part [1/s] of the poles of the linearised loop: the arm with ``payload`` at
    (0, theta2_eq) under the compensator designed for the arm without it; the loop is stable iff < 0."""
    design = manipulator_design(theta2_eq, params=params)
    loop = linear_closed_loop((0.0, theta2_eq), design, params.replace(payload=payload))
    return float(np.max(loop.poles().real))


def unstable_payload(theta2_eq, limit=None, tolerance=1e-3, params=TABLE_II_1):
    """The smallest payload [kg] at which the linearised loop at theta2_eq goes unstable (bisection), or
    None if it stays stable up to ``limit`` (default: the largest payload the arm takes,
    ``params.max_payload``).

    The plant is the arm with the payload linearised at (0, theta2_eq); the compensator is designed
    for the arm without it (:func:`controller_fmu.manipulator_design`).
    """
    def stable(mass):
        return loop_margin(theta2_eq, mass, params) < 0.0

    limit = params.max_payload if limit is None else limit
    if stable(limit):
        return None
    low, high = 0.0, limit
    while high - low > tolerance * max(1.0, high):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if stable(middle) else (low, middle)
    return high


def payload_study(out_dir, fmu_dir, payloads=PAYLOADS, theta2=PAYLOAD_THETA2, step=10.0, scheduler=None,
                  workers=None, stop_time=15.0, retry_failed=False):
    """Sweep payload x theta20 (10 deg step at theta10 = 0) and write ``out_dir/payload.md``.

    ``retry_failed``: run the cases recorded as failed again (:func:`cosim.thesis.sweep.run_sweep`).

    Returns
    -------
    list of dict
        The sweep's rows.
    """
    out_dir = Path(out_dir)
    cases = sweep_cases(theta2=tuple(theta2), step1=(float(step),), payload=tuple(payloads))
    rows, figures = _run_study(cases, {"theta2", "payload"}, out_dir, fmu_dir, scheduler=scheduler, workers=workers,
                               stop_time=stop_time, retry_failed=retry_failed)
    thresholds = {angle: unstable_payload(math.radians(angle)) for angle in sorted({r["theta2"] for r in rows})}
    payload_figure(rows, figures / "payload_overshoot.png", "nl_po", "nonlinear peak overshoot [deg]")
    payload_figure(rows, figures / "payload_settling.png", "nl_st", "nonlinear settling time [s]")
    lines = [
        "# Payload robustness",
        "",
        "A point mass at the tip of link 2 that the design does not know (the compensator of Ch. IV for the",
        f"bare arm), {step:g} deg step of both joints at theta10 = 0, {len(rows)} cases (sweep.csv).",
        "",
        "The payload at which the linearised loop goes unstable (the largest real part of its poles crosses",
        f"zero; bisection up to {TABLE_II_1.max_payload:g} kg, the largest payload the arm model takes):",
        "",
        "| theta20 [deg] | unstable from [kg] |",
        "| --- | --- |",
    ]
    for angle, mass in thresholds.items():
        lines.append(f"| {angle:g} | {f'stable up to {TABLE_II_1.max_payload:g}' if mass is None else f'{mass:.3g}'} |")
    lines += ["", "The co-simulated loops (linear and nonlinear arm with the payload); `margin` is the largest real part",
              "of the linearised loop's poles [1/s] (stable when negative):", "",
              "| theta20 [deg] | payload [kg] | margin [1/s] | nl PO [deg] | nl ST [s] | max err [deg] | slip | stable |",
              "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in sorted(rows, key=lambda r: (r["theta2"], r["payload"])):
        margin = loop_margin(math.radians(row["theta2"]), row["payload"])
        lines.append(f"| {row['theta2']:g} | {row['payload']:g} | {margin:+.3f} | {row['nl_po']} | {row['nl_st']} | "
                     f"{row['max_err']} | {row['slip']} | {row['stable']}"
                     f"{' (' + row['reason'] + ')' if row['reason'] else ''} |")
    lines += ["", "![overshoot](figures/payload_overshoot.png)", "", "![settling](figures/payload_settling.png)", ""]
    (out_dir / "payload.md").write_text("\n".join(lines) + "\n")
    return rows
