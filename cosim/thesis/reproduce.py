"""``armcosim reproduce``: all of Chapter V, linear and nonlinear, with our FMUs and master.

Every experiment (:mod:`cosim.thesis.cases`) is a command on a plant FMU coupled to
PolePlacementController (or DigitalPolePlacementController) by :mod:`cosim.fmi.master`, plus, where a number is compared, the
monolithic reference loop of :mod:`cosim.analysis.reference`. The cases run in parallel processes
through Dask (each process has its own pythonfmu interpreter state); each writes its CSV as it goes
(``runs/<case>.csv.partial``, renamed when complete) and, last, ``runs/<case>.json``: the case's
settings, the identity (GUID, SHA-256) of the FMUs it ran and the SHA-256 of its CSV files, or the
reason it failed. A rerun loads a completed run instead of simulating it again only if that record
matches the case, the FMUs and the files (a file that does not is named in a warning and run again),
so an interrupted reproduction resumes where it stopped and never reuses another case's numbers.
"""
import math
import os
import signal
import time
from dataclasses import asdict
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
from cosim.fmi.identity import fmu_identity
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
from .stored import file_sha256, plain, read_json, warn_bad_file, write_json

__all__ = ["run_case", "coupling_study", "digital_study", "reproduce"]

REFERENCE_INTERVAL = 1e-3


#: Version of the run records (``runs/<case>.json``); a run recorded in another version is run again.
RUN_VERSION = 1
_RUN_FORMAT = "armcosim-run"


def _case_fmus(case, fmu_dir):
    """The FMUs a case runs: (plant, controller) paths."""
    fmu_dir = Path(fmu_dir)
    plant = fmu_dir / ("PlanarArm.fmu" if case.plant == "nonlinear" else "PlanarArmLinear.fmu")
    controller = fmu_dir / ("DigitalPolePlacementController.fmu" if case.controller == "digital"
                            else "PolePlacementController.fmu")
    return plant, controller


def _run_inputs(case, fmu_dir, identities):
    """What a run depends on besides the code: the case's settings and its FMUs' identities."""
    return {"case": plain(asdict(case)),
            "fmus": {path.stem: identities[path.stem] for path in _case_fmus(case, fmu_dir)}}


def run_case(case, fmu_dir, runs_dir, fmu_identities=None, reuse=True):
    """Run one case (co-simulation and, if asked, the monolithic reference); resume if done.

    A run stored in ``runs_dir`` is reused only if its record (``<case>.json``) is this case's, made
    with the same FMUs (``fmu_identities``: name -> :func:`cosim.fmi.identity.fmu_identity`, read
    from ``fmu_dir`` if not given), and its files are those recorded; anything else is run again
    (``reuse=False``: run in any case).

    Returns
    -------
    dict
        ``cosim`` and ``reference`` structured arrays, ``wall`` seconds of the co-simulation, and
        ``failure`` (the reason, or None).

    Warns
    -----
    cosim.thesis.stored.ResultFileWarning
        For a record or file that is not what its name says (it is run again).
    """
    runs_dir = Path(runs_dir)
    record_path = runs_dir / f"{case.name}.json"
    cosim_path = runs_dir / f"{case.name}.csv"
    reference_path = runs_dir / f"{case.name}.reference.csv"
    if fmu_identities is None:
        fmu_identities = {path.stem: fmu_identity(path) for path in _case_fmus(case, fmu_dir)}
    inputs = _run_inputs(case, fmu_dir, fmu_identities)
    stored = _stored_run(record_path, case, inputs) if reuse and record_path.exists() else None
    if stored is not None:
        return stored
    theta0 = tuple(math.radians(a) for a in case.theta0_deg)
    record = {"format": _RUN_FORMAT, "version": RUN_VERSION, "name": case.name, "inputs": inputs, "failure": None,
              "files": {"cosim": None, "reference": None}}
    partial = cosim_path.with_suffix(".csv.partial")
    writer = CsvWriter(partial, RECORDED_COLUMNS)
    started = time.perf_counter()
    try:
        cosim = simulate_case(case, fmu_dir, writer=writer)
    except CoSimulationError as error:  # the loop diverged: a finding to report, not a crash
        record["failure"] = str(error)
        write_json(record_path, record)
        return {"name": case.name, "cosim": None, "reference": None, "wall": None, "failure": str(error)}
    finally:
        writer.close()
    wall = time.perf_counter() - started
    os.replace(partial, cosim_path)
    record["files"]["cosim"] = {"file": cosim_path.name, "sha256": file_sha256(cosim_path), "rows": len(cosim)}
    reference = None
    if case.reference:
        design = manipulator_design(theta0[1], poles=case.poles)
        reference = simulate_reference(theta0, case.command(), case.stop_time, REFERENCE_INTERVAL, plant=case.plant,
                                       design=design, torque_model=("linear", "saturated")[case.torque_model])
        write_csv(reference, reference_path.with_suffix(".partial"))
        os.replace(reference_path.with_suffix(".partial"), reference_path)
        record["files"]["reference"] = {"file": reference_path.name, "sha256": file_sha256(reference_path),
                                        "rows": len(reference)}
    write_json(record_path, record)  # last: a run is complete when its record is there
    return {"name": case.name, "cosim": cosim, "reference": reference, "wall": wall, "failure": None}


def _stored_run(record_path, case, inputs):
    """The stored run of ``case`` if its record and files match (else None, warned where a file is wrong)."""
    data, problem = read_json(record_path)
    if problem is None:
        problem = _record_problem(data, case)
    if problem is not None:
        warn_bad_file(record_path, problem)
        return None
    if data["version"] != RUN_VERSION or data["inputs"] != inputs:
        return None  # another format, or run with other FMUs: run again
    if data["failure"] is not None:
        return {"name": case.name, "cosim": None, "reference": None, "wall": None, "failure": data["failure"]}
    arrays = {}
    for kind in ("cosim", "reference"):
        entry = data["files"][kind]
        if entry is None:
            arrays[kind] = None
            continue
        path = record_path.parent / entry["file"]
        problem = _run_file_problem(path, entry, case)
        if problem is not None:
            warn_bad_file(path, problem)
            return None
        arrays[kind] = read_csv(path)
    return {"name": case.name, "cosim": arrays["cosim"], "reference": arrays["reference"], "wall": None,
            "failure": None}


def _record_problem(data, case):
    """What is wrong with a run record for ``case`` (None if nothing): its schema and its case."""
    expected = {"format", "version", "name", "inputs", "failure", "files"}
    if not (isinstance(data, dict) and set(data) == expected and data["format"] == _RUN_FORMAT):
        found = ", ".join(sorted(map(str, data))) if isinstance(data, dict) else type(data).__name__
        return f"is not a run record (found {found or 'nothing'}; expected {', '.join(sorted(expected))})"
    if data["name"] != case.name or not isinstance(data["inputs"], dict) or \
            data["inputs"].get("case") != plain(asdict(case)):
        return f"records another case ({data['name']!r}), not {case.name!r}"
    files = data["files"]
    if not (isinstance(files, dict) and set(files) == {"cosim", "reference"}
            and (data["failure"] is None or isinstance(data["failure"], str))):
        return "has no valid files and failure entries"
    for kind in ("cosim", "reference"):
        entry = files[kind]
        if entry is not None and not (isinstance(entry, dict) and set(entry) == {"file", "sha256", "rows"}
                                      and entry["file"] == f"{case.name}{'.reference' if kind == 'reference' else ''}.csv"):
            return f"has a {kind} entry that is not this case's file"
    if data["failure"] is None and files["cosim"] is None:
        return "records neither a run nor a failure"
    if case.reference and data["failure"] is None and files["reference"] is None:
        return "records no reference run, which this case has"
    return None


def _run_file_problem(path, entry, case):
    """What is wrong with a stored CSV of a run (None if nothing): its bytes, columns, values, time span."""
    if not path.exists():
        return "is missing"
    if file_sha256(path) != entry["sha256"]:
        return "is not the file its record was written with (SHA-256 differs)"
    try:
        result = read_csv(path)
    except ValueError as error:
        return f"does not parse ({error})"
    names = result.dtype.names or ()
    if "time" not in names or len(result) != entry["rows"] or len(result) < 2:
        return f"has not the recorded {entry['rows']} rows with a time column"
    values = np.column_stack([result[name] for name in names])
    time = result["time"]
    if not (np.all(np.isfinite(values)) and np.all(np.diff(time) > 0) and time[0] == 0.0
            and abs(time[-1] - case.stop_time) <= 1e-9 * max(1.0, case.stop_time)):
        return f"holds values that are not finite, or times not from 0 to {case.stop_time:g} s"
    return None


def _exit_on_interrupt():
    """(Worker processes of reproduce.) Ctrl-C reaches the whole process group; a worker then ends
    at once and silently (its half-written run is a .partial file), and the main process reports."""
    signal.signal(signal.SIGINT, lambda signum, frame: os._exit(130))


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
    built = build_fmus(fmu_dir)
    cases = chapter_v_cases(quick)
    # longest first, so that two processes finish together
    cases = sorted(cases, key=lambda case: -case.stop_time * (2 if case.plant == "nonlinear" else 1))
    identities = {name: fmu_identity(path) for name, path in built.items()}
    # the stored runs are checked here, so that a bad file is warned about once, in this process
    stored = {}
    for case in cases:
        inputs = _run_inputs(case, fmu_dir, identities)
        record_path = runs_dir / f"{case.name}.json"
        run = _stored_run(record_path, case, inputs) if record_path.exists() else None
        if run is not None:
            stored[case.name] = run
    missing = [case for case in cases if case.name not in stored]
    tasks = [dask.delayed(run_case)(case, fmu_dir, runs_dir, identities, reuse=False) for case in missing]
    schemes = () if quick else COUPLING_SCHEMES
    tasks += [dask.delayed(coupling_study)(scheme, fmu_dir) for scheme in schemes]
    digital = () if quick else [(m, p, s) for m in DIGITAL_METHODS for p, s in DIGITAL_CASES]
    tasks += [dask.delayed(digital_study)(m, p, s, fmu_dir) for m, p, s in digital]
    print(f"running {len(tasks)} tasks on {workers} processes ({len(stored)} runs stored and reused) ...")
    with ProgressBar(dt=1.0):
        outcomes = dask.compute(*tasks, scheduler="processes", num_workers=workers, initializer=_exit_on_interrupt)
    coupling_rows = [row for rows in outcomes[len(missing): len(missing) + len(schemes)] for row in rows] or None
    digital_rows = [row for rows in outcomes[len(missing) + len(schemes):] for row in rows] or None
    results = {**stored, **{outcome["name"]: outcome for outcome in outcomes[: len(missing)]}}
    elapsed = time.perf_counter() - started
    write_report(out_dir, cases, results, coupling_rows, elapsed, workers, digital_rows=digital_rows)
    print(
        f"wrote {out_dir / 'report.md'}, {out_dir / 'table_V8.csv'} and {out_dir / 'figures'}: "
        f"simulations {elapsed:.1f} s, in all {time.perf_counter() - started:.1f} s"
    )
    return 0
