"""``armcosim conclusions``: the searches, the study on the FMUs and Dask, its CSVs and its report.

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

from controller_fmu import THESIS_POLES, manipulator_design
from cosim.analysis.model_reduction import command_to_angle_loop, minimal_loop, reduce_loop, step_response
from cosim.analysis.reference import simulate_reference
from cosim.thesis import conclusions as study
from cosim.thesis.conclusions import (
    FAILED,
    REDUCED_ORDER_COLUMNS,
    SAVED,
    SLIP_REMEDY_COLUMNS,
    SLIPS,
    TOLERANCE,
    UNSTABLE,
    outcome,
    report_constants,
    report_text,
    run_searches,
    threshold_search,
)
from cosim.thesis.experiments import DEFAULT_COMM_STEP
from cosim.thesis.signals import StepCommand
from cosim.thesis.sweep import SweepCase, sweep_row
from tests.cosim.analysis.test_model_reduction import channel_hankel_singular_values

ROW = (0.0, 0.0, 12.0)  # slips with the laboratory's steppers (peak torque ~5.1 N.m)
PAIR = (-90.0, -80.0)
STOP = 2.5  # s: the 12 deg step is within 1 deg of its command by then


# ----------------------------------------------------------------------------- the search alone


def _drive(search, evaluate):
    """Run a threshold_search against a stand-in for the co-simulation; return its result and the x run."""
    tried = []
    points = next(search)
    try:
        while True:
            tried += points
            points = search.send({x: evaluate(x) for x in points})
    except StopIteration as stop:
        return stop.value, tried


def _row(kind):
    return {SAVED: {"stable": "Y", "slip": "N"}, SLIPS: {"stable": "Y", "slip": "Y"},
            UNSTABLE: {"stable": "N", "slip": "-", "reason": "ends 3 deg from its command at t = 15 s"},
            FAILED: {"stable": "N", "slip": "-", "reason": "linear arm: breakpoint 0.1 s is not on the grid"}}[kind]


@pytest.mark.parametrize("guess", [1.0, 3.2, 3.4, 50.0])
def test_the_search_closes_on_the_threshold_to_its_tolerance(guess):
    threshold = 3.3
    result, tried = _drive(threshold_search(guess, {}, 100.0), lambda x: _row(SLIPS if x < threshold else SAVED))
    assert result["outcome"] == SAVED
    assert threshold <= result["answer"] and result["below"] < threshold
    assert result["answer"] - result["below"] <= TOLERANCE * result["answer"]
    assert len(tried) <= 40


def test_a_loop_lost_before_the_slip_stops_is_reported_as_lost():
    result, _ = _drive(threshold_search(5.0, {3.0: _row(SLIPS)}, 100.0),
                       lambda x: _row(SLIPS if x < 4.0 else UNSTABLE))
    assert result["outcome"] == UNSTABLE and 4.0 <= result["answer"] <= 4.0 / (1 - TOLERANCE)


def test_a_narrow_window_between_slip_and_loss_is_found():
    result, _ = _drive(threshold_search(3.0, {}, 100.0),
                       lambda x: _row(SLIPS if x < 3.3 else SAVED if x < 3.5 else UNSTABLE))
    assert result["outcome"] == SAVED and 3.3 <= result["answer"] < 3.5


def test_the_bracket_has_limits():
    result, tried = _drive(threshold_search(5.0, {}, 20.0), lambda x: _row(SLIPS))
    assert result["outcome"] == SLIPS and result["answer"] is None and max(tried) == 20.0
    result, _ = _drive(threshold_search(5.0, {}, 20.0), lambda x: _row(SAVED))  # nothing slips: down to the floor
    assert result["outcome"] == SAVED and result["below"] is None and result["answer"] <= 20.0 * study.FLOOR * 1.0001


def test_a_grid_and_a_failed_case():
    result, tried = _drive(threshold_search(0.3, {0.0: _row(SLIPS)}, 10.0, quantum=5e-4),
                           lambda x: _row(SLIPS if x < 0.2873 else SAVED))
    assert all(abs(x / 5e-4 - round(x / 5e-4)) < 1e-9 for x in tried)
    assert 0.2873 <= result["answer"] <= 0.2873 + 5e-4 + TOLERANCE * result["answer"]
    result, _ = _drive(threshold_search(0.3, {}, 10.0), lambda x: _row(FAILED))
    assert result["outcome"] == FAILED and "grid" in result["reason"]


class _Case(tuple):
    """A stand-in for SweepCase: (threshold, x) with a key."""

    def key(self):
        return repr(tuple(self))


def test_searches_advance_together_one_batch_per_round():
    batches = []

    def run(cases):
        batches.append(list(cases))
        return [_row(SLIPS if case[1] < case[0] else SAVED) for case in cases]

    searches = {threshold: threshold_search(threshold * 1.3, {}, 100.0) for threshold in (2.0, 7.0)}
    results = run_searches(searches, lambda name, x: _Case((name, x)), run)
    assert 2.0 <= results[2.0]["answer"] < 2.0 / (1 - TOLERANCE) and 7.0 <= results[7.0]["answer"] < 7.0 / (1 - TOLERANCE)
    assert len(batches[0]) == 4  # the first round: both searches' two probes together
    alone = [len(_drive(threshold_search(t * 1.3, {}, 100.0), lambda x, t=t: _row(SLIPS if x < t else SAVED))[1])
             for t in (2.0, 7.0)]
    assert sum(len(batch) for batch in batches) == sum(alone)  # nothing run twice
    assert len(batches) < sum(alone) / 2  # ... and in rounds shared by both


def test_outcome_reads_a_sweep_row():
    assert [outcome(_row(kind)) for kind in (SAVED, SLIPS, UNSTABLE, FAILED)] == [SAVED, SLIPS, UNSTABLE, FAILED]
    diverged = {"stable": "N", "slip": "-", "reason": "nonlinear arm: plant: fmi2DoStep(t = 1.5 s) returned fmi2Fatal"}
    assert outcome(diverged) == UNSTABLE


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


def test_the_reduced_order_row_against_independent_computations(answered):
    _, (row,) = _csv(answered["out"] / "reduced_order.csv")
    poles = list(THESIS_POLES)
    poles[2], poles[5] = PAIR
    expected = np.sort(np.concatenate([channel_hankel_singular_values(poles[:3]),
                                       channel_hankel_singular_values(poles[3:])]))[::-1]
    np.testing.assert_allclose([float(row["hsv_5"]), float(row["hsv_6"])], expected[4:], rtol=1e-7)
    step = math.radians(study.REDUCED_STEP_DEG)
    # balanced reduction's bound, per input, over the two inputs
    assert float(row["max_dev_linear"]) <= 2 * 2 * (expected[4] + expected[5]) * step
    # the nonlinear arm: the monolithic reference loop (LSODA) instead of the co-simulation
    design = manipulator_design(0.0, poles=poles)
    reference = simulate_reference((0.0, 0.0), StepCommand((0.0, 0.0), (step, step)), study.REDUCED_STOP_TIME, 1e-3,
                                   plant="nonlinear", design=design)
    fourth = reduce_loop(minimal_loop(command_to_angle_loop((0.0, 0.0), design), order=6), 4)
    deviation = np.column_stack([reference["theta1"], reference["theta2"]]) - step_response(
        fourth, reference["time"], [step, step])
    assert float(row["max_dev_nonlinear"]) == pytest.approx(np.max(np.abs(deviation)), rel=1e-3)


def test_a_rerun_computes_nothing_and_writes_the_same_tables(answered, tmp_path):
    out = tmp_path / "again"
    shutil.copytree(answered["out"], out)  # (the other tests read the first run's files)
    cases = sorted((out / "sweep" / "cases").glob("*.json"))
    before = {path: path.stat().st_mtime_ns for path in cases}
    tables = {name: (out / name).read_text() for name in ("reduced_order.csv", "slip_remedies.csv")}
    study.conclusions(out, answered["fmu_dir"], workers=1, rows=(ROW,), pole_pairs=(PAIR,), stop_time=STOP,
                      progress=False)
    assert sorted((out / "sweep" / "cases").glob("*.json")) == cases
    assert {path: path.stat().st_mtime_ns for path in cases} == before
    assert {name: (out / name).read_text() for name in tables} == tables


# ----------------------------------------------------------------------------- the report

NUMBER = re.compile(r"(?<![\w.^/])-?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")
REFERENCE = re.compile(r"\b(?:Fig\.|Figure|Table|Tables|Eq\.|Ch\.|Section)\s+[IVX]+\.\d+|\b[IVX]+\.\d+|^#+ \d+\.")


def _prose_numbers(text):
    """Number tokens of the text outside tables, quotes, images and references to the thesis."""
    found = []
    for line in text.splitlines():
        if line.startswith(("|", ">", "!")):
            continue
        found += NUMBER.findall(REFERENCE.sub(" ", line))
    return found


def _table_numbers(text):
    return {token for line in text.splitlines() if line.startswith("|") for token in NUMBER.findall(line)}


def _check_every_number_is_accounted_for(text, facts, rows):
    allowed = _table_numbers(text) | report_constants(facts) | {str(k) for k in range(rows + 1)} | {"1", "2"}
    stray = [token for token in _prose_numbers(text) if token not in allowed]
    assert not stray, stray


def test_every_number_in_the_report_is_in_its_tables_or_a_setting(answered):
    text = (answered["out"] / "conclusions.md").read_text()
    facts = {"stop_time": STOP, "elapsed": answered["result"]["elapsed"], "cases": 0, "ramp_printed": None}
    facts["cases"] = int(re.search(r"from (\d+) co-simulated cases", text).group(1))
    _check_every_number_is_accounted_for(text, facts, rows=1)


def test_the_report_says_what_the_tables_say(answered):
    text = (answered["out"] / "conclusions.md").read_text()
    _, remedies = _csv(answered["out"] / "slip_remedies.csv")
    saved = sum(math.isfinite(float(r["tau_max_needed"])) for r in remedies if r["slip"] == "Y")
    assert f"A stronger stepper saves {saved} of the 1 rows that slip" in text
    assert f"lasting {float(remedies[0]['ramp_needed']):.3g} s" in text
    _, (reduced,) = _csv(answered["out"] / "reduced_order.csv")
    verdict = "Yes" if float(reduced["max_dev_linear"]) <= 0.1 * float(reduced["max_dev_nonlinear"]) else "No"
    assert f"**Answer.** {verdict}." in text


def _synthetic():
    """Tables of invented numbers that take the report's other branches: a thesis pair that is not
    good enough, a row a stronger stepper loses, a row no ramp saves."""
    reduced = [{"real_pole_1": p1, "real_pole_2": p2, "hsv_5": h5, "hsv_6": h6, "hsv": [0.6, 0.5, 0.12, h4, h5, h6],
                "max_dev_linear": lin, "max_dev_nonlinear": nl, "peak_torque": tau, "peak_angle": angle,
                "comm_step": 5e-4, "limit": 1e-3, "failure": None}
               for p1, p2, h4, h5, h6, lin, nl, tau, angle in ((-90.0, -80.0, 0.111, 7.1e-4, 5.3e-4, 3.7e-3, 0.0123, 3.33, 34.4),
                                                               (-900.0, -800.0, 0.107, 8.9e-6, 7.7e-6, 9.1e-4, 0.0047, 4.77, 49.1))]
    design_study = {"model": {"slow": {"frequency": 22.2, "damping": 0.0031, "shape": 0.29, "link": 1},
                              "fast": {"frequency": 123.0, "damping": 0.017, "shape": -0.41, "link": 2}},
                    "loops": {0.0: {"margin": -0.41, "frequency": 117.0, "damping": 0.0071}}}
    six = {"nl_po": 0.011, "nl_st": 2.47, "max_err": 0.131, "slip": "N", "stable": "Y"}
    four = {"nl_po": 0.77, "nl_st": 7.71, "max_err": 0.29, "slip": "Y", "stable": "Y"}
    design_rows = {(0.0, 0.0, 10.0): {"sixth": six, "fourth": four},
                   (0.0, 0.0, 30.0): {"sixth": dict(six, slip="Y"), "fourth": dict(four, stable="N", nl_st=math.inf)}}
    torque_saved = {"answer": 5.55, "below": 5.51, "outcome": SAVED, "results": {}}
    torque_lost = {"answer": 9.87, "below": 9.81, "outcome": UNSTABLE, "results": {}}
    ramp_saved = {"answer": 0.1115, "below": 0.111, "outcome": SAVED, "results": {0.0: {}, 0.1: {}, 0.1115: {}}}
    ramp_lost = {"answer": None, "below": 10.0, "outcome": SLIPS, "results": {0.0: {}, 10.0: {}}}
    remedies = [
        {"theta10": 0.0, "theta20": 0.0, "dv": 12.0, "slip": "Y", "tau_max_needed": 5.55, "ramp_needed": 0.1115,
         "torque": torque_saved, "ramp": ramp_saved, "peak_torque": 5.47, "peak_angle": 57.3, "travel": 12.2,
         "range": 61.0, "answer_range": 53.0},
        {"theta10": 0.0, "theta20": 0.0, "dv": 30.0, "slip": "Y", "tau_max_needed": math.inf, "ramp_needed": math.inf,
         "torque": torque_lost, "ramp": ramp_lost, "peak_torque": 12.9, "peak_angle": 135.5, "travel": 31.7,
         "range": 61.0, "answer_range": 31.0},
    ]
    facts = {"stop_time": 15.0, "elapsed": 123.4, "cases": 77, "printed": {(0, 0, 12): "Y", (0, 0, 30): "Y"},
             "ramp_printed": {"duration": 0.625, "angle": 43.2}}
    return reduced, design_study, design_rows, remedies, facts


def test_the_report_follows_invented_tables_into_their_other_branches():
    reduced, design_study, design_rows, remedies, facts = _synthetic()
    text = report_text(reduced, design_study, design_rows, remedies, facts)
    assert "**Answer.** No." in text  # 9.1e-4 is more than a tenth of 0.0047
    assert "It does not work on the real arm" in text and "does not settle within 1 deg in 1 (0/30" in text
    assert "A stronger stepper saves 1 of the 2 rows that slip, with 5.55 N.m" in text
    assert "It cannot save 1 (0/30" in text and "from 9.87 N.m (0/30) on" in text
    assert "Why: the design recomputed for a stiffer stepper tolerates less travel" in text
    assert "A ramp saves 1 of the 2 rows that slip, lasting 0.112 s; 0/30 cannot be saved by a ramp up to 10 s" in text
    _check_every_number_is_accounted_for(text, facts, rows=2)
    # and no number of the real study's tables leaks into a report of other tables
    assert "0.00193" not in text and "4.26" not in text
