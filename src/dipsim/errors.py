"""Errors that carry a one-line message for the user.

Library code raises :class:`InputError` for bad input (a ValueError, so plain Python callers can
catch it as such); the CLI prints its message on one line and exits with status 2.
"""


class InputError(ValueError):
    """Bad input: the message names the parameter and what is allowed."""


class DamagedRunError(InputError):
    """A run directory's checkpoint cannot be read: that run cannot resume (a sweep reports the
    point as failed and goes on with the others)."""


EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # Ctrl-C: 128 + SIGINT, the shell convention
