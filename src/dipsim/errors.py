"""Errors that carry a one-line message for the user.

Library code raises :class:`InputError` for bad input (a ValueError, so plain Python callers can
catch it as such); the CLI prints its message on one line and exits with status 2.
"""


class InputError(ValueError):
    """Bad input: the message names the parameter and what is allowed."""


START_OVER = "run with --force to start over"


class DamagedRunError(InputError):
    """A run directory's files cannot be resumed from (a checkpoint unreadable, missing, or not
    of its trajectory or configuration): that run cannot resume (a sweep reports the point as
    failed and goes on with the others). ``fix`` says what to do; the default, starting over,
    is said another way where --force does not exist (:meth:`starting_over`)."""

    def __init__(self, problem: str, fix: str = START_OVER):
        super().__init__(problem, fix)  # both in args: the error pickles (dask workers)
        self.problem, self.fix = problem, fix

    def __str__(self) -> str:
        return f"{self.problem}; {self.fix}"

    def starting_over(self, how: str) -> "DamagedRunError":
        """This error, with ``how`` to start over instead of --force."""
        return DamagedRunError(self.problem, how if self.fix == START_OVER else self.fix)


EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # Ctrl-C: 128 + SIGINT, the shell convention
