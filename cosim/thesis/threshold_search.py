"""The bisection of ``armcosim conclusions``: the smallest holding torque, the shortest ramp, at which a run no longer slips.

A search is a generator (:func:`threshold_search`): it yields the points it wants run and is sent
their sweep rows, so that several searches can share one batch of cases per round on the sweep
engine (:func:`run_searches`). Nothing here knows the arm: a row is judged by :func:`outcome`.
"""
import math

__all__ = [
    "SAVED",
    "SLIPS",
    "UNSTABLE",
    "FAILED",
    "TOLERANCE",
    "SPREAD",
    "GROWTH",
    "FLOOR",
    "DIGITS",
    "outcome",
    "round_point",
    "threshold_search",
    "run_searches",
]

#: Bisection: stop when the bracket is within this fraction of its upper end.
TOLERANCE = 0.01
#: First bracket around a prediction: prediction * (1 -+ SPREAD); widened by GROWTH while it does not
#: bracket.
SPREAD = 0.01
GROWTH = 1.1
#: Outcomes of a run (:func:`outcome`).
SAVED, SLIPS, UNSTABLE, FAILED = "saved", "slips", "unstable", "failed"
#: The smallest x a search tries, as a fraction of its bracket's upper end.
FLOOR = 1e-3
#: Significant digits of a searched value (the case key is the same on every rerun).
DIGITS = 6


def outcome(row):
    """How a sweep row ended: ``"saved"`` (settled, no slip), ``"slips"`` (settled, slipped),
    ``"unstable"`` (the nonlinear loop diverged in a step, or was not within 1 deg of its command at
    the end) or ``"failed"`` (anything else: the linear loop is stable by design, so its failure, or a
    setting refused before a run -- an off-grid ramp, a bad parameter -- is an error, no finding).

    Examples
    --------
    >>> outcome({"stable": "Y", "slip": "N"}), outcome({"stable": "N", "slip": "-", "reason": "ends 2 deg from"})
    ('saved', 'unstable')
    >>> outcome({"stable": "N", "slip": "-", "reason": "linear arm: breakpoint 0.3 s is not on the grid"})
    'failed'
    """
    if row["stable"] != "Y":
        reason = str(row.get("reason", ""))
        lost = reason.startswith("ends ") or (reason.startswith("nonlinear arm") and "fmi2DoStep" in reason)
        return UNSTABLE if lost else FAILED
    return SLIPS if row["slip"] == "Y" else SAVED


def round_point(value, quantum=None):
    """``value`` to DIGITS significant digits, or to a whole multiple (>= 1) of ``quantum`` (a point
    of a search: the same case key on every rerun).

    Examples
    --------
    >>> round_point(0.28731234567), round_point(0.2873, 5e-4)
    (0.287312, 0.2875)
    """
    if quantum:
        return float(f"{max(1, round(value / quantum)) * quantum:.{DIGITS + 3}g}")
    return float(f"{value:.{DIGITS}g}")


def _bracket(results):
    """(largest x that still slips, smallest x that does not) of the rows so far, None if there is none."""
    stopped = sorted(x for x, row in results.items() if outcome(row) in (SAVED, UNSTABLE))
    high = stopped[0] if stopped else None
    slipping = [x for x, row in results.items() if outcome(row) == SLIPS and (high is None or x < high)]
    return (max(slipping) if slipping else None), high


def threshold_search(guess, known, limit, tolerance=TOLERANCE, spread=SPREAD, growth=GROWTH, quantum=None):
    """Bisection for the smallest x (a holding torque, a ramp duration) at which a run no longer slips.

    A generator: it yields lists of x to run and is sent ``{x: row}`` (sweep rows) for them. Larger x
    is assumed to help (monotone), and a run that is lost (:func:`outcome` ``"unstable"``) counts as
    not slipping any more -- so the bracket closes on the first x at which the run either is saved
    or is lost, and which of the two it is decides the answer.

    The search ends: going up stops at ``limit``, going down (only while the lowest x tried is saved)
    at ``limit * FLOOR``, and the bisection halves a bracket of positive width.

    Parameters
    ----------
    guess : float
        A prediction of the answer: the first bracket is ``guess * (1 -+ spread)``, widened by
        ``growth`` until it brackets (a guess that is not a positive number: ``limit * FLOOR``).
    known : dict
        ``{x: row}`` already run (the printed case: torque 4.3 N.m, or ramp 0).
    limit : float
        The largest x tried (> 0).
    tolerance : float
        The search stops when ``high - low <= tolerance * high``.
    quantum : float, optional
        Every x a whole multiple of it (a ramp must end on the communication grid).

    Returns
    -------
    dict
        ``answer`` (the smallest x found not to slip, None if none up to ``limit``), ``below``
        (the largest x found to slip, None if none above the floor), ``outcome`` at ``answer``
        (``"saved"`` or ``"unstable"``, ``"slips"`` when even ``limit`` slips, ``"failed"`` with a
        ``reason`` when a case did not run), ``results`` (every row, by x).

    Examples
    --------
    A run slips below x = 3.3 (a stand-in for the co-simulation):

    >>> search = threshold_search(3.0, {}, 100.0)
    >>> points = next(search)
    >>> try:
    ...     while True:
    ...         points = search.send({x: {"stable": "Y", "slip": "Y" if x < 3.3 else "N"} for x in points})
    ... except StopIteration as stop:
    ...     result = stop.value
    >>> 3.3 <= result["answer"] <= 3.3 / (1 - TOLERANCE), result["outcome"]
    (True, 'saved')
    """
    results = dict(known)
    floor = limit * FLOOR

    def point(x):
        return round_point(min(limit, max(floor, x)), quantum)

    def failure():
        failed = [x for x, row in results.items() if outcome(row) == FAILED]
        if failed:
            return {"answer": None, "below": None, "outcome": FAILED, "results": results,
                    "reason": results[failed[0]]["reason"]}
        return None

    if not (isinstance(guess, (int, float)) and math.isfinite(guess) and guess > 0):
        guess = floor
    results.update((yield sorted({point(guess * (1.0 - spread)), point(guess * (1.0 + spread))})))
    low, high = _bracket(results)
    while high is None and not failure():  # everything tried slips: go up
        top = max(results)
        if top >= limit:
            return {"answer": None, "below": top, "outcome": SLIPS, "results": results}
        results.update((yield [point(top * growth)]))
        low, high = _bracket(results)
    while low is None and not failure():  # nothing tried slips: go down, while what was tried is saved
        if outcome(results[high]) != SAVED or high <= floor:
            return {"answer": high, "below": None, "outcome": outcome(results[high]), "results": results}
        results.update((yield [point(high / growth)]))
        low, high = _bracket(results)
    while not failure() and high - low > max(tolerance * high, quantum or 0.0):
        middle = point(0.5 * (low + high))
        if not low < middle < high:  # the grid or the floor allows no point in between
            break
        results.update((yield [middle]))
        low, high = _bracket(results)
    return failure() or {"answer": high, "below": low, "outcome": outcome(results[high]), "results": results}


def run_searches(searches, make_case, run):
    """Drive several :func:`threshold_search` generators together, one batch of cases per round.

    Parameters
    ----------
    searches : dict
        ``{name: generator}``.
    make_case : callable
        ``make_case(name, x)`` -> :class:`SweepCase`.
    run : callable
        ``run(cases)`` -> the sweep rows of the cases, in order (:func:`cosim.thesis.sweep.run_sweep`).

    Returns
    -------
    dict
        ``{name: the search's result}``.
    """
    pending, done = {}, {}
    for name, search in searches.items():
        try:
            pending[name] = next(search)
        except StopIteration as stop:
            done[name] = stop.value
    while pending:
        wanted = {(name, x): make_case(name, x) for name, xs in pending.items() for x in xs}
        cases = list(dict.fromkeys(wanted.values()))
        rows = {case.key(): row for case, row in zip(cases, run(cases))}
        following = {}
        for name, xs in pending.items():
            try:
                following[name] = searches[name].send({x: rows[wanted[(name, x)].key()] for x in xs})
            except StopIteration as stop:
                done[name] = stop.value
        pending = following
    return done
