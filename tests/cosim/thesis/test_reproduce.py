"""armcosim reproduce on a reduced case set: Table V.8's slip column and the co-simulation's max
error against the monolithic loop, the report and the figures (the full run is benchmarks' job)."""
import csv
import dataclasses
import json

import pytest

from cosim.thesis.cases import Case
from cosim.thesis.reproduce import reproduce, run_case
from cosim.thesis.stored import ResultFileWarning
from cosim.thesis.report import thesis_data_directory


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory, fmu_paths):
    out = tmp_path_factory.mktemp("reproduce")
    fmu_dir = next(iter(fmu_paths.values())).parent
    assert reproduce(out, workers=2, quick=True, fmu_dir=fmu_dir) == 0
    return out


def _thesis_rows():
    with open(thesis_data_directory() / "table_V8.csv") as handle:
        return {(int(r["theta10"]), int(r["theta20"]), int(r["dv"])): r for r in csv.DictReader(handle)}


def test_table_V8_slip_column_and_max_error(reproduced):
    thesis = _thesis_rows()
    with open(reproduced / "table_V8.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [*rows[0]] == ["theta10", "theta20", "dv", "lin_po", "lin_st", "nl_po", "nl_st", "max_err", "slip", "max_tau",
                          "max_dtheta_e"]
    assert len(rows) == 3
    for row in rows:
        printed = thesis[(int(row["theta10"]), int(row["theta20"]), int(row["dv"]))]
        assert row["slip"] == printed["slip"]
        # the thesis' max errors follow from the model within ~10 %, one row excepted (0/30/10: the
        # report's discussion)
        assert float(row["max_err"]) == pytest.approx(float(printed["max_err"]), rel=0.1)


def test_report_compares_with_the_monolithic_loop(reproduced):
    report = (reproduced / "report.md").read_text()
    assert "Slip column equal to the thesis' in 3 of 3 rows" in report
    assert "within\n2 % of the monolithic reference in 3 of 3 rows" in report
    assert "Settling time" in report
    for figure in ("V.1", "V.2", "V.11"):
        assert (reproduced / "figures" / f"Figure_{figure}.png").stat().st_size > 10_000


def test_a_second_run_resumes_from_the_saved_runs(reproduced, fmu_paths):
    runs = sorted((reproduced / "runs").glob("*.csv"))
    stamps = {path: path.stat().st_mtime_ns for path in runs}
    fmu_dir = next(iter(fmu_paths.values())).parent
    assert reproduce(reproduced, workers=1, quick=True, fmu_dir=fmu_dir) == 0
    assert all(path.stat().st_mtime_ns == stamp for path, stamp in stamps.items())


# -- runs/ files: reused only when their record matches the case, its FMUs and its files -----------------

SHORT = Case("V8_short_linear", theta0_deg=(0.0, 0.0), kind="step", delta_deg=(10.0, 10.0), plant="linear",
             stop_time=0.5)
OTHER = Case("V8_other_linear", theta0_deg=(0.0, 30.0), kind="step", delta_deg=(10.0, 10.0), plant="linear",
             stop_time=0.5)


@pytest.fixture
def runs(tmp_path, fmu_paths):
    """SHORT and OTHER run once into tmp_path (each: record, CSV and reference CSV)."""
    fmu_dir = next(iter(fmu_paths.values())).parent
    first = {case.name: run_case(case, fmu_dir, tmp_path) for case in (SHORT, OTHER)}
    return fmu_dir, first


def _json_edit(change):
    def edit(path, other):
        data = json.loads(path.read_text())
        change(data)
        path.write_text(json.dumps(data))
    return edit


RUN_CORRUPTIONS = {
    "record truncated": ("json", lambda path, other: path.write_text(path.read_text()[:40])),
    "record {}": ("json", lambda path, other: path.write_text("{}")),
    "record null": ("json", lambda path, other: path.write_text("null")),
    "record [1,2]": ("json", lambda path, other: path.write_text("[1, 2]")),
    "another case's record": ("json", lambda path, other: path.write_text(other.read_text())),
    "another case's CSV": ("csv", lambda path, other: path.write_bytes(other.with_suffix(".csv").read_bytes())),
    "CSV truncated": ("csv", lambda path, other: path.write_bytes(path.read_bytes()[:300])),
    "reference CSV edited": ("reference.csv", lambda path, other: path.write_text(
        path.read_text().replace("\n0.0", "\n1e300", 1))),
    "record lies about its rows": ("json", _json_edit(lambda data: data["files"]["cosim"].update(rows=3))),
}


@pytest.mark.parametrize("corruption", list(RUN_CORRUPTIONS))
def test_a_corrupt_run_file_is_named_in_a_warning_and_run_again(runs, tmp_path, corruption):
    fmu_dir, first = runs
    suffix, corrupt = RUN_CORRUPTIONS[corruption]
    target = tmp_path / f"{SHORT.name}.{suffix}"
    corrupt(target, tmp_path / f"{OTHER.name}.json")
    with pytest.warns(ResultFileWarning) as caught:
        again = run_case(SHORT, fmu_dir, tmp_path)
    messages = [str(w.message) for w in caught if issubclass(w.category, ResultFileWarning)]
    assert len(messages) == 1 and "\n" not in messages[0]
    assert messages[0].startswith(str(tmp_path / SHORT.name))
    assert again["wall"] is not None  # simulated again, not loaded
    for kind in ("cosim", "reference"):
        assert again[kind].tolist() == first[SHORT.name][kind].tolist()
    reloaded = run_case(SHORT, fmu_dir, tmp_path)  # and now it is reused
    assert reloaded["wall"] is None and reloaded["cosim"].tolist() == again["cosim"].tolist()


def test_a_run_is_reused_only_with_the_same_fmus_and_case(runs, tmp_path):
    fmu_dir, first = runs
    assert run_case(SHORT, fmu_dir, tmp_path)["wall"] is None  # reused
    identities = {name: {"model": name, "guid": "{x}", "sha256": "0" * 64}
                  for name in ("PlanarArm", "PlanarArmLinear", "PolePlacementController",
                               "DigitalPolePlacementController")}
    assert run_case(SHORT, fmu_dir, tmp_path, fmu_identities=identities)["wall"] is not None  # other FMUs
    longer = dataclasses.replace(SHORT, stop_time=1.0)  # the same name, another case
    with pytest.warns(ResultFileWarning, match="records another case"):
        rerun = run_case(longer, fmu_dir, tmp_path)
    assert rerun["wall"] is not None and rerun["cosim"]["time"][-1] == 1.0


# -- a machine with no C compiler at all ---------------------------------------------------------------

def test_without_any_c_compiler_the_job_runs_on_the_pythonfmu_units_and_says_so_once(tmp_path):
    """No cc, gcc, clang on PATH and no ziglang (blocked in every process of the run, the workers and
    the compilers' too, as Python's documented ``sys.modules[name] = None`` does): reproduce still
    completes, on the pythonfmu units, and says why in one line."""
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    bin_dir = tmp_path / "bin"  # the one program on PATH: this Python
    bin_dir.mkdir()
    (bin_dir / "python").symlink_to(sys.executable)
    assert all(shutil.which(name, path=str(bin_dir)) is None for name in ("cc", "gcc", "clang"))
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text("import sys\nsys.modules['ziglang'] = None  # not installed\n")
    checkout = Path(__file__).resolve().parents[3]
    environment = {key: value for key, value in os.environ.items() if key not in ("CC", "PYTHONPATH")}
    environment.update(PATH=str(bin_dir), PYTHONPATH=os.pathsep.join([str(site), str(checkout)]))
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "cosim", "reproduce", "--quick", "--workers", "2", "--out", str(out)],
                            cwd=tmp_path, env=environment, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    said = [line for line in result.stdout.splitlines() if "cannot be built here" in line]
    assert len(said) == 1, result.stdout
    assert "no C compiler found" in said[0] and "pythonfmu units" in said[0]
    report = (out / "report.md").read_text()
    assert "pythonfmu" in report.split("\n\n", 2)[1] and "native C units" not in report
    assert "Slip column equal to the thesis' in 3 of 3 rows" in report
    assert not [path for path in (out / "fmus").rglob("*") if "C-" in path.name or path.name.endswith("C.fmu")]
