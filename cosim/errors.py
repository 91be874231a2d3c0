"""The exceptions of ``cosim``, one base for every kind of failure.

* :class:`InputError` (a ``ValueError``): an argument is not what a function or command accepts.
  It carries ``problems``, every problem found (each naming the parameter, what is allowed and what
  came), so that a validator can collect them all and raise once.
* :class:`CoSimulationError` (a ``RuntimeError``): an FMU call failed, an engine stopped, or a loop
  diverged while running.
"""

__all__ = ["InputError", "CoSimulationError", "UnknownVariableError", "ExportError"]


class InputError(ValueError):
    """Bad input; ``problems`` lists every problem found, the message joins them.

    Parameters
    ----------
    problems : str or sequence of str
        Each names the parameter, what is allowed and what came.

    Examples
    --------
    >>> str(InputError(["stop_time must be > 0 s, got -1", "step_size must be > 0 s, got nan"]))
    'stop_time must be > 0 s, got -1; step_size must be > 0 s, got nan'
    """

    def __init__(self, problems):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


class CoSimulationError(RuntimeError):
    """An FMU call failed, an engine stopped early, or the coupled loop diverged."""


class UnknownVariableError(KeyError, InputError):
    """A component or variable named in a system description does not exist."""

    def __init__(self, problems):
        InputError.__init__(self, problems)

    def __str__(self):
        return "; ".join(self.problems)


class ExportError(InputError):
    """A system cannot be exported (container FMU, SSP) or run in an engine as asked."""
