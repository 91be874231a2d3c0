"""armcosim reproduce on a reduced case set: Table V.8's slip column and the co-simulation's max
error against the monolithic loop, the report and the figures (the full run is benchmarks' job)."""
import csv

import pytest

from cosim.thesis.reproduce import reproduce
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
