"""Exceptions of the pole-placement design, and the collector with which a validator raises them once."""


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


class ProblemCollector:
    """The problems a validator finds in several arguments, each with its error type, raised once.

    A validator checks every argument before it gives up, so that a user sees every problem of a
    call at once; :meth:`raise_if_any` then raises the problems' common type (or :class:`DesignError`
    when they are of different kinds) with every message.

    Examples
    --------
    >>> from controller_fmu.poles import validate_pole_set
    >>> problems = ProblemCollector()
    >>> problems.add(InvalidSamplingError, "sample_period must be a finite number > 0 [s]; got -1")
    >>> problems.collect(validate_pole_set, [-1.0, 2.0], 2) is None
    True
    >>> problems.raise_if_any()
    Traceback (most recent call last):
    ...
    controller_fmu.errors.DesignError: sample_period must be a finite number > 0 [s]; got -1; poles: every pole must have a negative real part (Re(s) < 0); got 2
    """

    def __init__(self):
        self._found = []

    def __bool__(self):
        return bool(self._found)

    def add(self, kind, message):
        """Record ``message`` (a str naming its parameter) as a problem of type ``kind``."""
        self._found.append((kind, message))

    def collect(self, validator, *args, **kwargs):
        """``validator(*args, **kwargs)``; if it raises a :class:`DesignError`, its problems are
        recorded (with its type) and None is returned."""
        try:
            return validator(*args, **kwargs)
        except DesignError as error:
            self._found.extend((type(error), message) for message in error.problems)
            return None

    def raise_if_any(self):
        """Raise every problem recorded, once: their type if they share one, else DesignError."""
        if not self._found:
            return
        kinds = {kind for kind, _ in self._found}
        kind = kinds.pop() if len(kinds) == 1 else DesignError
        raise kind([message for _, message in self._found])
