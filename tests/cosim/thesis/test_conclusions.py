"""``armcosim conclusions``: the study on the FMUs and Dask, its CSVs and its report.

The study runs once, small (one row of Table V.8's kind that slips, one pair of real poles, 2.5 s
cases); its answers are then checked by runs of their own, just inside and just outside each
bisection's answer, and its numbers against independent computations.
"""
import csv
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from controller_fmu import manipulator_design
from cosim.analysis.model_reduction import command_to_angle_loop, minimal_loop, reduce_loop
from cosim.analysis.reference import simulate_reference
from cosim.thesis import conclusions as study
from cosim.thesis.conclusions import REDUCED_ORDER_COLUMNS, SLIP_REMEDY_COLUMNS
from cosim.thesis.conclusions_tables import REDUCED_STEP_DEG, REDUCED_STOP_TIME, pole_set
from cosim.thesis.threshold_search import SAVED, SLIPS, TOLERANCE, outcome
from cosim.thesis.experiments import DEFAULT_COMM_STEP
from cosim.thesis.signals import StepCommand
from cosim.thesis.sweep import SweepCase, sweep_row
from tests.cosim.analysis.test_model_reduction import (
    decoupled_loop_hankel_values,
    hankel_singular_value_tolerances,
    step_deviation_bound,
)
from tests.cosim.thesis.test_conclusions_report import check_every_number_is_accounted_for
from tests.error_bounds import gamma

ROW = (0.0, 0.0, 12.0)  # slips with the laboratory's steppers (peak torque ~5.1 N.m)
PAIR = (-90.0, -80.0)
STOP = 2.5  # s: the 12 deg step is within 1 deg of its command by then


# ----------------------------------------------------------------------------- the study


@pytest.fixture(scope="module")
def answered(fmu_paths, tmp_path_factory):
    out = tmp_path_factory.mktemp("conclusions")
    fmu_dir = Path(fmu_paths["PlanarArm"]).parent
    result = study.conclusions(out, fmu_dir, workers=2, rows=(ROW,), pole_pairs=(PAIR,), stop_time=STOP,
                               progress=False)
    return {"out": out, "fmu_dir": fmu_dir, "result": result}


def _csv(path):
    with open(path, newline="") as handle:
        lines = handle.read().splitlines()
    return lines[0].split(","), list(csv.DictReader(lines))


def _fresh(fmu_dir, **parameters):
    """One run of the row outside the study (no cache): its outcome."""
    return outcome(sweep_row(SweepCase(ROW[0], ROW[1], ROW[2], ROW[2], linear=False, **parameters), fmu_dir, STOP))


def test_the_files_and_their_columns(answered):
    out = answered["out"]
    for name in ("conclusions.md", "reduced_order.csv", "slip_remedies.csv", "figures/reduced_order_steps.png",
                 "figures/slip_margin_ramp.png", "sweep/sweep.csv"):
        assert (out / name).is_file(), name
    header, rows = _csv(out / "reduced_order.csv")
    assert tuple(header) == REDUCED_ORDER_COLUMNS and len(rows) == 1
    header, rows = _csv(out / "slip_remedies.csv")
    assert tuple(header) == SLIP_REMEDY_COLUMNS and len(rows) == 1
    assert rows[0]["slip"] == "Y" and all(math.isfinite(float(rows[0][k])) for k in ("tau_max_needed", "ramp_needed"))


def test_the_holding_torque_answer_from_just_inside_and_just_outside(answered):
    _, (row,) = _csv(answered["out"] / "slip_remedies.csv")
    needed = float(row["tau_max_needed"])
    assert _fresh(answered["fmu_dir"], tau_max=needed) == SAVED
    assert _fresh(answered["fmu_dir"], tau_max=needed * (1 - TOLERANCE)) == SLIPS


def test_the_ramp_answer_from_just_inside_and_just_outside(answered):
    _, (row,) = _csv(answered["out"] / "slip_remedies.csv")
    needed = float(row["ramp_needed"])
    outside = math.floor(needed * (1 - TOLERANCE) / DEFAULT_COMM_STEP) * DEFAULT_COMM_STEP  # on the grid
    assert _fresh(answered["fmu_dir"], ramp=needed) == SAVED
    assert _fresh(answered["fmu_dir"], ramp=outside) == SLIPS


def test_the_holding_torque_is_the_peak_torque_of_the_printed_step(answered):
    """The linear theory's prediction: the design recomputed for a stiffer stepper keeps theta(t) and the
    torque it takes; the search finds it within its tolerance (and the nonlinear arm's few per mille)."""
    remedy = answered["result"]["remedies"][0]
    assert remedy["peak_torque"] <= remedy["tau_max_needed"] <= remedy["peak_torque"] * (1 + 2 * TOLERANCE)


def _modal_step_response(system, times, amplitude):
    """y(t) = C V diag((e^(l t) - 1) / l) V^-1 B a + D a (distinct eigenvalues l): a second route to
    the exact step response, and a bound on its rounding, n gamma(n) kappa(V) ||C|| ||V^-1 B a|| max_t
    |(e^(l t) - 1) / l| (the eigenvectors' backward error through their condition number)."""
    A, B, C, D = (np.asarray(x, dtype=float) for x in (system.A, system.B, system.C, system.D))
    values, vectors = np.linalg.eig(A)
    weights = np.linalg.solve(vectors, B @ amplitude)
    factors = np.expm1(np.outer(times, values)) / values
    response = ((factors * weights) @ (C @ vectors).T).real + D @ amplitude
    n = A.shape[0]
    rounding = n * gamma(n) * np.linalg.cond(vectors) * np.linalg.norm(C, 2) * np.linalg.norm(weights) * np.max(
        np.abs(factors))
    return response, rounding


def test_the_reduced_order_row_against_independent_computations(answered):
    _, (row,) = _csv(answered["out"] / "reduced_order.csv")
    # the Hankel singular values: scipy's Gramians of the decoupled loop, within the Hankel-norm
    # distance of the computed loop to it (tests/cosim/analysis/test_model_reduction.py)
    loop = minimal_loop(command_to_angle_loop((0.0, 0.0), manipulator_design(0.0, poles=pole_set(PAIR))), order=6)
    expected, expected_bounds, exact = decoupled_loop_hankel_values(PAIR)
    tolerance = hankel_singular_value_tolerances(loop, PAIR)
    got = np.array([float(row["hsv_5"]), float(row["hsv_6"])])
    assert np.all(np.abs(got - expected[4:]) <= tolerance + expected_bounds[4:])
    assert np.all(np.abs(got - exact[4:]) <= tolerance)
    # the linear arm: within the L1 bound of the reduction's error system
    fourth = reduce_loop(loop, 4)
    step = math.radians(REDUCED_STEP_DEG)
    assert float(row["max_dev_linear"]) <= step_deviation_bound(loop, fourth, np.array([step, step]))
    # the nonlinear arm: the study's own co-simulation (runs/), against the fourth-order model's step
    # response by a second route (modes) -- the column is what it says, to their rounding ...
    run = np.genfromtxt(answered["out"] / "runs" / "reduced_order_90_80_nonlinear.csv", delimiter=",", names=True)
    theta = np.column_stack([run["theta1"], run["theta2"]])
    y4, rounding = _modal_step_response(fourth, run["time"], np.array([step, step]))
    assert abs(float(row["max_dev_nonlinear"]) - np.max(np.abs(theta - y4))) <= rounding + gamma(2) * np.max(np.abs(theta))
    # ... and the monolithic reference loop (LSODA) departs from the model as the co-simulation does: at
    # the times both have, within the default coupling's accuracy (1e-3 deg for a 10 deg step,
    # tests/cosim/thesis/test_experiments.py), so max |theta - y4| of the two within it too
    reference = simulate_reference((0.0, 0.0), StepCommand((0.0, 0.0), (step, step)), REDUCED_STOP_TIME,
                                   DEFAULT_COMM_STEP, plant="nonlinear", design=manipulator_design(0.0, poles=pole_set(PAIR)))
    index = np.minimum(np.rint(run["time"] / DEFAULT_COMM_STEP).astype(int), reference.size - 1)
    common = np.abs(reference["time"][index] - run["time"]) <= 1e-9
    assert common.sum() >= run.size - 2  # all but the first, refined, steps
    reference_theta = np.column_stack([reference["theta1"], reference["theta2"]])[index[common]]
    coupling = math.radians(1e-3)
    assert np.max(np.abs(theta[common] - reference_theta)) <= coupling
    assert abs(np.max(np.abs(reference_theta - y4[common])) - np.max(np.abs(theta[common] - y4[common]))) <= coupling


def test_a_rerun_computes_nothing_and_writes_the_same_tables(answered, tmp_path):
    out = tmp_path / "again"
    shutil.copytree(answered["out"], out)  # (the other tests read the first run's files)
    cases = sorted((out / "sweep" / "cases").glob("*.json"))
    before = {path: path.stat().st_mtime_ns for path in cases}
    tables = {name: (out / name).read_text() for name in ("reduced_order.csv", "slip_remedies.csv")}
    again = study.conclusions(out, answered["fmu_dir"], workers=1, rows=(ROW,), pole_pairs=(PAIR,), stop_time=STOP,
                              progress=False)
    assert again["reused"] == again["cases"] == len(cases)
    assert answered["result"]["reused"] == 0
    assert sorted((out / "sweep" / "cases").glob("*.json")) == cases
    assert {path: path.stat().st_mtime_ns for path in cases} == before
    assert {name: (out / name).read_text() for name in tables} == tables


# ----------------------------------------------------------------------------- the report


def test_every_number_in_the_report_is_in_its_tables_or_a_setting(answered):
    text = (answered["out"] / "conclusions.md").read_text()
    facts = {"stop_time": STOP, "elapsed": answered["result"]["elapsed"], "cases": 0, "ramp_printed": None}
    facts["cases"] = int(re.search(r"from (\d+) co-simulated cases", text).group(1))
    check_every_number_is_accounted_for(text, facts, rows=1)


def test_the_report_says_what_the_tables_say(answered):
    text = (answered["out"] / "conclusions.md").read_text()
    _, remedies = _csv(answered["out"] / "slip_remedies.csv")
    saved = sum(math.isfinite(float(r["tau_max_needed"])) for r in remedies if r["slip"] == "Y")
    assert f"A stronger stepper saves {saved} of the 1 rows that slip" in text
    assert f"lasting {float(remedies[0]['ramp_needed']):.3g} s" in text
    _, (reduced,) = _csv(answered["out"] / "reduced_order.csv")
    verdict = "Yes" if float(reduced["max_dev_linear"]) <= 0.1 * float(reduced["max_dev_nonlinear"]) else "No"
    assert f"**Answer.** {verdict}." in text
