"""``conclusions.md``: Chapter VI's questions, the methods and the answers, every sentence generated from the tables.

A number in the text is one printed in a table of the report (the same digits), one of
:func:`report_constants` (the study's settings, the thesis' quoted values), or a count of table
rows: tests/cosim/thesis/test_conclusions_report.py holds the report to that.
"""
import math

from controller_fmu import THESIS_POLES
from plant_fmu.dynamics import SLIP_ANGLE
from plant_fmu.parameters import TABLE_II_1

from .conclusions_tables import (
    COMM_STEP_FRACTION,
    RAMP_LIMIT,
    REDUCED_STEP_DEG,
    REDUCED_STOP_TIME,
    TORQUE_LIMIT,
)
from .signals import THESIS_RAMP_TIME
from .sweep import SETTLE_LIMIT_DEG
from .threshold_search import TOLERANCE

__all__ = ["ADEQUATE", "RINGING", "report_constants", "report_text"]

#: The fourth-order model is "as good as the sixth-order one" on the real arm when its error is at most
#: this fraction of the nonlinear arm's departure from it.
ADEQUATE = 0.1
#: A pair of poles with a damping ratio below this "rings" (the report's wording).
RINGING = 0.05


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
    lines += ["Co-simulated on PlanarArm.fmu (nonlinear), each row as in Table V.8 (sixth: the thesis' design; fourth: "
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
