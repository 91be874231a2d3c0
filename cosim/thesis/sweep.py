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
again over the same folder, does only what is missing, also when the grid was widened. A case that
fails (the loop diverges, an FMU refuses its inputs) is recorded with its reason and the sweep goes
on; a worker that dies is replaced and its case retried on another (Dask's own retry), then recorded
as failed.
"""
import csv
import dataclasses
import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Tuple

from controller_fmu import THESIS_POLES
from cosim.errors import CoSimulationError, InputError

from .cases import STOP_TIME, Case
from .experiments import simulate_case
from .metrics import table_v8_record

__all__ = [
    "GRID_PARAMETERS",
    "RESULT_COLUMNS",
    "SweepCase",
    "parse_values",
    "sweep_cases",
    "sweep_row",
    "run_sweep",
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
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        return [round(start + k * step, 12) for k in range(count)]
    values = []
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

    def key(self):
        """A name for the case's result file, the same for the same case in any sweep."""
        text = json.dumps(_plain(dataclasses.asdict(self)), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def thesis_cases(self, stop_time=STOP_TIME):
        """The linear and the nonlinear :class:`~cosim.thesis.cases.Case` of this point."""
        common = dict(theta0_deg=(self.theta1, self.theta2), kind="step", delta_deg=(self.step1, self.step2),
                      stop_time=stop_time, poles=tuple(self.poles), comm_step=self.comm_step, reference=False,
                      payload=self.payload, controller=self.controller, sample_period=self.sample_period)
        return (Case(f"sweep_{self.key()}_linear", plant="linear", **common),
                Case(f"sweep_{self.key()}_nonlinear", plant="nonlinear", **common))


def _plain(value):
    if isinstance(value, complex):
        return [value.real, value.imag]
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def sweep_cases(theta1=(0.0,), theta2=(0.0,), step1=(10.0,), step2=None, payload=(0.0,), poles=(THESIS_POLES,),
                comm_step=(None,), controller=("continuous",), sample_period=(None,)):
    """Every combination of the value lists, as :class:`SweepCase` (``step2=None``: equal steps).

    Raises
    ------
    SweepError
        For values a case cannot take (every problem listed).
    """
    problems = []
    if any(p < 0 for p in payload):
        problems.append(f"--payload must be >= 0 kg; got {list(payload)}")
    if any(c not in ("continuous", "digital") for c in controller):
        problems.append(f"--controller must be continuous or digital; got {list(controller)}")
    if any(h is not None and not h > 0 for h in comm_step):
        problems.append(f"--comm-step must be > 0 s; got {list(comm_step)}")
    if any(T is not None and not T > 0 for T in sample_period):
        problems.append(f"--sample-period must be > 0 s; got {list(sample_period)}")
    if any(len(p) != 6 for p in poles):
        problems.append("--poles: every set needs six poles")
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


def sweep_row(case, fmu_dir, stop_time=STOP_TIME):
    """Co-simulate a case's linear and nonlinear loops and measure them as Table V.8 does.

    Returns
    -------
    dict
        The case's parameters and RESULT_COLUMNS. ``stable`` is "Y" when both runs finished and the
        nonlinear response ended within SETTLE_LIMIT_DEG of its command, else "N" with a ``reason``.
    """
    row = {"key": case.key(), **_plain(dataclasses.asdict(case))}
    runs = {}
    for thesis_case in case.thesis_cases(stop_time):
        try:
            runs[thesis_case.plant] = simulate_case(thesis_case, fmu_dir)
        except (CoSimulationError, InputError) as error:  # diverged, or an FMU refused its inputs
            return _failed_row(case, f"{thesis_case.plant} arm: {str(error).splitlines()[0]}")
    linear, nonlinear = runs["linear"], runs["nonlinear"]
    start = (math.radians(case.theta1), math.radians(case.theta2))
    target = (start[0] + math.radians(case.step1), start[1] + math.radians(case.step2))
    row.update(table_v8_record(linear, nonlinear, start, target))
    final = math.degrees(max(abs(nonlinear["theta1"][-1] - target[0]), abs(nonlinear["theta2"][-1] - target[1])))
    stable = final <= SETTLE_LIMIT_DEG
    row["stable"] = "Y" if stable else "N"
    row["reason"] = "" if stable else f"ends {final:.3g} deg from its command at t = {stop_time:g} s"
    return row


def _failed_row(case, reason):
    """The row of a case that did not run to the end: no numbers, ``stable`` N and the reason."""
    return {"key": case.key(), **_plain(dataclasses.asdict(case)), **{name: math.nan for name in RESULT_COLUMNS},
            "slip": "-", "stable": "N", "reason": reason}


def _columns(cases, swept):
    equal_steps = all(c.step1 == c.step2 for c in cases)
    columns = ["theta10", "theta20"] + (["dv"] if equal_steps else ["dv1", "dv2"])
    columns += [name for name in ("payload", "poles", "comm_step", "controller", "sample_period") if name in swept]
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


def run_sweep(cases, out_dir, fmu_dir, swept=(), scheduler=None, workers=None, progress=True, stop_time=STOP_TIME):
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
        Worker processes of the local cluster (default: one per core).
    progress : bool
        A progress bar on standard error.

    Returns
    -------
    list of dict
        The rows, in the order of ``cases``.
    """
    from dask.distributed import Client, LocalCluster, as_completed  # optional at import: only sweeps need it

    out_dir = Path(out_dir)
    (out_dir / "cases").mkdir(parents=True, exist_ok=True)
    done = {}
    for case in cases:
        path = out_dir / "cases" / f"{case.key()}.json"
        if path.exists():
            done[case.key()] = json.loads(path.read_text())
    missing = [case for case in cases if case.key() not in done]
    columns = _columns(cases, swept)
    csv_path = out_dir / "sweep.csv"
    started = time.perf_counter()
    if missing:
        cluster = None
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(scheduler or cluster)
        try:
            futures = [client.submit(sweep_row, case, str(fmu_dir), stop_time, key=f"sweep-{case.key()}", pure=False)
                       for case in missing]
            by_future = dict(zip(futures, missing))
            # the rows done so far under this sweep's columns (a widened grid may add columns), then
            # each row as it finishes; rewritten in grid order at the end
            _write_csv(csv_path, columns, [done[case.key()] for case in cases if case.key() in done])
            with open(csv_path, "a", newline="") as handle:
                writer = csv.writer(handle)
                for count, future in enumerate(as_completed(futures), start=1):
                    case = by_future[future]
                    try:
                        row = future.result()
                    except Exception as error:  # noqa: BLE001 - a lost worker or a bug: recorded, the sweep goes on
                        row = _failed_row(case, f"{type(error).__name__}: {error}")
                    (out_dir / "cases" / f"{case.key()}.json.partial").write_text(json.dumps(row))
                    (out_dir / "cases" / f"{case.key()}.json.partial").replace(out_dir / "cases" / f"{case.key()}.json")
                    done[case.key()] = row
                    writer.writerow(_csv_row(row, columns))
                    handle.flush()
                    if progress:
                        _progress(count, len(missing), len(cases) - len(missing), started)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        if progress:
            print(file=sys.stderr)
    rows = [done[case.key()] for case in cases]
    _write_csv(csv_path, columns, rows)
    return rows


def _progress(count, total, resumed, started):
    width = 40
    filled = int(width * count / total)
    rate = count / max(time.perf_counter() - started, 1e-9) * 60.0
    print(f"\r[{'#' * filled}{' ' * (width - filled)}] {count}/{total} cases"
          f"{f' (+{resumed} resumed)' if resumed else ''}, {rate:.1f} per minute", end="", file=sys.stderr, flush=True)

