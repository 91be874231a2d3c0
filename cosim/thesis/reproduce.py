"""``armcosim reproduce``: all of Chapter V, linear and nonlinear, with our FMUs and master.

Every experiment (:mod:`cosim.thesis.cases`) is a command on a plant FMU coupled to a controller FMU by
:mod:`cosim.fmi.master`, plus, where a number is compared, the monolithic reference loop of
:mod:`cosim.analysis.reference`. The loops run on the native units (PlanarArmC, PlanarArmLinearC and the
native controller built for each design: no question of the report depends on which implementation
of a unit runs), and a few of them once more on the pythonfmu units, to show that the two kinds agree;
without a C compiler (and without Zig's) everything runs on the pythonfmu units, and the run says so.
No loop runs twice: every distinct loop is one task, and the studies that need a loop another task
runs (a reference, a longer run of the same loop) take its result. The tasks run in parallel processes
through Dask (the FMUs are built first, in the same processes); each writes its CSV as it goes
(``runs/<case>.csv.partial``, renamed when complete) and, last, ``runs/<case>.json``: the case's
settings, the identity (GUID, SHA-256) of the FMUs it ran and the SHA-256 of its CSV files, or the
reason it failed. A rerun loads a completed run instead of simulating it again only if that record
matches the case, the FMUs and the files (a file that does not is named in a warning and run again),
so an interrupted reproduction resumes where it stopped and never reuses another case's numbers.
"""
import concurrent.futures
import dataclasses
import math
import multiprocessing
import os
import signal
import time
from dataclasses import asdict
from pathlib import Path

import dask
import numpy as np

from controller_fmu import THESIS_POLES, manipulator_design
from cosim.analysis.reference import simulate_reference
from cosim.errors import CoSimulationError, InputError
from cosim.fmi.build import build_fmus
from cosim.fmi.identity import fmu_identity
from cosim.fmi.results import CsvWriter, read_csv, write_csv

from .cases import DIGITAL_V8_PERIOD, TABLE_V8_CASES, chapter_v_cases, unit_check_cases
from .chapter_studies import (  # noqa: F401 - the studies' names, as reproduce has always offered them
    COUPLING_SCHEMES,
    COUPLING_STEPS,
    DIGITAL_CASES,
    DIGITAL_METHODS,
    DIGITAL_PERIODS,
    DIGITAL_STOP,
    UNSETTLED_DEG,
    coupling_reference,
    coupling_study,
    digital_designs,
    digital_radii,
    digital_study,
)
from .experiments import RECORDED_COLUMNS, case_fmus, simulate_case
from .native import build_study_units, continuous_controller_fmu, digital_controller_fmu
from .printed import missing_data
from .progress import Progress, dask_progress
from .report import exact_linear_step_info, write_report
from .stored import file_sha256, plain, read_json, warn_bad_file, write_json

__all__ = ["run_case", "coupling_study", "digital_study", "reproduce", "COUPLING_SCHEMES", "COUPLING_STEPS",
           "DIGITAL_PERIODS", "DIGITAL_METHODS", "DIGITAL_CASES", "DIGITAL_STOP", "UNSETTLED_DEG"]

REFERENCE_INTERVAL = 1e-3


#: Version of the run records (``runs/<case>.json``); a run recorded in another version is run again.
RUN_VERSION = 1
_RUN_FORMAT = "armcosim-run"


def _run_inputs(case, fmu_dir, identities):
    """What a run depends on besides the code: the case's settings and its FMUs' identities."""
    return {"case": plain(asdict(case)),
            "fmus": {path.stem: identities.get(path.stem) for path in case_fmus(case, fmu_dir)}}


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
        fmu_identities = {path.stem: fmu_identity(path) for path in case_fmus(case, fmu_dir)}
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


def _build(kind, fmu_dir, items=()):
    """(A task.) Build FMUs into ``fmu_dir``: "python" the pythonfmu units, "native" the native arms
    (returns None, or why they cannot be built), "designs" the native controllers of ``items``."""
    if kind == "python":
        return build_fmus(fmu_dir)
    if kind == "native":
        return build_study_units(fmu_dir)
    for controller, theta_eq, poles, period, method in items:
        if controller == "digital":
            digital_controller_fmu(Path(fmu_dir) / "designs", theta_eq, period, method, poles=poles)
        else:
            continuous_controller_fmu(Path(fmu_dir) / "designs", theta_eq, poles=poles)
    return None


def _design_of(case):
    theta0 = tuple(math.radians(a) for a in case.theta0_deg)
    period = (case.sample_period or DIGITAL_V8_PERIOD) if case.controller == "digital" else None
    method = case.design_method if case.controller == "digital" else None
    return case.controller, theta0, tuple(case.poles), period, method


def _native_designs(quick):
    """The designs whose native controllers the run on the native units needs (keys of :func:`_design_of`)."""
    designs = sorted({_design_of(case) for case in _study_cases(quick, "native") if case.units == "native"}, key=repr)
    if not quick:
        designs += [("digital", theta_eq, None, T, method) for theta_eq, T, method in digital_designs()]
    return designs


def _study_cases(quick, units):
    """The cases of the run on these units, and the pythonfmu cases that check the native ones."""
    cases = [dataclasses.replace(case, units=units) for case in chapter_v_cases(quick)]
    if units == "native" and not quick:
        cases += unit_check_cases()
    return cases


def _digital_inputs(runs, plant, step_deg):
    """The reference and the 1 kHz delta run of the digital study's loop, from the runs that have them."""
    reference = runs.get(f"V8_0_0_{step_deg:g}_{plant}")
    delta = runs.get(f"D8_0_0_{step_deg:g}_{plant}")
    return (None if reference is None else reference["reference"],
            None if delta is None or delta["cosim"] is None else {DIGITAL_V8_PERIOD: delta["cosim"]})


def _digital_task(method, plant, step_deg, fmu_dir, units, reference_run, delta_run, radii):
    """(A task.) :func:`digital_study` with the loops other tasks ran and the method's radii."""
    runs = {}
    if reference_run is not None:
        runs[f"V8_0_0_{step_deg:g}_{plant}"] = reference_run
    if delta_run is not None and method == "delta":
        runs[f"D8_0_0_{step_deg:g}_{plant}"] = delta_run
    reference, runs_at = _digital_inputs(runs, plant, step_deg)
    return digital_study(method, plant, step_deg, fmu_dir, reference=reference, runs_at=runs_at, units=units,
                         radii=radii)


def _coupling_task(scheme, fmu_dir, units, reference, default_run):
    """(A task.) :func:`coupling_study` with the reference and Table V.8's run of the default scheme."""
    return coupling_study(scheme, fmu_dir, reference=reference,
                          default_run=None if default_run is None else default_run["cosim"], units=units)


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
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=context, initializer=_exit_on_interrupt) as pool:
        def compute(tasks, phase):
            with dask_progress(phase):
                return dask.compute(*tasks, scheduler="processes", pool=pool, chunksize=1)

        # the FMUs: the native arms and the native controller of every design in the processes, while this
        # one builds the pythonfmu units (as it always has: built in a worker during the test suite they
        # came out without their binaries, cause not found). The designs start with the arms: if the arms
        # cannot be built, neither can they, and their outcome is dropped.
        native = pool.submit(_build, "native", fmu_dir)
        designs = _native_designs(quick)
        chunks = [designs[k::2 * workers] for k in range(2 * workers)]  # small: they fill in after the arms
        built = [pool.submit(_build, "designs", fmu_dir, [_defaults(d) for d in chunk]) for chunk in chunks if chunk]
        progress = Progress(f"building the {len(designs)} designs", len(built))
        build_fmus(fmu_dir)
        why_not = native.result()
        units = "native" if why_not is None else "python"
        if why_not is not None:
            print(f"reproduce: the native FMUs cannot be built here ({why_not}); running every loop on the "
                  "pythonfmu units (slower)")
            concurrent.futures.wait(built)  # the same missing compiler: nothing to report twice
        else:
            for future in concurrent.futures.as_completed(built):
                future.result()
                progress.advance()
        cases = _study_cases(quick, units)
        # longest first, so that the processes finish together (a pythonfmu loop costs ~50 native ones)
        cases = sorted(cases, key=lambda case: -case.stop_time * (2 if case.plant == "nonlinear" else 1)
                       * (50 if case.units == "python" else 1))
        paths = {path for case in cases for path in case_fmus(case, fmu_dir)}
        identities = {path.stem: fmu_identity(path) for path in paths}
        # the stored runs are checked here, so that a bad file is warned about once, in this process
        stored = {}
        for case in cases:
            record_path = runs_dir / f"{case.name}.json"
            run = _stored_run(record_path, case, _run_inputs(case, fmu_dir, identities)) if record_path.exists() else None
            if run is not None:
                stored[case.name] = run
        runs = {case.name: stored.get(case.name) or dask.delayed(run_case)(case, fmu_dir, runs_dir, identities,
                                                                             reuse=False)
                for case in cases}
        missing = [case for case in cases if case.name not in stored]
        tasks = [runs[case.name] for case in missing]
        coupling, digital, radii = [], [], {}
        if not quick:
            reference = dask.delayed(coupling_reference)()
            coupling = [dask.delayed(_coupling_task)(scheme, fmu_dir, units, reference, runs.get("V8_0_0_10_linear"))
                        for scheme in COUPLING_SCHEMES]
            radii = {m: dask.delayed(digital_radii)(m) for m in DIGITAL_METHODS}  # once per method
            digital = [dask.delayed(_digital_task)(m, p, s, fmu_dir, units, runs.get(f"V8_0_0_{s:g}_{p}"),
                                                   runs.get(f"D8_0_0_{s:g}_{p}"), radii[m])
                       for m in DIGITAL_METHODS for p, s in DIGITAL_CASES]
        # the exact linear loop of each Table V.8 row (python-control), in the same processes
        names = {case.name for case in cases}
        rows = [row for row in TABLE_V8_CASES if "V8_{}_{}_{}_linear".format(*row) in names]
        exact = [dask.delayed(exact_linear_step_info)(*row) for row in rows]
        studies = len(coupling) + len(digital) + len(radii) + (0 if quick else 1) + len(exact)
        print(f"running {len(tasks) + studies} tasks on {workers} processes "
              f"({len(stored)} runs stored and reused; {units} units) ...")
        outcomes = compute(tasks + coupling + digital + exact, "simulations")
        done = outcomes[: len(tasks)]
        coupling_rows = [row for rows in outcomes[len(tasks): len(tasks) + len(coupling)] for row in rows] or None
        digital_rows = [row for rows in outcomes[len(tasks) + len(coupling): len(outcomes) - len(exact)]
                        for row in rows] or None
        exact_rows = dict(zip(rows, outcomes[len(outcomes) - len(exact):]))
        results = {**stored, **{outcome["name"]: outcome for outcome in done}}
        elapsed = time.perf_counter() - started
        with dask_progress("the report and its figures"):  # drawn in the same processes (their imports done)
            write_report(out_dir, cases, results, coupling_rows, elapsed, workers, digital_rows=digital_rows,
                         units=units, pool=pool, exact_rows=exact_rows)
    print(
        f"wrote {out_dir / 'report.md'}, {out_dir / 'table_V8.csv'} and {out_dir / 'figures'}: "
        f"simulations {elapsed:.1f} s, in all {time.perf_counter() - started:.1f} s"
    )
    return 0


def _defaults(design):
    """A design key with the thesis' poles where none is given."""
    controller, theta_eq, poles, period, method = design
    return controller, theta_eq, THESIS_POLES if poles is None else poles, period, method
