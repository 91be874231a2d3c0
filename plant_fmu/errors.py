"""Exceptions of the arm model."""


class InvalidParameterError(ValueError):
    """A physical constant or an input is outside what the model allows.

    The message lists every offending parameter, what was allowed and what came.
    """

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))
