"""cosim.thesis.conclusions_report: conclusions.md follows its tables -- every number in its text is
in a table or a setting, and invented tables take it into its other branches (the real study's
report is checked in tests/cosim/thesis/test_conclusions.py)."""
import math
import re

from cosim.thesis.conclusions_report import report_constants, report_text
from cosim.thesis.threshold_search import SAVED, SLIPS, UNSTABLE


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


def check_every_number_is_accounted_for(text, facts, rows):
    allowed = _table_numbers(text) | report_constants(facts) | {str(k) for k in range(rows + 1)} | {"1", "2"}
    stray = [token for token in _prose_numbers(text) if token not in allowed]
    assert not stray, stray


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
    check_every_number_is_accounted_for(text, facts, rows=2)
    # and no number of the real study's tables leaks into a report of other tables
    assert "0.00193" not in text and "4.26" not in text
