"""The written results of ``armcosim reproduce``: report.md, table_V8.csv and the figures."""
import csv
import math
from pathlib import Path

import dask
import numpy as np
from dask import delayed

from controller_fmu import manipulator_design
from cosim.analysis.linear_loop import linear_closed_loop, linear_step_info
from plant_fmu.kinematics import THESIS_LINE

from .cases import TABLE_V8_CASES, TABLE_V8_FIGURES
from .chapter_studies import DIVERGED, NOT_SETTLED, UNSETTLED_DEG, UNSTABLE
from .figures import coupling_error_figure, digital_error_figure, four_panel_figure, trajectory_figure
from .metrics import SETTLING_BAND, max_electrical_angle, max_error, table_v8_record, table_v8_row
from .printed import THESIS_DATA, printed_figures, printed_table_v8, printed_tables, read_table

__all__ = ["thesis_data_directory", "write_report", "table_comparison", "exact_linear_step_info"]

G_NAMES = ("g11", "g12", "g21", "g22")


def thesis_data_directory():
    """The thesis' tables as printed (package data of cosim.thesis, see data/README.md)."""
    return THESIS_DATA


def table_comparison(name, table):
    """Rows (symbol, printed, ours, relative difference) for one of Tables V.1-V.7."""
    g, sigma, poles = read_table(table)
    design = manipulator_design(math.radians(table["theta2_deg"]), poles=poles, kv=table["kv"])
    rows = []
    for k, symbol in enumerate(G_NAMES):
        rows.append((symbol, g[symbol], float(design.G.ravel()[k])))
    for k, value in enumerate(sigma):
        rows.append((f"sigma{k}", value, float(design.sigma[k])))
    return [(s, p, o, (o - p) / p if p not in (None, 0) else math.nan) for s, p, o in rows]


def exact_linear_step_info(theta10_deg, theta20_deg, step_deg):
    """Table V.8's linear columns of one row from the exact linear loop (python-control's ``step_info``).

    Parameters
    ----------
    theta10_deg, theta20_deg : float
        The row's equilibrium [deg]; the thesis' design there.
    step_deg : float
        The step of both joint commands [deg].

    Returns
    -------
    dict
        ``overshoot_deg`` and ``settling_time_s`` (:func:`cosim.analysis.linear_loop.linear_step_info`,
        the settling band of :data:`cosim.thesis.metrics.SETTLING_BAND`).
    """
    start = (math.radians(theta10_deg), math.radians(theta20_deg))
    loop = linear_closed_loop(start, manipulator_design(start[1]))
    # over the runs' 15 s (the thesis' design settles in 2.3 s; the 30 s default gives the same values)
    return linear_step_info(loop, (math.radians(step_deg),) * 2, SETTLING_BAND.relative, duration=15.0)


def _fmt(value, digits=3):
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if not math.isfinite(value):
        return "inf" if value > 0 else "-"
    return f"{value:.{digits}f}"


def _tables_section(lines):
    data = printed_tables()
    lines += [
        "## Tables V.1-V.7: compensator parameters",
        "",
        "Computed by `controller_fmu.manipulator_design` (decoupled design of Ch. IV / App. D-E, sigmas by",
        "polynomial arithmetic). Tables V.1, V.6, V.7 with kv = 34.2 rad/(V.s) (Table II.1); Tables V.2-V.5",
        "were evidently computed with kv = 0.684 (= 34.2/50) and are reproduced with it. Printed values with",
        "the OCR readings of cosim/thesis/data/README.md (lost minus signs, V.6 sigma5 = -19271.199, V.7's poles",
        "-90/-80 printed as -900/-800).",
        "",
        "| table | theta10, theta20 [deg] | kv | max rel. diff. of g | median / max rel. diff. of sigma (|sigma| >= 1) | worst sigma |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    details = []
    for name in sorted(data):
        table = data[name]
        rows = table_comparison(name, table)
        g_rows = [r for r in rows if r[0] in G_NAMES]
        s_rows = [r for r in rows if r[0].startswith("sigma") and r[1] is not None and abs(r[1]) >= 1]
        g_max = max(abs(r[3]) for r in g_rows)
        s_rel = [abs(r[3]) for r in s_rows]
        worst = max(s_rows, key=lambda r: abs(r[3]))
        lines.append(
            f"| {name} | {table['theta1_deg']:g}, {table['theta2_deg']:g} | {table['kv']:g} | {100 * g_max:.2f} % | "
            f"{100 * float(np.median(s_rel)):.2f} % / {100 * max(s_rel):.2f} % | {worst[0]}: {worst[1]:g} vs {worst[2]:.3f} |"
        )
        details.append((name, rows))
    lines += [
        "",
        "Every g and every sigma agrees within 0.5 % except Table V.3's sigma5 (-1111.696 printed, -1123.5 ours) and",
        "sigma15 (1601.29, 1618.6): both are sums whose terms cancel twentyfold (sigma5 = q3 sigma18 + q2 sigma7 - q1",
        "sigma20 - q0 sigma21 = -12322 + 786 + 9785 + 640), so the 0.1 % by which the printed sigma20 differs from ours",
        "becomes 1 %. The printed sigma5 is consistent with the printed sigma18..sigma21, i.e. the difference lies",
        "in the thesis' own arithmetic, not in the transcription.",
        "",
    ]
    for name, rows in details:
        lines += [f"<details><summary>Table {name} in full</summary>", "", "| symbol | printed | ours | rel. diff. |", "| --- | --- | --- | --- |"]
        for symbol, printed, ours, rel in rows:
            lines.append(f"| {symbol} | {_fmt(printed, 4)} | {ours:.4f} | {_fmt(100 * rel, 2)} % |")
        lines += ["", "</details>", ""]


#: The FMUs of each kind of unit, as the report names them.
UNIT_TEXT = {
    "native": "the native C units PlanarArmC / PlanarArmLinearC + PolePlacementControllerC (and, for the digital "
              "controller, DigitalPolePlacementControllerC), one controller FMU built for each design",
    "python": "the FMUs PlanarArm / PlanarArmLinear + PolePlacementController (and DigitalPolePlacementController), "
              "pythonfmu",
}
#: Two kinds of unit agree when the angles of the same loop differ by at most this [rad].
UNIT_AGREEMENT_RAD = 1e-8


def write_report(out_dir, cases, results, coupling_rows, elapsed, workers, digital_rows=None, units="python",
                 pool=None, exact_rows=None):
    """Write figures, table_V8.csv and report.md from the case results (and the digital study's rows).

    ``units`` is the kind of FMU the loops ran on ("native" or "python"); with "native" the runs of
    :func:`cosim.thesis.cases.unit_check_cases` (pythonfmu) are compared with their native twins.
    ``pool``: a process pool (``concurrent.futures``) the figures are drawn in, instead of new processes.
    ``exact_rows``: {(theta10, theta20, dv): :func:`exact_linear_step_info`} computed already (a row
    missing there is computed here).
    """
    every_result = results
    results = {name: r for name, r in results.items() if r.get("cosim") is not None}  # the failed are listed
    out_dir = Path(out_dir)
    figures = out_dir / "figures"
    figures.mkdir(exist_ok=True)
    jobs = []  # figures, drawn in parallel at the end
    lines = [
        "# Chapter V reproduced",
        "",
        "Doustmohammadi (1991), *Evaluation of a Pole Placement Controller for a Planar Manipulator*, reproduced",
        f"with {UNIT_TEXT[units]}, coupled by our fmpy",
        "master (`cosim.fmi.master`, FMI 2.0 Jacobi steps, quadratic input extrapolation in both FMUs, start of each",
        "transient refined), and compared with a monolithic closed loop (plant and compensator as one ODE,",
        "LSODA, rtol 1e-10: `cosim.analysis.reference`).",
        "",
        f"Wall time of this reproduction: {elapsed:.1f} s on {workers} processes.",
        "",
        "**Settling time** (the thesis does not define it): the time after which both joints stay within "
        f"{SETTLING_BAND.describe()} of their targets (see `cosim.thesis.metrics`). **Peak overshoot**: how far a joint passes its target, the larger of the two joints. "
        "**Max. error**: nonlinear minus linear response, the signed value of largest magnitude over both joints. "
        "**Slip**: a stepper's electrical torque angle beyond 45 deg(el) on either joint (Fig. II.2; with the "
        "thesis' linear torque model, |tau| > 4.3 N.m).",
        "",
    ]
    _tables_section(lines)

    thesis = printed_table_v8()
    table_rows = []
    lines += [
        "## Table V.8",
        "",
        "Ours from the co-simulated runs; `ref` = the monolithic loop; `lin ST exact` = python-control's",
        "`step_info` of the exact linear loop (`cosim.analysis.linear_loop`, same band). PO in deg, ST in s,",
        "errors in deg.",
        "",
        "| theta10 | theta20 | dv | lin PO | lin ST (thesis) | lin ST exact | nl PO (thesis) | nl ST (thesis) | max err (thesis) | max err ref | err vs ref | slip (thesis) | figure |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    slip_matches = 0
    err_within = 0
    counted = 0
    continuous_rows = {}  # each row measured once, for both tables
    for (theta1, theta2, dv), figure in zip(TABLE_V8_CASES, TABLE_V8_FIGURES):
        linear = results.get(f"V8_{theta1}_{theta2}_{dv}_linear")
        nonlinear = results.get(f"V8_{theta1}_{theta2}_{dv}_nonlinear")
        if linear is None or nonlinear is None:
            continue
        counted += 1
        start = (math.radians(theta1), math.radians(theta2))
        target = (start[0] + math.radians(dv), start[1] + math.radians(dv))
        ours = table_v8_row(linear["cosim"], nonlinear["cosim"], start, target)
        continuous_rows[(theta1, theta2, dv)] = ours
        exact = (exact_rows or {}).get((theta1, theta2, dv)) or exact_linear_step_info(theta1, theta2, dv)
        ref_err = max_error(linear["reference"], nonlinear["reference"]).value_deg
        printed = thesis[(theta1, theta2, dv)]
        slip_matches += ours["slip"] == printed["slip"]
        relative = abs(ours["max_err_deg"] - ref_err) / abs(ref_err)
        err_within += relative <= 0.02
        record = table_v8_record(linear["cosim"], nonlinear["cosim"], start, target, row=ours)
        table_rows.append({"theta10": theta1, "theta20": theta2, "dv": dv, **record})
        lines.append(
            f"| {theta1} | {theta2} | {dv} | {ours['lin_po_deg']:.2f} | {ours['lin_st_s']:.2f} ({printed['lin_st']}) | "
            f"{exact['settling_time_s']:.2f} | "
            f"{ours['nl_po_deg']:.2f} ({printed['nl_po']}) | {ours['nl_st_s']:.2f} ({printed['nl_st']}) | "
            f"{abs(ours['max_err_deg']):.3f} ({printed['max_err']}) | {abs(ref_err):.3f} | {100 * relative:.3f} % | "
            f"{ours['slip']} ({printed['slip']}) | {figure} |"
        )
        jobs.append(delayed(four_panel_figure)(
            linear["cosim"], nonlinear["cosim"], figures / f"Figure_{figure}.png",
            f"Figure {figure}: {dv} deg step to both joints around theta10 = {theta1} deg, theta20 = {theta2} deg",
        ))
    with open(out_dir / "table_V8.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=["theta10", "theta20", "dv", "lin_po", "lin_st", "nl_po", "nl_st",
                                                    "max_err", "slip", "max_tau", "max_dtheta_e"])
        writer.writeheader()
        writer.writerows(table_rows)
    within_10 = [r for r in table_rows if abs(r["max_err"] - float(thesis[(r["theta10"], r["theta20"], r["dv"])]["max_err"]))
                 <= 0.1 * float(thesis[(r["theta10"], r["theta20"], r["dv"])]["max_err"])]
    lines += [
        "",
        f"Slip column equal to the thesis' in {slip_matches} of {counted} rows; max. error of the co-simulation within",
        f"2 % of the monolithic reference in {err_within} of {counted} rows; within 10 % of the thesis' max. error in",
        f"{len(within_10)} of {counted} rows.",
        "",
    ]
    v8_summary = {"rows": counted, "slip": slip_matches, "within_10": len(within_10)}
    _other_figures(lines, results, figures, jobs)
    if coupling_rows:
        lines += [
            "## Coupling error against the communication step",
            "",
            "10 deg step of both joints, linear arm, 6 s, max deviation [deg] from the monolithic linear loop.",
            "`diverged`: the coupled run stopped being finite, an FMU refused its inputs, or it ended more than 90 deg",
            "off.",
            "",
        ]
        steps = sorted({h for _, h, _ in coupling_rows})
        lines.append("| scheme | " + " | ".join(f"h = {h * 1e3:g} ms" for h in steps) + " |")
        lines.append("| --- |" + " --- |" * len(steps))
        for scheme in dict.fromkeys(r[0] for r in coupling_rows):
            values = {h: e for s, h, e in coupling_rows if s == scheme}
            lines.append(f"| {scheme} | " + " | ".join(f"{values[h]:.2e}" if math.isfinite(values[h]) else "diverged"
                                                     for h in steps) + " |")
        jobs.append(delayed(coupling_error_figure)(coupling_rows, figures / "coupling_error.png", "Jacobi coupling error, 10 deg step, linear arm"))
        lines += ["", "![coupling error](figures/coupling_error.png)", ""]
    if digital_rows:
        _digital_section(lines, digital_rows, every_result, figures, jobs, continuous_rows)
    if units == "native":
        _unit_check_section(lines, every_result)
    _discussion(lines, v8_summary)
    walls = [(name, r["wall"], next(c for c in cases if c.name == name).stop_time) for name, r in results.items() if r.get("wall")]
    if walls:
        per_second = [w / stop for _, w, stop in walls]
        lines += [
            "## Cost",
            "",
            f"Co-simulation wall time per simulated second over the {len(walls)} runs simulated now: median "
            f"{np.median(per_second):.3f} s, max {max(per_second):.3f} s ({workers} processes; {units} units).",
            "",
        ]
    (out_dir / "report.md").write_text("\n".join(lines) + "\n")
    if pool is not None:
        dask.compute(*jobs, scheduler="processes", pool=pool, chunksize=1)
    else:
        dask.compute(*jobs, scheduler="processes" if workers > 1 else "sync", num_workers=workers)


def _unit_check_section(lines, results):
    """The loops run on both kinds of unit: the native and the pythonfmu FMUs agree."""
    pairs = []
    for name in sorted(n for n in results if n.startswith(("U8_", "UD8_"))):
        twin = ("D8_" if name.startswith("UD8_") else "V8_") + name.split("_", 1)[1]
        python, native = results.get(name), results.get(twin)
        if python and native and python.get("cosim") is not None and native.get("cosim") is not None:
            a, b = python["cosim"], native["cosim"]
            same_times = len(a) == len(b) and np.array_equal(a["time"], b["time"])
            gap = max(float(np.max(np.abs(a[j] - b[j]))) for j in ("theta1", "theta2")) if same_times else math.inf
            pairs.append((twin, gap))
    if not pairs:
        return
    lines += [
        "## The native and the pythonfmu units agree",
        "",
        "The loops above ran on the native C units; these ran once more on the pythonfmu units of the product",
        "card (PlanarArm, PlanarArmLinear, PolePlacementController, DigitalPolePlacementController), same coupling,",
        "same steps. Largest difference of theta1, theta2 over the 15 s (every recorded time) [rad]; they agree",
        f"when it is at most {UNIT_AGREEMENT_RAD:g} rad. (The two kinds round differently -- scipy's and the C layer's",
        "matrix exponentials, numpy's and C's kinematics -- by a few units of 1e-16 per step; the loop carries such",
        "differences, it does not amplify them.)",
        "",
        "| loop | max difference [rad] | agree |",
        "| --- | --- | --- |",
    ]
    for twin, gap in pairs:
        lines.append(f"| {twin} | {gap:.2e} | {'yes' if gap <= UNIT_AGREEMENT_RAD else 'NO'} |")
    agree = sum(gap <= UNIT_AGREEMENT_RAD for _, gap in pairs)
    lines += ["", f"{agree} of {len(pairs)} loops agree within {UNIT_AGREEMENT_RAD:g} rad.", ""]


def _digital_section(lines, rows, results, figures, jobs, continuous_rows=None):
    """The digital controller: stability and accuracy against the sample period, and Table V.8 again."""
    periods = sorted({r["T"] for r in rows})
    cases = list(dict.fromkeys((r["plant"], r["step_deg"]) for r in rows))
    lines += [
        "## The digital controller (DigitalPolePlacementController)",
        "",
        "The thesis' design carried over to the ZOH-sampled arm with one sample of computation delay",
        "(`controller_fmu.digital_design`, method `delta`; `zoh` and `tustin` emulate the continuous compensator",
        "with python-control's `sample_system`), coupled by plain FMI Jacobi steps with held inputs at its sample",
        "period T. Max deviation [deg] of both joints from the continuous thesis design (the monolithic loop, same",
        "plant), step of both joints at theta20 = 0, 5 s, sampled every 10 ms. `unstable: rho >= 1`: the sampled",
        f"linear loop's spectral radius is at least 1; `{NOT_SETTLED}`: the run ended more than {UNSETTLED_DEG:g} deg",
        f"from its command; `{DIVERGED}`: its values stopped being finite (or the controller's state overflowed).",
        "",
        "| method | T [ms] | rho (linear) | " + " | ".join(f"{p} {s:g} deg" for p, s in cases) + " |",
        "| --- | --- | --- |" + " --- |" * len(cases),
    ]
    by_key = {(r["method"], r["T"], r["plant"], r["step_deg"]): r for r in rows}
    for method in dict.fromkeys(r["method"] for r in rows):
        for T in periods:
            radius = by_key[(method, T, cases[0][0], cases[0][1])]["radius"]
            cells = []
            for plant, step in cases:
                row = by_key[(method, T, plant, step)]
                value = row["deviation_deg"]
                cells.append(f"{value:.2e}" if math.isfinite(value) else (row.get("outcome") or DIVERGED))
            stability = f"{radius:.6f}" + ("" if radius < 1 else f" ({UNSTABLE})")
            lines.append(f"| {method} | {T * 1e3:g} | {stability} | " + " | ".join(cells) + " |")
    lines += ["", "Slowest sample rate within 0.1 deg of the continuous design (10 deg step, linear and nonlinear arm):", ""]
    for method in dict.fromkeys(r["method"] for r in rows):
        good = [T for T in periods
                if all(by_key[(method, T, plant, 10.0)]["deviation_deg"] <= 0.1 for plant in ("linear", "nonlinear")
                       if (method, T, plant, 10.0) in by_key)]
        lines.append(f"- {method}: " + (f"T = {max(good) * 1e3:g} ms ({1 / max(good):g} Hz)" if good else "none of the rates studied"))
    jobs.append(delayed(digital_error_figure)(rows, figures / "digital_error.png",
                                              "Digital controller: deviation from the continuous design, 10 deg step"))
    lines += ["", "![digital controller error](figures/digital_error.png)", ""]
    # Table V.8 once more, the delta redesign at 1 kHz
    lines += [
        "### Table V.8 with the delta redesign at 1 kHz",
        "",
        "The same 14 cases with DigitalPolePlacementController (T = 1 ms, held inputs) instead of the continuous",
        "compensator; `cont` = the continuous design's co-simulated value of the table above.",
        "",
        "| theta10 | theta20 | dv | lin PO | lin ST (cont) | nl PO (cont) | nl ST (cont) | max err (cont) | slip (cont) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for theta1, theta2, dv in TABLE_V8_CASES:
        digital = [results.get(f"D8_{theta1}_{theta2}_{dv}_{plant}") for plant in ("linear", "nonlinear")]
        continuous = [results.get(f"V8_{theta1}_{theta2}_{dv}_{plant}") for plant in ("linear", "nonlinear")]
        if None in digital or None in continuous:
            continue
        failed = [r for r in digital if r["cosim"] is None]
        if failed:
            plants = ", ".join(r["name"].rsplit("_", 1)[1] for r in failed)
            lines.append(f"| {theta1} | {theta2} | {dv} | {DIVERGED} ({plants} arm: {failed[0]['failure'].splitlines()[0]}) "
                         "| | | | | |")
            continue
        start = (math.radians(theta1), math.radians(theta2))
        target = (start[0] + math.radians(dv), start[1] + math.radians(dv))
        ours = table_v8_row(digital[0]["cosim"], digital[1]["cosim"], start, target)
        cont = (continuous_rows or {}).get((theta1, theta2, dv)) or table_v8_row(
            continuous[0]["cosim"], continuous[1]["cosim"], start, target)
        lines.append(
            f"| {theta1} | {theta2} | {dv} | {ours['lin_po_deg']:.2f} | {ours['lin_st_s']:.2f} ({cont['lin_st_s']:.2f}) | "
            f"{ours['nl_po_deg']:.2f} ({cont['nl_po_deg']:.2f}) | {ours['nl_st_s']:.2f} ({cont['nl_st_s']:.2f}) | "
            f"{abs(ours['max_err_deg']):.3f} ({abs(cont['max_err_deg']):.3f}) | {ours['slip']} ({cont['slip']}) |"
        )
    lines.append("")


def _deviation_deg(result, reference):
    """Largest |theta_result - theta_reference| [deg] at the result's times (interpolating the reference)."""
    if reference is None:
        return math.nan
    return math.degrees(max(
        float(np.max(np.abs(result[joint] - np.interp(result["time"], reference["time"], reference[joint]))))
        for joint in ("theta1", "theta2")
    ))


def _discussion(lines, v8):
    """Where we agree with the thesis, and where and why not."""
    lines += [
        "## Where we agree with the thesis, and where not",
        "",
        "*Agreement.* The design reproduces Tables V.1-V.7 (0.1-0.3 % typical; the exceptions above are",
        "cancellation in the thesis' own sums), once Tables V.2-V.5 are read as computed with kv = 0.684",
        f"instead of Table II.1's 34.2. Table V.8's slip column matches in {v8['slip']} of {v8['rows']} rows and its",
        f"maximum linear/nonlinear error within 10 % in {v8['within_10']} of {v8['rows']}; Fig. V.19's -3.3 deg and",
        "Fig. V.15's 43.2 deg(el) come out as -3.32 deg and 43.7 deg(el). The co-simulation of the FMUs and the",
        "monolithic loop give the same table to a few 1e-5 relative: the differences below are the thesis',",
        "not the coupling's.",
        "",
        "*Differences.* (1) Row 0/30/10 of Table V.8 prints a max. error of .08 deg; both our loops give 0.34",
        "deg, in line with the neighbouring rows (0/0/10: 0.11, 0/90/10: 0.37): probably a misprint. (2) The",
        "thesis does not define settling time. With a band of 0.5 % of the step (our choice) the linear loop",
        "settles in 2.31 s against the printed 2.5 s; a 2 % band gives 1.81 s, 0.3 % gives 2.49 s, and no band",
        "fits the linear and the nonlinear columns at once; at theta20 = 135 deg our nonlinear loop settles",
        "3-4 s later than printed. (3) The linear loop overshoots by 0.001-0.004 deg (the complex pole pairs",
        "-3.2 +- 0.2j, -3 +- 1j), printed as 0. (4) At theta20 = 135 deg our nonlinear overshoots are about half",
        "the printed ones. (5) Fig. V.18's 0.003 deg (joint 1 alone): with theta2 held at 0 the arm's equations",
        "for joint 1 are exactly linear, and both our loops give ~1e-9 deg; the thesis' value looks like its",
        "integrator's tolerance. (6) The straight line: the text says both v1 and v2 change by more than",
        "130 deg; theta1 does (137 deg), the relative elbow angle theta2 changes by 90.5 deg (the absolute",
        "angle of link 2, theta1 + theta2, by more than 130 deg).",
        "",
        "*Findings beyond the thesis.* The compensator is unstable on its own (a pole at +9.3 1/s for the",
        "Table V.1 design): the loop is stable only because the K(s)u path sees the u that drives the plant.",
        "Sampled and held, as in a digital controller or a plain FMI coupling, the loop diverges above",
        "h = 0.47 ms (cosim.analysis.coupling, confirmed by the coupling table above); with the real poles at -90/-80",
        "(Table V.7) it diverges above 22 us. Input extrapolation inside the FMUs makes FMI coupling work:",
        "quadratic extrapolation is stable to 0.60 ms and, with the start of each transient refined, stays",
        "within 2.5e-4 deg of the continuous loop at 0.5 ms. The digital controller (its section above) needs",
        "neither: redesigned for the sampled arm with the master's sample of delay, a plain held coupling is",
        "its design loop, and its disturbance rejection is matched to the continuous design's, so the",
        "nonlinear arm follows the continuous loop as closely as the linear one does.",
        "",
    ]


def _other_figures(lines, results, figures, jobs):
    data = printed_figures()
    lines += ["## Figures V.15-V.20 and the numbers the text quotes", "", "| quantity | thesis | ours (co-sim) | ours (monolithic) |", "| --- | --- | --- | --- |"]

    def pair(stem):
        return results.get(f"{stem}_linear"), results.get(f"{stem}_nonlinear")

    linear, nonlinear = pair("V15_ramp")
    if linear and nonlinear:
        ours = max_electrical_angle(nonlinear["cosim"])
        reference = max_electrical_angle(nonlinear["reference"])
        lines.append(f"| Fig. V.15 ramp (0.625 s, 50 deg): max stepper torque angle [deg(el)] | {data['fig_V15_max_stepper_angle']['value']} | {ours:.1f} | {reference:.1f} |")
        jobs.append(delayed(four_panel_figure)(linear["cosim"], nonlinear["cosim"], figures / "Figure_V.15.png", "Figure V.15: ramp command (50 deg in 0.625 s) to both joints"))
    for stem, key, figure in (("V18_joint1", "fig_V18_joint1_only_max_error", "V.18"), ("V19_joint2", "fig_V19_joint2_only_max_error", "V.19")):
        linear, nonlinear = pair(stem)
        if linear and nonlinear:
            ours = max_error(linear["cosim"], nonlinear["cosim"]).value_deg
            reference = max_error(linear["reference"], nonlinear["reference"]).value_deg
            lines.append(f"| Fig. {figure}: max error, 50 deg step of joint {stem[-1]} only [deg] | {data[key]['value']} | {ours:.3f} | {reference:.3f} |")
            jobs.append(delayed(four_panel_figure)(linear["cosim"], nonlinear["cosim"], figures / f"Figure_{figure}.png", f"Figure {figure}: 50 deg step of joint {stem[-1]} only"))
    linear, nonlinear = pair("V20_shifted")
    if linear and nonlinear:
        ours = max_error(linear["cosim"], nonlinear["cosim"]).value_deg
        reference = max_error(linear["reference"], nonlinear["reference"]).value_deg
        lines.append(f"| Fig. V.20 (poles -90, -80): max error of the 10 deg step [deg] | (not printed) | {ours:.3f} | {reference:.3f} |")
        jobs.append(delayed(four_panel_figure)(linear["cosim"], nonlinear["cosim"], figures / "Figure_V.20.png", "Figure V.20: 10 deg step, real poles shifted to -90, -80"))
    slip_rows = []
    for dv in (30, 50):
        spring, saturated = results.get(f"V8_0_0_{dv}_nonlinear"), results.get(f"slip_{dv}_saturated")
        if spring and saturated:
            final = [math.degrees(saturated["cosim"][joint][-1]) for joint in ("theta1", "theta2")]
            deviation = max_error(spring["cosim"], saturated["cosim"]).value_deg
            agreement = _deviation_deg(saturated["cosim"], saturated["reference"])
            slip_rows.append(f"| {dv} deg step, theta20 = 0 | {final[0]:.1f}, {final[1]:.1f} | {deviation:.1f} | {abs(agreement):.2g} |")
            jobs.append(delayed(four_panel_figure)(
                spring["cosim"], saturated["cosim"], figures / f"Figure_slip_{dv}.png",
                f"{dv} deg step: the thesis' linear stepper spring against a torque that saturates at 4.3 N.m",
                labels=("linear spring (thesis)", "saturating torque"),
            ))
    for duration, figure in ((20, "V.16"), (60, "V.17")):
        linear, nonlinear = pair(f"V{16 if duration == 20 else 17}_line_{duration}s")
        if linear and nonlinear:
            deviation = np.max(np.abs(nonlinear["cosim"]["y_tip"] - THESIS_LINE[0][1]))
            lines.append(f"| Fig. {figure}: straight line in {duration} s, max deviation of the tip from y = 0.40 m [cm] | (plotted) | {100 * deviation:.2f} | - |")
            line = np.array(THESIS_LINE).T
            jobs.append(delayed(trajectory_figure)(nonlinear["cosim"], linear["cosim"], line, figures / f"Figure_{figure}.png",
                              f"Figure {figure}: straight line from x = -70 cm to 70 cm in {duration} s"))
    lines.append("")
    if slip_rows:
        lines += [
            "## What slip does (beyond the thesis)",
            "",
            "The thesis only flags slip (torque angle > 45 deg(el), |tau| > 4.3 N.m). PlanarArm's `torque_model = 1` makes the stepper's",
            "torque-angle characteristic saturate instead: linear up to 45 electrical degrees (4.3 N.m at the",
            "joint, Fig. II.2), constant beyond. With it the 30 deg step still settles, after a large",
            "excursion; at 50 deg the drives wind up past the rotors and the arm is lost (it spins away): the",
            "linear design's robustness in Table V.8 rests on the linear spring. (Once lost, the motion is",
            "chaotic, so co-simulation and monolithic loop part ways in the 50 deg case.)",
            "",
            "| case | final theta1, theta2 [deg] | max. deviation from the linear spring [deg] | co-sim vs monolithic [deg] |",
            "| --- | --- | --- | --- |",
            *slip_rows,
            "",
            "Figures: `figures/Figure_slip_30.png`, `figures/Figure_slip_50.png`.",
            "",
        ]
