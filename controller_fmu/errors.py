"""Exceptions of the pole-placement design."""


class DesignError(ValueError):
    """Base class: the design cannot be carried out for the data given.

    ``problems`` lists every problem found; the message joins them.
    """

    def __init__(self, problems):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


class InvalidPoleSetError(DesignError):
    """A pole set is of the wrong size, not self-conjugate, not finite or not stable."""


class InvalidSamplingError(DesignError):
    """A sample period that is not a finite number > 0, or an unknown discretisation method."""


class NotControllableError(DesignError):
    """The pair (A, B) is not completely state controllable, or B is not of full column rank."""


class NotCoprimeError(DesignError):
    """R(s) and P(s) are not relatively right prime (the plant is not observable)."""


class InvalidSystemError(DesignError):
    """The matrices A, B, C, D do not have consistent, finite shapes."""
