"""cosim.thesis.threshold_search: the bisections of armcosim conclusions, against stand-ins for the
co-simulation whose thresholds are known (the study's own answers are checked by runs in
tests/cosim/thesis/test_conclusions.py)."""
import pytest

from cosim.thesis.threshold_search import (
    FAILED,
    FLOOR,
    SAVED,
    SLIPS,
    TOLERANCE,
    UNSTABLE,
    outcome,
    round_point,
    run_searches,
    threshold_search,
)


def _drive(search, evaluate):
    """Run a threshold_search against a stand-in for the co-simulation; return its result and the x run."""
    tried = []
    points = next(search)
    try:
        while True:
            tried += points
            points = search.send({x: evaluate(x) for x in points})
    except StopIteration as stop:
        return stop.value, tried


def _row(kind):
    return {SAVED: {"stable": "Y", "slip": "N"}, SLIPS: {"stable": "Y", "slip": "Y"},
            UNSTABLE: {"stable": "N", "slip": "-", "reason": "ends 3 deg from its command at t = 15 s"},
            FAILED: {"stable": "N", "slip": "-", "reason": "linear arm: breakpoint 0.1 s is not on the grid"}}[kind]


@pytest.mark.parametrize("guess", [1.0, 3.2, 3.4, 50.0])
def test_the_search_closes_on_the_threshold_to_its_tolerance(guess):
    threshold = 3.3
    result, tried = _drive(threshold_search(guess, {}, 100.0), lambda x: _row(SLIPS if x < threshold else SAVED))
    assert result["outcome"] == SAVED
    assert threshold <= result["answer"] and result["below"] < threshold
    assert result["answer"] - result["below"] <= TOLERANCE * result["answer"]
    assert len(tried) <= 40


def test_a_loop_lost_before_the_slip_stops_is_reported_as_lost():
    result, _ = _drive(threshold_search(5.0, {3.0: _row(SLIPS)}, 100.0),
                       lambda x: _row(SLIPS if x < 4.0 else UNSTABLE))
    assert result["outcome"] == UNSTABLE and 4.0 <= result["answer"] <= 4.0 / (1 - TOLERANCE)


def test_a_narrow_window_between_slip_and_loss_is_found():
    result, _ = _drive(threshold_search(3.0, {}, 100.0),
                       lambda x: _row(SLIPS if x < 3.3 else SAVED if x < 3.5 else UNSTABLE))
    assert result["outcome"] == SAVED and 3.3 <= result["answer"] < 3.5


def test_the_bracket_has_limits():
    result, tried = _drive(threshold_search(5.0, {}, 20.0), lambda x: _row(SLIPS))
    assert result["outcome"] == SLIPS and result["answer"] is None and max(tried) == 20.0
    result, _ = _drive(threshold_search(5.0, {}, 20.0), lambda x: _row(SAVED))  # nothing slips: down to the floor
    assert result["outcome"] == SAVED and result["below"] is None and result["answer"] <= 20.0 * FLOOR * 1.0001


def test_a_grid_and_a_failed_case():
    result, tried = _drive(threshold_search(0.3, {0.0: _row(SLIPS)}, 10.0, quantum=5e-4),
                           lambda x: _row(SLIPS if x < 0.2873 else SAVED))
    assert all(abs(x / 5e-4 - round(x / 5e-4)) < 1e-9 for x in tried)
    assert 0.2873 <= result["answer"] <= 0.2873 + 5e-4 + TOLERANCE * result["answer"]
    result, _ = _drive(threshold_search(0.3, {}, 10.0), lambda x: _row(FAILED))
    assert result["outcome"] == FAILED and "grid" in result["reason"]


class _Case(tuple):
    """A stand-in for SweepCase: (threshold, x) with a key."""

    def key(self):
        return repr(tuple(self))


def test_searches_advance_together_one_batch_per_round():
    batches = []

    def run(cases):
        batches.append(list(cases))
        return [_row(SLIPS if case[1] < case[0] else SAVED) for case in cases]

    searches = {threshold: threshold_search(threshold * 1.3, {}, 100.0) for threshold in (2.0, 7.0)}
    results = run_searches(searches, lambda name, x: _Case((name, x)), run)
    assert 2.0 <= results[2.0]["answer"] < 2.0 / (1 - TOLERANCE) and 7.0 <= results[7.0]["answer"] < 7.0 / (1 - TOLERANCE)
    assert len(batches[0]) == 4  # the first round: both searches' two probes together
    alone = [len(_drive(threshold_search(t * 1.3, {}, 100.0), lambda x, t=t: _row(SLIPS if x < t else SAVED))[1])
             for t in (2.0, 7.0)]
    assert sum(len(batch) for batch in batches) == sum(alone)  # nothing run twice
    assert len(batches) < sum(alone) / 2  # ... and in rounds shared by both


def test_outcome_reads_a_sweep_row():
    assert [outcome(_row(kind)) for kind in (SAVED, SLIPS, UNSTABLE, FAILED)] == [SAVED, SLIPS, UNSTABLE, FAILED]
    diverged = {"stable": "N", "slip": "-", "reason": "nonlinear arm: plant: fmi2DoStep(t = 1.5 s) returned fmi2Fatal"}
    assert outcome(diverged) == UNSTABLE


def test_a_point_is_rounded_to_its_digits_or_its_grid():
    assert round_point(1.23456789) == 1.23457
    assert round_point(0.2873, 5e-4) == 0.2875 and round_point(1e-5, 5e-4) == 5e-4  # at least one quantum

