"""Studies at scale: Table V.8 rows over a grid of cases, on a Dask cluster.

A sweep is the product of value lists, one per swept parameter (:data:`GRID_PARAMETERS`):
equilibrium angles, steps, payload, pole sets, communication step, controller, sample period.
Every point is a :class:`SweepCase`; :func:`sweep_row` co-simulates its linear and nonlinear loop with
our FMUs exactly as ``armcosim reproduce`` does for Table V.8 (:func:`cosim.thesis.experiments.simulate_case`)
and returns one row with the definitions and units of ``table_V8.csv`` (:func:`cosim.thesis.metrics.table_v8_record`)
and more: ``max_tau`` [N.m], ``max_dtheta_e`` [deg(el)], ``stable`` and the reason of a failure.

:func:`run_sweep` runs the cases on a ``dask.distributed`` cluster -- a local one, one worker process
per core (each process has its own pythonfmu interpreter), or an existing scheduler -- and writes
each finished case at once (``cases/<key>.json``, then ``sweep.csv``): a sweep that was killed, run
again over the same folder, does only what is missing, also when the grid was widened. A stored case
is reused only if it was computed from the same inputs -- the case's settings, the stop time, the
FMUs' identity (GUID and SHA-256 of each .fmu the case uses) and the result format
(:data:`RESULT_VERSION`); anything else is computed again, and a case file that is not what its key
says (truncated, not the schema, another case's result) is named in a warning and computed again.
A case that fails (the loop diverges, an FMU refuses its inputs) is recorded with its reason and the
sweep goes on; a worker that dies is replaced and its case retried on another (Dask's own retry),
then recorded as failed; ``retry_failed`` runs recorded failures again. On the native units a Dask
task runs the cases of whole designs, up to CASES_PER_TASK (:func:`_tasks`: each design is then made
once, on one worker); a task whose worker died runs again, and then each of its cases alone, so that
a case that kills its worker is the only one recorded as failed for it.
"""
import contextlib
import csv
import dataclasses
import hashlib
import json
import logging
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Tuple

from controller_fmu import THESIS_POLES
from controller_fmu.digital import ARM_SAMPLE_PERIODS
from cosim.errors import CoSimulationError, InputError
from cosim.fmi.identity import FileVersionCache, fmu_identity
from plant_fmu.parameters import TABLE_II_1

from .cases import STOP_TIME, UNITS, Case
from .cluster import CLUSTER_CONFIG, local_cluster, quiet_distributed_logs
from .experiments import case_fmus, sample_period_of, simulate_case
from .metrics import table_v8_record
from .native import build_study_units
from .progress import Progress, is_terminal
from .stored import plain as _plain
from .stored import read_json, warn_bad_file, write_json

__all__ = [
    "GRID_PARAMETERS",
    "RESULT_COLUMNS",
    "RESULT_VERSION",
    "MAX_CASES",
    "MIN_COMM_STEP",
    "SweepCase",
    "grid_size",
    "parse_values",
    "sweep_cases",
    "sweep_row",
    "run_sweep",
    "local_cluster",
    "CLUSTER_CONFIG",
    "SweepError",
]

#: The parameters a sweep can span, with their unit on the command line.
GRID_PARAMETERS = ("theta1", "theta2", "step1", "step2", "payload", "poles", "comm_step", "controller",
                   "sample_period")
#: Result columns after the case's own (theta10, theta20, dv or dv1/dv2, and the swept parameters).
RESULT_COLUMNS = ("lin_po", "lin_st", "nl_po", "nl_st", "max_err", "slip", "max_tau", "max_dtheta_e", "stable",
                  "reason")
#: A nonlinear response that ends further than this from its command did not settle: unstable [deg].
SETTLE_LIMIT_DEG = 1.0
#: Version of the case files' format (``cases/<key>.json``); a file of another version is computed again.
RESULT_VERSION = 2
_CASE_FORMAT = "armcosim-sweep-case"
#: The most cases one sweep takes (counted from the value lists before any case is built): 100000
#: cases of 15 s take about an hour on two workers (ESTIMATED_WALL_PER_SECOND).
MAX_CASES = 100_000
#: The smallest communication step a sweep takes [s] (the master's refined start begins at 1e-5 s;
#: 15 s at 1e-6 s are already 15 million steps per run).
MIN_COMM_STEP = 1e-6
#: Wall time per simulated second of one case (its linear and nonlinear run) on one worker [s], on the
#: native units: ``python benchmarks/bench_sweep.py`` measured 800-870 cases of 15 s per minute and worker
#: (median and best of 4; 22.5 on the pythonfmu units).
ESTIMATED_WALL_PER_SECOND = 60.0 / 800.0 / 15.0
#: The FMUs a case runs, by its controller.
_CASE_FMUS = {"continuous": ("PlanarArm", "PlanarArmLinear", "PolePlacementController"),
              "digital": ("PlanarArm", "PlanarArmLinear", "DigitalPolePlacementController")}
_NUMBER_COLUMNS = tuple(name for name in RESULT_COLUMNS if name not in ("slip", "stable", "reason"))


class SweepError(InputError):
    """A sweep's grid or options are not what the sweep accepts."""


def parse_values(text, flag, kind=float):
    """``"a,b,c"`` or ``"start:stop:step"`` (stop included when on the grid) as a list.

    Parameters
    ----------
    text : str
    flag : str
        The command-line flag, for messages.
    kind : callable
        ``float`` (default) or ``str`` (no ranges).

    Examples
    --------
    >>> parse_values("-90,0,90", "--theta2")
    [-90.0, 0.0, 90.0]
    >>> parse_values("5:20:5", "--step")
    [5.0, 10.0, 15.0, 20.0]
    """
    text = str(text).strip()
    if kind is float and text.count(":") == 2:
        try:
            start, stop, step = (float(part) for part in text.split(":"))
        except ValueError as error:
            raise SweepError(f"{flag}: {text!r} is not start:stop:step of numbers") from error
        if not (math.isfinite(start) and math.isfinite(stop) and math.isfinite(step) and step > 0 and stop >= start):
            raise SweepError(f"{flag}: start:stop:step needs finite numbers with step > 0 and stop >= start; got {text!r}")
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > MAX_CASES:
            raise SweepError(f"{flag}: {text} has {count} values; a sweep takes at most {MAX_CASES} cases")
        return [round(start + k * step, 12) for k in range(count)]
    values = []
    if text.count(",") >= MAX_CASES:
        raise SweepError(f"{flag}: {text.count(',') + 1} values; a sweep takes at most {MAX_CASES} cases")
    for token in (t.strip() for t in text.split(",")):
        if not token:
            raise SweepError(f"{flag}: empty value in {text!r}")
        if kind is float:
            try:
                value = float(token)
            except ValueError as error:
                raise SweepError(f"{flag}: {token!r} is not a number") from error
            if not math.isfinite(value):
                raise SweepError(f"{flag}: {token!r} is not finite")
            values.append(value)
        else:
            values.append(token)
    return values


@dataclass(frozen=True)
class SweepCase:
    """One point of a sweep. Angles in deg, payload in kg, times in s (the command line's units).

    ``poles`` is a tuple of six complex poles (s-plane), ``controller`` "continuous" or "digital".
    ``ramp`` > 0 reaches the step by a ramp of that duration [s] (Fig. V.15) instead of at once;
    ``tau_max`` [N.m] is the holding torque of another stepper of the same step angle (stiffness
    proportional, design recomputed; None: Table II.1's); ``design_order`` 4 is the compensator
    designed on the fourth-order model (:mod:`controller_fmu.reduced_order`); ``linear`` False runs
    the nonlinear arm only (no ``lin_po``, ``lin_st``, ``max_err``: a search for slip needs no more).
    """

    theta1: float
    theta2: float
    step1: float
    step2: float
    payload: float = 0.0
    poles: Tuple[complex, ...] = THESIS_POLES
    comm_step: Optional[float] = None
    controller: str = "continuous"
    sample_period: Optional[float] = None
    ramp: float = 0.0
    tau_max: Optional[float] = None
    design_order: int = 6
    linear: bool = True

    def key(self):
        """A name for the case's result file, the same for the same case in any sweep."""
        key = self.__dict__.get("_key")
        if key is None:  # kept beside the fields (not one of them): a sweep asks each case's key often
            text = json.dumps(_plain(dataclasses.asdict(self)), sort_keys=True)
            key = hashlib.sha256(text.encode()).hexdigest()[:16]
            object.__setattr__(self, "_key", key)
        return key

    def thesis_cases(self, stop_time=STOP_TIME, units="python"):
        """The linear (unless ``linear`` is False) and the nonlinear :class:`~cosim.thesis.cases.Case` of this
        point, on ``units`` (:data:`cosim.thesis.cases.UNITS`)."""
        common = dict(theta0_deg=(self.theta1, self.theta2), kind="ramp" if self.ramp > 0 else "step",
                      delta_deg=(self.step1, self.step2), duration=self.ramp,
                      stop_time=stop_time, poles=tuple(self.poles), comm_step=self.comm_step, reference=False,
                      payload=self.payload, controller=self.controller, sample_period=self.sample_period,
                      tau_max=self.tau_max, design_order=self.design_order, units=units)
        nonlinear = Case(f"sweep_{self.key()}_nonlinear", plant="nonlinear", **common)
        if not self.linear:
            return (nonlinear,)
        return (Case(f"sweep_{self.key()}_linear", plant="linear", **common), nonlinear)


def sweep_cases(theta1=(0.0,), theta2=(0.0,), step1=(10.0,), step2=None, payload=(0.0,), poles=(THESIS_POLES,),
                comm_step=(None,), controller=("continuous",), sample_period=(None,)):
    """Every combination of the value lists, as :class:`SweepCase` (``step2=None``: equal steps).

    Raises
    ------
    SweepError
        For values a case cannot take (every problem listed).
    """
    problems = []
    bad_payloads = [m for m in payload if not _valid_payload(m)]
    if bad_payloads:
        problems.append(f"--payload must be >= 0 kg and at most {TABLE_II_1.max_payload:g} kg (10 times the "
                        f"arm's own mass, plant_fmu.parameters); got {bad_payloads}")
    if any(c not in ("continuous", "digital") for c in controller):
        problems.append(f"--controller must be continuous or digital; got {list(controller)}")
    if any(h is not None and not (math.isfinite(h) and h >= MIN_COMM_STEP) for h in comm_step):
        problems.append(f"--comm-step must be >= {MIN_COMM_STEP:g} s; got {list(comm_step)}")
    low, high = ARM_SAMPLE_PERIODS
    if any(T is not None and not (low <= T <= high) for T in sample_period):
        problems.append(f"--sample-period must lie in [{low:g}, {high:g}] s (the arm's digital design); "
                        f"got {list(sample_period)}")
    elif "digital" in controller:
        problems += comm_step_problems(comm_step, [T for T in sample_period if T is not None])
    if any(len(p) != 6 for p in poles):
        problems.append("--poles: every set needs six poles")
    size = grid_size(theta1, theta2, step1, step2, payload, poles, comm_step, controller, sample_period)
    if size > MAX_CASES:
        problems.append(f"the grid has {size} cases; a sweep takes at most {MAX_CASES} (split it, or use coarser "
                        "steps)")
    if problems:
        raise SweepError(problems)
    cases = []
    steps = [(a, a) for a in step1] if step2 is None else [(a, b) for a in step1 for b in step2]
    for t1 in theta1:
        for t2 in theta2:
            for s1, s2 in steps:
                for m in payload:
                    for p in poles:
                        for c in controller:
                            periods = sample_period if c == "digital" else (None,)
                            for T in periods:
                                for h in comm_step:
                                    cases.append(SweepCase(t1, t2, s1, s2, m, tuple(complex(x) for x in p), h, c,
                                                           T if c == "digital" else None))
    return list(dict.fromkeys(cases))  # a continuous case does not repeat for every sample period


def grid_size(theta1=(0.0,), theta2=(0.0,), step1=(10.0,), step2=None, payload=(0.0,), poles=(THESIS_POLES,),
              comm_step=(None,), controller=("continuous",), sample_period=(None,)):
    """The number of cases of :func:`sweep_cases` with these value lists (at most; repeated values
    count once in the grid), from the lists' lengths, without building a case.

    Examples
    --------
    >>> grid_size(theta2=range(360), step1=range(60))
    21600
    """
    steps = len(step1) if step2 is None else len(step1) * len(step2)
    controllers = sum(len(sample_period) if c == "digital" else 1 for c in set(controller))
    return len(theta1) * len(theta2) * steps * len(payload) * len(poles) * controllers * len(comm_step)


def comm_step_problems(comm_steps, sample_periods):
    """Problems of a digital case's communication steps: each must be T/k for a whole k >= 1."""
    problems = []
    for h in comm_steps:
        for T in sample_periods:
            if h is None:
                continue
            k = round(T / h)
            if not (k >= 1 and abs(k * h - T) <= 1e-9 * T):
                problems.append(f"--comm-step {h:g} s does not divide --sample-period {T:g} s: a digital case "
                                f"steps T/k for a whole k >= 1 (e.g. {T:g} or {T / 2:g} s)")
    return problems


def _valid_payload(mass):
    try:
        TABLE_II_1.replace(payload=mass)
    except ValueError:
        return False
    return True


def sweep_row(case, fmu_dir, stop_time=STOP_TIME, units="python"):
    """Co-simulate a case's linear and nonlinear loops and measure them as Table V.8 does (the linear
    columns NaN for a case with ``linear`` False), on the pythonfmu or the native units
    (:func:`cosim.thesis.experiments.case_fmus`).

    Returns
    -------
    dict
        The case's parameters and RESULT_COLUMNS. ``stable`` is "Y" when both runs finished and the
        nonlinear response ended within SETTLE_LIMIT_DEG of its command, else "N" with a ``reason``.
    """
    row = {"key": case.key(), **_plain(dataclasses.asdict(case))}
    runs = {}
    for thesis_case in case.thesis_cases(stop_time, units):
        try:
            runs[thesis_case.plant] = simulate_case(thesis_case, fmu_dir)
        except (CoSimulationError, InputError) as error:  # diverged, or an FMU refused its inputs
            return _failed_row(case, f"{thesis_case.plant} arm: {str(error).splitlines()[0]}")
    nonlinear = runs["nonlinear"]
    start = (math.radians(case.theta1), math.radians(case.theta2))
    target = (start[0] + math.radians(case.step1), start[1] + math.radians(case.step2))
    row.update(table_v8_record(runs.get("linear", nonlinear), nonlinear, start, target))
    if "linear" not in runs:  # the nonlinear arm only: nothing to compare it with
        row.update(lin_po=math.nan, lin_st=math.nan, max_err=math.nan)
    final = math.degrees(max(abs(nonlinear["theta1"][-1] - target[0]), abs(nonlinear["theta2"][-1] - target[1])))
    stable = final <= SETTLE_LIMIT_DEG
    row["stable"] = "Y" if stable else "N"
    row["reason"] = "" if stable else f"ends {final:.3g} deg from its command at t = {stop_time:g} s"
    row["failed"] = False
    return row


def _failed_row(case, reason):
    """The row of a case that did not run to the end: no numbers, ``stable`` N and the reason."""
    return {"key": case.key(), **_plain(dataclasses.asdict(case)), **{name: math.nan for name in RESULT_COLUMNS},
            "slip": "-", "stable": "N", "reason": reason, "failed": True}


def _columns(cases, swept):
    equal_steps = all(c.step1 == c.step2 for c in cases)
    columns = ["theta10", "theta20"] + (["dv"] if equal_steps else ["dv1", "dv2"])
    columns += [name for name in ("payload", "poles", "comm_step", "controller", "sample_period", "ramp", "tau_max",
                                  "design_order") if name in swept]
    return columns + list(RESULT_COLUMNS)


def _csv_row(row, columns):
    values = {"theta10": row["theta1"], "theta20": row["theta2"], "dv": row["step1"], "dv1": row["step1"],
              "dv2": row["step2"], **row}
    if "poles" in columns:
        values["poles"] = ";".join(f"{complex(*p)}" for p in row["poles"])
    return [values.get(name, "") for name in columns]


def _write_csv(path, columns, rows):
    """``sweep.csv`` anew (through a partial file, so that a reader never sees half of it)."""
    partial = path.with_suffix(".csv.partial")
    with open(partial, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow(_csv_row(row, columns))
    partial.replace(path)


def run_sweep(cases, out_dir, fmu_dir, swept=(), scheduler=None, workers=None, progress=True, stop_time=STOP_TIME,
              retry_failed=False, units="native"):
    """Run the cases on Dask, writing each finished case at once; resume what is already done.

    Parameters
    ----------
    cases : list of SweepCase
    out_dir : path-like
        ``cases/<key>.json`` per finished case and ``sweep.csv`` (one row per case, grid order).
    fmu_dir : path-like
        The built FMUs (every worker reads them).
    swept : iterable of str
        The parameters with more than one value, written as columns.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running scheduler; default a local cluster.
    workers : int, optional
        Worker processes of the local cluster (default: one per core), >= 1.
    progress : bool
        The plan (cases stored, to compute, a time estimate) and the progress on standard error: a bar
        on a terminal, elsewhere (a log, CI) one line at every further tenth of the cases.
    stop_time : float
        Simulated time of every run [s], finite and > 0.
    retry_failed : bool
        Run the cases stored as failed (a run that did not reach the end) again.
    units : {"native", "python"}
        Which FMUs run the loops: the native C units (PlanarArmC, PlanarArmLinearC, built into
        ``fmu_dir`` for this machine if missing, and one native controller per design, built into
        ``fmu_dir/designs`` by the worker that first runs a case of it) or the pythonfmu units of
        ``fmu_dir``. Without a C
        compiler (and without Zig's) "native" falls back to "python" and says so in one line.

    Returns
    -------
    list of dict
        The rows, in the order of ``cases``.

    Raises
    ------
    SweepError
        Bad options (every problem listed), or digital cases whose communication step does not
        divide the controller FMU's own sample period.
    cosim.fmi.identity.FmuFileError
        An FMU in ``fmu_dir`` that is missing or not a readable FMU (before any case runs).

    Warns
    -----
    cosim.thesis.stored.ResultFileWarning
        For every stored case file that is not what its key says; the case is computed again.
    """
    problems = []
    if not (isinstance(stop_time, (int, float)) and math.isfinite(stop_time) and stop_time > 0):
        problems.append(f"--stop-time must be a finite number > 0 s; got {stop_time!r}")
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        problems.append(f"--workers must be a whole number >= 1; got {workers!r}")
    if units not in UNITS:
        problems.append(f"units must be one of {', '.join(UNITS)}; got {units!r}")
    if problems:
        raise SweepError(problems)
    fmu_dir = Path(fmu_dir)
    needed = sorted({name for case in cases for name in _CASE_FMUS[case.controller]})
    for name in needed:  # each FMU checked and hashed once per version of it in this process
        _identity_here(fmu_dir / f"{name}.fmu")
    if units == "native":
        units = _native_units(fmu_dir)

    if any(case.controller == "digital" and case.sample_period is None for case in cases):
        default = sample_period_of(fmu_dir / "DigitalPolePlacementController.fmu")
        problems = comm_step_problems(sorted({c.comm_step for c in cases if c.controller == "digital"}, key=str),
                                      [default])
        if problems:
            raise SweepError([p + " (the controller FMU's default sample period)" for p in problems])

    from dask.distributed import Client, as_completed  # optional at import: only sweeps need it

    out_dir = Path(out_dir)
    (out_dir / "cases").mkdir(parents=True, exist_ok=True)
    done = {}
    recomputed = {}  # why stored cases are computed again -> count
    for case in cases:
        key = case.key()
        path = out_dir / "cases" / f"{key}.json"
        if key in done or not path.exists():
            continue
        inputs = _inputs(case, stop_time, _fmu_identities(case, fmu_dir, stop_time, units))
        row, why = _stored_row(path, case, inputs)
        if row is None:
            recomputed[why] = recomputed.get(why, 0) + 1
        elif row["failed"] and retry_failed:
            recomputed["a failure, retried"] = recomputed.get("a failure, retried", 0) + 1
        else:
            done[key] = row
    missing = list({case.key(): case for case in cases if case.key() not in done}.values())
    columns = _columns(cases, swept)
    csv_path = out_dir / "sweep.csv"
    started = time.perf_counter()
    if missing:
        cluster = None if scheduler is not None else local_cluster(workers)
        client = Client(scheduler or cluster)
        lines = None if not progress or is_terminal(sys.stderr) else Progress(
            "sweep", len(missing), sys.stderr, unit="cases")
        try:
            if progress:
                _print_plan(cases, missing, recomputed, stop_time, len(client.scheduler_info()["workers"]))
            tasks = _tasks(missing, units, sum(client.nthreads().values()))
            by_future = {}

            def submit(task, prefix="sweep"):  # the first task runs first (a higher priority)
                future = client.submit(_sweep_rows, task, str(fmu_dir), stop_time, units, pure=False,
                                       key=f"{prefix}-{task[0].key()}", priority=len(tasks) - len(by_future))
                by_future[future] = task
                return future

            finished = as_completed([submit(task) for task in tasks])
            # the rows done so far under this sweep's columns (a widened grid may add columns), then
            # each row as it finishes; rewritten in grid order at the end
            _write_csv(csv_path, columns, [done[case.key()] for case in cases if case.key() in done])
            count = 0
            with open(csv_path, "a", newline="") as handle:
                writer = csv.writer(handle)
                for future in finished:
                    task = by_future[future]
                    try:
                        results = future.result()
                    except Exception as error:  # noqa: BLE001 - a lost worker or a bug: recorded, the sweep goes on
                        if len(task) > 1:  # each case on its own: a case that kills its worker takes no other with it
                            for case in task:
                                finished.add(submit([case], prefix="sweep-alone"))
                            continue
                        results = [(_failed_row(task[0], f"{type(error).__name__}: {error}"), None)]
                    for case, (row, fmus) in zip(task, results):
                        if fmus is None:  # the case failed before its FMUs were known there
                            # a design that cannot be built or an unreadable FMU: then none are recorded
                            with contextlib.suppress(ValueError, RuntimeError, OSError):
                                fmus = _fmu_identities(case, fmu_dir, stop_time, units)
                        write_json(out_dir / "cases" / f"{case.key()}.json",
                                   {"format": _CASE_FORMAT, "version": RESULT_VERSION, "key": case.key(),
                                    "inputs": _inputs(case, stop_time, fmus or {}), "row": row})
                        done[case.key()] = row
                        writer.writerow(_csv_row(row, columns))
                        handle.flush()
                        count += 1
                        if lines is not None:
                            lines.advance()
                        elif progress:
                            _progress(count, len(missing), len(cases) - len(missing), started)
        except KeyboardInterrupt:
            # every finished case is stored; the cluster stops with the cases it was running, which
            # distributed reports at length: nothing of it is news
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            if progress and lines is None:
                print(file=sys.stderr)
            if cluster is not None:
                with contextlib.suppress(OSError, TimeoutError):
                    client.run(quiet_distributed_logs)
            raise
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        if progress and lines is None:
            print(file=sys.stderr)
    rows = [done[case.key()] for case in cases]
    _write_csv(csv_path, columns, rows)
    return rows


def _native_units(fmu_dir):
    """"native" if the native arms are in ``fmu_dir`` or can be built there (they are then), else
    "python", with one line that says why."""
    arms = [fmu_dir / "PlanarArmC.fmu", fmu_dir / "PlanarArmLinearC.fmu"]
    why_not = None if all(path.is_file() for path in arms) else build_study_units(fmu_dir)
    if why_not is not None:
        print(f"sweep: the native FMUs cannot be built here ({why_not}); running every case on the pythonfmu "
              "units (slower)", file=sys.stderr)
        return "python"
    return "native"


def _fmu_identities(case, fmu_dir, stop_time, units):
    """The identities (:func:`_identity_here`) of every FMU a case's loops run, by name: on the native units the arms and
    the design's native controller (built into ``fmu_dir/designs`` if missing, by
    :func:`~cosim.thesis.experiments.case_fmus`), on the pythonfmu units those of its controller."""
    fmu_dir = Path(fmu_dir)
    if units == "native":
        loops = case.thesis_cases(stop_time, "native")  # both loops run the same design
        paths = sorted({path for loop in loops for path in case_fmus(loop, fmu_dir)}, key=lambda path: path.stem)
    else:
        paths = [fmu_dir / f"{name}.fmu" for name in _CASE_FMUS[case.controller]]
    return {path.stem: _identity_here(path) for path in paths}


_IDENTITIES = FileVersionCache(limit=1024)  # a worker's cases share a few FMUs, as do the sweeps of a process


def _identity_here(path):
    """:func:`~cosim.fmi.identity.fmu_identity` of a file, computed once per version of it in this process."""
    return _IDENTITIES.get(path, lambda: fmu_identity(path))


def _sweep_rows(cases, fmu_dir, stop_time, units):
    """(A task, run on a worker.) Each case's :func:`sweep_row` with the identities of the FMUs it ran
    (found, and a native design's controller built, here), in order: ``[(row, fmus), ...]``; a case
    that fails anyhow gets its failed row (and ``fmus`` None if they were not found) and the next runs."""
    results = []
    for case in cases:
        fmus = None
        try:
            fmus = _fmu_identities(case, fmu_dir, stop_time, units)
            row = sweep_row(case, fmu_dir, stop_time, units)
        except Exception as error:  # noqa: BLE001 - a bug or an FMU that cannot be built: this case's failure
            row = _failed_row(case, f"{type(error).__name__}: {error}")
        results.append((row, fmus))
    return results


#: The most cases a task runs on the native units (some 0.5 s of work): each task costs the process
#: that runs the sweep ~4-6 ms of Dask's CPU (its scheduler, the nannies, the client), which two workers
#: on two cores take from the cases.
CASES_PER_TASK = 8


def _tasks(cases, units, threads):
    """The cases in tasks, in the order they should start. On the native units the cases of one
    design (the same equilibrium, poles, controller and sample period, or else the same stepper and
    design order) go together, whole designs a task while they fit in CASES_PER_TASK: a worker then
    computes a design and reads its controller's model description (~20 ms) once for all of its
    cases. The last ``2 * threads`` cases run one a task, so that no worker waits long for another at
    the end. Which cases share a task changes only the time, not a result."""
    if units != "native" or len(cases) <= 2 * threads:
        return [[case] for case in cases]
    groups = {}
    for case in cases:
        design = (case.theta1, case.theta2, case.poles, case.controller, case.sample_period, case.tau_max,
                  case.design_order)
        groups.setdefault(design, []).append(case)
    ordered = [case for group in groups.values() for case in group]
    alone = 2 * max(threads, 1)
    grouped = len(ordered) - alone  # the cases before the last 2 * threads
    tasks, position = [], 0
    for group in groups.values():
        group = group[: max(0, grouped - position)]
        position += len(group)
        if tasks and len(tasks[-1]) + len(group) > CASES_PER_TASK:
            tasks.append([])  # a design that does not fit starts a task of its own
        while group:
            if not tasks or len(tasks[-1]) == CASES_PER_TASK:
                tasks.append([])
            room = CASES_PER_TASK - len(tasks[-1])
            tasks[-1].extend(group[:room])
            group = group[room:]
    return tasks + [[case] for case in ordered[grouped:]]


def _inputs(case, stop_time, fmus):
    """Everything a case's result depends on besides the code: its settings, the stop time, its FMUs."""
    return {"case": _plain(dataclasses.asdict(case)), "stop_time": float(stop_time), "fmus": fmus}


def _stored_row(path, case, inputs):
    """The row stored in ``path`` if it is this case's, computed from ``inputs``: (row, None); else
    (None, why it is computed again). A file that is not what its key says is warned about."""
    data, problem = read_json(path)
    if problem is None:
        if isinstance(data, dict) and "format" not in data and data.get("key") == case.key() and "reason" in data:
            return None, "written by an older armcosim (a bare row, result format 1)"
        problem = _case_file_problem(data, case)
    if problem is not None:
        warn_bad_file(path, problem)
        return None, "an unusable file (warned above)"
    if data["version"] != RESULT_VERSION:
        return None, f"of result format {data['version']!r}, not {RESULT_VERSION}"
    if data["inputs"]["stop_time"] != inputs["stop_time"]:
        return None, f"computed with another stop time (not {inputs['stop_time']:g} s)"
    if data["inputs"]["fmus"] != inputs["fmus"]:
        return None, "computed with other FMUs (GUID or content)"
    if data["inputs"] != inputs:
        return None, "computed from other inputs"
    return data["row"], None


def _case_file_problem(data, case):
    """What is wrong with a case file's content for ``case`` (None if nothing): its schema and key."""
    if not isinstance(data, dict):
        return f"holds {type(data).__name__} {json.dumps(data)[:40]}, not a case object"
    expected = {"format", "version", "key", "inputs", "row"}
    if set(data) != expected or data["format"] != _CASE_FORMAT:
        return (f"is not a sweep case file (entries {', '.join(sorted(map(str, data))) or 'none'}; expected "
                f"{', '.join(sorted(expected))} with format {_CASE_FORMAT})")
    key, plain = case.key(), _plain(dataclasses.asdict(case))
    inputs, row = data["inputs"], data["row"]
    if data["key"] != key:
        return f"holds the result of case {data['key']!r}, not of {key!r}"
    if not (isinstance(inputs, dict) and set(inputs) == {"case", "stop_time", "fmus"}
            and isinstance(inputs["fmus"], dict) and isinstance(inputs["stop_time"], (int, float))):
        return "has no valid inputs entry (case, stop_time, fmus)"
    if inputs["case"] != plain:
        return f"holds another case's result ({inputs['case']!r})"
    needed = ("key", *plain, *RESULT_COLUMNS, "failed")
    if not isinstance(row, dict) or any(name not in row for name in needed):
        missing = [name for name in needed if not isinstance(row, dict) or name not in row]
        return f"has a row without {', '.join(missing)}"
    if row["key"] != key or any(row[name] != value for name, value in plain.items()):
        return "has a row of another case"
    bad = [name for name in _NUMBER_COLUMNS if type(row[name]) not in (int, float)]
    if bad or row["slip"] not in ("Y", "N", "-") or row["stable"] not in ("Y", "N") \
            or not isinstance(row["reason"], str) or type(row["failed"]) is not bool:
        return f"has a row whose values are not of the schema ({', '.join(bad) or 'slip, stable, reason or failed'})"
    return None


def _print_plan(cases, missing, recomputed, stop_time, workers):
    """The plan on standard error: cases stored and reused, to compute (and why), a time estimate."""
    reused = len({case.key() for case in cases}) - len(missing)
    seconds = len(missing) * stop_time * ESTIMATED_WALL_PER_SECOND / max(workers, 1)
    estimate = (f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60.0:.0f} min" if seconds < 7200
                else f"{seconds / 3600.0:.1f} h")
    print(f"sweep: {len(missing)} of {reused + len(missing)} cases to compute ({reused} stored and reused), about "
          f"{estimate} on {workers} worker{'s' if workers != 1 else ''} ({ESTIMATED_WALL_PER_SECOND:.2f} s of wall "
          f"per simulated second of a case)", file=sys.stderr)
    for why, count in recomputed.items():
        print(f"sweep: {count} stored case{'s' if count != 1 else ''} computed again: {why}", file=sys.stderr)


def _progress(count, total, resumed, started):
    width = 40
    filled = int(width * count / total)
    rate = count / max(time.perf_counter() - started, 1e-9) * 60.0
    print(f"\r[{'#' * filled}{' ' * (width - filled)}] {count}/{total} cases"
          f"{f' (+{resumed} resumed)' if resumed else ''}, {rate:.1f} per minute", end="", file=sys.stderr, flush=True)

