"""cosim.thesis.sweep and ``armcosim sweep``: the grid, a row against the single-case run, resume, and a
Dask scheduler with workers started here on loopback."""
import json
import math
import socket
import subprocess
import sys
import time

import pytest

from cosim.cli import _sweep_grid, build_parser
from cosim.thesis.cases import Case
from cosim.thesis.experiments import simulate_case
from cosim.thesis.metrics import table_v8_record
from cosim.thesis.sweep import SweepCase, SweepError, parse_values, run_sweep, sweep_cases, sweep_row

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
    linear = simulate_case(Case("a", (0.0, 0.0), "step", (10.0, 10.0), "linear", stop_time=STOP), fmu_dir)
    nonlinear = simulate_case(Case("b", (0.0, 0.0), "step", (10.0, 10.0), "nonlinear", stop_time=STOP), fmu_dir)
    expected = table_v8_record(linear, nonlinear, (0.0, 0.0), (math.radians(10.0),) * 2)
    row = sweep_row(case, fmu_dir, STOP)
    assert {name: row[name] for name in expected} == expected
    assert expected["slip"] == "N" and 4.2 < expected["max_tau"] < 4.3  # Table V.8: no slip at 10 deg
    assert row["stable"] == "Y"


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
    that case diverge alone: the reason is the FMU's refusal of the non-finite input."""
    cases = sweep_cases(comm_step=(5e-4, 2e-3))
    rows = run_sweep(cases, tmp_path, fmu_paths["PlanarArm"].parent, swept={"comm_step"}, workers=2, progress=False,
                     stop_time=STOP)
    assert [row["stable"] for row in rows] == ["Y", "N"]
    assert "must be finite" in rows[1]["reason"] or "diverge" in rows[1]["reason"], rows[1]["reason"]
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
