"""``armcosim reproduce``: all of Chapter V, linear and nonlinear, with our FMUs and master.

Every experiment (:mod:`cosim.thesis.cases`) is a command on a plant FMU coupled to
PolePlacementController (or DigitalPolePlacementController) by :mod:`cosim.fmi.master`, plus, where a number is compared, the
monolithic reference loop of :mod:`cosim.analysis.reference`. The cases run in parallel processes
through Dask (each process has its own pythonfmu interpreter state); each writes its CSV as it goes
(``runs/<case>.csv.partial``, renamed when complete), and a rerun loads the completed ones instead of
simulating them again, so an interrupted reproduction resumes where it stopped.
"""
import math
import os
import time
from pathlib import Path

import dask
import numpy as np
from dask.diagnostics import ProgressBar

from controller_fmu import digital_design, manipulator_design
from controller_fmu.digital import METHODS
from cosim.analysis.coupling import CouplingSetting
from cosim.analysis.reference import simulate_reference
from cosim.analysis.sampled_loop import sampled_loop_radius
from cosim.errors import CoSimulationError, InputError
from cosim.fmi.build import build_fmus
from cosim.fmi.results import CsvWriter, read_csv, write_csv

from .cases import chapter_v_cases
from .experiments import (
    OUTPUT_INTERVAL,
    RECORDED_COLUMNS,
    closed_loop_description,
    simulate_case,
    simulate_closed_loop,
)
from .printed import missing_data
from .report import write_report
from .signals import StepCommand

__all__ = ["run_case", "coupling_study", "digital_study", "reproduce"]

REFERENCE_INTERVAL = 1e-3


def run_case(case, fmu_dir, runs_dir):
    """Run one case (co-simulation and, if asked, the monolithic reference); resume if done.

    Returns
    -------
    dict
        ``cosim`` and ``reference`` structured arrays, ``wall`` seconds of the co-simulation.
    """
    runs_dir = Path(runs_dir)
    cosim_path = runs_dir / f"{case.name}.csv"
    reference_path = runs_dir / f"{case.name}.reference.csv"
    theta0 = tuple(math.radians(a) for a in case.theta0_deg)
    command = case.command()
    wall = None
    if cosim_path.exists():
        cosim = read_csv(cosim_path)
    else:
        partial = cosim_path.with_suffix(".csv.partial")
        failed_path = cosim_path.with_suffix(".failed")
        if failed_path.exists():  # a case that failed before fails again: its reason was kept
            return {"name": case.name, "cosim": None, "reference": None, "wall": None,
                    "failure": failed_path.read_text()}
        writer = CsvWriter(partial, RECORDED_COLUMNS)
        started = time.perf_counter()
        try:
            cosim = simulate_case(case, fmu_dir, writer=writer)
        except CoSimulationError as error:  # the loop diverged: a finding to report, not a crash
            failed_path.write_text(str(error))
            return {"name": case.name, "cosim": None, "reference": None, "wall": None, "failure": str(error)}
        finally:
            writer.close()
        wall = time.perf_counter() - started
        os.replace(partial, cosim_path)
    reference = None
    if case.reference:
        if reference_path.exists():
            reference = read_csv(reference_path)
        else:
            design = manipulator_design(theta0[1], poles=case.poles)
            reference = simulate_reference(theta0, command, case.stop_time, REFERENCE_INTERVAL, plant=case.plant,
                                           design=design, torque_model=("linear", "saturated")[case.torque_model])
            write_csv(reference, reference_path.with_suffix(".partial"))
            os.replace(reference_path.with_suffix(".partial"), reference_path)
    return {"name": case.name, "cosim": cosim, "reference": reference, "wall": wall, "failure": None}


COUPLING_SCHEMES = (
    ("held inputs (FMI default)", (0, 0, 0), False),
    ("linear extrapolation", (1, 1, 1), False),
    ("quadratic extrapolation", (2, 2, 2), False),
    ("quadratic + refined start (default)", (2, 2, 2), True),
)
COUPLING_STEPS = (1e-4, 2.5e-4, 5e-4, 1e-3)


def coupling_study(scheme, fmu_dir):
    """Max deviation [deg] from the monolithic loop against the communication step for one scheme
    (10 deg step of both joints, linear arm, 6 s); ``inf`` where the coupled loop diverges."""
    name, orders, refine = scheme
    theta0 = (0.0, 0.0)
    command = StepCommand(theta0, (math.radians(10.0), math.radians(10.0)))
    stop = 6.0
    reference = simulate_reference(theta0, command, stop, 1e-2, plant="linear", design=manipulator_design(0.0))
    fmu_dir = Path(fmu_dir)
    rows = []
    for h in COUPLING_STEPS:
        system = closed_loop_description(
            fmu_dir / "PlanarArmLinear.fmu", fmu_dir / "PolePlacementController.fmu", theta0,
            setting=CouplingSetting(*orders),
        )
        try:
            result = simulate_closed_loop(system, command, stop, comm_step=h, output_interval=1e-2,
                                          initial_step=min(1e-5, h) if refine else None)
            error = math.degrees(max(np.max(np.abs(result["theta1"] - reference["theta1"])),
                                     np.max(np.abs(result["theta2"] - reference["theta2"]))))
            if not math.isfinite(error) or error > 90:
                error = math.inf
        except CoSimulationError:  # a diverging run ends in a non-finite value or an FMU error
            error = math.inf
        rows.append((name, h, error))
    return rows


#: The digital study: sample periods [s], methods, and the cases (plant, step [deg]) at theta20 = 0.
DIGITAL_PERIODS = (1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2)
DIGITAL_METHODS = METHODS
DIGITAL_CASES = (("linear", 10.0), ("nonlinear", 10.0), ("linear", 50.0), ("nonlinear", 50.0))
DIGITAL_STOP = 5.0
#: A run that ends further than this from its command counts as not settled (unstable) [deg].
UNSETTLED_DEG = 1.0


def digital_study(method, plant, step_deg, fmu_dir):
    """The digital controller against the continuous thesis design, for every sample period.

    One method, one plant, one step of both joints at theta20 = 0, 5 s: the max deviation [deg] of
    the co-simulated loop (DigitalPolePlacementController with held inputs at its sample period)
    from the monolithic continuous loop, and the spectral radius of the sampled linear loop.

    Returns
    -------
    list of dict
        ``method, plant, step_deg, T, radius, deviation_deg`` (``inf`` where the run diverged or did
        not settle within UNSETTLED_DEG of the command).
    """
    theta0 = (0.0, 0.0)
    step = math.radians(step_deg)
    command = StepCommand(theta0, (step, step))
    reference = simulate_reference(theta0, command, DIGITAL_STOP, OUTPUT_INTERVAL, plant=plant)
    plant_fmu = Path(fmu_dir) / ("PlanarArm.fmu" if plant == "nonlinear" else "PlanarArmLinear.fmu")
    rows = []
    for T in DIGITAL_PERIODS:
        radius = sampled_loop_radius(digital_design(0.0, T, method=method), theta0)
        system = closed_loop_description(plant_fmu, Path(fmu_dir) / "DigitalPolePlacementController.fmu", theta0,
                                         sample_period=T, design_method=method)
        try:
            result = simulate_closed_loop(system, command, DIGITAL_STOP, comm_step=T, output_interval=OUTPUT_INTERVAL)
            deviation = math.degrees(max(float(np.max(np.abs(result[j] - reference[j]))) for j in ("theta1", "theta2")))
            final = math.degrees(max(abs(result[j][-1] - reference[j][-1]) for j in ("theta1", "theta2")))
            if not math.isfinite(deviation) or final > UNSETTLED_DEG:
                deviation = math.inf
        except CoSimulationError:  # diverged: a non-finite value, or the controller's state overflowed
            deviation = math.inf
        rows.append({"method": method, "plant": plant, "step_deg": step_deg, "T": T, "radius": radius,
                     "deviation_deg": deviation})
    return rows


def reproduce(out_dir, workers=2, quick=False, fmu_dir=None):
    """Run all of Chapter V into ``out_dir``: runs/, table_V8.csv, figures, report.md.

    Raises
    ------
    InputError
        Before any simulation, if the thesis' printed tables (package data) are missing or
        ``workers`` is not a positive whole number.
    """
    problems = [f"the thesis' printed tables are missing: {path} (reinstall planar-arm-cosim)" for path in missing_data()]
    if not (isinstance(workers, int) and workers >= 1):
        problems.append(f"workers must be a whole number >= 1; got {workers!r}")
    if problems:
        raise InputError(problems)
    out_dir = Path(out_dir)
    runs_dir = out_dir / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    fmu_dir = Path(fmu_dir) if fmu_dir else out_dir / "fmus"
    started = time.perf_counter()
    build_fmus(fmu_dir)
    cases = chapter_v_cases(quick)
    # longest first, so that two processes finish together
    cases = sorted(cases, key=lambda case: -case.stop_time * (2 if case.plant == "nonlinear" else 1))
    tasks = [dask.delayed(run_case)(case, fmu_dir, runs_dir) for case in cases]
    schemes = () if quick else COUPLING_SCHEMES
    tasks += [dask.delayed(coupling_study)(scheme, fmu_dir) for scheme in schemes]
    digital = () if quick else [(m, p, s) for m in DIGITAL_METHODS for p, s in DIGITAL_CASES]
    tasks += [dask.delayed(digital_study)(m, p, s, fmu_dir) for m, p, s in digital]
    print(f"running {len(tasks)} tasks on {workers} processes ...")
    with ProgressBar(dt=1.0):
        outcomes = dask.compute(*tasks, scheduler="processes", num_workers=workers)
    coupling_rows = [row for rows in outcomes[len(cases): len(cases) + len(schemes)] for row in rows] or None
    digital_rows = [row for rows in outcomes[len(cases) + len(schemes):] for row in rows] or None
    results = {outcome["name"]: outcome for outcome in outcomes[: len(cases)]}
    elapsed = time.perf_counter() - started
    write_report(out_dir, cases, results, coupling_rows, elapsed, workers, digital_rows=digital_rows)
    print(
        f"wrote {out_dir / 'report.md'}, {out_dir / 'table_V8.csv'} and {out_dir / 'figures'}: "
        f"simulations {elapsed:.1f} s, in all {time.perf_counter() - started:.1f} s"
    )
    return 0
