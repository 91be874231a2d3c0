"""Progress of long runs: a bar on a terminal, a few plain lines anywhere else.

On a terminal the bar is redrawn in place (Dask's :class:`dask.diagnostics.ProgressBar` for a Dask
computation). Written into a file or a CI log, a redrawn bar becomes one long line per second, so
there a phase reports one line each time another tenth of its work is done and one line when it
ends, as pip and tqdm do when their output is not a terminal.
"""
import sys
import time
from contextlib import contextmanager

from dask.callbacks import Callback
from dask.diagnostics import ProgressBar

__all__ = ["is_terminal", "LineProgress", "dask_progress", "Progress"]


def is_terminal(stream=None):
    """Whether ``stream`` (default standard output) is an interactive terminal."""
    stream = sys.stdout if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except ValueError:  # a closed stream
        return False


class Progress:
    """Count finished items of a phase; print ``"<phase>: k/n (p %)"`` at each further tenth and at the end.

    Parameters
    ----------
    phase : str
        What is being done (the start of every line).
    total : int
        Items in the phase.
    stream : file, optional
        Default standard output.
    unit : str
        What an item is, for the lines ("tasks", "cases").

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> progress = Progress("simulations", 20, out)
    >>> for _ in range(20):
    ...     progress.advance()
    >>> lines = out.getvalue().splitlines()
    >>> len(lines), lines[0].split(",")[0], lines[-1].split(",")[0]
    (10, 'simulations: 2/20 tasks (10 %)', 'simulations: 20/20 tasks (100 %)')
    """

    def __init__(self, phase, total, stream=None, unit="tasks"):
        self.phase = phase
        self.total = max(int(total), 0)
        self.stream = sys.stdout if stream is None else stream
        self.unit = unit
        self.done = 0
        self._tenths = 0
        self._started = time.perf_counter()

    def advance(self, count=1):
        self.done += count
        tenths = 10 if self.total == 0 else min(10, self.done * 10 // self.total)
        if tenths > self._tenths:
            self._tenths = tenths
            elapsed = time.perf_counter() - self._started
            end = f", done in {elapsed:.1f} s" if tenths == 10 else f", {elapsed:.0f} s"
            print(f"{self.phase}: {self.done}/{self.total} {self.unit} ({10 * tenths} %){end}", file=self.stream,
                  flush=True)


class LineProgress(Callback):
    """A Dask callback that reports a computation as :class:`Progress` lines (for logs, not terminals)."""

    def __init__(self, phase, stream=None):
        super().__init__()
        self._phase = phase
        self._stream = stream
        self._progress = None

    def _start_state(self, dsk, state):
        total = sum(len(state[k]) for k in ("ready", "waiting", "running", "finished"))
        self._progress = Progress(self._phase, total, self._stream)
        self._progress.advance(len(state["finished"]))

    def _posttask(self, key, result, dsk, state, worker_id):
        if self._progress is not None:
            self._progress.advance()


@contextmanager
def dask_progress(phase, stream=None):
    """Dask's progress bar on a terminal, :class:`LineProgress` lines elsewhere, for the computations
    inside the ``with`` block."""
    stream = sys.stdout if stream is None else stream
    if is_terminal(stream):
        with ProgressBar(dt=1.0, out=stream):
            yield
    else:
        with LineProgress(phase, stream):
            yield
