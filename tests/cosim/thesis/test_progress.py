"""Progress of long runs: a bar on a terminal, one line per tenth of the work elsewhere."""
import io

import dask

from cosim.thesis.progress import Progress, dask_progress, is_terminal


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def _tasks(count):
    return [dask.delayed(lambda k: k * k)(k) for k in range(count)]


def test_in_a_log_a_phase_writes_a_line_per_tenth_and_one_at_the_end():
    out = io.StringIO()
    assert not is_terminal(out)
    with dask_progress("simulations", out):
        results = dask.compute(*_tasks(40), scheduler="sync")
    assert list(results) == [k * k for k in range(40)]
    lines = out.getvalue().splitlines()
    assert 1 <= len(lines) <= 10 and "\r" not in out.getvalue()  # 40 tasks: at most one line per tenth
    assert lines[-1].startswith("simulations: 40/40 tasks (100 %), done in")


def test_on_a_terminal_the_bar_is_redrawn_in_place():
    out = _Terminal()
    with dask_progress("simulations", out):
        dask.compute(*_tasks(5), scheduler="sync")
    assert "\r" in out.getvalue() and "100% Completed" in out.getvalue()


def test_a_phase_of_few_items_still_reports_each_tenth_it_reaches():
    out = io.StringIO()
    progress = Progress("building", 3, out, unit="designs")
    for _ in range(3):
        progress.advance()
    assert [line.split(",")[0] for line in out.getvalue().splitlines()] == [
        "building: 1/3 designs (30 %)", "building: 2/3 designs (60 %)", "building: 3/3 designs (100 %)"]
