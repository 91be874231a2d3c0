"""cosim.thesis.sweep and ``armcosim sweep``: the grid, a row against the single-case run, resume, and a
Dask scheduler with workers started here on loopback."""
import hashlib
import json
import math
import os
import shutil
import socket
import subprocess
import sys
import time
import zipfile

import pytest

from cosim.cli import _sweep_grid, build_parser
from cosim.thesis.cases import Case
from cosim.thesis.experiments import simulate_case
from cosim.thesis.metrics import table_v8_record
from cosim.fmi.identity import FmuFileError
from cosim.thesis.stored import ResultFileWarning
from cosim.thesis.sweep import (
    SweepCase,
    SweepError,
    grid_size,
    local_cluster,
    parse_values,
    run_sweep,
    sweep_cases,
    sweep_row,
)
from cosim.thesis.sweep import CASES_PER_TASK, _tasks

STOP = 3.0  # s: long enough for the transient's metrics to differ between cases, short for the tests


def test_values_are_lists_or_ranges():
    assert parse_values("-90,0,90", "--theta2") == [-90.0, 0.0, 90.0]
    assert parse_values("5:60:5", "--step") == [5.0 * k for k in range(1, 13)]
    assert parse_values("0:1:0.25", "--payload") == [0.0, 0.25, 0.5, 0.75, 1.0]
    for bad in ("a,b", "1:0:1", "0:1:0", "1,,2", "nan"):
        with pytest.raises(SweepError, match="--x"):
            parse_values(bad, "--x")


def test_the_command_line_takes_negative_values_with_equals():
    arguments = build_parser().parse_args(["sweep", "--theta2=-90,0,90", "--step=10,30", "--out", "x"])
    grid, swept = _sweep_grid(arguments)
    assert grid["theta2"] == [-90.0, 0.0, 90.0] and grid["step1"] == [10.0, 30.0]
    assert swept == {"theta2", "step1"}
    assert len(sweep_cases(**grid)) == 6


def test_bad_grids_are_refused_with_every_problem():
    with pytest.raises(SweepError) as raised:
        sweep_cases(payload=(-1.0,), controller=("fuzzy",), comm_step=(-1e-3,))
    for fragment in ("--payload", "--controller", "--comm-step"):
        assert fragment in str(raised.value)


def test_a_row_equals_the_single_case_cosimulation(fmu_paths):
    """The sweep's row for (0, 0, 10), through a Dask worker, against the two co-simulations run here."""
    fmu_dir = fmu_paths["PlanarArm"].parent
    case = SweepCase(0.0, 0.0, 10.0, 10.0)
    common = dict(theta0_deg=(0.0, 0.0), kind="step", delta_deg=(10.0, 10.0), stop_time=STOP)
    linear = simulate_case(Case("a", plant="linear", **common), fmu_dir)
    nonlinear = simulate_case(Case("b", plant="nonlinear", **common), fmu_dir)
    expected = table_v8_record(linear, nonlinear, (0.0, 0.0), (math.radians(10.0),) * 2)
    row = sweep_row(case, fmu_dir, STOP)
    assert {name: row[name] for name in expected} == expected
    assert expected["slip"] == "N" and 4.2 < expected["max_tau"] < 4.3  # Table V.8: no slip at 10 deg
    assert row["stable"] == "Y"


def test_the_remedy_parameters_are_case_settings(fmu_paths):
    """ramp, tau_max, design_order and linear enter the key; a ramp case and a stronger stepper's run the
    single-case co-simulations they name; a case without the linear arm has no linear columns."""
    fmu_dir = fmu_paths["PlanarArm"].parent
    keys = {SweepCase(0.0, 0.0, 30.0, 30.0, **extra).key()
            for extra in ({}, {"ramp": 0.4}, {"tau_max": 8.6}, {"design_order": 4}, {"linear": False})}
    assert len(keys) == 5
    case = SweepCase(0.0, 0.0, 30.0, 30.0, ramp=0.4, tau_max=8.6, linear=False)
    row = sweep_row(case, fmu_dir, STOP)
    nonlinear = simulate_case(Case("c", theta0_deg=(0.0, 0.0), kind="ramp", delta_deg=(30.0, 30.0), plant="nonlinear",
                                   stop_time=STOP, duration=0.4, tau_max=8.6), fmu_dir)
    expected = table_v8_record(nonlinear, nonlinear, (0.0, 0.0), (math.radians(30.0),) * 2)
    assert {name: row[name] for name in ("nl_po", "nl_st", "slip", "max_tau", "max_dtheta_e")} == \
        {name: expected[name] for name in ("nl_po", "nl_st", "slip", "max_tau", "max_dtheta_e")}
    assert all(math.isnan(row[name]) for name in ("lin_po", "lin_st", "max_err"))
    # the stronger stepper's torque angle: 45 deg(el) at its own tau_max (stiffness scaled with it)
    assert row["max_dtheta_e"] == pytest.approx(45.0 * row["max_tau"] / 8.6, rel=1e-3)


def test_a_digital_case_without_a_sample_period_runs_at_the_fmus_default(fmu_paths):
    """sweep_cases(controller=("digital",)) leaves T unset: the case runs at the FMU's 1 ms, as T = 1 ms does."""
    fmu_dir = fmu_paths["PlanarArm"].parent
    default = sweep_row(sweep_cases(controller=("digital",))[0], fmu_dir, STOP)
    explicit = sweep_row(sweep_cases(controller=("digital",), sample_period=(1e-3,))[0], fmu_dir, STOP)
    assert default["stable"] == "Y", default["reason"]
    assert {name: default[name] for name in ("lin_po", "nl_po", "max_err", "slip")} == \
        {name: explicit[name] for name in ("lin_po", "nl_po", "max_err", "slip")}


def test_a_rerun_resumes_and_a_widened_grid_adds_only_what_is_missing(fmu_paths, tmp_path):
    fmu_dir = fmu_paths["PlanarArm"].parent
    first = sweep_cases(theta2=(0.0, 90.0))
    rows = run_sweep(first, tmp_path, fmu_dir, swept={"theta2"}, workers=2, progress=False, stop_time=STOP)
    files = {path.name: path.stat().st_mtime_ns for path in (tmp_path / "cases").glob("*.json")}
    assert len(files) == 2 and [row["theta2"] for row in rows] == [0.0, 90.0]
    widened = sweep_cases(theta2=(-45.0, 0.0, 90.0))
    again = run_sweep(widened, tmp_path, fmu_dir, swept={"theta2"}, workers=1, progress=False, stop_time=STOP)
    after = {path.name: path.stat().st_mtime_ns for path in (tmp_path / "cases").glob("*.json")}
    assert len(after) == 3 and all(after[name] == mtime for name, mtime in files.items())  # not run again
    assert [row["theta2"] for row in again] == [-45.0, 0.0, 90.0]
    assert again[1] == rows[0] and again[2] == rows[1]
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    assert lines[0].startswith("theta10,theta20,dv,lin_po") and len(lines) == 4


def test_a_failing_case_is_recorded_and_the_sweep_goes_on(fmu_paths, tmp_path):
    """A communication step beyond the coupling's stable range (2 ms: it diverges from 0.6 ms) makes
    that case diverge alone: the reason is the FMU's refusal of the non-finite input (pythonfmu units)
    or of a non-finite state (the native arm's fmi2Error: "the loop is unstable")."""
    cases = sweep_cases(comm_step=(5e-4, 2e-3))
    rows = run_sweep(cases, tmp_path, fmu_paths["PlanarArm"].parent, swept={"comm_step"}, workers=2, progress=False,
                     stop_time=STOP)
    assert [row["stable"] for row in rows] == ["Y", "N"]
    assert any(word in rows[1]["reason"] for word in ("must be finite", "diverge", "unstable")), rows[1]["reason"]
    assert json.loads((tmp_path / "cases" / f"{cases[1].key()}.json").read_text())["row"]["stable"] == "N"


def _free_port():
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_a_scheduler_and_workers_on_loopback_give_the_local_numbers(fmu_paths, tmp_path):
    pytest.importorskip("distributed")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    workers = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nworkers", "2",
                                "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    try:
        from dask.distributed import Client

        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout=5) as client:
                    if len(client.scheduler_info()["workers"]) >= 2:
                        break
            except OSError:
                pass
            assert time.monotonic() < deadline, "the scheduler and its workers did not come up"
            time.sleep(0.5)
        cases = sweep_cases(theta2=(0.0, 135.0), step1=(10.0, 30.0))
        fmu_dir = fmu_paths["PlanarArm"].parent
        remote = run_sweep(cases, tmp_path / "remote", fmu_dir, swept={"theta2", "step1"}, scheduler=address,
                           progress=False, stop_time=STOP)
        local = run_sweep(cases, tmp_path / "local", fmu_dir, swept={"theta2", "step1"}, workers=1, progress=False,
                          stop_time=STOP)
        assert remote == local
        assert (tmp_path / "remote" / "sweep.csv").read_text() == (tmp_path / "local" / "sweep.csv").read_text()
    finally:
        for process in (workers, scheduler):
            process.terminate()
        for process in (workers, scheduler):
            process.wait(timeout=30)


# -- results reused only when they came from the same inputs; bad case files; bad input -------------------


@pytest.fixture(scope="module")
def scheduler():
    """One local Dask cluster (one worker process) for the storage tests (local_cluster: this process'
    environment stays as it was)."""
    with local_cluster(1) as cluster:
        yield cluster.scheduler_address


def _case_file(folder, case):
    return folder / "cases" / f"{case.key()}.json"


def test_a_stored_case_is_reused_only_for_the_same_stop_time_and_fmus(fmu_paths, tmp_path, scheduler):
    """A row computed with --stop-time 1 is not reused by a 3 s sweep; a changed FMU file (same GUID,
    other bytes) makes every case that runs it be computed again."""
    fmu_dir = tmp_path / "fmus"
    shutil.copytree(fmu_paths["PlanarArm"].parent, fmu_dir)
    case = SweepCase(0.0, 0.0, 10.0, 10.0)
    short = run_sweep([case], tmp_path / "out", fmu_dir, scheduler=scheduler, progress=False, stop_time=1.0)
    stamp = _case_file(tmp_path / "out", case).stat().st_mtime_ns
    again = run_sweep([case], tmp_path / "out", fmu_dir, scheduler=scheduler, progress=False, stop_time=1.0)
    assert again == short and _case_file(tmp_path / "out", case).stat().st_mtime_ns == stamp  # reused
    longer = run_sweep([case], tmp_path / "out", fmu_dir, scheduler=scheduler, progress=False, stop_time=STOP)
    assert longer == [sweep_row(case, fmu_dir, STOP)] != short  # computed again, at 3 s
    assert json.loads(_case_file(tmp_path / "out", case).read_text())["inputs"]["stop_time"] == STOP
    stamp = _case_file(tmp_path / "out", case).stat().st_mtime_ns
    # the linear arm the case ran: the native one (or, where none can be built, the pythonfmu one)
    ran = json.loads(_case_file(tmp_path / "out", case).read_text())["inputs"]["fmus"]
    linear_arm = "PlanarArmLinearC" if "PlanarArmLinearC" in ran else "PlanarArmLinear"
    with zipfile.ZipFile(fmu_dir / f"{linear_arm}.fmu", "a") as archive:  # same model, other bytes
        archive.writestr("documentation/note.txt", "changed")
    run_sweep([case], tmp_path / "out", fmu_dir, scheduler=scheduler, progress=False, stop_time=STOP)
    stored = json.loads(_case_file(tmp_path / "out", case).read_text())
    assert _case_file(tmp_path / "out", case).stat().st_mtime_ns != stamp
    assert stored["inputs"]["fmus"][linear_arm]["sha256"] == \
        hashlib.sha256((fmu_dir / f"{linear_arm}.fmu").read_bytes()).hexdigest()


def test_recorded_failures_are_run_again_only_with_retry_failed(fmu_paths, tmp_path, scheduler):
    fmu_dir = fmu_paths["PlanarArm"].parent
    cases = sweep_cases(comm_step=(5e-4, 2e-3))  # 2 ms diverges: a recorded failure
    rows = run_sweep(cases, tmp_path, fmu_dir, swept={"comm_step"}, scheduler=scheduler, progress=False,
                     stop_time=STOP)
    assert [row["failed"] for row in rows] == [False, True]
    stamps = [_case_file(tmp_path, case).stat().st_mtime_ns for case in cases]
    run_sweep(cases, tmp_path, fmu_dir, swept={"comm_step"}, scheduler=scheduler, progress=False, stop_time=STOP)
    assert [_case_file(tmp_path, case).stat().st_mtime_ns for case in cases] == stamps
    retried = run_sweep(cases, tmp_path, fmu_dir, swept={"comm_step"}, scheduler=scheduler, progress=False,
                        stop_time=STOP, retry_failed=True)
    after = [_case_file(tmp_path, case).stat().st_mtime_ns for case in cases]
    assert after[0] == stamps[0] and after[1] != stamps[1]
    assert retried[1]["failed"] and retried[1]["reason"] == rows[1]["reason"]


CORRUPTIONS = {
    "truncated": lambda text, other: text[: len(text) // 2],
    "empty object": lambda text, other: "{}",
    "null": lambda text, other: "null",
    "a list": lambda text, other: "[1, 2]",
    "another case's file": lambda text, other: other,
    "a row edited": lambda text, other: json.dumps({**json.loads(text), "row": {**json.loads(text)["row"],
                                                                               "slip": "maybe"}}),
    "the key edited": lambda text, other: json.dumps({**json.loads(text), "key": json.loads(other)["key"]}),
}


@pytest.mark.parametrize("corruption", list(CORRUPTIONS))
def test_a_corrupt_case_file_is_named_in_a_warning_and_computed_again(fmu_paths, tmp_path, scheduler, corruption):
    fmu_dir = fmu_paths["PlanarArm"].parent
    cases = sweep_cases(theta2=(0.0, 90.0))
    rows = run_sweep(cases, tmp_path, fmu_dir, swept={"theta2"}, scheduler=scheduler, progress=False, stop_time=1.0)
    first, second = (_case_file(tmp_path, case) for case in cases)
    first.write_text(CORRUPTIONS[corruption](first.read_text(), second.read_text()))
    with pytest.warns(ResultFileWarning) as caught:
        again = run_sweep(cases, tmp_path, fmu_dir, swept={"theta2"}, scheduler=scheduler, progress=False,
                          stop_time=1.0)
    messages = [str(w.message) for w in caught if issubclass(w.category, ResultFileWarning)]
    assert len(messages) == 1 and messages[0].startswith(str(first)) and "\n" not in messages[0]
    assert again == rows  # computed again: the same numbers, each case once
    lines = (tmp_path / "sweep.csv").read_text().splitlines()
    assert [line.split(",")[1] for line in lines[1:]] == ["0.0", "90.0"]


def test_grids_are_counted_before_they_are_built():
    with pytest.raises(SweepError, match="1000001 values"):
        parse_values("0:1:1e-6", "--theta2")
    with pytest.raises(SweepError, match="has 1000000000001 values; a sweep takes at most 100000"):
        parse_values("0:1:1e-12", "--theta2")
    assert grid_size(theta1=range(1000), theta2=range(1000)) == 1_000_000
    with pytest.raises(SweepError, match="the grid has 1000000 cases; a sweep takes at most 100000"):
        sweep_cases(theta1=tuple(range(1000)), theta2=tuple(range(1000)))
    assert grid_size(theta2=range(360), step1=range(1, 61)) == len(sweep_cases(
        theta2=tuple(float(a) for a in range(360)), step1=tuple(float(s) for s in range(1, 61)))) == 21600


def test_bad_options_are_refused_before_any_case_runs(fmu_paths, tmp_path):
    fmu_dir = fmu_paths["PlanarArm"].parent
    for workers in (0, -1):
        with pytest.raises(SweepError, match="--workers must be a whole number >= 1"):
            run_sweep(sweep_cases(), tmp_path, fmu_dir, workers=workers, progress=False)
    for stop in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(SweepError, match="--stop-time must be a finite number > 0"):
            run_sweep(sweep_cases(), tmp_path, fmu_dir, stop_time=stop, progress=False)
    with pytest.raises(SweepError, match="--comm-step 0.0003 s does not divide --sample-period 0.001 s"):
        sweep_cases(controller=("digital",), comm_step=(3e-4, 5e-4), sample_period=(1e-3,))
    with pytest.raises(SweepError, match="--payload must be >= 0 kg and at most 81.56 kg"):
        sweep_cases(payload=(0.0, 1e9))
    with pytest.raises(SweepError, match="--sample-period must lie in"):
        sweep_cases(controller=("digital",), sample_period=(1e-300,))
    with pytest.raises(SweepError, match="--comm-step must be >= 1e-06 s"):
        sweep_cases(comm_step=(1e-300,))
    assert not list(tmp_path.iterdir())  # nothing was started


def test_a_broken_fmu_is_refused_before_any_case_runs(fmu_paths, tmp_path):
    fmu_dir = tmp_path / "fmus"
    shutil.copytree(fmu_paths["PlanarArm"].parent, fmu_dir)
    (fmu_dir / "PlanarArm.fmu").write_bytes(b"not a zip")
    with pytest.raises(FmuFileError, match="PlanarArm.fmu: not a readable FMU archive"):
        run_sweep(sweep_cases(), tmp_path / "out", fmu_dir, progress=False)


@pytest.mark.parametrize("steps", [5, 11])
def test_tasks_hold_each_case_once_a_design_together_and_end_one_case_a_task(steps):
    """The native cases of one design (here: one theta20) run in one task (in ceil(n / CASES_PER_TASK)
    if it has more), designs together while they fit in CASES_PER_TASK; the last 2 x threads cases run
    alone; every case once, in design order. On the pythonfmu units every case alone."""
    cases = sweep_cases(theta2=(0.0, 30.0, 60.0, 90.0), step1=tuple(5.0 * (k + 1) for k in range(steps)))
    tasks = _tasks(cases, "native", threads=2)
    assert [c.key() for task in tasks for c in task] == [c.key() for c in cases]  # grouped by theta20 already
    assert all(len(task) == 1 for task in tasks[-4:])
    assert all(len(task) <= CASES_PER_TASK for task in tasks)
    head = tasks[:-4]
    for theta2 in (0.0, 30.0, 60.0, 90.0):
        count = sum(c.theta2 == theta2 for task in head for c in task)
        holding = sum(any(c.theta2 == theta2 for c in task) for task in head)
        assert holding == -(-count // CASES_PER_TASK)
    if steps == 5:  # designs of 5 cases: one a task (two do not fit in 8); of the last, 1 before the tail
        assert [len(task) for task in tasks] == [5, 5, 6, 1, 1, 1, 1]
    assert all(len(task) == 1 for task in _tasks(cases, "python", threads=2))
    assert all(len(task) == 1 for task in _tasks(cases[:4], "native", threads=2))  # no more than 2 x threads


def test_a_local_cluster_leaves_this_process_environment_as_it_was():
    """distributed sets its workers' variables in the spawning process (MALLOC_TRIM_THRESHOLD_,
    OMP_NUM_THREADS, ...), which every later subprocess would inherit; local_cluster undoes that."""
    before = dict(os.environ)
    with local_cluster(1):
        assert dict(os.environ) == before
    assert dict(os.environ) == before
